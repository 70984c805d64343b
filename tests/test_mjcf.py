"""MJCF export (taichi_so.mjcf): every body loads in MuJoCo with our masses, joints, motors and
contacts; the exported kinematics, mass matrix, pendulum period, energy, ground sinking and
actuator laws agree with theory or with the independent numpy reference (reference_dynamics);
bad input gives one-line errors. Compiles no Taichi kernel."""
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from taichi_so import mjcf  # noqa: E402
from taichi_so.builder import Material, contact_params  # noqa: E402
from taichi_so.errors import BodyError, ParamError, TaichiSOError  # noqa: E402
from taichi_so.model import compile_model  # noqa: E402

BODIES = ["twowheeled", "hexapod", "humanoid", "humanoid_fixed", "chain", "tree21", "sphere", "servo"]
TREE = {"segments": 8, "shape_seed": 91}     # physical inertias, 2 prismatic joints, depth 4, branching


def load(body, params=None, **kw):
    return mujoco.MjModel.from_xml_string(mjcf.export(body, params, **kw))


def jid(m, name):
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)


def bid(m, name):
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)


def set_pose(m, d, spec, base_pos, base_quat, q):
    """Our state (base pose, q per segment) -> MuJoCo qpos (free joint: pos + quat w x y z)."""
    d.qpos[:] = 0
    if spec.floating:
        a = m.jnt_qposadr[jid(m, spec.segments[0].name)]
        d.qpos[a:a + 3], d.qpos[a + 3:a + 7] = base_pos, base_quat
    for b, s in enumerate(spec.segments[1:], 1):
        d.qpos[m.jnt_qposadr[jid(m, s.name)]] = q[b]


def our_model(body, params=None):
    _, p, spec = mjcf.describe(body, params)
    ground = {k: np.array([p["ground_" + k]]) for k in ("hardness", "elasticity", "roughness", "slip")}
    return compile_model(spec.name, [spec], spec.name, ground), spec, p


@pytest.mark.parametrize("body", BODIES)
def test_export_loads_with_our_masses_joints_motors_and_contacts(body):
    _, _, spec = mjcf.describe(body)
    m = load(body)
    massless = sum(1 for s in spec.segments if s.mass == 0)
    ours = sum(s.mass for s in spec.segments)
    theirs = m.body_mass[1:].sum() - massless * mjcf.PLACEHOLDER_MASS
    assert theirs == pytest.approx(ours, rel=1e-9)
    free = int(np.sum(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE))
    assert free == (1 if spec.floating else 0)
    assert m.njnt - free == len(spec.segments) - 1
    assert m.nu == len(spec.motors)
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)] == spec.motor_names
    assert int(np.sum(m.geom_type == mujoco.mjtGeom.mjGEOM_SPHERE)) == len(spec.contacts)
    # no automatic collisions (no self-collision); one ground pair per contact off a fixed base
    assert not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)
    on_fixed = sum(1 for c in spec.contacts if c[0] == 0 and not spec.floating)
    assert m.npair == len(spec.contacts) - on_fixed
    # the keyframe "start" holds our initial joint positions and the command u = 0
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "start")
    for s in spec.segments[1:]:
        assert m.key_qpos[k, m.jnt_qposadr[jid(m, s.name)]] == s.q0
    np.testing.assert_array_equal(m.key_ctrl[k], mjcf.start_ctrl(spec))


@pytest.mark.parametrize("body,params", [("hexapod", {}), ("humanoid", {}), ("humanoid_fixed", {}), ("chain", {}),
                                         ("tree", TREE)])
def test_start_pose_matches_the_reference_kinematics(body, params):
    """Body origins and orientations at the start keyframe = reference_dynamics.kinematics at q0."""
    from reference_dynamics import kinematics

    model, spec, _ = our_model(body, params)
    m = load(body, params)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_kinematics(m, d)
    A = model.arrays
    _, _, _, R, p = kinematics(model, 0, A["base_pos0"][0], A["base_quat0"][0], A["q0"][0])
    for b, s in enumerate(spec.segments):
        i = bid(m, s.name)
        np.testing.assert_allclose(d.xpos[i], p[b], atol=1e-12)
        np.testing.assert_allclose(d.xmat[i].reshape(3, 3), R[b], atol=1e-12)


@pytest.mark.parametrize("body,params", [("tree", TREE), ("tree", {**TREE, "floating": 0}), ("hexapod", {})])
def test_mass_matrix_matches_the_reference_at_a_random_pose(body, params):
    """mj_fullM at a random pose = the RNEA mass matrix of reference_dynamics, mapped to MuJoCo's
    coordinates: a free joint's qvel is (v of the base origin, world; omega, base frame), ours
    V = (omega; v at the world origin), all world; joints by name (MuJoCo numbers depth-first)."""
    from reference_dynamics import mass_matrix_and_bias, skew

    model, spec, _ = our_model(body, params)
    for b, s in enumerate(spec.segments):         # the export's placeholders (hexapod hips), as MuJoCo has them
        model.arrays["mass"][0, b], model.arrays["inertia"][0, b] = mjcf._inertial(s)
    rng = np.random.default_rng(3)
    nb = model.nb
    q = np.concatenate([[0.0], rng.normal(size=nb - 1) * 0.7])
    base_pos = np.array([0.3, -0.2, 1.1]) if spec.floating else model.arrays["base_pos0"][0]
    base_quat = rng.normal(size=4) if spec.floating else model.arrays["base_quat0"][0]
    base_quat = base_quat / np.linalg.norm(base_quat)
    M_ref, _ = mass_matrix_and_bias(model, 0, base_pos, base_quat, np.zeros(6), q, np.zeros(nb), -9.81)

    m = load(body, params)
    d = mujoco.MjData(m)
    set_pose(m, d, spec, base_pos, base_quat, q)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)

    nbase = 6 if spec.floating else 0
    n = nbase + nb - 1
    T = np.zeros((n, n))          # our generalized velocity = T @ (MuJoCo's, in our joint order)
    if spec.floating:
        from reference_dynamics import quat_to_rot
        R0 = quat_to_rot(base_quat)
        T[0:3, 3:6] = R0                               # omega = R0 omega_local
        T[3:6, 0:3] = np.eye(3)                        # v_O = v_p0 - omega x p0 = v_p0 + p0 x (R0 omega_local)
        T[3:6, 3:6] = skew(base_pos) @ R0
    T[nbase:, nbase:] = np.eye(nb - 1)
    M_ours = T.T @ M_ref @ T
    order = list(range(6)) if spec.floating else []      # MuJoCo dof index of each of our coordinates
    order += [m.jnt_dofadr[jid(m, s.name)] for s in spec.segments[1:]]
    M_mj = M[np.ix_(order, order)]
    assert np.abs(M_mj - M_ours).max() <= 1e-8 * max(1.0, np.abs(M_ours).max())


def test_pendulum_small_angle_period():
    L, g = 1.3, 9.81
    m = load("pendulum", {"length": L, "angle": 0.02, "dt": 1e-4, "substeps": 1})
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    n = int(round(6.0 / m.opt.timestep))
    q = np.empty(n)
    for i in range(n):
        mujoco.mj_step(m, d)
        q[i] = d.qpos[0]
    t = m.opt.timestep * np.arange(1, n + 1)
    down = np.nonzero((q[:-1] > 0) & (q[1:] <= 0))[0]              # downward zero crossings
    tc = t[down] + m.opt.timestep * q[down] / (q[down] - q[down + 1])
    period = np.mean(np.diff(tc))
    assert period == pytest.approx(2 * np.pi * np.sqrt(L / g), rel=0.01)
    assert period == pytest.approx(2 * np.pi * np.sqrt(L / g) * (1 + 0.02 ** 2 / 16), rel=1e-4)


def test_double_pendulum_energy_matches_the_reference_and_is_conserved():
    """Energy at the start = reference_dynamics.energy (our masses and frames), and RK4 at 0.1 ms
    keeps it for 1 s of the chaotic swing (no contacts, no damping)."""
    from reference_dynamics import energy

    params = {"angle1": 1.2, "angle2": -0.7, "dt": 1e-4, "substeps": 1}
    model, spec, p = our_model("double_pendulum", params)
    A = model.arrays
    kin, pot = energy(model, 0, A["base_pos0"][0], A["base_quat0"][0], np.zeros(6), A["q0"][0], np.zeros(model.nb),
                      p["gravity"])
    m = load("double_pendulum", params)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    assert d.energy[0] == pytest.approx(pot, abs=1e-9)         # -sum m g.x_com, the pivot included
    assert d.energy[1] == pytest.approx(kin, abs=1e-12)
    e0 = d.energy.sum()
    swing, drift = 0.0, 0.0
    for _ in range(int(round(1.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        swing = max(swing, abs(d.qpos[1] - spec.segments[2].q0))
        drift = max(drift, abs(d.energy.sum() - e0))
    assert swing > 0.5
    assert drift < 1e-8 * abs(e0)                               # measured 1.4e-10 J of 4.8 J


@pytest.mark.parametrize("impedance", [0.9, 0.01])
def test_sphere_sinks_by_our_spring_times_one_minus_impedance(impedance):
    """The contact solref comes from our k, c and MuJoCo's own inverse weight, so a resting ball
    sinks by (1 - d) m g / k below the ground layer (d: the contact impedance)."""
    params = {"mass": 2.0, "radius": 0.15, "hardness": 30.0}
    _, p, spec = mjcf.describe("sphere", params)
    g = Material(roughness=p["ground_roughness"], slip=p["ground_slip"], hardness=p["ground_hardness"],
                 elasticity=p["ground_elasticity"])
    k = contact_params(spec.contacts[0][3], g)[0]
    m = load("sphere", params, contact_impedance=impedance)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(int(round(3.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    sink = 0.15 - p["contact_layer"] - d.qpos[2]
    assert sink == pytest.approx((1 - impedance) * 2.0 * 9.81 / k, rel=1e-6)
    assert abs(d.qvel).max() < 1e-6


@pytest.mark.parametrize("kind", [0, 1, 2])
def test_actuator_laws(kind):
    """Unsaturated: velocity motor gain (target - qd); PD servo kp (target - q) - kd qd; the
    velocity-controlled servo gain ((vmax/2)(target - q) - qd)."""
    params = {"kind": kind, "gain": 3.0, "cap": 50.0, "vmax": 4.0}
    _, _, spec = mjcf.describe("servo", params)
    m = load("servo", params)
    d = mujoco.MjData(m)
    q, qd, u = 0.3, -0.2, 0.4
    d.qpos[0], d.qvel[0] = q, qd
    d.ctrl[:] = mjcf.command_to_ctrl(spec, [u])
    mujoco.mj_forward(m, d)
    gain, vmax = 3.0, 4.0
    expected = {0: gain * (vmax * u - qd), 1: gain * (u * 1.0 - q) - 0.1 * gain * qd,
                2: gain * (vmax / 2 * (u * 1.0 - q) - qd)}[kind]
    assert d.actuator_force[0] == pytest.approx(expected, rel=1e-12)
    d.ctrl[:] = mjcf.command_to_ctrl(spec, [1.0])
    d.qvel[0] = -1e3
    mujoco.mj_forward(m, d)
    assert d.actuator_force[0] == pytest.approx(50.0)          # the torque cap


def test_bungee_pulls_like_our_z_only_rope():
    """The humanoid's z-only bungee: the tendon's spring force along z is k (z_anchor - z), and
    its pull across is a thousandth of a N/m."""
    _, p, spec = mjcf.describe("humanoid")
    rope = spec.ropes[0]
    m = load("humanoid")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qpos[0] += 0.2                                   # move the robot 0.2 m sideways
    mujoco.mj_forward(m, d)
    i = bid(m, spec.segments[rope["segment"]].name)
    z = (d.xpos[i] + d.xmat[i].reshape(3, 3) @ rope["point"])[2]
    stretch = d.ten_length[0] - m.tendon_lengthspring[0, 1]
    assert stretch == pytest.approx(rope["anchor"][2] - z, abs=0.2 ** 2 / 1e4)   # + (offset)^2 / (2 * 1e4 m)
    across = rope["k"] * stretch * 0.2 / d.ten_length[0]          # the tendon's pull across, 0.2 m off
    assert across < 2e-3                                            # N; ours: 0
    assert m.tendon_stiffness[0] == rope["k"] and m.tendon_damping[0] == rope["c"]


def test_bad_input_gives_one_line_errors():
    with pytest.raises(BodyError) as e:
        mjcf.export("autistic")
    assert str(e.value) == "body 'autistic': a map world has no rigid bodies to export"
    cases = [(ParamError, lambda: mjcf.export("twowheeled", {"wheel_sise": 1.0})),
             (ParamError, lambda: mjcf.export("twowheeled", {"wheel_size": 99.0})),
             (ParamError, lambda: mjcf.export("no_such_body")),
             (ParamError, lambda: mjcf.export("sphere", contact_impedance=1.5)),
             (BodyError, lambda: mjcf.export("tree"))]                   # random, non-physical inertias
    for kind, call in cases:
        with pytest.raises(kind) as e:
            call()
        assert isinstance(e.value, TaichiSOError) and "\n" not in str(e.value)


def test_small_impedance_friction_is_our_viscous_law():
    """With contact_impedance 0.01 a ball sliding slowly on the ground feels about -v/slip_eff
    (ours), through MuJoCo's soft elliptic cone (2-3 % less: the ball's rotation adds to the
    inverse inertia at the contact, which MuJoCo's regulariser does not see)."""
    _, p, spec = mjcf.describe("sphere")
    g = Material(roughness=p["ground_roughness"], slip=p["ground_slip"], hardness=p["ground_hardness"],
                 elasticity=p["ground_elasticity"])
    slip = max(contact_params(spec.contacts[0][3], g)[3], p["slip_min"])
    m = load("sphere", {"substeps": 100}, contact_impedance=0.01)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(int(round(3.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    d.qvel[:] = 0
    d.qvel[0] = 0.01
    mujoco.mj_forward(m, d)
    f = np.zeros(6)
    mujoco.mj_contactForce(m, d, 0, f)                   # contact frame: normal, then tangential
    assert f[0] == pytest.approx(9.81, rel=1e-6)
    assert np.hypot(f[1], f[2]) == pytest.approx(0.01 / slip, rel=0.05)


@pytest.mark.parametrize("body", ["twowheeled", "hexapod", "humanoid", "chain"])
def test_contact_solref_is_our_spring_per_mujocos_own_inverse_weight(body):
    """Each pair's solref (timeconst, dampratio) = (2 m_c / c, c / (2 sqrt(k m_c))) and its
    solreffriction timeconst 2 slip_eff m_c, with m_c = 1 / body_invweight0 as compiled by MuJoCo
    (where these time constants are at least 2 timesteps; shorter ones are exported as 2 timesteps)."""
    _, p, spec = mjcf.describe(body)
    g = Material(roughness=p["ground_roughness"], slip=p["ground_slip"], hardness=p["ground_hardness"],
                 elasticity=p["ground_elasticity"])
    m = load(body)
    h = m.opt.timestep
    checked = 0
    for i in range(m.npair):
        gid = [g for g in (m.pair_geom1[i], m.pair_geom2[i])          # MuJoCo may swap the pair's order
               if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) != "ground"][0]
        c_idx = int(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, gid)[len("contact"):])
        seg, _, _, mat = spec.contacts[c_idx]
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[gid]) == spec.segments[seg].name
        k, c, mu, slip = contact_params(mat, g)
        m_c = 1.0 / m.body_invweight0[m.geom_bodyid[gid], 0]
        tc, ratio = 2 * m_c / c, c / (2 * np.sqrt(k * m_c))
        tc_f = 2 * max(slip, p["slip_min"]) * m_c
        if tc >= 2 * h:
            np.testing.assert_allclose(m.pair_solref[i], [tc, ratio], rtol=1e-9)
            checked += 1
        else:
            np.testing.assert_allclose(m.pair_solref[i], [2 * h, min(ratio, 1.0)], rtol=1e-12)
        assert m.pair_solreffriction[i, 0] == pytest.approx(max(tc_f, 2 * h), rel=1e-9)
        np.testing.assert_allclose(m.pair_friction[i, :2], [mu, mu])
    assert checked > 0


@pytest.mark.parametrize("body", ["hexapod", "humanoid"])
def test_limit_solref_is_our_stop_per_mujocos_own_inverse_weight(body):
    """solreflimit = (2 I / limit_c, limit_c / (2 sqrt(limit_k I))) with I = 1 / dof_invweight0 as
    compiled by MuJoCo (timeconst 2 timesteps and dampratio <= 1 where ours is shorter)."""
    _, p, spec = mjcf.describe(body)
    m = load(body)
    h = m.opt.timestep
    for s in spec.segments[1:]:
        j = jid(m, s.name)
        assert bool(m.jnt_limited[j]) == (s.limit is not None)
        if s.limit is None:
            continue
        np.testing.assert_array_equal(m.jnt_range[j], s.limit)
        inert = 1.0 / m.dof_invweight0[m.jnt_dofadr[j]]
        tc, ratio = 2 * inert / p["limit_c"], p["limit_c"] / (2 * np.sqrt(p["limit_k"] * inert))
        want = [tc, ratio] if tc >= 2 * h else [2 * h, min(ratio, 1.0)]
        np.testing.assert_allclose(m.jnt_solref[j], want, rtol=1e-9)
