"""HUMANOID (LPZRobots Skeleton): the DANCE humanoid model (5.632 kg,
1.77 m) with 17 velocity-controlled position servos, hung on a vertical bungee
rope (the paper's Braitenberg man, Sect. 3, and Sect. 7). LPZRobots' 17 bodies are 14 rigid
segments here (the Neck is merged into the Thorax and each hand into its forearm: they are
fixed joints there) plus 4 massless links of the universal joints.

Bodies
  humanoid        bungee on the Thorax, 17 DOF (default)
  humanoid_fixed  Thorax fixed to the world at the start pose, extra back side-bend joint,
                  18 DOF, no rope (the paper's Fig. 9)
  humanoid_rot    bungee, 17 DOF, plus the trunk rotation-velocity sensor (Fig. 10): 18 sensors, 17 motors
The three differ only in the defaults of the shared switches `fixed`, `back_side_bend` and
`rotation_sensor`; any combination can be asked for with any of the names.

World frame. The robot faces world +x, its left is +y, up is +z: robot-local (x lateral
left, y up, z forward) maps to world (z, x, y) + (0, 0, t). (LPZRobots places it facing +y
with (x, y, z) -> (-x, z, y) + t; this is the same body turned by 90 degrees about z.)
The left-right mirror is the world y -> -y, declared as mirror plane 'y'.

Segments, breadth-first from the Thorax (the main primitive; the base):
  0 thorax (Thorax + Neck, rigidly joined; the Head sphere is contact geometry only)
  1 shoulder_l_a1, 2 shoulder_r_a1 (massless links of the universal shoulders), 3 belly
    (in the 18-DOF body: 3 back_side_bend (massless link), and belly one level lower)
  upper_arm_l, upper_arm_r, trunk_comp; forearm_l, forearm_r (forearm + hand, rigid), hip;
  hip_l_a1, hip_r_a1 (massless links of the universal hips); thigh_l, thigh_r; shin_l,
  shin_r; foot_l, foot_r.
Every segment frame has its origin at its joint and is parallel to the world at the start
(T-pose, all joint angles 0). `fixed_segment` = 1 roots the tree at the Hip instead (the
Hip is then the base that `fixed` attaches to the world, as humanoid_DEP's fixate(Hip)).

Joints, motors and sensors in the spec's order (motor idx of section 4.3):
  0 hip_l_a1 (sagittal, + = leg forward), 1 hip_l_a2 (lateral, + = out), 2 hip_r_a1, 3 hip_r_a2,
  4 knee_l, 5 knee_r (- = bend), 6 ankle_l, 7 ankle_r (- = toes up), 8 shoulder_l_a1 (+ = arm
  down), 9 shoulder_l_a2 (+ = in, forward), 10 shoulder_r_a1, 11 shoulder_r_a2, 12 elbow_l,
  13 elbow_r (0 = straight, + = flexion), 14 pelvis (sideways), 15 back_bend (+ = thorax
  forward), 16 back_torsion; with back_side_bend: 14 pelvis, 15 back_torsion, 16 back_bend,
  17 back_side_bend (LPZRobots' order for that option). Joint angles equal ODE's angles
  (rate = axis . (omega_body1 - omega_body2), body1/body2 and axes as in section 4.3): where
  our parent is ODE's body1 the axis is negated. Sensor i = 2 (phi - min) / (max - min) - 1,
  motor u in [-1, 1] -> target min + (u + 1)/2 (max - min): u = 0 is the middle of each
  servo range (knee -0.9 rad, hip sagittal +0.84 rad), not the T-pose. The rotation sensor
  (appended) is the Hip's body-frame angular velocity about its lateral axis / 10.

Servos (section 3.3): torque cap power * power_factor * tanh(2|e|/(max - min) + d), desired
rate (vmax/2) e (at most |e|/h), reached through an implicit damper of `servo_gain` N m s/rad
(ODE's AMotor is a velocity constraint solved in one step; a large gain plays that role).
d = LPZRobots' getDefaultConf dampings (hip, pelvis 0.2, others 0.1) x damping_factor; the
humanoid simulations set dampingFactor 0, which is our default: no holding torque at the set
point. Physical joint stops (run params limit_k, limit_c) sit at the servo range ends pushed
away from zero by joint_limit_factor.

Bungee (section 4.6): a zero-length vertical spring from (x0, y0, bungee_height) to the
Thorax centre, F_z = k (z_anchor - z) - c v_z (bungee_xyz = 1: in all three axes, humanoid_DEP's
-fixbungee). LPZRobots adds its PullToPointOperator force only on control steps, so its mean
stiffness is force / controlinterval (humanoid_DEP 25/2 = 12.5 N/m, life_vs_copy 30/2 = 15,
zoo 50/4 = 12.5); our rope acts every substep, so bungee_k is that mean stiffness. Default
16 N/m: with g = 9.81 the robot then hangs with its soles ~0.16 m above the ground in the
T-pose, as the paper describes (the running mode needs it hanging in the air, Sect. 7.3); at
12.5 N/m the rope carries 77 % of the weight and the robot stands on the ground in a crouch.
bungee_c: LPZRobots' damp 0.1 means c = 0.1 k (1.6 N s/m for the default k). start_height 0.3 starts the Thorax ~0.14 m above its hanging equilibrium.

Contacts: ground only, no self-collision (LPZRobots lets forearms, hands, shins and feet collide
with each other and with the core; our engine has no body-body contacts). Capsules are their two
end spheres, boxes their 8 corners, the head and the hands spheres (67 contacts). Robot material
plastic (body_*); the paper's ground ("Env Normal") is the run params ground_roughness 2,
ground_slip 0, ground_hardness 10, ground_elasticity 0.95.

Run settings (RUN_DEFAULTS): LPZRobots' humanoid sims step 0.01 s with controlinterval 2, i.e.
dt = 0.02, and substeps 8 (h = 2.5 ms), the largest step of those tried (2, 2.5, 3.3, 4, 5 ms)
at which every behaviour test passes. Against a 0.05 ms reference (tests/test_convergence.py) at
2.5 ms the hanging height agrees within 0.03 mm and the Braitenberg man (c = -1.2, s4avg 15)
keeps its running mode (autocorrelation 0.90), its period (1.06 s) and its amplitude (0.602
against 0.594); random commands drive no joint more than 0.005 rad past its stop
(tests/test_humanoid.py allows 0.05). A stop acts within the step that would cross it
(docs/physics.md, "Joint stops that act within the step"); before it did, a joint went 0.18 rad
past at 5 ms and the default was 2 ms. Larger steps pass the convergence tolerances (up to 5 ms)
but not every behaviour test. Since the servo's desired rate is taken at the step's midpoint
(run parameter servo_rate_theta 0.5; docs/physics.md, "The velocity-controlled servo's rate
law") the servo test, the convergence tests and the Fig. 1 and Sect. 7.3 smoke tests pass at
3.3, 4 and 5 ms (re-measured 2026-12-22; docs/physics.md, "Default steps"); the Fig. 10 smoke
test does not: its pose-turn count, taken from the record at 0.1 s in the middle of the start,
grows with the step (0.091 turns at 0.5 ms, 0.103 at 2.5, 0.118 at 3.3, 0.132 at 5 ms: at 5 ms
the start stalls in its second to fourth control steps) and parts from the integrated rotation
sensor by more than its 0.05. Fig. 1 kept the pattern in 16/16 seeds at 2 and 2.5 ms, 15 at 3.3 and 4 ms, 14 at 5 ms
(docs/humanoid.md; measured before the midpoint rate).
The momentum projection (docs/physics.md, "Momentum") is what keeps the free-floating robot from
spinning up and diverging at 4-5 ms.
The paper's Fig. 1 also averages the sensors over s4avg = 15 control steps, a controller setting.
"""
import numpy as np

from taichi_so.builder import Material, box_inertia, capsule_inertia, sphere_inertia
from taichi_so.params import Param

NAME = "humanoid"
DOC = __doc__
RUN_DEFAULTS = {"dt": 0.02, "substeps": 8}    # physics step 2.5 ms (see "Run settings")

PI = np.pi

PARAMS = {
    "fixed": Param(0, 0, 1, "1: the base segment is fixed to the world at the start pose (no rope)",
                   integer=True, shared=True),
    "back_side_bend": Param(0, 0, 1, "1: the back bend becomes a universal joint with a side bend (18 DOF)",
                            integer=True, shared=True),
    "rotation_sensor": Param(0, 0, 1, "1: append the Hip's rotation rate about its lateral axis / 10 to the sensors",
                             integer=True, shared=True),
    "fixed_segment": Param(0, 0, 1, "root (and, with fixed, the segment fixed to the world): 0 Thorax, 1 Hip",
                           integer=True, shared=True),
    "power_factor": Param(0.6, 0.0, 100.0, "scales all servo torque caps (the paper's Fig. 1: .6)"),
    "damping_factor": Param(0.0, 0.0, 10.0, "scales the servo 'damping' d (holding torque at the set point)"),
    "servo_vmax": Param(20.0, 0.0, 1e3, "servo maxVel V: desired joint rate (V/2) * error [1/s]"),
    "servo_gain": Param(100.0, 0.0, 1e6, "implicit damper toward the desired rate [N m s/rad]"),
    "joint_limit_factor": Param(1.1, 1.0, 3.0, "physical stops = servo range ends pushed away from 0 by this factor"),
    "hip_power": Param(20.0, 0.0, 1e4, "hip sagittal servo power [N m]"),
    "hip2_power": Param(20.0, 0.0, 1e4, "hip lateral servo power [N m]"),
    "knee_power": Param(10.0, 0.0, 1e4, "knee servo power [N m]"),
    "ankle_power": Param(3.0, 0.0, 1e4, "ankle servo power [N m]"),
    "arm_power": Param(8.0, 0.0, 1e4, "shoulder servo power (both axes) [N m]"),
    "elbow_power": Param(4.0, 0.0, 1e4, "elbow servo power [N m]"),
    "pelvis_power": Param(20.0, 0.0, 1e4, "pelvis servo power [N m]"),
    "back_power": Param(20.0, 0.0, 1e4, "back servos power (each) [N m]"),
    "rel_force": Param(1.0, 0.0, 100.0, "extra factor on the shoulder and elbow powers (LPZRobots relForce)"),
    "hip_jl": Param(2.1, 0.01, PI, "hip sagittal range [-0.2, 1] * hip_jl [rad]"),
    "hip2_jl": Param(0.8, 0.01, PI, "hip lateral range [-0.4, 1] * hip2_jl [rad]"),
    "knee_jl": Param(2.0, 0.01, PI, "knee range [-1, 0.1] * knee_jl [rad]"),
    "ankle_jl": Param(PI / 2, 0.01, PI, "ankle range [-1, 0.5] * ankle_jl [rad]"),
    "arm_jl": Param(PI / 2, 0.01, PI, "shoulder ranges [-1, 1] and [-0.3, 1] * arm_jl [rad]"),
    "elbow_jl": Param(1.4, 0.01, PI, "elbow range [0, elbow_jl] [rad]"),
    "pelvis_jl": Param(PI / 10, 0.01, PI, "pelvis range +-pelvis_jl [rad]"),
    "back_jl": Param(PI / 3, 0.01, PI, "back ranges: bend [-0.7, 1.5], torsion and side bend [-1, 1] * back_jl"),
    "mass_factor": Param(1.0, 0.01, 100.0, "scales every mass (5.632 kg in all) and inertia"),
    "rel_arm_mass": Param(1.0, 0.01, 100.0, "extra factor on the hand masses"),
    "rel_leg_mass": Param(1.0, 0.01, 100.0, "extra factor on the thigh and shin masses"),
    "rel_feet_mass": Param(1.0, 0.01, 100.0, "extra factor on the foot masses"),
    "armature": Param(1e-3, 1e-9, 1.0, "rotor inertia of the massless links of the universal joints [kg m^2]"),
    "bungee_k": Param(16.0, 0.0, 1e5, "bungee stiffness, LPZRobots force / controlinterval [N/m]"),
    "bungee_c": Param(1.6, 0.0, 1e4, "bungee damping [N s/m] (LPZRobots: 0.1 * bungee_k)"),
    "bungee_height": Param(5.0, 0.0, 100.0, "height of the bungee anchor above the ground [m]"),
    "bungee_xyz": Param(0, 0, 1, "0: the rope pulls vertically only (LPZRobots -bungee); 1: in x, y and z toward "
                                 "the anchor above the start (-fixbungee)", integer=True),
    "start_height": Param(0.3, -0.2, 10.0, "gap between the soles and the ground at the start [m]"),
    "body_roughness": Param(0.8, 0.0, 100.0, "robot material (plastic) roughness"),
    "body_slip": Param(0.01, 0.0, 10.0, "robot material slip [m/(s N)]"),
    "body_hardness": Param(40.0, 0.1, 1e6, "robot material hardness"),
    "body_elasticity": Param(0.5, 0.0, 1.0, "robot material elasticity"),
}

# robot-local (x lateral left, y up, z forward) -> world (forward, left, up)
_P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_M = np.array([1.0, -1.0, 1.0])            # the left-right mirror in world coordinates
SOLE_Y = 0.1388 - 0.025                     # local height of the soles


def _w(v):
    return _P @ np.asarray(v, float)


def _wI(I):
    return _P @ np.asarray(I, float) @ _P.T


class _Part:
    """One rigid body at the start pose in world coordinates: mass, centre, inertia about the
    centre (world axes), contact spheres (world centre, radius) and the visual shapes
    (kind, a, b, radius) in world coordinates (BodyBuilder.visual_*)."""

    def __init__(self, mass, center, inertia, contacts=(), shapes=()):
        self.mass, self.center, self.inertia = float(mass), np.asarray(center, float), np.asarray(inertia, float)
        self.contacts, self.shapes = list(contacts), list(shapes)

    def mirrored(self):
        Mm = np.outer(_M, _M)
        shapes = [(k, _M * a, b if k == "box" else _M * b, r) for k, a, b, r in self.shapes]
        return _Part(self.mass, _M * self.center, Mm * self.inertia, [(_M * c, r) for c, r in self.contacts], shapes)


def _merge(a, b):
    """a and b rigidly joined (composite mass, centre and inertia)."""
    m = a.mass + b.mass
    c = (a.mass * a.center + b.mass * b.center) / m
    inertia = np.zeros((3, 3))
    for p in (a, b):
        d = p.center - c
        inertia = inertia + p.inertia + p.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return _Part(m, c, inertia, a.contacts + b.contacts, a.shapes + b.shapes)


def _box(mass, size_local, center_local, t, corners=True):
    size, center = np.abs(_w(size_local)), _w(center_local) + t
    contacts = []
    if corners:
        h = size / 2
        for sz in (1, -1):
            for sx in (1, -1):
                for sy in (1, -1):
                    contacts.append((center + h * (sx, sy, sz), 0.0))
    return _Part(mass, center, box_inertia(mass, *size), contacts, [("box", center, size, 0.0)])


def _capsule(mass, r, length, center_local, axis_local, t, tilt=0.0, ends=True):
    """Capsule along the local `axis_local` (0 x, 1 y), turned by `tilt` about the local z."""
    I = capsule_inertia(mass, r, length, axis=axis_local)
    c, s = np.cos(tilt), np.sin(tilt)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    I = Rz @ I @ Rz.T
    d = Rz[:, axis_local]
    center = _w(center_local) + t
    ends_w = (center + _w(d) * length / 2, center - _w(d) * length / 2)
    contacts = [(ends_w[0], r), (ends_w[1], r)] if ends else []
    return _Part(mass, center, _wI(I), contacts, [("capsule", ends_w[0], ends_w[1], r)])


def _sphere(mass, r, center_local, t):
    c = _w(center_local) + t
    return _Part(mass, c, sphere_inertia(mass, r), [(c, r)], [("sphere", c, np.zeros(3), r)])


def _parts(p, t):
    """The left side and midline bodies (world, start pose); the right side is their mirror."""
    mf = p["mass_factor"]
    thorax = _box(1.0 * mf, (0.33, 0.33, 0.21), (0, 1.50, 0.03), t)
    neck = _capsule(0.05 * mf, 0.05, 0.13, (0, 1.7384, 0.0253), 1, t, ends=False)
    head = _Part(0.0, _w((0, 1.7884, 0.0253)) + t, np.zeros((3, 3)), [(_w((0, 1.7884, 0.0253)) + t, 0.10)])
    parts = {
        "thorax": _merge(_merge(thorax, neck), head),
        "belly": _box(0.12 * mf, (0.30, 0.14, 0.19), (0, 1.33, 0.0201), t),
        "trunk_comp": _box(0.12 * mf, (0.30, 0.168, 0.19), (0, 1.177, 0.0201), t),
        "hip": _box(0.5 * mf, (0.20, 0.10, 0.10), (0, 1.131, 0.0052), t),
        "upper_arm_l": _capsule(0.2 * mf, 0.04, 0.28, (0.3094, 1.587, 0.0227), 0, t),
        "forearm_l": _merge(_capsule(0.121 * mf, 0.035, 0.28, (0.5798, 1.5909, 0.024), 0, t),
                            _sphere(0.1 * mf * p["rel_arm_mass"], 0.07, (0.7826, 1.5948, 0.024), t)),
        # tilted by pi/60 so that the lower end is nearer the midline
        "thigh_l": _capsule(0.5 * mf * p["rel_leg_mass"], 0.07, 0.43, (0.0949, 0.8525, 0.0253), 1, t, tilt=-PI / 60),
        "shin_l": _capsule(0.5 * mf * p["rel_leg_mass"], 0.06, 0.35, (0.0702, 0.3988, 0.0357), 1, t),
        "foot_l": _box(0.5 * mf * p["rel_feet_mass"], (0.10, 0.05, 0.30), (0.0624, 0.1388, 0.0708), t),
    }
    for name in ("upper_arm", "forearm", "thigh", "shin", "foot"):
        parts[name + "_r"] = parts[name + "_l"].mirrored()
    return parts


def _joints(p, t):
    """Joints as in section 4.3: (body1, body2, anchor (world), dofs); a dof is (motor name,
    ODE axis (world, left side), lo, hi, power, d). Universal joints list axis1 (fixed in body1)
    first. Right-side joints are the mirror images (anchor M a, axis -M k)."""
    pf, dfac = p["power_factor"], p["damping_factor"]
    arm = p["rel_force"]
    jl = {k: p[k] for k in ("hip_jl", "hip2_jl", "knee_jl", "ankle_jl", "arm_jl", "elbow_jl", "pelvis_jl", "back_jl")}
    left = [
        ("hip", "hip", "thigh", (0.1118, 1.0904, 0.011),
         [("a1", (1, 0, 0), -0.2 * jl["hip_jl"], jl["hip_jl"], p["hip_power"], 0.2),
          ("a2", (0, 0, -1), -0.4 * jl["hip2_jl"], jl["hip2_jl"], p["hip2_power"], 0.2)]),
        ("knee", "thigh", "shin", (0.078, 0.6146, 0.0396),
         [("", (1, 0, 0), -jl["knee_jl"], 0.1 * jl["knee_jl"], p["knee_power"], 0.1)]),
        ("ankle", "shin", "foot", (0.0624, 0.183, 0.0318),
         [("", (-1, 0, 0), -jl["ankle_jl"], 0.5 * jl["ankle_jl"], p["ankle_power"], 0.1)]),
        ("shoulder", "thorax", "upper_arm", (0.1768, 1.587, 0.0214),
         [("a1", (0, 0, 1), -jl["arm_jl"], jl["arm_jl"], p["arm_power"] * arm, 0.1),
          ("a2", (0, 1, 0), -0.3 * jl["arm_jl"], jl["arm_jl"], p["arm_power"] * arm, 0.1)]),
        ("elbow", "upper_arm", "forearm", (0.442, 1.587, 0.024),
         [("", (0, 1, 0), 0.0, jl["elbow_jl"], p["elbow_power"] * arm, 0.1)]),
    ]
    joints = {}
    for name, b1, b2, anchor, dofs in left:
        for side, sg in (("l", 1.0), ("r", -1.0)):
            a = _w(anchor) + t
            ds = [(f"{name}_{side}" + (f"_{d}" if d else ""), _w(k), lo, hi, P * pf, dm * dfac)
                  for d, k, lo, hi, P, dm in dofs]
            if sg < 0:
                a = _M * a
                ds = [(n, -_M * k, lo, hi, P, dm) for n, k, lo, hi, P, dm in ds]
            b1s = b1 if b1 in ("thorax", "hip") else f"{b1}_{side}"
            joints[f"{name}_{side}"] = (b1s, f"{b2}_{side}", a, ds)
    bj = jl["back_jl"]
    joints["pelvis"] = ("hip", "trunk_comp", _w((0, 1.15, 0.02052)) + t,
                        [("pelvis", _w((0, 0, 1)), -jl["pelvis_jl"], jl["pelvis_jl"], p["pelvis_power"] * pf,
                          0.2 * dfac)])
    joints["back_torsion"] = ("trunk_comp", "belly", _w((0, 1.2535, 0.0201)) + t,
                              [("back_torsion", _w((0, 1, 0)), -bj, bj, p["back_power"] * pf, 0.1 * dfac)])
    bend = ("back_bend", _w((-1, 0, 0)), -0.7 * bj, 1.5 * bj, p["back_power"] * pf, 0.1 * dfac)
    side = ("back_side_bend", _w((0, 0, -1)), -bj, bj, p["back_power"] * pf, 0.1 * dfac)
    joints["back"] = ("belly", "thorax", _w((0, 1.415, 0.02505)) + t, [bend, side] if p["back_side_bend"] else [bend])
    return joints


def motor_order(side_bend):
    legs_arms = ["hip_l_a1", "hip_l_a2", "hip_r_a1", "hip_r_a2", "knee_l", "knee_r", "ankle_l", "ankle_r",
                 "shoulder_l_a1", "shoulder_l_a2", "shoulder_r_a1", "shoulder_r_a2", "elbow_l", "elbow_r"]
    back = ["pelvis", "back_torsion", "back_bend", "back_side_bend"] if side_bend else ["pelvis", "back_bend",
                                                                                        "back_torsion"]
    return legs_arms + back


def _sort_key(name):
    """Children order: left-right pairs first (left, then right), midline last."""
    if name.endswith("_l") or "_l_" in name:
        return (0, name.replace("_l", "_r"), 0)
    if name.endswith("_r") or "_r_" in name:
        return (0, name, 1)
    return (1, name, 0)


def build(p, b):
    side_bend, fixed, rot_sensor = int(p["back_side_bend"]), int(p["fixed"]), int(p["rotation_sensor"])
    root = "hip" if int(p["fixed_segment"]) else "thorax"
    t = np.array([0.0, 0.0, p["start_height"] - SOLE_Y])
    parts = _parts(p, t)
    joints = _joints(p, t)
    mat = Material(p["body_roughness"], p["body_slip"], p["body_hardness"], p["body_elasticity"])

    # the base frame sits at the centre of the Thorax box (or of the Hip box)
    thorax_center = _w((0, 1.50, 0.03)) + t
    origin = {root: thorax_center if root == "thorax" else parts[root].center}
    # the segment tree, each joint entered from the root side: a universal joint is two revolute
    # joints with a massless link; our joint angle = ODE's angle (axis negated where our
    # parent is ODE's body1; a universal joint entered from body2 runs its axes in reverse)
    children = {}
    seg = {}          # segment -> (parent, axis (world), anchor (world), lo, hi, power, d, dof name)
    frontier, seen = [root], {root}
    while frontier:
        nxt = []
        for body in frontier:
            for b1, b2, anchor, dofs in joints.values():
                if body not in (b1, b2):
                    continue
                other = b2 if body == b1 else b1
                if other in seen:
                    continue
                seen.add(other)
                chain = [(n, -k, lo, hi, P, d) for n, k, lo, hi, P, d in dofs] if body == b1 else list(reversed(dofs))
                parent = body
                for i, (n, k, lo, hi, P, d) in enumerate(chain):
                    name = other if i == len(chain) - 1 else n
                    seg[name] = (parent, k, anchor, lo, hi, P, d, n)
                    children.setdefault(parent, []).append(name)
                    origin[name] = anchor
                    parent = name
                nxt.append(other)
        frontier = nxt
    order, queue = [], [root]
    while queue:
        s = queue.pop(0)
        order.append(s)
        queue.extend(sorted(children.get(s, []), key=_sort_key))

    base = parts[root]
    b.base(root, mass=base.mass, inertia=base.inertia, com=base.center - origin[root], pos=origin[root],
           floating=not fixed)
    f = p["joint_limit_factor"] - 1.0
    for name in order[1:]:
        parent, k, anchor, lo, hi, P, d, dof = seg[name]
        part = parts.get(name)
        stop = (lo - abs(lo) * f, hi + abs(hi) * f)
        rel = anchor - origin[parent]
        if part is None:
            b.link(name, parent, axis=k, anchor=rel, mass=0.0, armature=p["armature"], limit=stop)
        else:
            b.link(name, parent, axis=k, anchor=rel, mass=part.mass, inertia=part.inertia,
                   com=part.center - anchor, armature=0.0, limit=stop)
    for name in order:
        part = parts.get(name)
        if part is not None:
            for c, r in part.contacts:
                b.sphere_contact(name, c - origin[name], r, mat, visual=False)
            for kind, a, size_or_b, r in part.shapes:
                if kind == "box":
                    b.visual_box(name, size_or_b, a - origin[name])
                elif kind == "capsule":
                    b.visual_capsule(name, a - origin[name], size_or_b - origin[name], r)
                else:
                    b.visual_sphere(name, a - origin[name], r)
    dof_seg = {seg[n][7]: n for n in seg}
    for m in motor_order(side_bend):
        parent, k, anchor, lo, hi, P, d, dof = seg[dof_seg[m]]
        b.servo_vel(dof_seg[m], lo, hi, power=max(P, 1e-12), damp=d, vmax=p["servo_vmax"], gain=p["servo_gain"])
    for m in motor_order(side_bend):
        lo, hi = seg[dof_seg[m]][3:5]
        b.sensor(m, "joint_angle", dof_seg[m], scale=2.0 / (hi - lo), center=(hi + lo) / 2)
    if rot_sensor:
        b.sensor("hip_rotation", "body_angvel", "hip", scale=0.1, axis=(0.0, 1.0, 0.0))
    if not fixed:
        b.rope("thorax", thorax_center - origin["thorax"], (thorax_center[0], thorax_center[1], p["bungee_height"]),
               k=p["bungee_k"], c=p["bungee_c"],
               dims=(1.0, 1.0, 1.0) if int(p["bungee_xyz"]) else (0.0, 0.0, 1.0))
    pairs = [(n, n.replace("_l", "_r", 1)) for n in order if _sort_key(n)[0] == 0 and _sort_key(n)[2] == 0]
    b.mirror("y", pairs=pairs)


class _Body:
    def __init__(self, name, defaults, doc):
        self.NAME, self.DOC, self.build = name, doc, build
        self.RUN_DEFAULTS = RUN_DEFAULTS
        self.PARAMS = {k: (Param(defaults[k], v.lo, v.hi, v.doc, v.integer, v.shared) if k in defaults else v)
                       for k, v in PARAMS.items()}


BODIES = {
    "humanoid": _Body("humanoid", {}, DOC),
    "humanoid_fixed": _Body("humanoid_fixed", {"fixed": 1, "back_side_bend": 1}, DOC),
    "humanoid_rot": _Body("humanoid_rot", {"rotation_sensor": 1}, DOC),
}
