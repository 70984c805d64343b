"""Dropped on the ground with zero controls (issue 31 §2): Gymnasium's Ant and Humanoid, loaded
with taichi_so.mjcf.load, against MuJoCo on the same files at the models' own steps (Ant
0.01 s, Humanoid 0.003 s; MuJoCo with the files' own RK4 and solver). docs/mjcf.md, "Contacts",
explains each difference; the tolerances come from there.

  * Ant has one rest with zero controls: the ankles on their 30° stops (the weight lowers the
    torso toward that stop; friction holds the feet only by creeping in both engines). From
    Gymnasium's start (ankles at 0, 30° outside their range) our stiff stop flings them through
    the range and back before landing, MuJoCo's soft limit lands them at ~71°, and its soft
    friction lets the feet creep to the stops by ~14 s (still 0.556 m at 3 s). From either
    start both engines end on the stops, and the torso heights differ by the resting
    penetrations alone: MuJoCo's soft contact (solref 0.02 1, solimp 0.9 0.95 0.001) sinks
    0.342 mm, our spring k = hardness W per sphere 1/(4 hardness) = 0.25 mm on four feet:
    ours is 0.089 mm higher (the ankle stops' deflections add 3 µm).
  * Humanoid falls over. Its own self-contacts are dropped by the loader (ignore_unsupported),
    so MuJoCo runs with them switched off (the same contact set; with them it lies at 85 mm).
    The lying torso's height is set by the pose it falls into and slowly creeps in, not by the
    contact law (penetrations below 1 mm in both): under MuJoCo's own alternatives (step,
    integrator, solref, solimp, cone, friction) it spans 99.2..107.2 mm at 10 s around its
    default 104.2 mm; ours is 102.7 mm (98.8 mm from inside the ranges, MuJoCo 104.3 mm).
"""
import os
import re
import warnings

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
gymnasium = pytest.importorskip("gymnasium")

import taichi_so as ts  # noqa: E402
from taichi_so import mjcf  # noqa: E402

ASSETS = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")


def _load(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mjcf.load(os.path.join(ASSETS, name), ignore_unsupported=True)


def _mujoco(name, seconds, inside=False, self_contacts=True, at=()):
    """MuJoCo's run of the file from its qpos0 (inside: hinge positions clipped into their
    ranges) with zero controls; the torso height at the times `at` and the final (model, data)."""
    m = mujoco.MjModel.from_xml_path(os.path.join(ASSETS, name))
    if not self_contacts:                        # the robot's geoms touch the floor (geom 0) only
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, 0) == "floor"
        m.geom_conaffinity[1:] = 0
    d = mujoco.MjData(m)
    if inside:
        for j in range(m.njnt):
            if m.jnt_limited[j] and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                a = m.jnt_qposadr[j]
                d.qpos[a] = np.clip(d.qpos[a], *m.jnt_range[j])
    marks = {int(round(t / m.opt.timestep)): t for t in at}
    z_at = {}
    for i in range(1, int(round(seconds / m.opt.timestep)) + 1):
        mujoco.mj_step(m, d)
        if i in marks:
            z_at[marks[i]] = float(d.qpos[2])
    return m, d, z_at


def _ours(body, seconds, inside=False):
    sim = ts.Simulation(body, envs=1, controller="constant")       # u = 0: ctrl 0, the middle of ctrlrange
    if inside:
        s = sim.snapshot()
        lo, hi = sim.model.arrays["limit_lo"], sim.model.arrays["limit_hi"]
        for b in range(1, sim.model.nb):
            if sim.model.has_limit[b]:
                s["q"][:, b] = np.clip(s["q"][:, b], lo[:, b], hi[:, b])
        sim.restore(s)
    sim.run(seconds=seconds, record=())
    return sim


GROUND_MODELS = ["ant.xml", "half_cheetah.xml", "hopper.xml", "humanoid.xml", "humanoidstandup.xml", "walker2d.xml"]


@pytest.mark.parametrize("name", GROUND_MODELS)
def test_ground_contacts_are_mujocos(name):
    """The geoms that get contact spheres are those MuJoCo collides with the floor (the robot
    lowered below it, MuJoCo's own collision with its midphase), and each sphere's radius is the
    geom's radius plus MuJoCo's own contact margin (its includemargin: MuJoCo 4.2 sums the two
    geoms' margins, Ant's 0.01 + 0.01). Before: a probe with the midphase on missed the geoms of
    bodies with several geoms (Humanoid's torso, head, lower arms and hands, HalfCheetah's
    head), and the margin was the larger of the two (Ant 10 mm short)."""
    body = _load(name)
    m = mujoco.MjModel.from_xml_path(os.path.join(ASSETS, name))
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    for b in range(1, m.nbody):
        if m.body_parentid[b] == 0 and m.body_weldid[b] != 0:
            j = m.body_jntadr[b]
            if m.body_jntnum[b] and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                d.qpos[m.jnt_qposadr[j] + 2] -= 1e3
            else:
                m.body_pos[b, 2] -= 1e3
    mujoco.mj_forward(m, d)
    touch = {}
    for c in d.contact[:d.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        if 0 in (g1, g2):
            touch[g1 + g2] = float(c.includemargin)
    n_spheres, n_geoms, left_out = map(lambda x: int(x or 0), re.search(
        r"(\d+) contact spheres on (\d+) geoms(?: \((\d+) inside others left out\))?", body.DOC).groups())
    T = mujoco.mjtGeom
    per_geom = {int(T.mjGEOM_SPHERE): 1, int(T.mjGEOM_CAPSULE): 2, int(T.mjGEOM_BOX): 8}
    assert n_geoms == len(touch)
    assert n_spheres + left_out == sum(per_geom[int(m.geom_type[g])] for g in touch)
    radii = {round(float(m.geom_size[g, 0]) + mg, 12) for g, mg in touch.items() if m.geom_type[g] != T.mjGEOM_BOX}
    ours = {round(float(r), 12) for s in body._segs for _, r, _ in s.contacts}
    assert ours <= radii | {round(mg, 12) for mg in touch.values()}, (sorted(ours - radii), sorted(radii))


@pytest.fixture(scope="module")
def ant():
    return _load("ant.xml")


@pytest.mark.parametrize("start", ["gymnasium", "inside"])
def test_ant_rests_on_its_ankle_stops_as_high_as_in_mujoco(ant, start):
    """Both engines end with the four ankles on their 30° stops; the torso heights differ by
    MuJoCo's resting penetration minus ours (0.342 - 0.25 mm), within 20 µm (the stops'
    deflections: 3 µm)."""
    inside = start == "inside"
    m, d, z_at = _mujoco("ant.xml", 3.0 if inside else 20.0, inside=inside, at=(3.0,))
    sim = _ours(ant, 3.0, inside=inside)
    s = sim.snapshot()
    z_ours, z_mj = float(s["base_pos"][0, 2]), float(d.qpos[2])
    lo, hi = sim.model.arrays["limit_lo"][0], sim.model.arrays["limit_hi"][0]
    for b, label in ant._joint_label.items():                       # ours: on the 30° stop
        if label.startswith("ankle"):
            assert abs(np.degrees(min(abs(lo[b]), abs(hi[b]))) - 30.0) < 1e-9
            assert abs(np.degrees(abs(s["q"][0, b])) - 30.0) < 0.01, label
    for i in range(1, 5):                                           # MuJoCo: on the 30° stop
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"ankle_{i}")
        assert abs(np.degrees(abs(d.qpos[m.jnt_qposadr[j]])) - 30.0) < 0.01
    feet = [c for c in d.contact[:d.ncon]]
    assert len(feet) == 4
    pen_mj = float(np.mean([c.includemargin - c.dist for c in feet]))
    pen_ours = 1.0 / (4 * ant.PARAMS["hardness"].default)          # W/4 on k = hardness W
    assert abs(pen_mj - 0.342e-3) < 0.005e-3 and pen_ours == 0.25e-3
    assert abs((z_ours - z_mj) - (pen_mj - pen_ours)) < 20e-6, (z_ours, z_mj, pen_mj, pen_ours)
    assert abs(z_ours - z_mj) < 0.2e-3
    if not inside:                                                  # MuJoCo's soft friction creeps there slowly
        assert z_at[3.0] > z_mj + 0.1, z_at


@pytest.mark.parametrize("start", ["gymnasium", "inside"])
def test_fallen_humanoid_lies_as_high_as_in_mujoco_without_self_contacts(start):
    """Humanoid falls onto its back; after 10 s the torso height equals MuJoCo's (its
    self-contacts off, as the loader drops them) within 8 mm: the span of MuJoCo's own heights
    under its own alternative settings (99.2..107.2 mm). Measured: Gymnasium's start (knees 2°
    outside their range) 102.7 against 104.2 mm, inside the ranges 98.8 against 104.3 mm."""
    inside = start == "inside"
    body = _load("humanoid.xml")
    _, d, _ = _mujoco("humanoid.xml", 10.0, inside=inside, self_contacts=False)
    sim = _ours(body, 10.0, inside=inside)
    z_ours, z_mj = float(sim.snapshot()["base_pos"][0, 2]), float(d.qpos[2])
    assert z_mj < 0.15 and z_ours < 0.15                            # both lie on the ground
    assert abs(z_ours - z_mj) < 8e-3, (z_ours, z_mj)
