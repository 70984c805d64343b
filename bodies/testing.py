"""Test rigs for checking the engine against theory, and a hexapod-sized tree for benchmarks.

pendulum         point mass on a massless rod, fixed pivot (small-angle period 2 pi sqrt(L/g))
double_pendulum  two rods with distributed mass, passive (energy conservation)
top              free asymmetric rigid body without gravity (angular momentum conservation)
sphere           a ball resting on the elastic ground (static sinking m g / k)
box              a flat box on its 8 corner contacts (sliding to rest: the Coulomb stopping distance)
servo            one rod driven by a velocity motor, a PD servo or a velocity-controlled servo
tree             a random tree of n segments with mixed joints and a floating base (ABA check)
tree21           21 segments, 18 servos, 2 spring whiskers, 10 ground contacts (benchmarks)
"""
import numpy as np

from taichi_so.builder import Material, box_inertia, capsule_inertia, sphere_inertia
from taichi_so.params import Param


class _Body:
    def __init__(self, name, params, build, doc):
        self.NAME, self.PARAMS, self.build, self.DOC = name, params, build, doc


def _pendulum(p, b):
    b.base("pivot", mass=1.0, inertia=np.eye(3) * 1e-3, floating=False)
    b.link("bob", "pivot", axis=(0, 1, 0), mass=p["mass"], com=(0, 0, -p["length"]),
           inertia=np.zeros((3, 3)), armature=0.0, q0=p["angle"])


def _double_pendulum(p, b):
    L, m = p["length"], p["mass"]
    rod = capsule_inertia(m, 0.02, L, axis=2)
    b.base("pivot", mass=1.0, inertia=np.eye(3) * 1e-3, floating=False)
    b.link("upper", "pivot", axis=(0, 1, 0), mass=m, com=(0, 0, -L / 2), inertia=rod, armature=0.0, q0=p["angle1"])
    b.link("lower", "upper", axis=(0, 1, 0), anchor=(0, 0, -L), mass=m, com=(0, 0, -L / 2), inertia=rod,
           armature=0.0, q0=p["angle2"])


def _top(p, b):
    b.base("body", mass=1.0, inertia=np.diag([p["i1"], p["i2"], p["i3"]]), com=(0.0, 0.0, 0.0),
           pos=(0.3, -0.2, 1.0))


def _sphere(p, b):
    r = p["radius"]
    b.base("ball", mass=p["mass"], inertia=sphere_inertia(p["mass"], r), pos=(0.0, 0.0, r + p["height"]))
    b.sphere_contact("ball", (0, 0, 0), r, Material(p["roughness"], 0.01, p["hardness"], p["elasticity"]))
    b.rope("ball", (0, 0, 0), (0, 0, 2.0), k=p["rope_k"])
    b.mirror("y")
    b.mirror("x")


def _box(p, b):
    sx, sy, sz = p["length"], p["width"], p["height"]
    b.base("box", mass=p["mass"], inertia=box_inertia(p["mass"], sx, sy, sz), pos=(0.0, 0.0, sz / 2 + p["gap"]))
    b.box_contact("box", (sx, sy, sz), Material(p["roughness"], p["slip"], p["hardness"], 0.5))
    b.mirror("y")
    b.mirror("x")


def _servo(p, b):
    """One rod on a hinge, driven by the actuator selected by `kind`."""
    b.base("stand", mass=1.0, inertia=np.eye(3) * 1e-3, floating=False)
    b.link("arm", "stand", axis=(0, 1, 0), mass=1.0, com=(0.25, 0, 0), inertia=capsule_inertia(1.0, 0.02, 0.5, axis=0),
           armature=0.0)
    kind, cap = int(p["kind"]), p["cap"]
    if kind == 0:
        b.velocity_motor("arm", scale=p["vmax"], cap=cap, gain=p["gain"])
    elif kind == 1:
        b.position_servo("arm", -1.0, 1.0, kp=p["gain"], kd=0.1 * p["gain"], cap=cap)
    else:
        b.servo_vel("arm", -1.0, 1.0, power=cap, damp=0.1, vmax=p["vmax"], gain=p["gain"])
    b.sensor("arm", "joint_angle", "arm")


def _stop(p, b):
    """One rod on a hinge with stops at +-stop, driven into them by a fast velocity motor."""
    b.base("stand", mass=1.0, inertia=np.eye(3) * 1e-3, floating=False)
    b.link("arm", "stand", axis=(0, 1, 0), mass=1.0, com=(0.25, 0, 0), inertia=capsule_inertia(1.0, 0.02, 0.5, axis=0),
           armature=0.0, limit=(-p["stop"], p["stop"]))
    b.velocity_motor("arm", scale=p["vmax"], cap=p["cap"], gain=p["gain"])
    b.sensor("arm", "joint_angle", "arm")


def _tree(p, b):
    """Reproducible random tree: parents drawn among earlier segments (breadth-first order
    is restored by sorting on depth), random axes, anchors, masses and inertias."""
    rng = np.random.default_rng(int(p["shape_seed"]))
    n = int(p["segments"])
    parent = [-1] + [int(rng.integers(0, i)) for i in range(1, n)]
    depth = [0] * n
    for i in range(1, n):
        depth[i] = depth[parent[i]] + 1
    order = sorted(range(n), key=lambda i: (depth[i], parent[i] if i else -1, i))
    # re-sort so that children of one parent are contiguous (BFS by parent's new index)
    new = {0: 0}
    bfs = [0]
    for i in bfs:
        for j in order:
            if parent[j] == i:
                new[j] = len(bfs)
                bfs.append(j)
    names = [f"s{k}" for k in range(n)]

    def inertia():
        A = rng.normal(size=(3, 3))
        Q, _ = np.linalg.qr(A)
        return Q @ np.diag(rng.uniform(0.01, 0.1, 3)) @ Q.T

    b.base(names[0], mass=2.0, inertia=inertia(), com=rng.normal(size=3) * 0.05, pos=(0.0, 0.0, 1.0),
           floating=bool(p["floating"]))
    for old in bfs[1:]:
        k = new[old]
        ax = rng.normal(size=3)
        ax /= np.linalg.norm(ax)
        ax = ax / np.linalg.norm(ax)
        joint = "prismatic" if rng.uniform() < 0.2 else "revolute"
        b.link(names[k], names[new[parent[old]]], joint=joint, axis=ax, anchor=rng.normal(size=3) * 0.2,
               mass=float(rng.uniform(0.2, 1.0)), com=rng.normal(size=3) * 0.1, inertia=inertia(),
               armature=0.0, q0=float(rng.normal() * 0.3))


def _tree21(p, b):
    """A hexapod-sized tree: trunk, 2 whiskers (springs), 6 legs x (hip yaw, hip pitch, knee)."""
    s = p["leg_length"]
    b.base("trunk", mass=1.0, inertia=box_inertia(1.0, 1.0, 0.33, 0.125), pos=(0, 0, 2 * s * 0.9))
    plastic = Material.plastic()
    for side, sg in (("l", 1.0), ("r", -1.0)):
        b.link(f"whisker_{side}", "trunk", axis=(0, 1, 0), anchor=(0.5, sg * 0.1, 0.05),
               mass=0.01, com=(0.1, 0, 0), inertia=capsule_inertia(0.01, 0.01, 0.2, axis=0),
               spring=(0.2, 0.01, 0.0))
    legs = [(f"{fb}{side}", x, sg) for fb, x in (("f", 0.4), ("m", 0.0), ("h", -0.4)) for side, sg in (("l", 1.0), ("r", -1.0))]
    for name, x, sg in legs:
        b.link(f"{name}_coxa", "trunk", axis=(0, 0, 1) if sg > 0 else (0, 0, -1), anchor=(x, sg * 0.17, 0), mass=0.0,
               armature=1e-3, limit=(-0.9, 0.9))
    for name, x, sg in legs:
        b.link(f"{name}_thigh", f"{name}_coxa", axis=(1, 0, 0) if sg > 0 else (-1, 0, 0), mass=0.05,
               com=(0, sg * s / 2, 0), inertia=capsule_inertia(0.05, 0.02, s, axis=1), armature=1e-3, limit=(-1.3, 1.3))
    for name, x, sg in legs:
        b.link(f"{name}_shin", f"{name}_thigh", axis=(1, 0, 0) if sg > 0 else (-1, 0, 0), anchor=(0, sg * s, 0),
               mass=0.05, com=(0, 0, -s / 2), inertia=capsule_inertia(0.05, 0.02, s, axis=2), armature=1e-3,
               limit=(-1.8, 1.8))
        b.sphere_contact(f"{name}_shin", (0, 0, -s), 0.02, Material.rubber(20.0))
    b.box_contact("trunk", (1.0, 0.33, 0.125), plastic)
    for part, lo, hi in (("coxa", -0.9, 0.9), ("thigh", -1.3, 1.3), ("shin", -1.8, 1.8)):
        for name, x, sg in legs:
            b.position_servo(f"{name}_{part}", lo, hi, kp=p["servo_power"], kd=0.1 * p["servo_power"],
                             cap=p["servo_power"], centered=True)
    for part in ("coxa", "thigh", "shin"):
        for name, x, sg in legs:
            b.sensor(f"{name}_{part}", "joint_angle", f"{name}_{part}", scale=1.0)
    pairs = [("whisker_l", "whisker_r")] + [(f"{fb}l_{part}", f"{fb}r_{part}") for part in ("coxa", "thigh", "shin") for fb in "fmh"]
    b.mirror("y", pairs=pairs)


BODIES = {
    "pendulum": _Body("pendulum", {"length": Param(1.0, 1e-3, 100.0, "rod length [m]"),
                                   "mass": Param(1.0, 1e-3, 100.0, "bob mass [kg]"),
                                   "angle": Param(0.05, -3.2, 3.2, "initial angle [rad]")}, _pendulum, "point pendulum"),
    "double_pendulum": _Body("double_pendulum", {"length": Param(0.5, 1e-3, 100.0, "rod length [m]"),
                                                 "mass": Param(1.0, 1e-3, 100.0, "rod mass [kg]"),
                                                 "angle1": Param(1.0, -3.2, 3.2, "initial upper angle"),
                                                 "angle2": Param(-0.5, -3.2, 3.2, "initial lower angle")},
                             _double_pendulum, "double pendulum"),
    "top": _Body("top", {"i1": Param(0.1, 1e-4, 10.0, "principal inertia 1"), "i2": Param(0.2, 1e-4, 10.0, "principal inertia 2"),
                         "i3": Param(0.3, 1e-4, 10.0, "principal inertia 3")}, _top, "free asymmetric top"),
    "sphere": _Body("sphere", {"radius": Param(0.1, 1e-3, 10.0, "radius [m]"), "mass": Param(1.0, 1e-3, 1e3, "mass [kg]"),
                               "height": Param(0.0, 0.0, 10.0, "initial gap [m]"),
                               "hardness": Param(40.0, 0.1, 1e6, "sphere hardness"),
                               "elasticity": Param(0.5, 0.0, 1.0, "sphere elasticity"),
                               "roughness": Param(0.8, 0.0, 100.0, "sphere roughness"),
                               "rope_k": Param(0.0, 0.0, 1e12, "stiffness of a zero-length rope from (0, 0, 2) [N/m]")},
                   _sphere, "ball on the ground"),
    "box": _Body("box", {"mass": Param(1.0, 1e-3, 1e3, "mass [kg]"), "length": Param(0.4, 1e-3, 10.0, "x size [m]"),
                         "width": Param(0.4, 1e-3, 10.0, "y size [m]"), "height": Param(0.1, 1e-3, 10.0, "z size [m]"),
                         "gap": Param(0.0, -0.01, 10.0, "initial gap under the box [m]"),
                         "roughness": Param(0.8, 0.0, 100.0, "box roughness"),
                         "slip": Param(0.0, 0.0, 10.0, "box slip [m/(s N)]"),
                         "hardness": Param(40.0, 0.1, 1e6, "box hardness")}, _box, "box on the ground"),
    "servo": _Body("servo", {"kind": Param(0, 0, 2, "0 velocity motor, 1 PD servo, 2 velocity-controlled servo",
                                           integer=True, shared=True),
                             "cap": Param(2.0, 1e-3, 1e3, "torque cap [N m]"), "gain": Param(100.0, 0.0, 1e6, "gain"),
                             "vmax": Param(4.0, 0.0, 1e3, "rate scale [rad/s]")}, _servo, "actuator test rig"),
    "stop": _Body("stop", {"stop": Param(0.5, 0.0, 3.0, "stop angle [rad] (stops at +-stop)"),
                           "cap": Param(5.0, 1e-3, 1e3, "motor torque cap [N m]"),
                           "gain": Param(100.0, 0.0, 1e6, "motor gain [N m s/rad]"),
                           "vmax": Param(20.0, 0.0, 1e3, "motor rate at u = 1 [rad/s]")}, _stop, "joint stop test rig"),
    "tree": _Body("tree", {"segments": Param(10, 2, 200, "number of segments", integer=True, shared=True),
                           "shape_seed": Param(0, 0, 2 ** 31, "seed of the random shape", integer=True, shared=True),
                           "floating": Param(1, 0, 1, "floating (1) or fixed (0) base", integer=True, shared=True)},
                  _tree, "random tree"),
    "tree21": _Body("tree21", {"leg_length": Param(0.3, 0.05, 2.0, "leg segment length [m]"),
                               "servo_power": Param(1.5, 0.0, 100.0, "servo gain and torque cap")}, _tree21,
                    "hexapod-sized benchmark tree"),
}
