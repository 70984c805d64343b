"""HEXAPOD (bodies/hexapod.py; paper section 8): structure, mass and
geometry against the spec, exact mirror symmetry, rest after the drop, servo laws (torques
from an independent inverse dynamics) and stability under random commands.

Runs use the body's default physics step (1 ms, RUN_DEFAULTS; its convergence is
tests/test_convergence.py's)."""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so import builder as B
from taichi_so.bodies import hexapod
from taichi_so.controllers import Linear
from taichi_so.model import compile_model
from conftest import mirror_defect

FINE = {}   # the body's RUN_DEFAULTS
NM = 18
SERVO_LIMIT = np.r_[np.full(6, 0.9), np.full(6, 1.3), np.full(6, 1.8)]   # hip up/down, front/back, knee
LEGS = ["fl", "fr", "ml", "mr", "hl", "hr"]
PLASTIC = {k: np.array([v]) for k, v in dict(hardness=40.0, elasticity=0.5, roughness=0.8, slip=0.01).items()}


def _model(**params):
    p = {k: float(v.default) for k, v in hexapod.PARAMS.items()}
    p.update(params)
    b = B.BodyBuilder("hexapod")
    hexapod.build(p, b)
    return compile_model("hexapod", [b.spec], "hexapod", PLASTIC)


def _poses_at_zero(m):
    """World rotation and origin of every segment at q = 0 from the model arrays (numpy)."""
    A = m.arrays
    R = [np.eye(3)]
    p = [A["base_pos0"][0]]
    for b in range(1, m.nb):
        lam = m.parent[b]
        R.append(R[lam] @ A["joint_rot"][0, b])
        p.append(p[lam] + R[lam] @ A["joint_anchor"][0, b])
    return np.array(R), np.array(p)


def _commands(u):
    """Constant motor commands u (18,) through the fixed controller y = tanh(C x + h), C = 0."""
    return Linear(C=np.zeros((NM, NM)), h=np.arctanh(np.asarray(u, float)))


def test_structure_mass_geometry_and_mirror_map():
    sim = ts.Simulation("hexapod", controller="fixed", params=FINE)
    m = sim.model
    # sim setting p = 0.5: trunk 0.5, coxa and tibia 0.5/12 each, tarsi and 4 whisker segments 1/10 of that
    assert m.total_mass()[0] == pytest.approx(1.0 + 10 * 0.5 / 120, rel=1e-12)          # 1.0417 kg
    assert _model(body_mass_fraction=0.7).total_mass()[0] == pytest.approx(1.025, rel=1e-12)  # LPZRobots default
    assert (m.nb, m.nm, m.ns, m.nc) == (29, 18, 18, 34)
    assert int((m.arrays["mass"][0, 1:] == 0).sum()) == 6            # the universal hips' massless links
    assert int(m.has_limit[1:].sum()) == 28                           # every joint has its stops
    assert sim.sensor_names[:2] == ["updown_fl", "updown_fr"] and sim.sensor_names[12] == "knee_fl"
    assert sim.motor_names[6] == "coxa_fl" and sim.motor_names[17] == "tibia_hr"
    assert m.reward_kind == B.SENSOR_BODY_LINVEL
    # positions of LPZRobots' start pose (pose = identity, trunk centre at legLength = 0.6)
    R, p = _poses_at_zero(m)
    p = p - [0.0, 0.0, p[0, 2] - 0.6]
    seg = m.segment_names.index
    np.testing.assert_allclose(p[seg("hip1_hr")], [-0.4545, -0.1667, 0.5583], atol=1e-3)
    np.testing.assert_allclose(p[seg("hip1_mr")], [-0.0045, -0.1667, 0.5583], atol=1e-3)
    np.testing.assert_allclose(p[seg("tibia_hr")], [-0.532, -0.456, 0.558], atol=1e-3)      # knee
    np.testing.assert_allclose(p[seg("tarsus_fr")], [0.529, -0.477, 0.259], atol=1e-3)
    tarsus_hr = p[seg("tarsus_hr")] + R[seg("tarsus_hr")] @ m.arrays["com"][0, seg("tarsus_hr")]
    np.testing.assert_allclose(tarsus_hr, [-0.563, -0.495, 0.191], atol=1e-3)
    np.testing.assert_allclose(p[seg("whisker1_l")], [0.52, 0.083, 0.625], atol=1e-3)
    np.testing.assert_allclose(p[seg("whisker2_r")], [0.791, -0.176, 0.713], atol=1e-3)
    np.testing.assert_allclose(R[seg("hip1_fr")] @ m.arrays["joint_axis"][0, seg("hip1_fr")],
                               [-0.966, -0.259, 0.0], atol=1e-3)   # spec's axis with our sign convention
    foot = p[seg("tarsus_ml")] + R[seg("tarsus_ml")] @ [0.0, 0.15 + 0.01875, 0.0]   # left: along local +y
    assert foot[2] == pytest.approx(0.100, abs=1e-3)                # the tip of the middle foot
    # mirror map: every partner with sign +1, channels pair up (0, 1), (2, 3), ...
    mm = m.mirrors["y"]
    assert np.all(mm.sensor_partner == np.arange(18) ^ 1) and np.all(mm.sensor_sign == 1.0)
    assert np.all(mm.motor_partner == np.arange(18) ^ 1) and np.all(mm.motor_sign == 1.0)
    s = sim.snapshot()
    assert mirror_defect(sim.mirror(s, "y"), s) == 0.0
    with pytest.raises(ts.ParamError, match="not a symmetry"):
        sim.mirror(s, "x")


def test_extra_sensor_is_the_trunk_vertical_velocity():
    m = _model(extra_sensor=1)
    assert m.ns == 19 and m.sensor_names[18] == "trunk_vz"
    assert m.sensor_kind[18] == B.SENSOR_BODY_LINVEL_WORLD and m.sensor_seg[18] == 0
    np.testing.assert_array_equal(m.arrays["sensor_axis"][0, 18], [0.0, 0.0, 1.0])
    assert m.mirrors["y"].sensor_partner[18] == 18 and m.mirrors["y"].sensor_sign[18] == 1.0


def test_symmetric_drop_stays_bitwise_symmetric():
    """Fall, landing and the fixed loop y = tanh(1.5 x + 0.1) (which drives the legs): the
    state equals its own mirror image bit for bit at every check."""
    sim = ts.Simulation("hexapod", controller="fixed", params={"c": 1.5, "h0": 0.1, "noise": 0.0, **FINE})
    z0 = sim.snapshot()["base_pos"][0, 2]
    moved = 0.0
    for _ in range(6):
        sim.run(steps=50, record=())
        s = sim.snapshot()
        assert mirror_defect(sim.mirror(s, "y"), s) == 0.0
        moved = max(moved, np.abs(s["q"][0, 1:]).max())
    assert s["base_pos"][0, 2] < z0 - 0.05          # it fell and landed
    assert moved > 0.3                               # and the legs moved
    # the reward channel is the trunk's forward velocity at the start of a control step
    s = sim.snapshot()
    sim.run(steps=1, record=())
    qw, qx, qy, qz = s["base_quat"][0]
    forward = np.array([1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy)])
    v_com = s["base_vel"][0, 3:]          # the trunk's centre of mass is the base origin
    assert sim.fields.io.reward.to_numpy()[0] == pytest.approx(v_com @ forward, abs=1e-12)


def test_drop_lands_and_rests_standing():
    """Neutral command (u = 0, all servos at the centre of their range), the hexapod sim's
    gravity -6: it drops 0.1 m, bounces in a damped vertical oscillation and stands."""
    sim = ts.Simulation("hexapod", controller="fixed", params={"c": 0.0, "gravity": -6.0, **FINE})
    out = sim.run(seconds=12, record=("base", "joints"), record_every=10)
    z = out["base_pos"][:, 0, 2]
    assert z.min() < z[0] - 0.1                       # it fell onto its feet
    last = slice(-20, None)                           # the last 2 s
    assert z[-1] > 0.35                               # trunk centre; its bottom 0.29 m above the ground
    assert np.abs(out["base_vel"][last, 0]).max() < 1e-2
    assert np.abs(out["base_angvel"][last, 0]).max() < 3e-2
    assert np.abs(out["qd"][last, 0]).max() < 0.1
    q = out["base_quat"][-1, 0]
    assert 1 - 2 * (q[1] ** 2 + q[2] ** 2) > np.cos(0.05)     # trunk level within 3 degrees
    centres, radii = sim.contact_points()
    bottom = centres[0, :, 2] - radii[0]
    feet = [i for i, b in enumerate(np.repeat(np.arange(sim.model.nb), sim.model.contact_count))
            if sim.model.segment_names[b].startswith("tarsus")]
    assert np.all(bottom[feet] < 0.0)                 # all six feet carry load ...
    assert np.all(np.delete(bottom, feet) > 0.05)     # ... and nothing else touches


def _servo_run(u, seconds):
    """Trunk fixed in the air, no gravity, one physics step per control step (h = 1e-4)."""
    sim = ts.Simulation("hexapod", controller=_commands(u),
                        params={"fixed_trunk": 1, "gravity": 0.0, "start_height": 1.0, "substeps": 1, "dt": 1e-4})
    out = sim.run(seconds=seconds, record=("joints",), record_every=1)
    nb = sim.model.nb
    q = np.vstack([np.zeros((1, nb - 1)), out["q"][:, 0]])
    qd = np.vstack([np.zeros((1, nb - 1)), out["qd"][:, 0]])
    return sim, q, qd


def _applied_torques(sim, q, qd, steps, h=1e-4):
    """Joint torques that produced each step's acceleration, from the independent RNEA."""
    from reference_dynamics import rnea
    s = sim.snapshot()
    out = []
    for n in steps:
        qdd = np.r_[0.0, (qd[n + 1] - qd[n]) / h]
        tau = rnea(sim.model, 0, s["base_pos"][0], s["base_quat"][0], np.zeros(6), np.r_[0.0, q[n]],
                   np.r_[0.0, qd[n]], np.zeros(6), qdd, 0.0)
        out.append(tau[sim.model.motor_joint - 1])
    return np.array(out)


def test_hip_servos_reach_their_targets_within_speed_and_torque_limits():
    u = np.r_[np.full(6, 0.5), np.full(6, -0.5), np.zeros(6)]
    sim, q, qd = _servo_run(u, 2.0)
    j = sim.model.motor_joint[:12] - 1
    target = (u * SERVO_LIMIT)[:12]
    err = target - q[:, j]
    assert np.abs(err[-1]).max() < 1e-3                              # reached (targets 0.45 and -0.65 rad)
    assert np.all(np.abs(qd[:, j]).max(axis=0) <= 15.0 * np.abs(target))   # rate law (V/2)*error, V = 30
    tau = _applied_torques(sim, q, qd, range(0, 400, 8))[:, :12]
    cap = 1.5 * np.tanh(np.abs(err[0:400:8]) / SERVO_LIMIT[:12])     # P tanh(|e|/limit + d), d = 0
    assert np.all(np.abs(tau) <= cap * (1 + 1e-6))
    assert np.all((np.abs(tau) >= cap * (1 - 1e-6)).any(axis=0))     # each starts torque-limited


def test_knee_servo_is_an_elastic_position_servo_capped_at_its_power():
    u = np.r_[np.zeros(12), np.full(6, 0.8)]                          # target 1.44 rad: KP*e > KP
    sim, q, qd = _servo_run(u, 4.0)
    j = sim.model.motor_joint[12:] - 1
    assert np.abs(q[-1, j] - 1.44).max() < 2e-3
    assert q[:, j].max() > 1.5                                         # elastic: it overshoots
    tau = _applied_torques(sim, q, qd, range(0, 400, 8))[:, 12:]
    assert np.all(np.abs(tau) <= 0.8 * (1 + 1e-6))
    np.testing.assert_allclose(tau[0], 0.8, rtol=1e-6)                 # saturated at KP = 0.8 N m


def _random_commands(seconds, substeps, limit_factor=1.3):
    """y = tanh(x + xi) with white noise xi ~ U(-1, 1) on every sensor, every control step."""
    sim = ts.Simulation("hexapod", seed=7, controller="fixed",
                        params={"c": 1.0, "noise": 1.0, "substeps": substeps, "joint_limit_factor": limit_factor})
    m = sim.model
    stops = np.maximum(np.abs(m.arrays["limit_lo"][0, 1:]), m.arrays["limit_hi"][0, 1:])
    cmax, zmax = 0.0, 0.0
    excess = -np.inf
    for _ in range(int(seconds // 60)):
        out = sim.run(seconds=60, record=("base", "joints", "motors"), record_every=1)
        assert not sim.diverged
        for key in ("q", "qd", "base_pos", "base_vel", "y"):
            assert np.all(np.isfinite(out[key]))
        excess = max(excess, (np.abs(out["q"][:, 0]) - stops).max())
        cmax = max(cmax, np.abs(out["y"]).max())
        zmax = max(zmax, out["base_pos"][:, 0, 2].max())
    assert excess < 0.02                    # inside the stops (limit spring 2e4 N m/rad)
    assert cmax > 0.9                       # the commands really span the range
    assert zmax < 2.0                       # nothing flung away
    return excess


@pytest.mark.parametrize("substeps,limit_factor", [(100, 1.3), (4, 1.3), (100, 1.0)])   # 4: the default step
def test_random_commands_for_60_seconds_stay_finite_and_inside_the_stops(substeps, limit_factor):
    """limit_factor 1: the stops sit at the ends of the servo ranges, so full commands press
    the joints into them."""
    excess = _random_commands(60, substeps, limit_factor)
    if limit_factor == 1.0:
        assert excess > 0.0                 # the stops were reached


@pytest.mark.slow
def test_random_commands_for_600_seconds():
    _random_commands(600, 100)
