"""Sensor channels and sensor noise (once per control step, after the forward pass).

Noise follows LPZRobots: white uniform, x += noise*U(-1, 1); or coloured with tau < 1,
m <- m + sqrt(tau)*noise*U(-1, 1) - tau*m, x += m; only during the first noise_steps
control steps. U comes from the hash RNG keyed by (env seed, step, channel).
"""
import taichi as ti

from . import rng
from . import spatial as sp

JOINT_ANGLE = 0
JOINT_RATE = 1
BODY_ANGVEL = 2
BODY_LINVEL = 3
BODY_LINVEL_WORLD = 4


@ti.func
def sensor_value(m: ti.template(), s: ti.template(), w: ti.template(), e, i):
    kind = m.sensor_kind[i]
    b = m.sensor_seg[i]
    val = 0.0
    if kind == JOINT_ANGLE:
        val = s.q[e, b] - m.sensor_center[e, i]
    elif kind == JOINT_RATE:
        val = s.qd[e, b]
    else:
        v = w.v[e, b]
        om = sp.top(v)
        ax = m.sensor_axis[e, i]
        if kind != BODY_LINVEL_WORLD:
            ax = w.R[e, b] @ ax
        if kind == BODY_ANGVEL:
            val = om.dot(ax)
        else:
            val = (sp.bottom(v) + om.cross(w.com_w[e, b])).dot(ax)
    return m.sensor_scale[e, i] * val


@ti.func
def sense(m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), e, ns: ti.template()):
    step = s.step[e]
    noisy = step < m.noise_steps[e] and m.noise[e] > 0.0
    for i in range(ns):
        x = sensor_value(m, s, w, e, i)
        if noisy:
            u = rng.uniform(s.seed[e], step, i)
            tau = m.noise_tau[e]
            if tau >= 1.0:
                x += m.noise[e] * u
            else:
                nm = s.noise_m[e, i]
                nm = nm + ti.sqrt(tau) * m.noise[e] * u - tau * nm
                s.noise_m[e, i] = nm
                x += nm
        io.x[e, i] = x
