"""Momentum projection of a floating base (docs/physics.md, "Momentum").

Semi-implicit Euler in generalised coordinates conserves a floating system's momentum only to
O(h) over a run: the accelerations satisfy the momentum balance, but the positions advance with
the new velocities and the momentum depends on them. The projection makes the discrete momentum
follow its own balance exactly at the end of every control step. The targets start from the
state at the control step's start (linear momentum P, centre of mass C, angular momentum L about
it) and advance with each of its n physics steps as
  P+ = P + h (M g + F),   C+ = C + h P+ / M,   L+ = L + h tau_C,
with F and tau_C the step's contact and rope force and its torque about C (gravity has no
torque about the centre of mass). These come from the bodies' Newton-Euler equations, which sum
to dh_O/dt = sum_b (F0_b - Z_b a_b): the joint forces cancel, F0_b is the external wrench of
kernels/forces.py and Z_b its implicit impedance, acting on the ABA accelerations a_b. After the
control step's last physics step the differences are removed by a uniform velocity dv = dP / M
(adds M dv to P), a uniform shift of the base (moves the centre of mass) and a uniform rotation
rate dw = I_c^-1 dL about the centre of mass (changes neither P nor any joint rate).

The system totals (spatial momentum h_O about the base origin, M c, the rotational inertia about
O) come from one pass over the bodies and one sum from the leaves through each segment's
pairwise children tree (Scratch mom), as do the step's contact and rope wrenches (Scratch ext),
so mirrored robots get bitwise mirrored corrections.
"""
import taichi as ti

from . import spatial as sp
from .kinematics import body_inertia

N_TOTALS = 15   # Scratch mom: h_O (6) | sum m_b com_b (3) | rotational inertia about O (xx yy zz xy xz yz)
totals_t = ti.types.vector(N_TOTALS, ti.f64)


@ti.func
def rigid_inertia(m: ti.template(), w: ti.template(), e, b):
    """Body b's spatial inertia about the base origin (what forward kinematics writes into
    Scratch IA before contact impedances are added to it)."""
    return body_inertia(m, e, b, w.R[e, b], w.com_w[e, b])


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
def system_totals(m: ti.template(), w: ti.template(), e, nb: ti.template()):
    """[h_O | sum m_b com_b | I_O] over all bodies. Reads Scratch v, com_w and IA, which must
    hold the rigid inertias (right after forward kinematics); writes Scratch mom."""
    for b in range(nb):
        Ib = sp.sym_unpack(w.IA[e, b])
        f = Ib @ w.v[e, b]
        mc = m.mass[e, b] * w.com_w[e, b]
        w.mom[e, b] = totals_t(f[0], f[1], f[2], f[3], f[4], f[5], mc[0], mc[1], mc[2],
                               Ib[0, 0], Ib[1, 1], Ib[2, 2], Ib[0, 1], Ib[0, 2], Ib[1, 2])
    return subtree_sum(m, w.mom, e, nb)


@ti.func
def contact_rate(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template()):
    """The wrench about the base origin that the step's contacts and ropes exert: sum_b (F0_b -
    gravity_b - Z_b a_b) over the bodies whose Scratch IA carries an impedance Z_b (Scratch
    impeded: 1, contacts alone, F0_b - gravity_b and Z_b their tree sums in Scratch wc and wcI;
    2, a rope too, Z_b = IA_b - I_b; the others feel gravity alone). Reads Scratch impeded, wc,
    wcI, fext, IA, R, com_w and State a (this step's accelerations); writes Scratch ext."""
    for b in range(nb):
        f = sp.vec6(0.0)
        if w.impeded[e, b] == 1:
            cs = m.contact_start[b]
            f = w.wc[e, cs] - sp.sym_unpack(w.wcI[e, cs]) @ s.a[e, b]
        elif w.impeded[e, b] == 2:
            gravity = sp.wrench_at(w.com_w[e, b], sp.vec3(0.0, 0.0, m.mass[e, b] * m.gravity[e]))
            f = w.fext[e, b] - gravity - (sp.sym_unpack(w.IA[e, b]) - rigid_inertia(m, w, e, b)) @ s.a[e, b]
        w.ext[e, b] = f
    return subtree_sum(m, w.ext, e, nb)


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


@ti.func
def momentum_now(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template()):
    """(P, C, L) of the current state: linear momentum, world centre of mass, angular momentum
    about it. Scratch must hold the state's kinematics with rigid inertias."""
    P, c, L, _ = about_com(system_totals(m, w, e, nb), m.total_mass[e])
    return P, s.base_pos[e] + c, L


@ti.func
def momentum_targets(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template(), h, P, C, L):
    """The targets (P, C, L) one physics step on, from the step's accelerations (after ABA, before
    integration: the base origin is still the step's start)."""
    M = m.total_mass[e]
    r = contact_rate(m, s, w, e, nb)
    F = sp.bottom(r)
    arm = C - s.base_pos[e]
    P_next = P + h * (F + sp.vec3(0.0, 0.0, M * m.gravity[e]))
    return P_next, C + h * P_next / M, L + h * (sp.top(r) - arm.cross(F))


@ti.func
def project_momentum(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template(),
                     P_target, C_target, L_target):
    """Give the integrated state (Scratch: its kinematics, rigid inertias) momentum P_target,
    centre of mass C_target and angular momentum L_target, by a uniform velocity, shift and
    rotation rate of the base; writes State base_vel, base_pos (Scratch v, c: recompute them)."""
    M = m.total_mass[e]
    P, c, L, I_c = about_com(system_totals(m, w, e, nb), M)
    dv = (P_target - P) / M
    dw = I_c.inverse() @ (L_target - L)
    v = s.base_vel[e]
    s.base_vel[e] = sp.join(sp.top(v) + dw, sp.bottom(v) + dv + c.cross(dw))
    s.base_pos[e] = C_target - c
