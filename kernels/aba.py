"""Featherstone's articulated-body algorithm in world coordinates (docs/physics.md).

Backward pass from the leaves: each body's articulated inertia and bias force are its own
(with the implicit contact impedance of kernels/forces.py) plus the pairwise tree sum of its children's contributions (children are contiguous in
breadth-first order, mirror partners adjacent); each joint's actuator enters its pivot with
its torque cap (capped_actuator). Root: a = -IA^-1 pA for a floating base,
0 for a fixed one. Forward pass: joint accelerations qdd and body accelerations.

Reads Scratch IA, pA, S, c, tau, dimp, act_tau, act_dimp, act_cap and State a (the body
accelerations of the previous solve, for the cap decision's prediction); writes Scratch Ia,
pa, U, D, u, qdd and State a (this solve's body accelerations: the next step's prediction).
"""
import taichi as ti

from . import spatial as sp


@ti.func
def capped_actuator(s: ti.template(), w: ti.template(), e, b, parent, D, u, U):
    """Add joint b's actuator to its pivot D and joint force u. Its implicit law tau~ - d qdd is
    used when the torque it predicts, with qdd = (u - U (a_parent + c)) / D, lies within the cap;
    else the capped constant +-cap. The parent's acceleration is unknown until the forward pass;
    State a holds it from the previous solve, which predicts it better than 0 does (the
    hexapod's gaits, docs/physics.md "Predicted branches"). A decision from tau~ alone (no qdd)
    saturates a stiff law every step and makes the motor chatter bang-bang at the step rate: a
    wheel in ground contact at 1 ms did."""
    cap = w.act_cap[e, b]
    D_out, u_out = D, u
    if cap >= 0.0:
        t, d = w.act_tau[e, b], w.act_dimp[e, b]
        Di, ui = D + d, u + t
        pred = t - d * ((ui - U.dot(s.a[e, parent] + w.c[e, b])) / Di)
        if ti.abs(pred) > cap:
            u_out = u + (cap if pred > 0.0 else -cap)
        else:
            D_out, u_out = Di, ui
    return D_out, u_out


@ti.func
def articulated_body(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template(),
                     floating: ti.template()):
    for i in range(nb):
        b = nb - 1 - i
        IAs = w.IA[e, b]
        pA = w.pA[e, b]
        n = m.child_count[b]
        if n > 0:
            cs = m.child_start[b]
            sp.tree_sum(w.Ia, e, cs, n)
            sp.tree_sum(w.pa, e, cs, n)
            IAs = IAs + w.Ia[e, cs]
            pA = pA + w.pa[e, cs]
        IA = sp.sym_unpack(IAs)
        if b > 0:
            S = w.S[e, b]
            U = IA @ S
            D = S.dot(U) + m.armature[e, b] + w.dimp[e, b]
            u = w.tau[e, b] - S.dot(pA)
            D, u = capped_actuator(s, w, e, b, m.parent[b], D, u, U)
            U_D = U * (1.0 / D)          # one division, not 36 (the divisions cost 3 % of a step)
            Ia = IA - U.outer_product(U_D)
            w.Ia[e, b] = sp.sym_pack(Ia)
            w.pa[e, b] = pA + Ia @ w.c[e, b] + U_D * u
            w.U[e, b] = U
            w.D[e, b] = D
            w.u[e, b] = u
        else:
            a0 = sp.vec6(0.0)
            if ti.static(floating):
                a0 = -sp.solve6(IA, pA)
            s.a[e, 0] = a0
    for b in range(1, nb):
        ap = s.a[e, m.parent[b]] + w.c[e, b]
        qdd = (w.u[e, b] - w.U[e, b].dot(ap)) / w.D[e, b]
        w.qdd[e, b] = qdd
        s.a[e, b] = ap + w.S[e, b] * qdd
