"""A chain of TWOWHEELEDs passively coupled (paper section 2.2, collective motion of coupled
vehicles): N vehicles in a row along x, each a TWOWHEELED (capsule trunk, two velocity-driven
wheels), joined trunk to trunk by passive two-axis couplings (yaw and pitch hinges with a
massless link, soft springs toward straight).

Each vehicle has its own two wheel sensors and motors (channels 2k, 2k+1 = left, right wheel
of vehicle k); with the fixed wiring C = c*I every neuron sees only its own wheel: the control
is fully decentralised, and the vehicles interact only through the physical coupling.
"""

from taichi_so.builder import Material, capsule_inertia, sphere_inertia
from taichi_so.params import Param

NAME = "chain"
DOC = __doc__

PARAMS = {
    "vehicles": Param(3, 1, 32, "number of vehicles N", integer=True, shared=True),
    "wheel_size": Param(1.2, 0.5, 3.0, "wheel radius = 0.25*wheel_size [m]"),
    "gap": Param(0.3, 0.0, 5.0, "distance between the trunk tips of neighbours [m]"),
    "coupling_k": Param(0.5, 0.0, 1e4, "spring of the yaw and pitch couplings [N m/rad]"),
    "coupling_c": Param(0.05, 0.0, 1e4, "damper of the couplings [N m s/rad]"),
    "coupling_limit": Param(1.2, 0.01, 3.14, "yaw/pitch limit of the couplings [rad]"),
    "motor_speed": Param(12.0, 0.1, 1000.0, "wheel rate at u = 1 [rad/s]"),
    "motor_force": Param(5.0, 0.0, 1000.0, "motor torque cap [N m]"),
    "motor_gain": Param(200.0, 0.0, 1e6, "velocity-motor damping toward the target rate [N m s/rad]"),
}

R_TRUNK, L_CYL, TRACK = 0.25, 0.5, 0.35


def build(p, b):
    n = int(p["vehicles"])
    r_w = 0.25 * p["wheel_size"]
    half = L_CYL / 2 + R_TRUNK + p["gap"] / 2        # trunk centre to coupling point
    spring = (p["coupling_k"], p["coupling_c"], 0.0)
    lim = (-p["coupling_limit"], p["coupling_limit"])
    rubber, plastic = Material.rubber(40.0), Material.plastic()
    b.base("trunk0", mass=4.0, inertia=capsule_inertia(4.0, R_TRUNK, L_CYL, axis=0), pos=(0.0, 0.0, r_w))
    # breadth-first: each trunk's children are its two wheels, then the next vehicle's yaw link
    for k in range(n):
        trunk, c = f"trunk{k}", (0.0 if k == 0 else -half)   # trunk k's centre in its frame
        for side, sg in (("l", 1.0), ("r", -1.0)):
            b.link(f"wheel{k}{side}", trunk, axis=(0.0, 1.0, 0.0), anchor=(c, sg * TRACK, 0.0), mass=0.2,
                   inertia=sphere_inertia(0.2, r_w), armature=0.0)
        if k + 1 < n:
            b.link(f"yaw{k + 1}", trunk, axis=(0.0, 0.0, 1.0), anchor=(c - half, 0.0, 0.0), mass=0.0, armature=1e-3,
                   spring=spring, limit=lim)
            b.link(f"trunk{k + 1}", f"yaw{k + 1}", axis=(0.0, 1.0, 0.0), mass=4.0, com=(-half, 0.0, 0.0),
                   inertia=capsule_inertia(4.0, R_TRUNK, L_CYL, axis=0), armature=1e-3, spring=spring, limit=lim)
    for k in range(n):
        trunk, c = f"trunk{k}", (0.0 if k == 0 else -half)
        for side in "lr":
            b.sphere_contact(f"wheel{k}{side}", (0.0, 0.0, 0.0), r_w, rubber)
        b.capsule_contact(trunk, (c + L_CYL / 2, 0.0, 0.0), (c - L_CYL / 2, 0.0, 0.0), R_TRUNK, plastic)
    for k in range(n):
        for side in "lr":
            b.velocity_motor(f"wheel{k}{side}", scale=p["motor_speed"], cap=p["motor_force"], gain=p["motor_gain"])
    for k in range(n):
        for side in "lr":
            b.sensor(f"wheel{k}{side}", "joint_rate", f"wheel{k}{side}", scale=1.0 / p["motor_speed"])
    b.mirror("y", pairs=[(f"wheel{k}l", f"wheel{k}r") for k in range(n)])
