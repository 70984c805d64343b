"""TWOWHEELED (LPZRobots Nimm2): a capsule trunk along the driving
direction x and two sphere wheels on a common axle, each driven by a velocity motor.

Sensors are the wheel rates / motor_speed, motors set the target wheel rate motor_speed*u
(torque cap motor_force). The wheel radius is 0.25*wheel_size while the trunk keeps its
radius 0.25, so for wheel_size near 1 the trunk touches the ground when it tilts (the
paper's Figs. 3 and 7). Left wheel (+y) is channel 0, right wheel (-y) channel 1. The reward
channel (for reward-guided learning) is the trunk's forward speed.

Fore-aft asymmetry. The paper's "1.5:1.75" (Fig. 7, right) is not in LPZRobots' sources
(nor is it in the Nimm2 code). This project reads it as the ratio of the trunk's extents in
front of and behind the axle (tip to axle : axle to tip = 1.5 : 1.75), i.e. the axle sits
0.5*(1 - rho)/(1 + rho) = 3.8 cm ahead of the trunk centre for rho = 1.5/1.75; set it with
fore_aft_ratio (or directly with wheel_offset). Ground hardness and elasticity are the run
parameters ground_hardness and ground_elasticity (LPZRobots' substance formulas).

Step size: one physics step per control step, 10 ms (RUN_DEFAULTS substeps=1 at dt = 0.01); the
behaviour agrees with a 0.05 ms reference (tests/test_convergence.py): the fixed-SO(2) circle's
radius 6.1944 m at both, the sinking 6.395 mm, slow wheel commands within 0.002.
Ground contact and friction are implicit (docs/physics.md). An earlier version needed 0.16 ms:
a slow command (|u| < ~0.1) ended on a spurious wheel state (1.15 rad/s of the wrong sign at
1 ms). That was the wheel motor's torque cap, decided from the explicit torque estimate, which
made the motor chatter bang-bang at the step rate against the ground; the cap is now decided
on the implicit prediction (kernels/aba.py), and the slow command is tracked at 0.05-10 ms.
"""
from taichi_so.builder import Material, capsule_inertia, sphere_inertia
from taichi_so.params import Param

NAME = "twowheeled"
DOC = __doc__
RUN_DEFAULTS = {"substeps": 1}   # physics step 10 ms = the control period (see "Step size")

PARAMS = {
    "wheel_size": Param(1.0, 0.5, 3.0, "wheel radius = 0.25*wheel_size [m]"),
    "wheel_offset": Param(0.0, -0.5, 0.5, "fore-aft position of the axle on the trunk (+ = forward) [m]"),
    "fore_aft_ratio": Param(1.0, 0.1, 10.0, "front : back extent of the trunk about the axle; the paper's "
                                            "'1.5:1.75' is 1.5/1.75 (moves the axle, adds to wheel_offset)"),
    "mass_factor": Param(1.0, 0.01, 100.0, "scales trunk (4 kg) and wheel (0.2 kg) masses"),
    "motor_speed": Param(12.0, 0.1, 1000.0, "wheel rate at u = 1 [rad/s]; sensors are rates / motor_speed"),
    "motor_force": Param(5.0, 0.0, 1000.0, "motor torque cap [N m]"),
    "motor_gain": Param(200.0, 0.0, 1e6, "velocity-motor damping toward the target rate [N m s/rad]"),
    "wheel_hardness": Param(40.0, 0.1, 1e6, "wheel rubber hardness"),
    "wheel_elasticity": Param(0.95, 0.0, 1.0, "wheel rubber elasticity"),
    "wheel_roughness": Param(3.0, 0.0, 100.0, "wheel rubber roughness"),
    "wheel_slip": Param(0.0, 0.0, 10.0, "wheel slip [m/(s N)]"),
    "trunk_roughness": Param(0.8, 0.0, 100.0, "trunk (plastic) roughness"),
    "start_height": Param(0.0, 0.0, 10.0, "initial gap between the wheels and the ground [m]"),
    "start_heading": Param(0.0, -3.15, 3.15, "initial yaw of the robot [rad]"),
}

TRUNK_RADIUS = 0.25
TRUNK_CYLINDER = 0.5
TRACK_HALF = 0.35


def build(p, b):
    import numpy as np

    r_w = 0.25 * p["wheel_size"]
    half_length = TRUNK_CYLINDER / 2 + TRUNK_RADIUS                 # 0.5: trunk centre to tip
    rho = p["fore_aft_ratio"]                                        # (L/2 - o) / (L/2 + o) = rho
    offset = p["wheel_offset"] + half_length * (1.0 - rho) / (1.0 + rho)
    m_trunk, m_wheel = 4.0 * p["mass_factor"], 0.2 * p["mass_factor"]
    c, s = np.cos(p["start_heading"]), np.sin(p["start_heading"])
    yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    b.base("trunk", mass=m_trunk, inertia=capsule_inertia(m_trunk, TRUNK_RADIUS, TRUNK_CYLINDER, axis=0),
           pos=(0.0, 0.0, r_w + p["start_height"]), rot=yaw)
    rubber = Material(p["wheel_roughness"], p["wheel_slip"], p["wheel_hardness"], p["wheel_elasticity"])
    for name, side in (("wheel_left", 1.0), ("wheel_right", -1.0)):
        b.link(name, "trunk", joint="revolute", axis=(0.0, 1.0, 0.0),
               anchor=(offset, side * TRACK_HALF, 0.0), mass=m_wheel,
               inertia=sphere_inertia(m_wheel, r_w), armature=0.0)
        b.sphere_contact(name, (0.0, 0.0, 0.0), r_w, rubber)
    half = TRUNK_CYLINDER / 2
    b.capsule_contact("trunk", (half, 0.0, 0.0), (-half, 0.0, 0.0), TRUNK_RADIUS, Material.plastic(p["trunk_roughness"]))
    for name in ("wheel_left", "wheel_right"):
        b.velocity_motor(name, scale=p["motor_speed"], cap=p["motor_force"], gain=p["motor_gain"])
    for name in ("wheel_left", "wheel_right"):
        b.sensor(name, "joint_rate", name, scale=1.0 / p["motor_speed"])
    b.reward("body_linvel", "trunk", axis=(1.0, 0.0, 0.0))    # forward speed of the trunk [m/s]
    b.mirror("y", pairs=[("wheel_left", "wheel_right")])
    b.mirror("x")
