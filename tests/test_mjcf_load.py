"""MJCF load (taichi_so.mjcf.load): MuJoCo models as taichi-so bodies, checked against MuJoCo on
the same files (issue 31).

  * compiled model: for every Gymnasium MuJoCo model (and two small models of ours with ball
    joints, welded bodies, fromto, euler/axisangle frames, default classes, position and
    velocity actuators), each segment's mass, centre of mass and inertia at a random pose equal
    MuJoCo's composite of the bodies it carries within 1e-9 relative, the kinetic energy at a
    random velocity equals MuJoCo's 1/2 qvel' M qvel (ball joints as three hinges through
    massless links), joint ranges equal, and each actuator's joint force for a command u
    equals MuJoCo's qfrc_actuator for the ctrl that u maps to (gears, ctrl ranges, gains);
  * free dynamics without contact: a floating humanoid in zero gravity with a random velocity
    and a pendulum chain (hinge, ball, hinge) under gravity against MuJoCo RK4 at 0.1 ms over
    1 s: our semi-implicit Euler converges to it at first order (error halves with the step;
    the Richardson extrapolation of the two steps is much closer still);
  * a loaded body exports back to MJCF (taichi_so.mjcf.export) that MuJoCo compiles;
  * bad files give one-line errors naming the file, line and element (also through the CLI);
  * a loaded body runs in Simulation by object and by path, and Ant's two mirror planes hold
    bitwise through contacts and DEP.
"""
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
gymnasium = pytest.importorskip("gymnasium")

import taichi_so as ts  # noqa: E402
from taichi_so import bodies, enums, mjcf  # noqa: E402
from taichi_so.model import build_model  # noqa: E402
from taichi_so.params import resolve, tables_of  # noqa: E402
from taichi_so.simulation import run_defaults  # noqa: E402
from conftest import mirror_defect  # noqa: E402
from reference_dynamics import energy, kinematics  # noqa: E402

ASSETS = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")
GYM = sorted(f for f in os.listdir(ASSETS) if f.endswith(".xml"))

CHAIN = """<mujoco model="chain">
  <compiler angle="degree"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <default>
    <default class="link">
      <joint damping="0.05" armature="0.01"/>
      <geom type="capsule" size="0.04" density="800" contype="0" conaffinity="0"/>
    </default>
  </default>
  <worldbody>
    <body name="l1" pos="0 0 2" childclass="link">
      <joint name="j1" type="hinge" axis="0 1 0"/>
      <geom fromto="0 0 0 0.4 0 0"/>
      <body name="l2" pos="0.4 0 0" euler="0 0 30">
        <joint name="j2" type="ball" damping="0" armature="0"/>
        <geom fromto="0 0 0 0.35 0 -0.1" size="0.03"/>
        <body name="l3" pos="0.35 0 -0.1" axisangle="1 0 0 20">
          <joint name="j3" type="hinge" axis="1 1 0" stiffness="2" springref="10" ref="5"/>
          <geom type="box" size="0.05 0.1 0.02" pos="0 0.1 0"/>
          <body name="tip" pos="0 0.2 0">
            <geom type="sphere" size="0.05" mass="0.3"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

SERVOS = """<mujoco model="servos">
  <option timestep="0.001"/>
  <default><geom contype="0" conaffinity="1"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1" contype="1"/>
    <body name="base" pos="0 0 0.5">
      <freejoint/>
      <geom type="box" size="0.2 0.1 0.05" mass="2"/>
      <body name="arm" pos="0.2 0 0">
        <joint name="shoulder" axis="0 1 0" range="-1 1.5" ref="0.2"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="0.4"/>
        <body name="slider" pos="0.3 0 0">
          <joint name="slide" type="slide" axis="1 0 0" range="-0.1 0.1"/>
          <geom type="sphere" size="0.05" mass="0.2"/>
        </body>
      </body>
      <body name="wheel" pos="-0.2 0 0">
        <joint name="spin" axis="0 1 0"/>
        <geom type="sphere" size="0.06" mass="0.3"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="p_shoulder" joint="shoulder" kp="30" kv="2" gear="1.5" ctrlrange="-0.5 0.8"/>
    <motor name="m_slide" joint="slide" gear="-2" ctrlrange="-1 3" forcerange="-4 4"/>
    <velocity name="v_spin" joint="spin" kv="0.7" ctrlrange="-5 5"/>
  </actuator>
</mujoco>
"""


def _load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mjcf.load(path, **kw)


def _compiled(body):
    p = resolve(run_defaults(body), tables_of(body), 1)
    return build_model(body, p, 1)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("mjcf")
    out = {}
    for name, text in (("chain", CHAIN), ("servos", SERVOS)):
        out[name] = str(d / f"{name}.xml")
        with open(out[name], "w") as f:
            f.write(text)
    free = open(os.path.join(ASSETS, "humanoid.xml")).read()      # no limits, no gravity, no contacts
    free = free.replace('limited="true"', 'limited="false"', 1)
    free = free.replace('<option integrator="RK4"', '<option gravity="0 0 0" integrator="RK4"')
    free = free.replace("</option>", '<flag contact="disable"/></option>', 1)
    out["humanoid_free"] = str(d / "humanoid_free.xml")
    with open(out["humanoid_free"], "w") as f:
        f.write(free)
    out["dir"] = str(d)
    return out


def _path(name, files):
    return files[name] if name in files else os.path.join(ASSETS, name)


# -- 1. the compiled model -----------------------------------------------------------------------
def _random_state(model, rng):
    nb = model.nb
    q = np.concatenate([[0.0], rng.uniform(-0.6, 0.6, nb - 1)])
    qd = np.concatenate([[0.0], rng.normal(size=nb - 1)])
    A = model.arrays
    if model.floating:
        bq = rng.normal(size=4)
        return np.array([0.3, -0.2, 1.1]), bq / np.linalg.norm(bq), rng.normal(size=6), q, qd
    return A["base_pos0"][0], A["base_quat0"][0], np.zeros(6), q, qd


@pytest.mark.parametrize("name", GYM + ["chain", "servos"])
def test_compiled_model_equals_mujocos(name, files):
    """Masses, centres of mass and inertias per segment at a random pose (world frame), the
    kinetic energy at a random velocity, the total mass and the joint ranges: equal within 1e-9."""
    path = _path(name, files)
    body = _load(path, ignore_unsupported=True)
    model = _compiled(body)
    A = model.arrays
    m = mujoco.MjModel.from_xml_path(path)
    d = mujoco.MjData(m)
    bp, bq, bv, q, qd = _random_state(model, np.random.default_rng(1))
    qpos, qvel = body.mujoco_from_state(bp, bq, bv, q, qd)
    back = body.state_from_mujoco(qpos, qvel)                      # the state maps both ways
    for x, y in zip(back, (bp, bq, bv, q, qd)):
        np.testing.assert_allclose(x, y, atol=1e-12)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    _, _, _, R, p = kinematics(model, 0, bp, bq, q)
    shift = np.array([0.0, 0.0, body.plane_z])
    carried = []
    for b, seg in enumerate(model.segment_names):
        ids = body.segment_body_ids[seg]
        carried += ids
        M = float(sum(m.body_mass[i] for i in ids))
        if b == 0 and not model.floating:
            continue
        assert A["mass"][0, b] == pytest.approx(M, rel=1e-9, abs=1e-15), seg
        if M == 0:
            continue
        c = sum(m.body_mass[i] * d.xipos[i] for i in ids) / M
        I = np.zeros((3, 3))
        for i in ids:
            Ri, r = d.ximat[i].reshape(3, 3), d.xipos[i] - c
            I += Ri @ np.diag(m.body_inertia[i]) @ Ri.T + m.body_mass[i] * (r @ r * np.eye(3) - np.outer(r, r))
        ours_c = p[b] + R[b] @ A["com"][0, b] + shift
        ours_I = R[b] @ A["inertia"][0, b] @ R[b].T
        assert np.abs(ours_c - c).max() <= 1e-9 * max(1.0, np.abs(c).max()), seg
        assert np.abs(ours_I - I).max() <= 1e-9 * np.abs(I).max(), seg
    moving = [b for b in range(1, m.nbody) if m.body_weldid[b] != 0]
    assert sorted(i for i in carried if m.body_weldid[i] != 0) == moving       # every moving body once
    ours_mass = A["mass"][0].sum() if model.floating else A["mass"][0, 1:].sum()
    assert ours_mass == pytest.approx(m.body_mass[moving].sum(), rel=1e-12)
    # kinetic energy (our base velocity about the world origin for the reference)
    Mf = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, Mf)
    V = np.concatenate([bv[:3], bv[3:] - np.cross(bv[:3], bp)])
    kin, _ = energy(model, 0, bp, bq, V, q, qd, -9.81)
    massless_arm = 0.5 * mjcf.MASSLESS_ARMATURE * sum(qd[b] ** 2 for b in range(1, model.nb)
                                                      if A["mass"][0, b] == 0 and body._segs[b].armature == 0)
    assert kin - massless_arm == pytest.approx(0.5 * qvel @ Mf @ qvel, rel=1e-9)
    # joint ranges: ours (q = qpos - qpos0) + qpos0 = jnt_range (no margins in these files)
    for j in range(m.njnt):
        if not m.jnt_limited[j] or m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            continue
        jn = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        b = model.segment_names.index(body.joint_segment[jn][0][0])
        assert model.has_limit[b]
        q0 = m.qpos0[m.jnt_qposadr[j]]
        lo, hi = A["limit_lo"][0, b] + q0, A["limit_hi"][0, b] + q0
        np.testing.assert_allclose([lo, hi], m.jnt_range[j] + [m.jnt_margin[j], -m.jnt_margin[j]], rtol=1e-12,
                                   atol=1e-15)


@pytest.mark.parametrize("name", ["hopper.xml", "humanoid.xml", "chain"])
def test_loaded_bodies_export_back_to_mujoco(name, files):
    """taichi_so.mjcf.export of a loaded body compiles in MuJoCo with the same moving mass,
    joints and actuators (the export's placeholder masses on massless links aside)."""
    path = _path(name, files)
    body = _load(path, ignore_unsupported=True)
    m = mujoco.MjModel.from_xml_path(path)
    back = mujoco.MjModel.from_xml_string(mjcf.export(body))
    moving = [b for b in range(1, m.nbody) if m.body_weldid[b] != 0]
    moving_back = [b for b in range(1, back.nbody) if back.body_weldid[b] != 0]
    assert back.body_mass[moving_back].sum() == pytest.approx(m.body_mass[moving].sum(), rel=1e-6)
    assert back.nu == m.nu and back.nv == m.nv


MIRRORS = {"ant.xml": "xy", "inverted_double_pendulum.xml": "xy", "half_cheetah.xml": "y", "hopper.xml": "y",
           "walker2d.xml": "y", "walker2d_v5.xml": "y", "swimmer.xml": "y", "inverted_pendulum.xml": "y",
           "point.xml": "y", "reacher.xml": "", "pusher.xml": "", "pusher_v5.xml": "", "humanoid.xml": "",
           "humanoidstandup.xml": ""}


@pytest.mark.parametrize("name", GYM)
def test_mirror_planes_of_the_gymnasium_models(name):
    """The detected reflections that pass the compiler's exact checks; Humanoid's 'y' is
    detected but refused (its legs' armature and stiffness differ), and its DOC says why."""
    body = _load(os.path.join(ASSETS, name), ignore_unsupported=True)
    model = _compiled(body)
    assert "".join(sorted(model.mirrors)) == MIRRORS[name]
    for plane in model.mirror_errors:
        assert "not an exact symmetry" in body.mirror_info[plane] and "not an exact symmetry" in body.DOC
    if name == "humanoid.xml":
        assert "armature" in body.mirror_info["y"]


def _our_force(model, b, u, q, qd):
    """Our actuator's joint force (the explicit law, h -> 0; caps) for command u at q, qd."""
    A = {k: v[0, b] for k, v in model.arrays.items() if k.startswith("act_")}
    t, at = A["act_center"] + u * A["act_halfwidth"], model.act_type[b]
    if at == enums.ACT_POSITION:
        f = A["act_gain"] * (t - q) - A["act_damp"] * qd
    elif at == enums.ACT_MOTOR:
        f = t - A["act_damp"] * qd
    else:
        raise AssertionError(f"unexpected actuator type {at}")
    return float(np.clip(f, -A["act_cap"], A["act_cap"]))


@pytest.mark.parametrize("name", ["ant.xml", "half_cheetah.xml", "hopper.xml", "humanoid.xml", "walker2d.xml",
                                  "reacher.xml", "servos"])
def test_actuators_gears_and_ctrl_ranges_equal_mujocos(name, files):
    """For u in [-1, 1] (ctrl = its point of ctrlrange) at a random state, our joint force =
    MuJoCo's qfrc_actuator (gear, gain, bias, ctrlrange, forcerange); the gear parameters hold
    MuJoCo's gears; u = -1 and 1 are the ends of ctrlrange."""
    path = _path(name, files)
    body = _load(path, ignore_unsupported=True)
    model = _compiled(body)
    m = mujoco.MjModel.from_xml_path(path)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    bp, bq, bv, q, qd = _random_state(model, rng)
    qpos, qvel = body.mujoco_from_state(bp, bq, bv, q, qd)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(m.nu)]
    assert model.nm == m.nu == len(set(seg.actuator["mj"] for seg in body._segs if seg.actuator))
    checked = 0
    for u in (-1.0, -0.3, 0.0, 0.7, 1.0):
        for i, b in enumerate(model.motor_joint):
            seg = body._segs[b]
            a = seg.actuator["mj"]
            assert body.PARAMS[f"gear_{seg.actuator['param']}"].default == m.actuator_gear[a, 0]
            lo, hi = m.actuator_ctrlrange[a] if m.actuator_ctrllimited[a] else (-1.0, 1.0)
            d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, 0.0
            d.ctrl[a] = lo + (u + 1) / 2 * (hi - lo)
            mujoco.mj_forward(m, d)
            dof = m.jnt_dofadr[seg.mj_joint]
            theirs = d.qfrc_actuator[dof]
            ours = _our_force(model, b, u, q[b], qd[b])
            assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-12), (names[a], u)
            checked += 1
    assert checked == 5 * m.nu


# -- 2. free dynamics without contact ------------------------------------------------------------
T_FREE = 1.0
REF_STEP = 1e-4


def _mujoco_rk4(path, qpos, qvel):
    m = mujoco.MjModel.from_xml_path(path)
    m.opt.integrator, m.opt.timestep = mujoco.mjtIntegrator.mjINT_RK4, REF_STEP
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos, qvel
    for _ in range(int(round(T_FREE / REF_STEP))):
        mujoco.mj_step(m, d)
    return d.qpos.copy(), d.qvel.copy()


def _ours(body, qpos, qvel, substeps):
    """Our state after T_FREE from MuJoCo's (qpos, qvel), control step 1 ms, `substeps` physics
    steps each; zero motor commands."""
    sim = ts.Simulation(body, envs=1, controller="constant", params={"dt": 1e-3, "substeps": substeps})
    s = sim.snapshot()
    for k, v in zip(("base_pos", "base_quat", "base_vel", "q", "qd"), body.state_from_mujoco(qpos, qvel)):
        s[k][0] = v
    sim.restore(s)
    sim.run(steps=int(round(T_FREE / 1e-3)), record=())
    s = sim.snapshot()
    qp, qv = body.mujoco_from_state(*(s[k][0] for k in ("base_pos", "base_quat", "base_vel", "q", "qd")))
    return qp, qv


def _qpos_error(m, a, b):
    """Largest difference of two qpos (quaternions up to their sign)."""
    a, b = np.array(a), np.array(b)
    for j in range(m.njnt):
        n = {mujoco.mjtJoint.mjJNT_FREE: 4, mujoco.mjtJoint.mjJNT_BALL: 4}.get(m.jnt_type[j])
        if n:
            k = m.jnt_qposadr[j] + (3 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 0)
            if np.dot(a[k:k + 4], b[k:k + 4]) < 0:
                b[k:k + 4] *= -1
    return float(np.abs(a - b).max())


FREE_CASES = {   # name: (tolerance on qpos at 0.1 ms, the same on the Richardson extrapolation)
    "humanoid_free": (2e-4, 1e-7),     # measured 5.6e-5 (2.8e-5 at 0.05 ms), extrapolated 7.9e-9
    "chain": (1e-2, 6e-4),             # measured 6.0e-3 (2.9e-3), extrapolated 2.8e-4 (7.1e-5 from 0.05 and
}                                      # 0.025 ms: second order, so it converges to MuJoCo's solution)


@pytest.mark.parametrize("name", list(FREE_CASES))
def test_free_dynamics_converge_to_mujoco_rk4(name, files):
    """A floating humanoid in zero gravity with a random velocity (no limits, no contacts), and
    a pendulum chain hinge-ball-hinge with damping, armature and a spring under gravity, from a
    random state: after 1 s our qpos at the physics step h = 0.1 ms is within the tolerance of
    MuJoCo's RK4 at 0.1 ms, the error halves at h = 0.05 ms (first order), and 2 x(h/2) - x(h)
    is within the second, much smaller tolerance."""
    path = files[name]
    body = _load(path)
    m = mujoco.MjModel.from_xml_path(path)
    rng = np.random.default_rng(5)
    qpos = m.qpos0.copy()
    if name == "chain":
        qpos[0] = 0.8
        qb = np.array([1.0, 0.3, -0.2, 0.4])
        qpos[1:5] = qb / np.linalg.norm(qb)
        qpos[5] += 0.5
    qvel = rng.normal(size=m.nv)
    ref, _ = _mujoco_rk4(path, qpos, qvel)
    moved = float(np.abs(ref - qpos).max())
    assert moved > 0.5
    x1, _ = _ours(body, qpos, qvel, 10)
    x2, _ = _ours(body, qpos, qvel, 20)
    e1, e2 = _qpos_error(m, x1, ref), _qpos_error(m, x2, ref)
    rich = _qpos_error(m, 2 * np.array(x2) - np.array(x1), ref)
    print(f"{name}: qpos error after {T_FREE} s: {e1:.2e} at 0.1 ms, {e2:.2e} at 0.05 ms, Richardson {rich:.2e}; "
          f"moved {moved:.2f}")
    tol, tol_rich = FREE_CASES[name]
    assert e1 < tol
    assert 1.8 < e1 / e2 < 2.2
    assert rich < tol_rich


# -- 3. bad files ------------------------------------------------------------------------------------
BAD = {
    "malformed": ("<mujoco><worldbody><body></worldbody></mujoco>", "MuJoCo cannot compile it: XML parse error"),
    "unknown_joint": ("""<mujoco><worldbody><body><joint type="twist"/><geom size="0.1"/></body></worldbody>
</mujoco>""", "invalid keyword: 'twist' Element 'joint', line 1"),
    "mesh": ("""<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="b" pos="0 0 1">
      <freejoint/>
      <geom name="rock" type="mesh" mesh="tet"/>
    </body>
  </worldbody>
</mujoco>""", ':7: <geom name="rock">: mesh geoms as contact shapes are not supported'),
    "tendon": ("""<mujoco>
  <worldbody>
    <body name="a" pos="0 0 1">
      <joint name="j1" axis="0 1 0"/>
      <geom size="0.1" contype="0" conaffinity="0"/>
      <body name="b" pos="0.3 0 0">
        <joint name="j2" axis="0 1 0"/>
        <geom size="0.1" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="coupling" stiffness="3">
      <joint joint="j1" coef="1"/>
      <joint joint="j2" coef="-1"/>
    </fixed>
  </tendon>
</mujoco>""", ':13: <fixed name="coupling">: active tendons'),
}


@pytest.mark.parametrize("case", ["missing"] + list(BAD))
def test_bad_files_give_one_line_errors(case, tmp_path):
    path = str(tmp_path / f"{case}.xml")
    if case == "missing":
        want = "no such file"
    else:
        text, want = BAD[case]
        with open(path, "w") as f:
            f.write(text)
    with pytest.raises(mjcf.MJCFError) as err:
        mjcf.load(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(path) and want in msg, msg
    if case in ("mesh", "tendon"):                       # dropped on request, listed
        with pytest.warns(UserWarning, match="dropped 1 unsupported"):
            body = mjcf.load(path, ignore_unsupported=True)
        assert len(body.dropped) == 1 and want in body.dropped[0]


def test_an_inactive_tendon_is_dropped_with_a_note(tmp_path):
    path = str(tmp_path / "passive.xml")
    with open(path, "w") as f:
        f.write(BAD["tendon"][0].replace(' stiffness="3"', ""))
    body = mjcf.load(path)
    assert body.dropped == [] and any("coupling" in n and "no effect" in n for n in body.notes)


def test_missing_mujoco_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(mjcf.MJCFError, match=r"pip install .taichi-so\[mjcf\]."):
        mjcf.load(os.path.join(ASSETS, "ant.xml"))


def test_cli_run_of_a_bad_file_prints_one_line(tmp_path):
    path = str(tmp_path / "mesh.xml")
    with open(path, "w") as f:
        f.write(BAD["mesh"][0])
    r = subprocess.run([sys.executable, "-m", "taichi_so.cli", "run", path, "--steps", "1", "--threads", "1",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    lines = [x for x in r.stderr.splitlines() if x.strip() and not x.startswith("[Taichi]")]
    assert len(lines) == 1 and "mesh geoms as contact shapes are not supported" in lines[0], r.stderr


# -- 4. loaded bodies in the engine ---------------------------------------------------------------
def test_names_of_loaded_bodies_load_them_again(files):
    body = _load(os.path.join(ASSETS, "ant.xml"), sensors="joints", velocities=True)
    assert body.NAME.endswith("ant.xml?sensors=joints&velocities=1")
    again = bodies.get(body.NAME)
    assert again.NAME == body.NAME and len(again._sensor_order) == len(body._sensor_order) == 16
    assert bodies.get(body.NAME) is again                         # compiled once while the file is unchanged
    with pytest.raises(ts.ParamError, match="unknown load option 'colour'"):
        bodies.get(os.path.join(ASSETS, "ant.xml") + "?colour=red")


@pytest.fixture(scope="module")
def ant_sim():
    ant = _load(os.path.join(ASSETS, "ant.xml"))
    return ts.Simulation(ant, envs=2, seed=3, controller="dep")


def test_ant_has_both_mirror_planes(ant_sim):
    m = ant_sim.model
    assert set(m.mirrors) == {"x", "y"} and not m.mirror_errors
    assert m.nm == m.ns == 8


@pytest.mark.parametrize("plane", ["y", "x"])
def test_ant_mirror_image_starts_stay_mirror_images_bitwise(ant_sim, plane):
    """Env 1 starts as the mirror image of env 0 (a random state in the air); through the ground
    contacts and DEP both stay exact mirror images, bit for bit."""
    sim = ant_sim
    s = sim.snapshot()
    rng = np.random.default_rng(7)
    s["base_vel"][0] = rng.normal(size=6) * [0.5, 0.5, 1.0, 0.3, 0.3, 0.2]
    s["qd"][0, 1:] = rng.normal(size=sim.model.nb - 1) * 2
    s["q"][0, 1:] = rng.uniform(-0.3, 0.3, size=sim.model.nb - 1)
    yaw = rng.uniform(-1, 1)
    s["base_quat"][0] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    s["base_pos"][0, :2] = rng.normal(size=2)
    env0 = {k: v[:1] for k, v in s.items() if np.ndim(v)}
    mir = sim.mirror({k: np.concatenate([v, v]) for k, v in env0.items()}, plane)
    both = {k: np.concatenate([env0[k], mir[k][1:]]) for k in env0}
    both["time_step"] = s["time_step"]
    sim.restore(both)
    out = sim.run(steps=150, record=("base",))
    s = sim.snapshot()
    m0 = sim.mirror(s, plane)
    assert mirror_defect({k: v[:1] for k, v in m0.items() if np.ndim(v)},
                         {k: v[1:] for k, v in s.items() if np.ndim(v)}) == 0.0
    assert np.all(np.isfinite(out["base_pos"]))
    assert 0.05 < s["base_pos"][0, 2] < 1.0                       # landed and stands or lies on the ground


def test_simulation_and_cli_take_a_path(tmp_path, files):
    path = files["servos"]
    sim = ts.Simulation(path, envs=2, controller="sine")
    out = sim.run(steps=20, record=("base", "joints"))
    assert sim.model.name == path and np.all(np.isfinite(out["q"]))
    r = subprocess.run([sys.executable, "-m", "taichi_so.cli", "run", os.path.join(ASSETS, "hopper.xml"),
                        "--ignore-unsupported", "--steps", "5", "--threads", "1", "--record", "base",
                        "--out", str(tmp_path / "hop")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "dropped 4 unsupported" in r.stderr and os.path.exists(tmp_path / "hop" / "run.npz")
