"""External forces: gravity, the elastic ground (penalty spring-damper with regularised
Coulomb friction and force-dependent slip, as LPZRobots' soft contacts) and ropes.

Positions are relative to the base origin (see kinematics); world heights add base_pos.
Writes Scratch fext (external wrench about the base origin) and pA = v x_f (I v) - fext, the bias force
that starts the articulated-body backward pass. Contact wrenches of one body are summed
by the pairwise tree (mirror partners first).
"""
import taichi as ti

from . import spatial as sp


@ti.func
def ground_contact(m: ti.template(), w: ti.template(), e, b, c, height):
    """Wrench of contact sphere c of body b on the ground plane z = 0 (`height`: the base
    origin's world z)."""
    R, p, v = w.R[e, b], w.p[e, b], w.v[e, b]
    r = m.contact_radius[e, c]
    center = p + R @ m.contact_pos[e, c]
    depth = r - (center[2] + height) - m.contact_layer[e]
    out = sp.vec6(0.0)
    if depth > 0.0:
        x = center - sp.vec3(0.0, 0.0, r)
        vx = sp.bottom(v) + sp.top(v).cross(x)
        fn = m.contact_k[e, c] * depth - m.contact_c[e, c] * vx[2]
        if fn > 0.0:
            vt = ti.sqrt(vx[0] * vx[0] + vx[1] * vx[1])
            inv_slip = 1.0 / ti.max(m.contact_slip[e, c], m.slip_min[e])
            gain = inv_slip
            fmax = m.contact_mu[e, c] * fn
            if vt * inv_slip > fmax:
                gain = fmax / vt
            out = sp.wrench_at(x, sp.vec3(-gain * vx[0], -gain * vx[1], fn))
    return out


@ti.func
def rope_wrench(m: ti.template(), w: ti.template(), e, r, origin):
    """Tension-only rope from a world anchor to a body point, acting in the masked axes;
    its damper acts on the rate of change of the rope length."""
    b = m.rope_seg[r]
    R, p, v = w.R[e, b], w.p[e, b], w.v[e, b]
    x = p + R @ m.rope_point[e, r]
    dims = m.rope_dims[e, r]
    d = (m.rope_anchor[e, r] - origin - x) * dims
    L = d.norm()
    out = sp.vec6(0.0)
    if L > m.rope_rest[e, r] and L > 0.0:
        n = d / L
        vx = (sp.bottom(v) + sp.top(v).cross(x)) * dims
        tension = m.rope_k[e, r] * (L - m.rope_rest[e, r]) - m.rope_c[e, r] * vx.dot(n)   # dL/dt = -v.n
        if tension > 0.0:
            out = sp.wrench_at(x, tension * n)
    return out


@ti.func
def external_forces(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template(), nr: ti.template()):
    origin = s.base_pos[e]
    for b in range(nb):
        mass = m.mass[e, b]
        f = sp.wrench_at(w.com_w[e, b], sp.vec3(0.0, 0.0, mass * m.gravity[e]))
        n = m.contact_count[b]
        if n > 0:
            cs = m.contact_start[b]
            for i in range(n):
                w.wc[e, cs + i] = ground_contact(m, w, e, b, cs + i, origin[2])
            sp.tree_sum(w.wc, e, cs, n)
            f = f + w.wc[e, cs]
        w.fext[e, b] = f
    for r in range(nr):
        b = m.rope_seg[r]
        w.fext[e, b] = w.fext[e, b] + rope_wrench(m, w, e, r, origin)
    for b in range(nb):
        v = w.v[e, b]
        w.pA[e, b] = sp.cross_force(v, w.IA[e, b] @ v) - w.fext[e, b]
