"""External forces: gravity, the elastic ground (penalty spring-damper with regularised
Coulomb friction and force-dependent slip, as LPZRobots' soft contacts) and ropes, with the
contact and rope laws integrated implicitly (docs/physics.md, "Implicit contact").

Each active contact's force is linearised in its point velocity v_x: the step uses
F(v_x + dv) = F0 - B dv with dv = h (J a + w x v_c) the velocity change over the step of the
sphere's contact point (v_c: the velocity of the sphere's centre); F0 takes the known part
h w x v_c, the impedance the part h J a. The normal force includes its own spring's position
change, so F0_n = k depth - (c + h k) v_z and B_nn = c + h k; friction is a damper of gain
g = min(1/slip, mu F0_n / v_e), F0_t = -g v_t, B_tt = g, where v_e is the slip speed predicted
for the step's end from the body's acceleration of the previous step (v_t + h J a_prev,
tangential part; State a). The normal impedance acts while the sphere is compressed
(depth > 0), also in a step whose F0_n is clipped at 0 (separating faster than the spring
pushes): deciding it on F0_n instead makes a light body on a strong damper cycle contact on /
off with period 2 (a 4 g sphere at 5 ms rested 0.6 mm too deep with v_z = -+g h / 2). A rope
of tension T = k (L - rest) - c dL/dt gets F0 = (T - h k v.n) n and B = (c + h k) n n^T. For
the body's equation this adds h J^T B J (a point impedance, 6x6 about the base origin) to its
articulated inertia and F0 to its external wrench: implicit Euler of the contact impedance
inside the same O(n) ABA sweep, as the joint servos' h kd + h^2 kp on the ABA pivot. The run
parameter contact_implicit (theta, 0..1) scales h in all of this; theta = 0 is the explicit law.

Positions are relative to the base origin (see kinematics); world heights add base_pos.
Reads Scratch R, p, v, com_w, IA (the rigid inertias) and pA (v x_f (I v), from forward
kinematics), and State a. Writes Scratch impeded (1 where IA now carries a contact impedance,
the tree sum wcI[contact_start], and F0 a contact wrench, wc[contact_start]; 2 where a rope
acts too; read by kernels/momentum.py), fext (external wrench F0 about the base origin),
pA = v x_f (I v) - fext (the bias force that starts the articulated-body backward pass) and
adds h (contact + rope impedance) to IA. Contact wrenches and impedances of one body are
summed by the pairwise tree (mirror partners first); a body none of whose spheres is pressed
into the ground skips them (Scratch wc, wcI keep old values).
"""
import taichi as ti

from . import spatial as sp


@ti.func
def sphere_depth(m: ti.template(), w: ti.template(), e, b, c, height):
    """(centre, depth) of contact sphere c of body b: how far it is pressed into the ground."""
    r = m.contact_radius[e, c]
    center = w.p[e, b] + w.R[e, b] @ m.contact_pos[e, c]
    return center, r - (center[2] + height) - m.contact_layer[e]


@ti.func
def ground_contact(m: ti.template(), s: ti.template(), w: ti.template(), e, b, c, height, hi):
    """Wrench F0 and impedance B (6x6, about the base origin) of contact sphere c of body b on
    the ground plane z = 0 (`height`: the base origin's world z; hi = theta h)."""
    v = w.v[e, b]
    r = m.contact_radius[e, c]
    center, depth = sphere_depth(m, w, e, b, c, height)
    out = sp.vec6(0.0)
    imp = sp.mat6(0.0)
    if depth > 0.0:
        x = center - sp.vec3(0.0, 0.0, r)
        om = sp.top(v)
        vx = sp.bottom(v) + om.cross(x)
        # the contact point's velocity change over the step is h (J a + w x v_center): the
        # velocity-product part is known now and goes into F0 (a rolling wheel's bottom point
        # has J a = w^2 r upward, which is not a change of the centre's height)
        vx = vx + hi * om.cross(sp.bottom(v) + om.cross(center))
        k, cn = m.contact_k[e, c], m.contact_c[e, c]
        bn = cn + hi * k
        fn = ti.max(k * depth - bn * vx[2], 0.0)
        gain = 0.0
        if fn > 0.0:
            # the friction regime and gain are taken at the slip predicted for the step's end,
            # with the body's acceleration of the previous step (State a): a slide that slows
            # within the step keeps a force near mu f_n (docs/physics.md "Predicted branches")
            ap = s.a[e, b]
            ve = vx + hi * (sp.bottom(ap) + sp.top(ap).cross(x))
            vt = ti.sqrt(ve[0] * ve[0] + ve[1] * ve[1])
            inv_slip = 1.0 / ti.max(m.contact_slip[e, c], m.slip_min[e])
            gain = inv_slip
            fmax = m.contact_mu[e, c] * fn
            if vt * inv_slip > fmax:
                gain = fmax / vt
            out = sp.wrench_at(x, sp.vec3(-gain * vx[0], -gain * vx[1], fn))
        if hi > 0.0:      # the normal impedance stays while the sphere is compressed (see docstring)
            B = sp.mat3([[gain, 0.0, 0.0], [0.0, gain, 0.0], [0.0, 0.0, bn]])
            imp = sp.point_impedance(x, hi * B)
    return out, imp


@ti.func
def rope_wrench(m: ti.template(), w: ti.template(), e, r, origin, hi):
    """Wrench F0 and impedance of a tension-only rope from a world anchor to a body point,
    acting in the masked axes; its damper acts on the rate of change of the rope length."""
    b = m.rope_seg[r]
    R, p, v = w.R[e, b], w.p[e, b], w.v[e, b]
    x = p + R @ m.rope_point[e, r]
    dims = m.rope_dims[e, r]
    d = (m.rope_anchor[e, r] - origin - x) * dims
    L = d.norm()
    out = sp.vec6(0.0)
    imp = sp.mat6(0.0)
    if L > m.rope_rest[e, r] and L > 0.0:
        n = d / L
        vx = (sp.bottom(v) + sp.top(v).cross(x)) * dims
        k = m.rope_k[e, r]
        bn = m.rope_c[e, r] + hi * k
        tension = k * (L - m.rope_rest[e, r]) - bn * vx.dot(n)   # dL/dt = -v.n
        if tension > 0.0:
            out = sp.wrench_at(x, tension * n)
            if hi > 0.0:
                imp = sp.point_impedance(x, (hi * bn) * n.outer_product(n))
    return out, imp


@ti.func
def external_forces(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template(),
                    nr: ti.template(), h):
    origin = s.base_pos[e]
    hi = h * m.contact_implicit[e]
    for b in range(nb):
        f = sp.vec6(0.0)
        if m.massless[e, b] == 0:
            f = sp.wrench_at(w.com_w[e, b], sp.vec3(0.0, 0.0, m.mass[e, b] * m.gravity[e]))
        n = m.contact_count[b]
        cs = m.contact_start[b]
        pressed = False             # a body none of whose spheres touches skips its contact sums
        for i in range(n):
            pressed = pressed or sphere_depth(m, w, e, b, cs + i, origin[2])[1] > 0.0
        if pressed:
            for i in range(n):
                wrench, imp = ground_contact(m, s, w, e, b, cs + i, origin[2], hi)
                w.wc[e, cs + i] = wrench
                w.wcI[e, cs + i] = sp.sym_pack(imp)
            sp.tree_sum(w.wc, e, cs, n)
            sp.tree_sum(w.wcI, e, cs, n)
            f = f + w.wc[e, cs]
            w.IA[e, b] = w.IA[e, b] + w.wcI[e, cs]
        w.impeded[e, b] = 1 if pressed else 0
        w.fext[e, b] = f
        w.pA[e, b] = w.pA[e, b] - f      # the velocity-product force from forward kinematics
    for r in range(nr):
        b = m.rope_seg[r]
        fr, ir = rope_wrench(m, w, e, r, origin, hi)
        w.fext[e, b] = w.fext[e, b] + fr
        w.pA[e, b] = w.pA[e, b] - fr
        w.IA[e, b] = w.IA[e, b] + sp.sym_pack(ir)
        w.impeded[e, b] = 2
