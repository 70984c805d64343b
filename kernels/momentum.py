"""Momentum projection of a floating base (docs/physics.md, "Momentum").

Semi-implicit Euler in generalised coordinates conserves a floating system's momentum only to
O(h) over a run: the accelerations satisfy the momentum balance, but the positions advance with
the new velocities and the momentum depends on them. The projection makes the discrete momentum
follow its own balance exactly. With the totals before the step (spatial momentum h_O about the
base origin, its rate dh_O/dt = sum_b (I_b a_b + v_b x* I_b v_b) from the ABA accelerations,
which include every external and implicit contact force, and the centre of mass c):
  P+ = P + h dP/dt,   c+ = c + h P+ / M,   L_c+ = L_c + h tau_c.
After the step the differences are removed by a uniform velocity dv = dP / M (adds M dv to P),
a uniform shift of the base (moves c) and a uniform rotation rate dw = I_c^-1 dL about the
centre of mass (changes neither P nor any joint rate).

All three totals of the system (h_O, M c, the rotational inertia about O) come from one pass
over the bodies and one sum from the leaves through each segment's pairwise children tree
(Scratch mom), so mirrored robots get bitwise mirrored corrections.
Reads Scratch R, v, a, com_w, IA, impeded; writes Scratch mom.
"""
import taichi as ti

from . import spatial as sp

N_TOTALS = 15   # Scratch mom: h_O (6) | sum m_b com_b (3) | rotational inertia about O (xx yy zz xy xz yz)
totals_t = ti.types.vector(N_TOTALS, ti.f64)


@ti.func
def rigid_inertia(m: ti.template(), w: ti.template(), e, b):
    """Body b's spatial inertia about the base origin (what forward kinematics writes into
    Scratch IA before contact impedances are added to it)."""
    R = w.R[e, b]
    return sp.spatial_inertia(m.mass[e, b], w.com_w[e, b], R @ m.inertia[e, b] @ R.transpose())


@ti.func
def subtree_sum(m: ti.template(), buf: ti.template(), e, nb: ti.template()):
    """The sum over all bodies of buf[e, b] (leaves first, children by the tree), as a value:
    a ti.func that returns the field element buf[e, 0] itself hands back a reference, which
    the next function that writes buf changes."""
    for i in range(nb):
        b = nb - 1 - i
        n = m.child_count[b]
        if n > 0:
            cs = m.child_start[b]
            sp.tree_sum(buf, e, cs, n)
            buf[e, b] = buf[e, b] + buf[e, cs]
    total = buf[e, 0] * 0.0
    total = total + buf[e, 0]       # a local copy, loaded here
    return total


@ti.func
def system_totals(m: ti.template(), w: ti.template(), e, nb: ti.template(), h, fresh_inertia: ti.template()):
    """[h_O + h dh_O/dt | sum m_b com_b | I_O] over all bodies (h = 0: the momentum alone).
    fresh_inertia: Scratch IA holds the rigid inertias (right after forward kinematics), else
    those of the bodies whose IA carries a contact or rope impedance (Scratch impeded) are
    recomputed (the same operations as forward kinematics, so the same bits)."""
    for b in range(nb):
        Ib = w.IA[e, b]
        if ti.static(not fresh_inertia):
            if w.impeded[e, b] != 0:
                Ib = rigid_inertia(m, w, e, b)
        v = w.v[e, b]
        f = Ib @ v
        if h != 0.0:
            f = f + h * (Ib @ w.a[e, b] + sp.cross_force(v, f))
        mc = m.mass[e, b] * w.com_w[e, b]
        w.mom[e, b] = totals_t(f[0], f[1], f[2], f[3], f[4], f[5], mc[0], mc[1], mc[2],
                               Ib[0, 0], Ib[1, 1], Ib[2, 2], Ib[0, 1], Ib[0, 2], Ib[1, 2])
    return subtree_sum(m, w.mom, e, nb)


@ti.func
def about_com(t, M):
    """(P, c, L_c, I_c) from system totals t: linear momentum, centre of mass relative to the
    base origin, angular momentum and rotational inertia about the centre of mass."""
    P = sp.vec3(t[3], t[4], t[5])
    c = sp.vec3(t[6], t[7], t[8]) / M
    L = sp.vec3(t[0], t[1], t[2]) - c.cross(P)
    I_O = sp.mat3([[t[9], t[12], t[13]], [t[12], t[10], t[14]], [t[13], t[14], t[11]]])
    C = sp.skew(c)
    return P, c, L, I_O + M * (C @ C)           # parallel axes: I_O = I_c - M C C
