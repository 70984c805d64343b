"""HEXAPOD (LPZRobots Hexapod; paper section 8): a box trunk with two
passive whiskers and six legs, 18 motors.

World orientation at the start: the robot walks along +x (whiskers in front), y is its left,
z up, so its left-right mirror is the plane 'y' (y -> -y). Leg names: f/m/h (front, middle,
hind) and l/r (left +y, right -y), e.g. "fl" = front left.

Per leg: a universal hip (two revolute joints: `hip1_xx`, a massless link turning about the
horizontal axis across the coxa -- "up/down" --, then `coxa_xx` turning about the axis that is
vertical at q = 0 -- "front/back"), a knee hinge `tibia_xx` and a passive tarsus hinge
`tarsus_xx` (a linear spring-damper), both parallel to the hip's up/down axis. Each whisker
has two passive spring hinges (`whisker1_x`, nearly vertical axis: sideways swing;
`whisker2_x`, nearly lateral axis: up/down swing); this project reads the
paper's "two passive whisker joints" as two whiskers, and that is what is built here.

Joint angles, on both sides alike (the mirror maps every joint of a leg onto the partner's
joint with sign +1): hip up/down > 0 raises the leg, hip front/back > 0 swings it backward,
knee > 0 opens it (foot outward). q = 0 is LPZRobots' start pose: coxae
horizontal (front and hind ones turned leg_spreading toward the front/back), tibiae bent
tibia_bend down, tarsi bent tarsus_bend further outward.

Motors, sensors and channel order (partners adjacent, so the sum trees are mirror-closed):
  channels 0-5    hip up/down     fl, fr, ml, mr, hl, hr   (velocity-controlled servos)
  channels 6-11   hip front/back  fl, fr, ml, mr, hl, hr   (velocity-controlled servos)
  channels 12-17  knee            fl, fr, ml, mr, hl, hr   (PID position servos)
Hips (LPZRobots TwoAxisServoVel, section 3.3): target = u * limit, desired rate
(coxa_speed/2) * error, torque cap coxa_power * tanh(|error|/limit + coxa_damping).
Knees (OneAxisServo, section 3.1, with useTebiaMotors): target = u * tebia_limit, torque
tebia_power * (error - tebia_damping * rate), capped at tebia_power (an elastic response).
Sensors: joint angle / servo limit (not clipped; up to +-joint_limit_factor at the stops).
extra_sensor = 1 appends channel 18: the trunk's vertical velocity (world z, m/s; paper 8.2).
Reward channel: the trunk's forward velocity (body x axis, m/s; paper Fig. 14).

Contacts (all with the robot substance, against the ground only; there are no
self-collisions, as in LPZRobots with ignoreInternalCollisions): the 8 trunk corners, both end
spheres of each coxa capsule (hip and knee), the distal end sphere of each tibia (ankle), of
each tarsus (the foot) and of each second whisker segment: 34 spheres.

Defaults are the values of LPZRobots' hexapod simulation (percentageBodyMass 0.5, total
1.042 kg; coxaPower 1.5, coxa limits 0.9/1.3 rad, tebiaPower 0.8, tebia limit 1.8 rad,
robot substance rubber(20), one tarsus section). That simulation also used gravity -6,
a control period of 0.02 s (step 0.01, controlinterval 2) and noise 0.05: pass
gravity=-6, dt=0.02, substeps=200, noise=0.05 for those run settings. The start is upright,
start_height above the ground (0.1 m = LPZRobots' pose at z = 0); LPZRobots' sim dropped it
upside down and turned it with an orientation operator, which is not built here.

Step size: physics steps of 2.5 ms (RUN_DEFAULTS substeps=4 at dt=0.01), the largest of 2, 2.5,
3.33 and 5 ms that passes the settled check fixed in issue 30 (benchmarks/hexapod_step_choice.py;
docs/physics.md, "The hexapod's step, decided by the settled check"): continued from the 0.05 ms
run's state 2 s after the drop, the three gentle gaits of tests/test_convergence.py are 1.2, 1.3
and 8.8 mm off the 0.05 ms reference (1 cm allowed); over the 128-gait settled study
(benchmarks/hexapod_step_study.py --gaits 128 --settled 2) the 91 reproducible gaits have a
median error of 2.99 mm (3 mm allowed) and 70 of them (77 %) lie within 1 cm (75 % needed); the
drop stands 0.25 mm off with six feet loaded (2 mm allowed). 3.33 ms fails the study (67 of 91
within 1 cm), 5 ms also the settled gaits (24.4 mm). From the drop, where the gaits' fine
references themselves part by up to 2 cm, the three gaits are 33.5, 103.4 and 19.3 mm off at
2.5 ms (reported, not judged: the drop decides which posture a gait ends in). The default was
1 ms before (from the drop 1.1, 1.6, 9.7 mm; settled 0.6, 0.1, 0.6 mm). The contact is implicit
(docs/physics.md); with it explicit the 4 g feet needed 0.1 ms. The hip servos take their desired
rate at the step's start (RUN_DEFAULTS servo_rate_theta 0, as these numbers were measured; the
midpoint, 0.5, is the other bodies' default; docs/physics.md). The robot is multistable under
these commands, and some gaits' mean heights differ by centimetres between fine references
(docs/physics.md, "The hexapod's step" and "Predicted branches").

Departures from LPZRobots, in short: passive tarsus and whisker joints are linear
spring-dampers (the tarsus replaces a velocity servo held at 0 by the slope of its torque cap,
P/limit, and damping slope/(maxVel/2)); the hip velocity servo's ODE velocity constraint is an
implicit damper of gain coxa_gain toward the desired rate, under the same torque cap; the knee
PID's D term acts on the joint rate (no kick when the target jumps) and its D/I clips and the
10 m/s body-speed clamp are not modelled; joints carry a small armature; capsules and the box
touch the ground through spheres; channels are grouped by joint type with legs front to back,
left first (LPZRobots registers legs n = 0..5 from the hind right one, up/down and front/back
per leg, the 6 knees after the 12 hip channels).
"""
import numpy as np

from taichi_so.builder import Material, box_inertia, capsule_inertia
from taichi_so.params import Param

NAME = "hexapod"
DOC = __doc__
RUN_DEFAULTS = {"substeps": 4,     # physics step 2.5 ms, chosen by the settled check (see "Step size")
                "servo_rate_theta": 0.0}   # the hip servos' rate at the step's start, as judged (see "Step size")

PI = np.pi

PARAMS = {
    # trunk and mass split
    "size": Param(1.0, 0.1, 10.0, "trunk length [m] (LPZRobots size); hip x positions scale with it"),
    "width": Param(1.0 / 3.0, 0.05, 2.0, "trunk width as a fraction of size"),
    "height": Param(1.0 / 8.0, 0.02, 2.0, "trunk height as a fraction of size"),
    "mass": Param(1.0, 1e-3, 1e3, "nominal total mass [kg] (trunk + coxae + tibiae; tarsi and whiskers add 1/10 leg mass each)"),
    "body_mass_fraction": Param(0.5, 0.01, 0.99, "trunk share p of mass; each coxa and tibia gets (1-p)*mass/12 "
                                "(LPZRobots percentageBodyMass: 0.5 in the sim, 0.7 default)"),
    # legs
    "coxa_length": Param(0.3, 0.01, 10.0, "coxa (upper leg) capsule length [m] (legLength/2)"),
    "coxa_radius": Param(0.04, 0.001, 1.0, "coxa radius [m] (legLength/15)"),
    "tibia_length": Param(0.3, 0.01, 10.0, "tibia capsule length [m] (legLength/2)"),
    "tibia_radius": Param(0.0375, 0.001, 1.0, "tibia radius [m] (legLength/16)"),
    "tarsus_length": Param(0.15, 0.005, 10.0, "tarsus (foot) capsule length [m] (legLength/4)"),
    "tarsus_radius": Param(0.01875, 0.001, 1.0, "tarsus radius [m] (tibia radius/2)"),
    "leg_spacing": Param(0.45, 0.0, 2.0, "fore-aft distance between hip pairs as a fraction of size "
                         "(hips at x = size*(-1/2.2 + k*leg_spacing), k = 0 hind, 1 middle, 2 front)"),
    "leg_spreading": Param(PI / 12, -1.0, 1.0, "front/hind coxae (and tarsi) turned this far toward the front/back [rad]"),
    "tibia_bend": Param(1.5, 0.0, 3.0, "tibia bent down from the coxa at knee angle 0 [rad]"),
    "tarsus_bend": Param(PI / 12, -1.5, 1.5, "tarsus bent further outward at tarsus angle 0 [rad]"),
    # hip servos (velocity-controlled position servos)
    "coxa_power": Param(1.5, 1e-3, 1e3, "hip servo torque cap P [N m] (both axes)"),
    "coxa_damping": Param(0.0, 0.0, 1.0, "hip servo stiffness d: cap = P tanh(|e|/limit + d) (0: no holding torque at the target)"),
    "coxa_speed": Param(30.0, 0.0, 1e3, "hip servo maxVel V: desired rate (V/2)*error [1/s]"),
    "coxa_gain": Param(10.0, 0.0, 1e6, "hip servo velocity-loop gain [N m s/rad] (implicit damper toward the "
                       "desired rate; stands in for ODE's velocity constraint; about leg inertia / substep)"),
    "coxa_limit_v": Param(0.9, 0.01, 3.0, "hip up/down servo range +- [rad]"),
    "coxa_limit_h": Param(1.3, 0.01, 3.0, "hip front/back servo range +- [rad]"),
    # knee servos (PID position servos)
    "tebia_power": Param(0.8, 1e-3, 1e3, "knee servo KP [N m/rad], also its torque cap [N m]"),
    "tebia_damping": Param(0.01, 0.0, 10.0, "knee servo KD [s]: damping torque KP*KD*rate"),
    "tebia_limit": Param(1.8, 0.01, 3.0, "knee servo range +- [rad]"),
    "joint_limit_factor": Param(1.3, 1.0, 3.0, "physical joint stops at servo range * this factor (hips, knees, tarsi, whiskers)"),
    # passive springs
    "tarsus_limit": Param(1.8, 0.01, 3.0, "tarsus range +- [rad] (stops at joint_limit_factor times it)"),
    "tarsus_stiffness": Param(0.8 / 1.8, 0.0, 1e3, "tarsus spring [N m/rad] (LPZRobots: a velocity servo held at 0 with "
                              "P = 0.8 over +-1.8 rad: cap slope P/limit)"),
    "tarsus_damping": Param(0.8 / 1.8 / 10.0, 0.0, 1e3, "tarsus damper [N m s/rad] (stiffness / (maxVel/2) with maxVel 20)"),
    "whisker_limit": Param(PI / 6, 0.01, 3.0, "whisker hinge range +- [rad]"),
    "whisker_stiffness1": Param(0.1, 0.0, 1e3, "whisker base hinge spring KP [N m/rad]"),
    "whisker_stiffness2": Param(0.05, 0.0, 1e3, "whisker middle hinge spring KP [N m/rad]"),
    "whisker_damping": Param(0.01, 0.0, 10.0, "whisker spring KD [s]: damping KP*KD"),
    "whisker_length": Param(0.3, 0.01, 10.0, "length of each whisker segment [m]"),
    "whisker_radius": Param(0.02, 0.001, 1.0, "radius of the first whisker segment [m] (legLength/30); the second has half"),
    "whisker_spread": Param(PI / 10, -1.0, 1.0, "whisker bends (out, up, then out and down) [rad]"),
    # robot substance (LPZRobots rubber(20)) and start
    "roughness": Param(3.0, 0.0, 100.0, "robot roughness (friction factor; rubber 3)"),
    "hardness": Param(20.0, 0.1, 1e6, "robot hardness (rubber(20))"),
    "elasticity": Param(0.95, 0.0, 1.0, "robot elasticity (rubber 0.95)"),
    "slip": Param(0.0, 0.0, 10.0, "robot slip [m/(s N)] (rubber 0)"),
    "start_height": Param(0.1, 0.0, 10.0, "initial gap between the lowest contact (a foot) and the ground [m]"),
    "start_x": Param(0.0, -1e3, 1e3, "initial trunk x [m]"),
    "armature": Param(1e-4, 1e-9, 1.0, "armature of every joint [kg m^2] (the massless hip links need one; well "
                      "below a leg's inertia about its hip, ~7e-3; LPZRobots/ODE has none)"),
    "fixed_trunk": Param(0, 0, 1, "1: the trunk is fixed in space at its start pose (test rig; LPZRobots has no such "
                         "hexapod variant)", integer=True, shared=True),
    "extra_sensor": Param(0, 0, 1, "1: append the trunk's vertical velocity as sensor 18", integer=True, shared=True),
}

PAIRS = ("f", "m", "h")           # front, middle, hind; hip x index k = 2, 1, 0
SIDES = ("l", "r")
M = np.array([1.0, -1.0, 1.0])    # the y mirror
MM = np.outer(M, M)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _left_parts(p):
    """Segments and contacts of the left half (+y), in the trunk frame at q = 0.
    Returns ordered lists per level so that build() can emit left/right partners adjacently."""
    S, W, H = p["size"], p["width"] * p["size"], p["height"] * p["size"]
    legmass = (1.0 - p["body_mass_fraction"]) * p["mass"] / 12.0
    Lc, rc = p["coxa_length"], p["coxa_radius"]
    Lt, rt = p["tibia_length"], p["tibia_radius"]
    Ls, rs = p["tarsus_length"], p["tarsus_radius"]
    Lw, rw, ws = p["whisker_length"], p["whisker_radius"], p["whisker_spread"]
    f = p["joint_limit_factor"]
    sp = p["leg_spreading"]
    levels = [[], [], [], []]   # level 1: whisker1 + hip1; 2: whisker2 + coxa; 3: tibia; 4: tarsus
    # whiskers: first hinge at the trunk front, segment along local x, hinge axis local z
    ks = (p["whisker_stiffness1"], p["whisker_stiffness2"])
    wl = p["whisker_limit"] * f
    levels[0].append(dict(name="whisker1", parent=None, anchor=np.array([S / 2 + rw, W / 4, H / 5]),
                          rot=_ry(-ws) @ _rz(ws), axis=np.array([0.0, 0.0, 1.0]), mass=legmass / 10,
                          com=np.array([Lw / 2, 0.0, 0.0]), inertia=capsule_inertia(legmass / 10, rw, Lw, axis=0),
                          limit=(-wl, wl), spring=(ks[0], ks[0] * p["whisker_damping"], 0.0), contacts=[],
                          capsule=(np.array([Lw, 0.0, 0.0]), rw)))
    rot2 = _ry(ws) @ _rz(ws)
    axis2 = rot2.T @ np.array([np.sin(2 * ws), np.cos(2 * ws), 0.0])   # nearly lateral (section 6.2)
    levels[1].append(dict(name="whisker2", parent="whisker1", anchor=np.array([Lw, 0.0, 0.0]), rot=rot2,
                          axis=_unit(axis2), mass=legmass / 10, com=np.array([Lw / 2, 0.0, 0.0]),
                          inertia=capsule_inertia(legmass / 10, rw / 2, Lw, axis=0), limit=(-wl, wl),
                          spring=(ks[1], ks[1] * p["whisker_damping"], 0.0),
                          contacts=[(np.array([Lw, 0.0, 0.0]), rw / 2)], capsule=(np.array([Lw, 0.0, 0.0]), rw / 2)))
    hl, hh, kl, tl = (p["coxa_limit_v"] * f, p["coxa_limit_h"] * f, p["tebia_limit"] * f, p["tarsus_limit"] * f)
    for pair, k, turn in (("f", 2, -1.0), ("m", 1, 0.0), ("h", 0, 1.0)):
        leg = pair + "l"
        x = S * (-1.0 / 2.2 + k * p["leg_spacing"])
        levels[0].append(dict(name="hip1_" + leg, parent=None, anchor=np.array([x, W / 2, -H / 3]),
                              rot=_rz(turn * sp), axis=np.array([1.0, 0.0, 0.0]), mass=0.0,
                              com=np.zeros(3), inertia=np.zeros((3, 3)), limit=(-hl, hl), spring=None, contacts=[],
                              capsule=None))
        levels[1].append(dict(name="coxa_" + leg, parent="hip1_" + leg, anchor=np.zeros(3), rot=np.eye(3),
                              axis=np.array([0.0, 0.0, 1.0]), mass=legmass, com=np.array([0.0, Lc / 2, 0.0]),
                              inertia=capsule_inertia(legmass, rc, Lc, axis=1), limit=(-hh, hh), spring=None,
                              contacts=[(np.zeros(3), rc), (np.array([0.0, Lc, 0.0]), rc)],
                              capsule=(np.array([0.0, Lc, 0.0]), rc)))
        levels[2].append(dict(name="tibia_" + leg, parent="coxa_" + leg, anchor=np.array([0.0, Lc, 0.0]),
                              rot=_rx(-p["tibia_bend"]), axis=np.array([1.0, 0.0, 0.0]), mass=legmass,
                              com=np.array([0.0, Lt / 2, 0.0]), inertia=capsule_inertia(legmass, rt, Lt, axis=1),
                              limit=(-kl, kl), spring=None, contacts=[(np.array([0.0, Lt, 0.0]), rt)],
                              capsule=(np.array([0.0, Lt, 0.0]), rt)))
        rot_t = _rx(p["tarsus_bend"]) @ _rz(turn * sp)      # outward, then toward the back (hind) / front
        levels[3].append(dict(name="tarsus_" + leg, parent="tibia_" + leg, anchor=np.array([0.0, Lt, 0.0]),
                              rot=rot_t, axis=_unit(rot_t.T @ np.array([1.0, 0.0, 0.0])), mass=legmass / 10,
                              com=np.array([0.0, Ls / 2, 0.0]), inertia=capsule_inertia(legmass / 10, rs, Ls, axis=1),
                              limit=(-tl, tl), spring=(p["tarsus_stiffness"], p["tarsus_damping"], 0.0),
                              contacts=[(np.array([0.0, Ls, 0.0]), rs)], capsule=(np.array([0.0, Ls, 0.0]), rs)))
    return levels


def _mirrored(seg):
    """The right partner (-y) of a left segment: anchor, com and contacts mirrored, rotation
    M R M, axis -M k (so that partners have equal joint angles), inertia M I M."""
    r = dict(seg)
    r["name"] = seg["name"][:-1] + "r"
    r["parent"] = None if seg["parent"] is None else seg["parent"][:-1] + "r"
    r["anchor"] = M * seg["anchor"]
    r["rot"] = MM * seg["rot"]
    r["axis"] = -M * seg["axis"]
    r["com"] = M * seg["com"]
    r["inertia"] = MM * seg["inertia"]
    r["contacts"] = [(M * c, rad) for c, rad in seg["contacts"]]
    r["capsule"] = None if seg["capsule"] is None else (M * seg["capsule"][0], seg["capsule"][1])
    return r


def _segments(p):
    """All segments in breadth-first order, left/right partners adjacent; names end in l/r."""
    out = []
    for level in _left_parts(p):
        for seg in level:
            seg = dict(seg)
            if seg["name"].startswith("whisker"):
                seg["name"] += "_l"
                if seg["parent"]:
                    seg["parent"] += "_l"
            out += [seg, _mirrored(seg)]
    return out


def _lowest_point(p, segs):
    """Lowest contact point (sphere bottom) relative to the trunk centre at q = 0."""
    H = p["height"] * p["size"]
    frames = {None: (np.eye(3), np.zeros(3))}
    low = -H / 2
    for s in segs:
        Rp, pp = frames[s["parent"]]
        R, pos = Rp @ s["rot"], pp + Rp @ s["anchor"]
        frames[s["name"]] = (R, pos)
        for c, rad in s["contacts"]:
            low = min(low, (pos + R @ c)[2] - rad)
    return low


def build(p, b):
    S, W, H = p["size"], p["width"] * p["size"], p["height"] * p["size"]
    m_trunk = p["body_mass_fraction"] * p["mass"]
    segs = _segments(p)
    z0 = p["start_height"] - _lowest_point(p, segs)
    b.base("trunk", mass=m_trunk, inertia=box_inertia(m_trunk, S, W, H), pos=(p["start_x"], 0.0, z0),
           floating=not int(p["fixed_trunk"]))
    mat = Material(p["roughness"], p["slip"], p["hardness"], p["elasticity"])
    for s in segs:
        b.link(s["name"], s["parent"] or "trunk", axis=s["axis"], anchor=s["anchor"], mass=s["mass"],
               inertia=s["inertia"], com=s["com"], rot=s["rot"], armature=p["armature"], limit=s["limit"],
               spring=s["spring"])
    b.box_contact("trunk", (S, W, H), mat)
    for s in segs:
        for c, rad in s["contacts"]:
            b.sphere_contact(s["name"], c, rad, mat, visual=False)
        if s["capsule"] is not None:           # drawn from the joint to the segment's far end
            b.visual_capsule(s["name"], (0.0, 0.0, 0.0), *s["capsule"])
    legs = [pair + side for pair in PAIRS for side in SIDES]
    v, h = p["coxa_limit_v"], p["coxa_limit_h"]
    for joint, lim in (("hip1", v), ("coxa", h)):
        for leg in legs:
            b.servo_vel(f"{joint}_{leg}", -lim, lim, power=p["coxa_power"], damp=p["coxa_damping"],
                        vmax=p["coxa_speed"], gain=p["coxa_gain"])
    kl = p["tebia_limit"]
    for leg in legs:
        b.position_servo(f"tibia_{leg}", -kl, kl, kp=p["tebia_power"], kd=p["tebia_power"] * p["tebia_damping"],
                         cap=p["tebia_power"])
    for joint, kind, lim in (("hip1", "updown", v), ("coxa", "frontback", h), ("tibia", "knee", kl)):
        for leg in legs:
            b.sensor(f"{kind}_{leg}", "joint_angle", f"{joint}_{leg}", scale=1.0 / lim)
    if int(p["extra_sensor"]):
        b.sensor("trunk_vz", "body_linvel_world", "trunk", axis=(0.0, 0.0, 1.0))
    b.reward("body_linvel", "trunk", axis=(1.0, 0.0, 0.0))     # forward speed of the trunk [m/s]
    b.mirror("y", pairs=[(s["name"], segs[i + 1]["name"]) for i, s in enumerate(segs) if i % 2 == 0])
