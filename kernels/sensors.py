"""Sensor channels and sensor noise (once per control step, after the forward pass).

Noise follows LPZRobots: white uniform, x += noise*U(-1, 1); or coloured with tau < 1,
m <- m + sqrt(tau)*noise*U(-1, 1) - tau*m, x += m; during the first noise_steps control
steps (the kick). After them the level is noise_after and the colour noise_after_tau (default
0: none; the coloured state m carries over). U comes from the hash RNG keyed by (env seed,
step, channel), the same stream in both phases.
"""
import taichi as ti

from . import rng
from . import spatial as sp

from ..enums import SENSOR_BODY_ANGVEL, SENSOR_BODY_LINVEL_WORLD, SENSOR_JOINT_ANGLE, SENSOR_JOINT_RATE, SENSOR_MAP


@ti.func
def channel_value(s: ti.template(), w: ti.template(), e, kind, b, axis, center):
    """The unscaled value of a sensor-like channel of kind `kind` on segment (or map channel) b."""
    val = 0.0
    if kind == SENSOR_JOINT_ANGLE:
        val = s.q[e, b] - center
    elif kind == SENSOR_JOINT_RATE:
        val = s.qd[e, b]
    elif kind == SENSOR_MAP:
        val = s.world_x[e, b]
    else:
        v = w.v[e, b]
        om = sp.top(v)
        ax = axis
        if kind != SENSOR_BODY_LINVEL_WORLD:
            ax = w.R[e, b] @ ax
        if kind == SENSOR_BODY_ANGVEL:
            val = om.dot(ax)
        else:
            val = (sp.bottom(v) + om.cross(w.com_w[e, b])).dot(ax)
    return val


@ti.func
def sensor_value(m: ti.template(), s: ti.template(), w: ti.template(), e, i):
    return m.sensor_scale[e, i] * channel_value(s, w, e, m.sensor_kind[i], m.sensor_seg[i], m.sensor_axis[e, i],
                                                m.sensor_center[e, i])


@ti.func
def sense_reward(m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), e,
                 kind: ti.template(), seg: ti.template()):
    if ti.static(kind >= 0):
        io.reward[e] = m.reward_scale[e] * channel_value(s, w, e, kind, seg, m.reward_axis[e], m.reward_center[e])


@ti.func
def noisy_reading(m: ti.template(), s: ti.template(), w: ti.template(), e, i, step):
    """(x, noise state after it): sensor i with the noise of control step `step`."""
    x = sensor_value(m, s, w, e, i)
    nm = s.noise_m[e, i]
    level, tau = m.noise[e], m.noise_tau[e]
    if step >= m.noise_steps[e]:
        level, tau = m.noise_after[e], m.noise_after_tau[e]
    if level > 0.0:
        u = rng.uniform(s.seed[e], step, i)
        if tau >= 1.0:
            x += level * u
        else:
            nm = nm + ti.sqrt(tau) * level * u - tau * nm
            x += nm
    return x, nm


@ti.func
def sense(m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), e, ns: ti.template()):
    """io.x of this control step; advances the coloured noise's state."""
    for i in range(ns):
        x, nm = noisy_reading(m, s, w, e, i, s.step[e])
        s.noise_m[e, i] = nm
        io.x[e, i] = x


@ti.func
def preview(m: ti.template(), s: ti.template(), io: ti.template(), w: ti.template(), e, ns: ti.template()):
    """io.x as `sense` will read it at the start of the next control step, the noise state left
    alone (that sense then writes the same bits): an observation between launches."""
    for i in range(ns):
        x, _ = noisy_reading(m, s, w, e, i, s.step[e])
        io.x[e, i] = x
