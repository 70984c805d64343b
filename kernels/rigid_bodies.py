"""The rigid-body plant: one control step of the articulated robot in n_sub physics substeps.

Substep 0: forward kinematics -> sensors and reward -> controller -> motor targets (and, for a
floating base, the momentum at the start: kernels/momentum.py); every substep: forward
kinematics, external forces, joint torques, ABA (a second time when the step crosses a joint
stop that was not engaged), the momentum targets one step on, semi-implicit Euler; after the
last substep the momentum projection, whose forward kinematics the next control step keeps.
The plant hook (shared with kernels/map_world.py): control_step(e, m, s, io, w, dt, n_sub,
fresh) -> fresh, where fresh = 1 says Scratch holds the kinematics of the current state; and
diverged(e, s): the plant's state is not finite; observe(e, m, s, io, w): the sensors (and
reward) of the current state as the next control step will read them.
"""
import taichi as ti

from . import spatial as sp
from .actuators import catch_crossing_stops, joint_torques, motor_targets
from .aba import articulated_body
from .forces import external_forces
from .integrate import integrate
from .kinematics import forward_kinematics, velocities
from .momentum import momentum_now, momentum_targets, project_momentum
from .sensors import preview, sense, sense_reward
from .spatial import non_finite


@ti.data_oriented
class RigidBodies:
    def __init__(self, fields, controller, floating: bool, reward_kind: int = -1, reward_seg: int = 0):
        self.ctrl = controller
        self.floating = bool(floating)
        self.nb, self.ns, self.nm, self.nr = fields.nb, fields.ns, fields.nm, fields.nr
        self.reward_kind, self.reward_seg = reward_kind, reward_seg

    @ti.func
    def control_step(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), dt, n_sub,
                     fresh):
        nb, ns, nm = ti.static(self.nb, self.ns, self.nm)
        h = dt / n_sub
        kept = fresh
        project = False                 # the momentum projection (kernels/momentum.py) of a floating base
        if ti.static(self.floating):
            project = m.momentum_projection[e] != 0.0
        P, C, L = sp.vec3(0.0), sp.vec3(0.0), sp.vec3(0.0)
        for k in range(n_sub):
            if kept == 0:
                forward_kinematics(m, s, w, e, nb)
            if k == 0:
                sense(m, s, io, w, e, ns)
                sense_reward(m, s, io, w, e, self.reward_kind, self.reward_seg)
                self.ctrl.act(e, s.step[e], s.step[e] * dt, io)
                motor_targets(m, io, e, nm)
                if ti.static(self.floating):
                    if project:
                        P, C, L = momentum_now(m, s, w, e, nb)
            self.accelerations(e, m, s, io, w, h)
            if ti.static(self.floating):
                if project:
                    P, C, L = momentum_targets(m, s, w, e, nb, h, P, C, L)
            integrate(s, w, e, nb, self.floating, h)
            kept = 0
            if ti.static(self.floating):
                if project and k == n_sub - 1:
                    forward_kinematics(m, s, w, e, nb)
                    project_momentum(m, s, w, e, nb, P, C, L)
                    velocities(m, s, w, e, nb)
                    kept = 1            # Scratch holds the new state's kinematics
        return kept

    @ti.func
    def observe(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template()):
        """io.x and io.reward of the current state, as the next control step will sense them."""
        forward_kinematics(m, s, w, e, self.nb)
        preview(m, s, io, w, e, self.ns)
        sense_reward(m, s, io, w, e, self.reward_kind, self.reward_seg)

    @ti.func
    def diverged(self, e, s: ti.template()):
        bad = False
        for i in ti.static(range(3)):
            bad = bad or non_finite(s.base_pos[e][i])
        for i in ti.static(range(4)):
            bad = bad or non_finite(s.base_quat[e][i])
        for i in ti.static(range(6)):
            bad = bad or non_finite(s.base_vel[e][i])
        for b in range(self.nb):
            bad = bad or non_finite(s.q[e, b]) or non_finite(s.qd[e, b])
        return bad

    @ti.func
    def accelerations(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), h):
        """Scratch qdd and a of the step from the current kinematics: external forces, joint
        torques, ABA; solved a second time when it crosses a stop that was not engaged
        (kernels/actuators.py catch_crossing_stops). One call site, so ABA is compiled once."""
        nb, nr = ti.static(self.nb, self.nr)
        external_forces(m, s, w, e, nb, nr, h)
        joint_torques(m, s, io, w, e, nb, h)
        for solve in range(2):
            articulated_body(m, s, w, e, nb, self.floating)
            if solve == 1 or catch_crossing_stops(m, s, w, e, nb, h) == 0:
                break

    @ti.func
    def dynamics(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), h):
        """The accelerations of the current state and io.target (no integration)."""
        forward_kinematics(m, s, w, e, self.nb)
        self.accelerations(e, m, s, io, w, h)
