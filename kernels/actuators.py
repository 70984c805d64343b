"""Joint-space actuation: motor targets from commands, and the implicit joint torques.

Every joint force law here is a spring-damper toward a target, integrated implicitly
("stable PD"): with qd+ = qd + h qdd, tau = -kp (q + h qd+ - q*) - kd (qd+ - qd*) equals
tau~ - (h kd + h^2 kp) qdd, so the ABA pivot gets dimp = h kd + h^2 kp and the explicit part
tau~ is what remains. Laws: passive springs, joint limits (Scratch tau, dimp), and the joint's
actuator (Scratch act_tau = its tau~, act_dimp, act_cap): a velocity motor, a PD(+I) position
servo, LPZRobots' velocity-controlled position servo (its desired rate taken within the step
where the run parameter servo_rate_theta says: the midpoint by default) or a force motor
(target torque minus an implicit damper, MuJoCo's motor and general actuators). The
actuator's torque cap is applied in the ABA backward pass (kernels/aba.py), where the joint's
articulated inertia is known: the implicit law is used when its predicted torque lies within
the cap, else the capped constant (no implicit term).
"""
import taichi as ti

from . import spatial as sp

from ..enums import ACT_MOTOR, ACT_POSITION, ACT_VELOCITY


@ti.func
def motor_targets(m: ti.template(), io: ti.template(), e, nm: ti.template()):
    """Map motor commands u in [-1, 1] to joint targets (a rate or an angle); once per control step."""
    for i in range(nm):
        b = m.motor_joint[i]
        u = ti.min(1.0, ti.max(-1.0, io.y[e, i]))
        t = 0.0
        if m.act_type[b] == ACT_VELOCITY:
            t = m.act_scale[e, b] * u
        elif m.act_type[b] == ACT_POSITION and m.act_scale[e, b] == 0.0:
            t = u * m.act_hi[e, b] if u > 0.0 else -u * m.act_lo[e, b]
        else:
            t = m.act_center[e, b] + u * m.act_halfwidth[e, b]
        io.target[e, b] = t


@ti.func
def stop_law(m: ti.template(), e, q_pred, qd, stop, h):
    """(tau~, dimp) of an engaged joint stop at angle `stop`: the spring limit_k and damper
    limit_c, implicit like every joint law here."""
    kl, cl = m.limit_k[e], m.limit_c[e]
    return -kl * (q_pred - stop) - cl * qd, h * cl + h * h * kl


@ti.func
def joint_torques(m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), e,
                  nb: ti.template(), h):
    for b in range(1, nb):
        q, qd = s.q[e, b], s.qd[e, b]
        tau, dimp = 0.0, 0.0
        act_tau, act_dimp, act_cap = 0.0, 0.0, -1.0      # no actuator
        k, c = m.spring_k[e, b], m.spring_c[e, b]
        if k != 0.0 or c != 0.0:
            tau += -k * (q + h * qd - m.spring_q0[e, b]) - c * qd
            dimp += h * c + h * h * k
        if m.has_limit[b] != 0:
            # a stop engages when the step's predicted position q + h qd is past it (and, caught
            # after ABA, when the step's solution crosses it: catch_crossing_stops)
            q_pred = q + h * qd
            lo, hi = m.limit_lo[e, b], m.limit_hi[e, b]
            if q_pred < lo or q_pred > hi:
                t, d = stop_law(m, e, q_pred, qd, lo if q_pred < lo else hi, h)
                tau += t
                dimp += d
        at = m.act_type[b]
        if at != 0:
            target = io.target[e, b]
            gain, cap = m.act_gain[e, b], m.act_cap[e, b]
            law, d_law, cap_law = 0.0, 0.0, cap
            if at == ACT_VELOCITY:
                law, d_law = -gain * (qd - target), h * gain
            elif at == ACT_POSITION:
                kd, ki = m.act_damp[e, b], m.act_ki[e, b]
                err = target - q
                integral = s.servo_i[e, b]
                if ki != 0.0:
                    integral = ti.min(0.5, ti.max(-0.5, integral + h * err))
                    s.servo_i[e, b] = integral
                law, d_law = gain * (err - h * qd) - kd * qd + ki * integral, h * kd + h * h * gain
            elif at == ACT_MOTOR:
                kd = m.act_damp[e, b]
                law, d_law = target - kd * qd, h * kd
            else:
                # the desired rate (V/2) e taken at the error e - theta h qd+ within the step
                # (run parameter servo_rate_theta; 0.5: the midpoint, second order, while the
                # damper toward the rate stays backward Euler): tau = -gain ((1 + theta h V/2) qd+
                # - (V/2) e). At the step's start (theta 0, explicit) the servo runs ahead of the
                # exact law by O(h) (docs/physics.md, "The velocity-controlled servo's rate law").
                # Where even the explicit rate would cross the target in one step, it is clipped
                # to |e|/h and stays explicit.
                err = target - q
                half_v = 0.5 * m.act_vmax[e, b]
                rate = half_v * err
                lim = ti.abs(err) / h
                mid = 1.0
                if ti.abs(rate) <= lim:
                    mid = 1.0 + m.servo_rate_theta[e] * h * half_v
                else:
                    rate = ti.min(lim, ti.max(-lim, rate))
                cap_law = cap * sp.tanh(ti.abs(err) / m.act_halfwidth[e, b] + m.act_damp[e, b])
                law, d_law = -gain * (mid * qd - rate), h * gain * mid
            act_tau, act_dimp, act_cap = law, d_law, cap_law
        w.tau[e, b] = tau
        w.dimp[e, b] = dimp
        w.act_tau[e, b] = act_tau
        w.act_dimp[e, b] = act_dimp
        w.act_cap[e, b] = act_cap


@ti.func
def catch_crossing_stops(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template(), h):
    """Stops that this step's solution (Scratch qdd) crosses although the prediction q + h qd
    was inside them: engage their implicit law now (added to Scratch tau and dimp) and return 1,
    so that the caller solves the step again (one active-set iteration). A joint that a strong
    motor accelerates into its stop is caught within the step instead of one step later."""
    caught = 0
    for b in range(1, nb):
        if m.has_limit[b] != 0:
            q, qd = s.q[e, b], s.qd[e, b]
            q_pred = q + h * qd
            lo, hi = m.limit_lo[e, b], m.limit_hi[e, b]
            if lo <= q_pred and q_pred <= hi:
                q_new = q + h * (qd + h * w.qdd[e, b])
                if q_new < lo or q_new > hi:
                    t, d = stop_law(m, e, q_pred, qd, lo if q_new < lo else hi, h)
                    w.tau[e, b] = w.tau[e, b] + t
                    w.dimp[e, b] = w.dimp[e, b] + d
                    caught = 1
    return caught
