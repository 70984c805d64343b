"""Wheel on a rail (paper sections 2.2-2.3): one wheel whose rate is its sensor and whose
target rate is its motor, rolling along the world x axis.

A carriage slides along x (prismatic) and carries a vertical slider (prismatic z), so the
wheel's weight rests on the elastic ground; the wheel turns about y and is driven by a
velocity motor (target rate motor_speed*u, torque cap motor_force). The body is
forward-backward symmetric (mirror plane 'x': x -> -x).
"""
import numpy as np

from taichi_so.builder import Material, sphere_inertia
from taichi_so.params import Param

NAME = "rail_wheel"
DOC = __doc__

PARAMS = {
    "wheel_radius": Param(0.25, 0.01, 5.0, "wheel radius [m]"),
    "wheel_mass": Param(0.2, 1e-3, 100.0, "wheel mass [kg]"),
    "carriage_mass": Param(1.0, 1e-3, 100.0, "mass of the carriage riding on the rail [kg]"),
    "motor_speed": Param(12.0, 0.1, 1000.0, "wheel rate at u = 1 [rad/s]; sensor = rate / motor_speed"),
    "motor_force": Param(5.0, 0.0, 1000.0, "motor torque cap [N m]"),
    "motor_gain": Param(200.0, 0.0, 1e6, "velocity-motor damping toward the target rate [N m s/rad]"),
    "wheel_hardness": Param(40.0, 0.1, 1e6, "wheel rubber hardness"),
}


def build(p, b):
    r = p["wheel_radius"]
    b.base("rail", mass=1.0, inertia=np.eye(3), floating=False)
    b.link("carriage", "rail", joint="prismatic", axis=(1.0, 0.0, 0.0), mass=p["carriage_mass"],
           inertia=np.eye(3) * 1e-2, armature=0.0)
    b.link("lift", "carriage", joint="prismatic", axis=(0.0, 0.0, 1.0), anchor=(0.0, 0.0, r), mass=0.0,
           armature=1e-3)
    b.link("wheel", "lift", joint="revolute", axis=(0.0, 1.0, 0.0), mass=p["wheel_mass"],
           inertia=sphere_inertia(p["wheel_mass"], r), armature=0.0)
    b.sphere_contact("wheel", (0.0, 0.0, 0.0), r, Material.rubber(p["wheel_hardness"]))
    b.velocity_motor("wheel", scale=p["motor_speed"], cap=p["motor_force"], gain=p["motor_gain"])
    b.sensor("wheel", "joint_rate", "wheel", scale=1.0 / p["motor_speed"])
    b.mirror("x")
