"""Semi-implicit (symplectic) Euler: velocities first, then positions with the new velocities.

The base's spatial velocity (w; v_O) is integrated with its spatial acceleration at O; the
base origin moves with v_O + w x p; the quaternion is re-normalised exactly every substep.
"""
import taichi as ti

from . import spatial as sp


@ti.func
def integrate(s: ti.template(), w: ti.template(), e, nb: ti.template(), floating: ti.template(), h):
    for b in range(1, nb):
        qd = s.qd[e, b] + h * w.qdd[e, b]
        s.qd[e, b] = qd
        s.q[e, b] = s.q[e, b] + h * qd
    if ti.static(floating):
        v = s.base_vel[e] + h * w.a[e, 0]
        s.base_vel[e] = v
        p = s.base_pos[e]
        om = sp.top(v)
        s.base_pos[e] = p + h * (sp.bottom(v) + om.cross(p))
        s.base_quat[e] = sp.quat_integrate(s.base_quat[e], om, h)
