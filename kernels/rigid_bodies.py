"""The rigid-body plant: one control step of the articulated robot in n_sub physics substeps.

Substep 0: forward kinematics -> sensors and reward -> controller -> motor targets; every
substep: forward kinematics (kept from the last substep where the momentum projection already
computed it for the current state), external forces, joint torques, ABA (a second time when
the step crosses a joint stop that was not engaged), integration.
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
from .momentum import about_com, system_totals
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
        nb, ns, nm, nr = ti.static(self.nb, self.ns, self.nm, self.nr)
        h = dt / n_sub
        kept = fresh
        for k in range(n_sub):
            if kept == 0:
                forward_kinematics(m, s, w, e, nb)
            if k == 0:
                sense(m, s, io, w, e, ns)
                sense_reward(m, s, io, w, e, self.reward_kind, self.reward_seg)
                self.ctrl.act(e, s.step[e], s.step[e] * dt, io)
                motor_targets(m, io, e, nm)
            self.accelerations(e, m, s, io, w, h)
            kept = self.integrate_step(e, m, s, w, h)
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
    def integrate_step(self, e, m: ti.template(), s: ti.template(), w: ti.template(), h):
        """Semi-implicit Euler, then (floating base, momentum_projection = 1) the momentum
        projection of kernels/momentum.py: P+ = P + h dP/dt, c+ = c + h P+ / M and L_c+ = L_c + h tau_c
        exactly, by a uniform velocity, shift and rotation rate of the robot. Returns 1 when
        Scratch holds the kinematics of the new state (the projection ran forward kinematics),
        so the next substep need not."""
        nb = ti.static(self.nb)
        fresh = 0
        if ti.static(self.floating):
            if m.momentum_projection[e] != 0.0:
                M = m.total_mass[e]
                P_target, c, L_target, _ = about_com(system_totals(m, w, e, nb, h, False), M)
                com_target = s.base_pos[e] + c + h * P_target / M
                integrate(s, w, e, nb, self.floating, h)
                forward_kinematics(m, s, w, e, nb)
                P, c, L, I_c = about_com(system_totals(m, w, e, nb, 0.0, True), M)
                dv = (P_target - P) / M
                dw = I_c.inverse() @ (L_target - L)
                v = s.base_vel[e]
                s.base_vel[e] = sp.join(sp.top(v) + dw, sp.bottom(v) + dv + c.cross(dw))
                s.base_pos[e] = com_target - c
                velocities(m, s, w, e, nb)
                fresh = 1
            else:
                integrate(s, w, e, nb, self.floating, h)
        else:
            integrate(s, w, e, nb, self.floating, h)
        return fresh

    @ti.func
    def accelerations(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), h):
        """Scratch qdd and a of the step from the current kinematics: external forces, joint
        torques, ABA; solved a second time when it crosses a stop that was not engaged
        (kernels/actuators.py catch_crossing_stops). One call site, so ABA is compiled once."""
        nb, nr = ti.static(self.nb, self.nr)
        external_forces(m, s, w, e, nb, nr, h)
        joint_torques(m, s, io, w, e, nb, h)
        for solve in range(2):
            articulated_body(m, w, e, nb, self.floating)
            if solve == 1 or catch_crossing_stops(m, s, w, e, nb, h) == 0:
                break

    @ti.func
    def dynamics(self, e, m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), h):
        """The accelerations of the current state and io.target (no integration)."""
        forward_kinematics(m, s, w, e, self.nb)
        self.accelerations(e, m, s, io, w, h)
