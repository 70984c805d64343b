"""Momentum projection of a floating base (docs/physics.md, "Momentum").

Semi-implicit Euler in generalised coordinates conserves the floating system's linear momentum
P = sum_b m_b v_com,b only to O(h) over a run: the accelerations satisfy dP/dt = F_ext, but the
positions advance with the new velocities and P depends on them. The projection makes the
discrete momentum follow its own balance exactly: after the step P+ = P + h dP/dt, with dP/dt
= sum_b m_b a_com,b from the ABA accelerations (which include every external and implicit
contact force). The difference is removed by a uniform velocity of the whole robot (the base's
linear velocity += dP / M, which adds exactly M dv to P and changes no joint rate).

Sums over bodies run from the leaves through each segment's pairwise children tree (Scratch
mom), so mirrored robots get bitwise mirrored corrections.
Reads Scratch R, v, a, com_w; writes Scratch mom, mom6, inertia3.
"""
import taichi as ti

from . import spatial as sp


@ti.func
def com_velocity(w: ti.template(), e, b):
    v = w.v[e, b]
    return sp.bottom(v) + sp.top(v).cross(w.com_w[e, b])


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
def momentum(m: ti.template(), w: ti.template(), e, nb: ti.template()):
    for b in range(nb):
        w.mom[e, b] = m.mass[e, b] * com_velocity(w, e, b)
    return subtree_sum(m, w.mom, e, nb)


@ti.func
def mass_moment(m: ti.template(), w: ti.template(), e, nb: ti.template()):
    """sum_b m_b com_b, relative to the base origin."""
    for b in range(nb):
        w.mom[e, b] = m.mass[e, b] * w.com_w[e, b]
    return subtree_sum(m, w.mom, e, nb)


@ti.func
def momentum_rate(m: ti.template(), w: ti.template(), e, nb: ti.template()):
    """sum_b m_b a_com,b: the classical acceleration of a body point x is J(x) a + w x v_x."""
    for b in range(nb):
        a, v, x = w.a[e, b], w.v[e, b], w.com_w[e, b]
        acc = sp.bottom(a) + sp.top(a).cross(x) + sp.top(v).cross(com_velocity(w, e, b))
        w.mom[e, b] = m.mass[e, b] * acc
    return subtree_sum(m, w.mom, e, nb)


@ti.func
def rigid_inertia(m: ti.template(), w: ti.template(), e, b):
    R = w.R[e, b]
    return sp.spatial_inertia(m.mass[e, b], w.com_w[e, b], R @ m.inertia[e, b] @ R.transpose())


@ti.func
def angular_state(m: ti.template(), w: ti.template(), e, nb: ti.template(), c, h):
    """(L_c + h tau_c, I_c): the angular momentum about the centre of mass c (relative to the base
    origin) plus h times the external torque about it (from the accelerations; h = 0: L_c alone),
    and the composite rotational inertia about c."""
    for b in range(nb):
        Ib = rigid_inertia(m, w, e, b)
        v = w.v[e, b]
        f = Ib @ v
        if h != 0.0:
            f = f + h * (Ib @ w.a[e, b] + sp.cross_force(v, f))
        w.mom6[e, b] = f
        w.inertia3[e, b] = sp.mat3([[Ib[0, 0], Ib[0, 1], Ib[0, 2]], [Ib[1, 0], Ib[1, 1], Ib[1, 2]],
                                    [Ib[2, 0], Ib[2, 1], Ib[2, 2]]])
    hO = subtree_sum(m, w.mom6, e, nb)
    I_O = subtree_sum(m, w.inertia3, e, nb)
    C = sp.skew(c)
    I_c = I_O + m.total_mass[e] * (C @ C)           # parallel axes: I_O = I_c - M C C
    return sp.top(hO) - c.cross(sp.bottom(hO)), I_c
