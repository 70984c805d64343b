"""Semi-implicit (symplectic) Euler: velocities first, then positions with the new velocities.

The base state is (w; v_p), the angular velocity and the velocity of the base origin. The
ABA gives the spatial acceleration (dw/dt; a) about the base origin as a point fixed in
space, so dv_p/dt = a + w x v_p. The quaternion is re-normalised exactly every substep.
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
        v, a = s.base_vel[e], s.a[e, 0]
        om, vp = sp.top(v), sp.bottom(v)
        om_new = om + h * sp.top(a)
        vp_new = vp + h * (sp.bottom(a) + om.cross(vp))
        s.base_vel[e] = sp.join(om_new, vp_new)
        s.base_pos[e] = s.base_pos[e] + h * vp_new
        s.base_quat[e] = sp.quat_integrate(s.base_quat[e], om_new, h)
