"""HUMANOID (bodies/humanoid.py): structure, exact mirror symmetry, rest on the bungee,
servo response, stability under random commands, and the Braitenberg man (paper Sect. 3.2).

Runs use the body's RUN_DEFAULTS, dt = 0.02 (LPZRobots: step 0.01 x controlinterval 2) and 8
substeps (h = 2.5 ms; its convergence is tests/test_convergence.py's).
Two batch shapes are compiled: the bungee body and the fixed-trunk body, each with 2 envs and
the "fixed" controller.
"""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so.bodies import get
from taichi_so.builder import BodyBuilder
from taichi_so.controllers import Linear, mirror_matrix, mirror_vector
from taichi_so.model import compile_model
from taichi_so.params import RUN_PARAMS, resolve
from conftest import mirror_defect, periodicity

RUN = dict(get("humanoid").RUN_DEFAULTS)
DT = RUN["dt"]
ORDER17 = ["hip_l_a1", "hip_l_a2", "hip_r_a1", "hip_r_a2", "knee_l", "knee_r", "ankle_l", "ankle_r",
           "shoulder_l_a1", "shoulder_l_a2", "shoulder_r_a1", "shoulder_r_a2", "elbow_l", "elbow_r",
           "pelvis", "back_bend", "back_torsion"]
ORDER18 = ORDER17[:14] + ["pelvis", "back_torsion", "back_bend", "back_side_bend"]


def _model(name, **params):
    body = get(name)
    p = resolve(params, [("body", body.PARAMS), ("run", RUN_PARAMS)], 1)
    b = BodyBuilder(name)
    body.build({k: float(p[k][0]) for k in body.PARAMS}, b)
    ground = {k: p["ground_" + k] for k in ("hardness", "elasticity", "roughness", "slip")}
    return compile_model(name, [b.spec], name, ground)


def _start_points(m):
    """World contact-sphere centres at the start pose (every frame is world-aligned at q = 0)."""
    A = m.arrays
    origin = np.zeros((m.nb, 3))
    origin[0] = A["base_pos0"][0]
    for b in range(1, m.nb):
        origin[b] = origin[m.parent[b]] + A["joint_anchor"][0, b]
    body = np.repeat(np.arange(m.nb), m.contact_count)
    return origin, origin[body] + A["contact_pos"][0], A["contact_radius"][0], body


@pytest.mark.parametrize("name,nm,ns,nb,floating,nr", [("humanoid", 17, 17, 18, True, 1),
                                                        ("humanoid_fixed", 18, 18, 19, False, 0),
                                                        ("humanoid_rot", 17, 18, 18, True, 1)])
def test_structure_masses_channels_and_mirror_map(name, nm, ns, nb, floating, nr):
    m = _model(name)
    assert m.total_mass()[0] == pytest.approx(5.632, abs=1e-12)
    assert _model(name, mass_factor=1.5).total_mass()[0] == pytest.approx(1.5 * 5.632, abs=1e-12)
    assert (m.nm, m.ns, m.nb, m.floating, m.nr) == (nm, ns, nb, floating, nr)
    if nr:
        assert list(m.arrays["rope_dims"][0, 0]) == [0.0, 0.0, 1.0]
        assert list(_model(name, bungee_xyz=1).arrays["rope_dims"][0, 0]) == [1.0, 1.0, 1.0]
    assert m.nb - 1 == nm                       # every joint (massless links included) is a servo
    order = ORDER18 if nm == 18 else ORDER17
    assert m.sensor_names[:nm] == order
    if ns > nm:
        assert m.sensor_names[nm:] == ["hip_rotation"]
    mm = m.mirrors["y"]
    partner = {n: n.replace("_l", "_r", 1) if "_l" in n else n.replace("_r", "_l", 1) for n in order}
    assert [m.sensor_names[i] for i in mm.sensor_partner[:nm]] == [partner[n] for n in order]
    flips = {"pelvis", "back_torsion", "back_side_bend"}      # sideways and torsion angles change sign
    assert list(mm.motor_sign) == [-1.0 if n in flips else 1.0 for n in order]
    if ns > nm:
        assert mm.sensor_sign[nm] == 1.0                       # pitch rate is mirror invariant
    # servo ranges and stops of section 4.3 / section 3 (joint_limit_factor 1.1)
    A = m.arrays
    seg = dict(zip(m.sensor_names, m.motor_joint))
    for n, lo, hi in (("hip_l_a1", -0.42, 2.1), ("hip_r_a2", -0.32, 0.8), ("knee_l", -2.0, 0.2),
                      ("ankle_r", -np.pi / 2, np.pi / 4), ("shoulder_l_a2", -0.3 * np.pi / 2, np.pi / 2),
                      ("elbow_r", 0.0, 1.4), ("pelvis", -np.pi / 10, np.pi / 10),
                      ("back_bend", -0.7 * np.pi / 3, np.pi / 2)):
        b = seg[n]
        assert A["act_lo"][0, b] == pytest.approx(lo) and A["act_hi"][0, b] == pytest.approx(hi)
        assert A["limit_lo"][0, b] == pytest.approx(lo - 0.1 * abs(lo))
        assert A["limit_hi"][0, b] == pytest.approx(hi + 0.1 * abs(hi))
        i = m.sensor_names.index(n)
        assert A["sensor_scale"][0, i] * (hi - A["sensor_center"][0, i]) == pytest.approx(1.0)
        assert A["sensor_scale"][0, i] * (lo - A["sensor_center"][0, i]) == pytest.approx(-1.0)
    # torque caps: power x power_factor 0.6 (section 4.4)
    for n, power in (("hip_l_a1", 20), ("knee_r", 10), ("ankle_l", 3), ("shoulder_r_a1", 8), ("elbow_l", 4),
                     ("pelvis", 20), ("back_torsion", 20)):
        assert A["act_cap"][0, seg[n]] == pytest.approx(0.6 * power)
    # geometry: soles at start_height, height 1.774 m, arm span 1.705 m
    origin, centres, radii, body = _start_points(m)
    bottom, top = centres[:, 2] - radii, centres[:, 2] + radii
    assert bottom.min() == pytest.approx(0.3, abs=1e-12)
    assert top.max() - bottom.min() == pytest.approx(1.774, abs=1e-3)
    assert (centres[:, 1] + radii).max() == pytest.approx(0.7826 + 0.07, abs=1e-12)
    assert (centres[:, 1] - radii).min() == pytest.approx(-(0.7826 + 0.07), abs=1e-12)


def test_fixed_segment_hip_reroots_the_same_body():
    a, b = _model("humanoid"), _model("humanoid", fixed_segment=1)
    assert a.segment_names[0] == "thorax" and b.segment_names[0] == "hip"
    assert b.total_mass()[0] == pytest.approx(5.632, abs=1e-12)
    assert b.sensor_names == a.sensor_names
    ca, cb = np.sort(_start_points(a)[1], axis=0), np.sort(_start_points(b)[1], axis=0)
    assert np.abs(ca - cb).max() < 1e-12


def _symmetric_linear(model, rng, scale):
    """A random C and h that commute with the left-right mirror (C = M(C), h = M(h) exactly)."""
    mm = model.mirrors["y"]
    C = rng.normal(size=(1, model.nm, model.ns)) * scale
    h = rng.normal(size=(1, model.nm)) * 0.3
    return (C + mirror_matrix(C, mm))[0] / 2, (h + mirror_vector(h, mm.motor_partner, mm.motor_sign))[0] / 2


@pytest.mark.parametrize("name", ["humanoid", "humanoid_fixed"])
def test_symmetric_start_stays_bitwise_symmetric_and_mirror_starts_mirror(name):
    rng = np.random.default_rng(2)
    model = _model(name)
    C, h = _symmetric_linear(model, rng, 1.0)
    C[np.arange(model.nm), np.arange(model.nm)] = -1.2
    sim = ts.Simulation(name, envs=2, controller=Linear(C=C, h=h), params=RUN)
    s = sim.snapshot()
    assert mirror_defect(sim.mirror(s, "y"), s) == 0.0
    # env 1 starts as the mirror image of a perturbed env 0
    s["qd"][0, 1:] = rng.normal(size=sim.model.nb - 1)
    s["base_vel"][0] = rng.normal(size=6) * 0.2 * (1.0 if sim.model.floating else 0.0)
    m = sim.mirror(s, "y")
    for k in ("q", "qd", "base_pos", "base_quat", "base_vel"):
        s[k][1] = m[k][0]
    sim.restore(s)
    sym = ts.Simulation(name, envs=2, controller=Linear(C=C, h=h), params=RUN)   # same shape: no new compile
    for _ in range(3):
        sym.run(steps=100, record=())
        t = sym.snapshot()
        assert mirror_defect(sym.mirror(t, "y"), t) == 0.0
    moved = np.abs(t["q"][0, 1:]).max()
    assert moved > 0.1
    sim.run(steps=300, record=())
    s = sim.snapshot()
    m = sim.mirror(s, "y")
    assert mirror_defect({k: v[:1] for k, v in m.items() if np.ndim(v) and k != "seed"},
                         {k: v[1:] for k, v in s.items() if np.ndim(v) and k != "seed"}) == 0.0
    assert np.abs(s["q"][0] - s["q"][1]).max() > 1e-3          # the two envs really differ


def test_rest_on_the_bungee_is_a_bounded_hanging_pose():
    """u = 0 (the middle of every servo range): the robot falls a little, bobs on the rope and
    hangs free of the ground with its joints near the set points (d = 0: no holding torque, so
    gravity pulls them a little away). With humanoid_DEP's 12.5 N/m (env 1) it stands on the ground."""
    sim = ts.Simulation("humanoid", envs=2, controller="fixed", params={**RUN, "c": 0.0, "bungee_k": [16.0, 12.5]})
    out = sim.run(seconds=20.0, record=("base", "joints", "sensors"))
    assert not sim.diverged and np.all(np.isfinite(out["q"]))
    last = slice(-100, None)                                        # the last 2 s
    z = out["base_pos"][last, :, 2]
    assert np.all((z[:, 0] > 1.4) & (z[:, 0] < 1.7))
    assert np.all((z[:, 1] > 1.1) & (z[:, 1] < 1.4))
    qd = np.abs(out["qd"][last]).max(axis=(0, 2))                   # joint rates [rad/s]
    assert qd[0] < 1.0 and qd[1] < 0.3                              # the bob keeps the feet swinging a little
    assert np.abs(out["base_vel"][last]).max() < 0.5                # the rope is undamped: it still bobs
    assert np.abs(out["x"][last]).max() < 0.35                      # near the set points (sensor units)
    centres, radii = sim.contact_points()
    low = (centres[:, :, 2] - radii).min(axis=1)
    assert low[0] > 0.0 and low[1] < 0.0                            # hanging free / standing


def servo_step_response(run=RUN):
    """The servo test's run (its docstring below) at the run settings `run`: the arm's
    inertia about the axis, the sensor x, joint rate qd and angle q of the commanded joint per
    control step, its angle error e, and the step at which each env arrives (also
    benchmarks/issue30_servo_step/servo_rate.py)."""
    sim = ts.Simulation("humanoid_fixed", envs=2, controller="fixed",
                        params={**run, "c": 0.0, "power_factor": [0.6, 0.05], "gravity": 0.0})
    sim.run(seconds=2.0, record=())                                 # settle at u = 0
    i = sim.sensor_names.index("shoulder_l_a1")
    b = sim.model.motor_joint[i]
    s = sim.snapshot()
    u = 0.8
    s["ctrl_h"][:, i] = np.arctanh(u)
    sim.restore(s)
    A, parent = sim.model.arrays, sim.model.parent
    R, p = sim.body_poses()
    inertia = np.zeros(2)                  # of the arm about the joint axis, now (the axis is fixed)
    for e in range(2):
        ax = R[e, parent[b]] @ A["joint_axis"][e, b]
        for k in range(b, sim.model.nb):
            if _descends(parent, k, b):
                d = p[e, k] + R[e, k] @ A["com"][e, k] - p[e, b]
                d = d - ax * (d @ ax)
                inertia[e] += ax @ R[e, k] @ A["inertia"][e, k] @ R[e, k].T @ ax + A["mass"][e, k] * (d @ d)
    out = sim.run(seconds=3.0, record=("joints", "sensors"))
    x = np.concatenate([s["io_x"][None, :, i], out["x"][:, :, i]])
    qd = np.concatenate([s["qd"][None, :, b], out["qd"][:, :, b - 1]])
    half = (A["act_hi"][0, b] - A["act_lo"][0, b]) / 2
    e = (u - x) * half                                              # angle error [rad]
    arrive = [int(np.argmax(np.abs(x[:, k] - u) < 0.05)) for k in range(2)]
    q = np.concatenate([s["q"][None, :, b], out["q"][:, :, b - 1]])
    return dict(A=A, b=b, u=u, x=x, qd=qd, q=q, e=e, half=half, inertia=inertia, arrive=arrive)


def test_servo_reaches_its_target_within_speed_and_torque_limits():
    """Trunk fixed, no gravity: the left shoulder's axis 1 (about the fixed forward axis; the arm
    turns about it as one rigid piece) is commanded from the middle of its range to u = 0.8.
    power_factor 0.6 (env 0): starts torque-limited, then follows the desired rate (vmax/2) e,
    arrives in ~0.35 s and stays. power_factor 0.05 (env 1): torque-limited all the way, arrives
    later and, with d = 0, overshoots up to its stop. The arm's angular acceleration times its
    inertia about the axis never exceeds the cap P pf tanh(2|e|/(max - min) + d)."""
    r = servo_step_response()
    A, b, u, x, qd, e, half, inertia, arrive = (r[k] for k in ("A", "b", "u", "x", "qd", "e", "half", "inertia", "arrive"))
    assert 0.2 < arrive[0] * DT < 0.6 and arrive[1] > arrive[0]
    assert np.all(np.abs(x[-50:, 0] - u) < 0.02)                    # env 0 stays at the target
    assert np.abs(x[:, 1]).max() < 1.1 + 0.01                       # env 1 swings up to the stop
    # speed: until it is near the target (where the cap tanh(2|e|/(max - min)) is too small to
    # brake it fully), the strong servo never exceeds the desired rate of one control step before
    n = arrive[0]
    assert np.all(np.abs(qd[1:n, 0]) <= A["act_vmax"][0, b] / 2 * np.abs(e[:n - 1, 0]) * 1.02)
    # torque: inertia x mean angular acceleration over a control step <= the cap at its start
    for k in range(2):
        n = arrive[k]
        cap = A["act_cap"][k, b] * np.tanh(np.abs(e[:n, k]) / half + A["act_damp"][k, b])
        torque = inertia[k] * np.abs(np.diff(qd[:n + 1, k])) / DT
        assert np.all(torque <= cap * 1.02)
        assert torque.max() > 0.7 * cap[0]                          # the cap is what limited it


def _descends(parent, k, b):
    while k > b:
        k = parent[k]
    return k == b


def _random_run(seconds):
    rng = np.random.default_rng(5)
    C = rng.normal(size=(2, 17, 17)) * 0.5
    # at the 0.5 ms step this test was written for: worst excursion 0.004 rad (0.007 at 5 ms, where
    # a stop that engaged only once crossed let a joint 0.18 rad past; docs/physics.md)
    sim = ts.Simulation("humanoid", envs=2, seed=11, controller=Linear(C=C),
                        params={**RUN, "substeps": 40, "noise": 0.3})
    lo, hi = sim.model.arrays["limit_lo"][0, 1:], sim.model.arrays["limit_hi"][0, 1:]
    worst, moved = 0.0, 0.0
    for _ in range(int(seconds // 60)):
        out = sim.run(seconds=60.0, record=("joints", "motors"))
        assert not sim.diverged and np.all(np.isfinite(out["q"])) and np.all(np.isfinite(out["qd"]))
        worst = max(worst, float(np.maximum(out["q"] - hi, lo - out["q"]).max()))
        moved = max(moved, float(out["y"].std(0).min()))
    assert worst < 0.05                                             # inside the stops (+ penetration) [rad]
    assert moved > 0.2                                              # the commands really were random


def test_random_commands_60s_stay_finite_and_inside_the_stops():
    _random_run(60.0)


@pytest.mark.slow
def test_random_commands_600s_stay_finite_and_inside_the_stops():
    _random_run(600.0)


def _sensor_stats(x):
    return periodicity(x, DT)


def _phase(a, b, period):
    t = np.arange(len(a)) * DT
    z = np.exp(-2j * np.pi * t / period)
    return float(np.degrees(np.angle(np.dot(b - b.mean(), z) / np.dot(a - a.mean(), z))))


def test_braitenberg_man_without_sensor_averaging():
    """C = c I, powerfactor 0.6, on the bungee. What robustly holds with the engine's fixed
    controller (no sensor averaging): c = +0.3 settles to a fixed point; c = -1.2 stays bounded.
    (Without s4avg, c = -1.2 does not develop the running mode: see test below and the report.)"""
    sim = ts.Simulation("humanoid", envs=2, seed=3, controller="fixed", params={**RUN, "c": [-1.2, 0.3], "noise": 0.01})
    out = sim.run(seconds=60.0, record=("sensors", "base"))
    x = out["x"][-1000:]                                            # the last 20 s
    assert not sim.diverged and np.all(np.isfinite(x))
    assert np.abs(x).max() < 1.3
    assert x[:, 1].std(0).max() < 0.05                              # c = +0.3: a fixed point (+ the bungee's bob)


def test_braitenberg_man_runs_with_sensor_averaging():
    """Paper Fig. 1 (s4avg 15, powerfactor .6, cInit -1.2): a sustained periodic whole-body mode
    with legs, knees and arms in anti-phase left/right and each arm in anti-phase with the leg of
    its side (running); c = +0.3 rests. Measured with an EMA x <- x + (x - x)/s4avg."""
    sim = ts.Simulation("humanoid", envs=2, seed=3, controller="fixed",
                        params={**RUN, "c": [-1.2, 0.3], "noise": 0.01, "s4avg": 15})
    out = sim.run(seconds=60.0, record=("sensors",))
    x = out["x"][-1000:]
    names = sim.sensor_names
    amp, acf, period = _sensor_stats(x[:, 0])
    assert amp > 0.3 and acf > 0.8 and 0.5 < period < 2.0
    for a, b in (("hip_l_a1", "hip_r_a1"), ("knee_l", "knee_r"), ("shoulder_l_a2", "shoulder_r_a2"),
                 ("hip_l_a1", "shoulder_l_a2")):
        ph = _phase(x[:, 0, names.index(a)], x[:, 0, names.index(b)], period)
        assert abs(ph) > 150, (a, b, ph)
    assert x[:, 1].std(0).max() < 0.05
