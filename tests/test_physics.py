"""The engine against theory: periods, energy, momentum, contact sinking, servos, and ABA
against an independent numpy computation."""
import numpy as np
import pytest

import taichi_so as ts

G = 9.81


def test_pendulum_small_amplitude_period():
    sim = ts.Simulation("pendulum", controller="constant", params={"angle": 0.05, "length": 1.0})
    out = sim.run(seconds=20, record=("joints",))
    q, t = out["q"][:, 0, 0], out["time"]
    i = np.nonzero((q[:-1] < 0) & (q[1:] >= 0))[0]
    crossings = t[i] - q[i] * (t[i + 1] - t[i]) / (q[i + 1] - q[i])
    period = np.diff(crossings).mean()
    theory = 2 * np.pi * np.sqrt(1.0 / G) * (1 + 0.05 ** 2 / 16)
    assert len(crossings) >= 8
    assert abs(period / theory - 1) < 1e-4


def test_resting_sphere_sinks_mg_over_k():
    # sphere plastic(40) on ground plastic(40): k = 100*40*40/80 = 2000 N/m; ODE surface layer 1 mm
    mass = np.array([1.0, 2.5])
    sim = ts.Simulation("sphere", envs=2, controller="constant", params={"mass": mass})
    out = sim.run(seconds=6, record=("base",))
    sink = 0.1 - out["base_pos"][-1, :, 2]
    assert sink == pytest.approx(mass * G / 2000.0 + 0.001, rel=1e-6)
    assert np.abs(out["base_vel"][-1]).max() < 1e-6


def _energy_drift(substeps):
    from reference_dynamics import energy
    sim = ts.Simulation("double_pendulum", controller="constant", params={"substeps": substeps, "dt": 0.01})
    m = sim.model

    def total():
        s = sim.snapshot()
        k, p = energy(m, 0, s["base_pos"][0], s["base_quat"][0], s["base_vel"][0], s["q"][0], s["qd"][0], -G)
        return k + p

    e0 = total()
    sim.run(seconds=1.0, record=())
    return (total() - e0) / abs(e0)


def test_double_pendulum_energy_drift_is_first_order():
    coarse, fine = _energy_drift(10), _energy_drift(100)   # h = 1 ms and 0.1 ms
    assert abs(coarse) < 0.05
    ratio = coarse / fine
    assert 5.0 < ratio < 20.0, (coarse, fine)


def _rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _at_origin(s, e):
    """The engine's base velocity (w; velocity of the base origin) as the reference's spatial
    velocity about the world origin, (w; v_O) with v_O = v_p - w x p."""
    w, vp = s["base_vel"][e, :3], s["base_vel"][e, 3:]
    return np.concatenate([w, vp - np.cross(w, s["base_pos"][e])])


def _top_drift(substeps, projection=1):
    from reference_dynamics import momentum
    sim = ts.Simulation("top", controller="constant",
                        params={"gravity": 0.0, "substeps": substeps, "momentum_projection": projection})
    s = sim.snapshot()
    w = np.array([0.3, 4.0, 0.2])   # near the unstable middle axis: a tumbling top
    s["base_vel"][0] = np.concatenate([w, np.zeros(3)])   # the base origin (= centre of mass) at rest
    sim.restore(s)

    def L():
        s = sim.snapshot()
        return momentum(sim.model, 0, s["base_pos"][0], s["base_quat"][0], _at_origin(s, 0), s["q"][0], s["qd"][0])

    lin0, ang0 = L()
    out = sim.run(seconds=5.0, record=("base",))
    lin1, ang1 = L()
    assert np.linalg.norm(lin1 - lin0) < 1e-9
    w_body = [_rot(q).T @ w for q, w in zip(out["base_quat"][:, 0], out["base_angvel"][:, 0])]
    assert min(wb[1] for wb in w_body) < 0.0   # it really tumbles: the middle axis flips
    return np.linalg.norm(ang1 - ang0) / np.linalg.norm(ang0)


def test_free_asymmetric_top_conserves_angular_momentum():
    """Torque-free: plain semi-implicit Euler's angular momentum error is first order in h; the
    momentum projection (the default, kernels/momentum.py) holds it to rounding."""
    coarse, fine = _top_drift(10, 0), _top_drift(100, 0)      # h = 1 ms and 0.1 ms
    assert fine < 5e-4
    assert 5.0 < coarse / fine < 20.0, (coarse, fine)
    assert _top_drift(10) < 1e-12


@pytest.mark.parametrize("floating", [1, 0])
def test_aba_matches_independent_dynamics(floating):
    from reference_dynamics import accelerations
    E = 8
    sim = ts.Simulation("tree", envs=E, controller="constant",
                        params={"segments": 10, "floating": floating, "gravity": -G})
    rng = np.random.default_rng(4)
    s = sim.snapshot()
    nb = sim.model.nb
    q = rng.normal(size=(E, nb)) * 0.7
    qd = rng.normal(size=(E, nb)) * 2.0
    q[:, 0] = qd[:, 0] = 0.0
    quat = rng.normal(size=(E, 4))
    s["base_quat"] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    s["base_pos"] = rng.normal(size=(E, 3))
    s["base_vel"] = rng.normal(size=(E, 6)) * (1.0 if floating else 0.0)
    s["q"], s["qd"] = q, qd
    sim.restore(s)
    a0, qdd = sim.accelerations()
    for e in range(E):
        ra0, rqdd = accelerations(sim.model, e, s["base_pos"][e], s["base_quat"][e], _at_origin(s, e), q[e], qd[e],
                                  np.zeros(nb), -G)
        # the engine's spatial acceleration is about the base origin p0; move it to the world origin
        a0[e, 3:] = a0[e, 3:] - np.cross(a0[e, :3], s["base_pos"][e])
        scale = max(1.0, np.abs(rqdd).max(), np.abs(ra0).max())
        assert np.abs(qdd[e, 1:] - rqdd[1:]).max() / scale < 1e-9
        assert np.abs(a0[e] - ra0).max() / scale < 1e-9


@pytest.mark.parametrize("kind,u,target", [(0, 0.5, 2.0), (1, 0.6, 0.6), (2, 0.6, 0.6)])
def test_servo_reaches_target_within_torque_cap(kind, u, target):
    """Velocity motor (target rate 4*u), PD servo and velocity-controlled servo (target angle);
    substeps=1 so that the applied torque is exactly inertia * (qd_{n+1} - qd_n) / h."""
    cap = 2.0
    sim = ts.Simulation("servo", controller="constant",
                        params={"kind": kind, "u": u, "cap": cap, "gravity": 0.0, "substeps": 1, "dt": 0.001})
    out = sim.run(seconds=6.0, record=("joints",))   # the servo_vel approach is exp(-vmax/2 t)
    q, qd = out["q"][:, 0, 0], out["qd"][:, 0, 0]
    inertia = sim.model.arrays["inertia"][0, 1][1, 1] + 1.0 * 0.25 ** 2   # about the hinge
    torque = inertia * np.diff(np.concatenate([[0.0], qd])) / 0.001
    assert np.abs(torque).max() <= cap * (1 + 1e-9)
    assert np.abs(torque).max() > 0.5 * cap       # the cap was actually reached
    final = qd[-1] if kind == 0 else q[-1]
    assert final == pytest.approx(target, abs=1e-3)


def test_free_body_far_from_the_origin_keeps_its_straight_path():
    """A tumbling free body flying 3 km: the spatial reference point moves with the base, so
    precision and stability do not depend on the distance (the centre of mass moves on a
    straight line at constant velocity, to rounding)."""
    sim = ts.Simulation("top", controller="constant", params={"gravity": 0.0, "substeps": 10})
    s = sim.snapshot()
    v = np.array([30.0, -4.0, 2.0])
    s["base_vel"][0] = np.concatenate([[0.3, 4.0, 0.2], v])
    sim.restore(s)
    p0 = s["base_pos"][0].copy()
    out = sim.run(seconds=100.0, record=("base",), record_every=100)
    drift = out["base_pos"][:, 0] - (p0 + out["time"][:, None] * v)
    assert np.abs(drift).max() < 1e-8 * 3000
    assert np.abs(out["base_vel"][:, 0] - v).max() < 1e-9


def test_twowheeled_tracks_a_slow_wheel_command_at_every_step():
    """A constant command u drives both wheels at u * motor_speed (x = u in sensor units; the
    wheel slips a little against the dragging trunk), at physics steps from 1 to 10 ms. Before the
    motor cap was decided on the implicit prediction (kernels/aba.py), the capped motor chattered
    bang-bang against the ground at >= 0.16 ms steps and ended at about 1.15 rad/s of the wrong
    sign while the robot stood still."""
    for substeps in (10, 1):
        sim = ts.Simulation("twowheeled", envs=3, controller="constant",
                            params={"u": [-0.05, 0.02, 0.3], "substeps": substeps})
        sim.run(seconds=10, record=())
        x = sim.snapshot()["qd"][:, 1:] / 12.0
        assert x[:, 0] == pytest.approx([-0.05, 0.02, 0.3], abs=0.002)
        assert np.array_equal(x[:, 0], x[:, 1])                  # mirror-symmetric


def test_a_fast_joint_is_caught_by_its_stop_within_the_step():
    """A rod driven by a velocity motor (20 rad/s, cap 5 N m) into its stop at 0.5 rad, at a 5 ms
    step: a stop that engaged only once crossed let it 0.012 rad past (measured); engaged on the
    step's solution (kernels/actuators.py catch_crossing_stops) it goes 0.0006 rad past, and it
    then rests where the stop spring balances the motor's torque cap, cap / limit_k."""
    sim = ts.Simulation("stop", envs=2, controller="constant",
                        params={"u": [1.0, -1.0], "gravity": 0.0, "dt": 0.01, "substeps": 2})
    out = sim.run(seconds=2.0, record=("joints",))
    q = out["q"][:, :, 0]
    assert np.abs(q).max(axis=0) == pytest.approx([0.5, 0.5], abs=2e-3)    # free run: 0.5 + 0.1 before
    rest = 5.0 / float(sim.params["limit_k"][0])                            # cap / limit_k = 2.5e-4 rad
    assert np.abs(q[-1]) - 0.5 == pytest.approx([rest, rest], rel=1e-6)
    assert np.array_equal(q[:, 0], -q[:, 1])                              # mirror-symmetric


def test_joint_sin_cos_agrees_with_libm_and_is_exactly_odd_and_even():
    """kernels/spatial.py sin_cos (fdlibm's polynomial kernels after a reduction by pi/2; libm's
    pair beyond 8e5 rad), which every revolute joint's rotation uses: within 1.2e-16 of numpy's
    sin and cos on joint angles and spinning-wheel angles, and sin(-q) = -sin q, cos(-q) = cos q
    bit for bit, which the mirror tests rely on."""
    import taichi as ti
    from taichi_so.kernels import spatial as sp

    ts.runtime.ensure_init()

    @ti.kernel
    def evaluate(q: ti.types.ndarray(), s: ti.types.ndarray(), c: ti.types.ndarray()):
        for i in range(q.shape[0]):
            s[i], c[i] = sp.sin_cos(q[i])

    rng = np.random.default_rng(5)
    q = np.concatenate([rng.uniform(-4, 4, 20000), rng.uniform(-1e6, 1e6, 20000),
                        [0.0, np.pi / 4, np.pi / 2, np.pi, 3 * np.pi / 2, 7.9999e5, 8e5, 1e-300]])
    q = np.concatenate([q, -q])
    s, c = np.zeros_like(q), np.zeros_like(q)
    evaluate(q, s, c)
    assert np.abs(s - np.sin(q)).max() <= 1.2e-16 and np.abs(c - np.cos(q)).max() <= 1.2e-16
    n = len(q) // 2
    assert np.array_equal(s[n:], -s[:n]) and np.array_equal(c[n:], c[:n])
    assert np.mean(s == np.sin(q)) > 0.8         # mostly the same bits as libm


def test_servo_tanh_agrees_with_libm_and_is_exactly_odd():
    """kernels/spatial.py tanh (a fitted polynomial below 0.55, one exp above), which the torque
    cap of the velocity-controlled position servos uses: within 2 ulp of numpy's tanh on small,
    moderate and saturating arguments, 1 beyond 22, and tanh(-x) = -tanh x bit for bit."""
    import taichi as ti
    from taichi_so.kernels import spatial as sp

    ts.runtime.ensure_init()

    @ti.kernel
    def evaluate(x: ti.types.ndarray(), t: ti.types.ndarray()):
        for i in range(x.shape[0]):
            t[i] = sp.tanh(x[i])

    rng = np.random.default_rng(6)
    x = np.concatenate([rng.uniform(0, 1, 20000), rng.uniform(0, 30, 20000), np.logspace(-300, 1, 2000),
                        np.nextafter(0.55, [0, 1]), np.nextafter(22.0, [0, 30]), [0.0, 0.55, 22.0, 1e300]])
    x = np.concatenate([x, -x])
    t = np.zeros_like(x)
    evaluate(x, t)
    ref = np.tanh(x)
    assert np.all(np.abs(t - ref) <= 2 * np.spacing(np.abs(ref))) and np.all(t[np.abs(x) >= 22.0] == np.sign(x[np.abs(x) >= 22.0]))
    n = len(x) // 2
    assert np.array_equal(t[n:], -t[:n])
