"""Featherstone's articulated-body algorithm in world coordinates (physics_design.md 3.3).

Backward pass from the leaves: each body's articulated inertia and bias force are its own
plus the pairwise tree sum of its children's contributions (children are contiguous in
breadth-first order, mirror partners adjacent). Root: a = -IA^-1 pA for a floating base,
0 for a fixed one. Forward pass: joint accelerations qdd and body accelerations.
"""
import taichi as ti

from . import spatial as sp


@ti.func
def articulated_body(m: ti.template(), w: ti.template(), e, nb: ti.template(), floating: ti.template()):
    for i in range(nb):
        b = nb - 1 - i
        IA = w.IA[e, b]
        pA = w.pA[e, b]
        n = m.child_count[b]
        if n > 0:
            cs = m.child_start[b]
            sp.tree_sum(w.Ia, e, cs, n)
            sp.tree_sum(w.pa, e, cs, n)
            IA = IA + w.Ia[e, cs]
            pA = pA + w.pa[e, cs]
        if b > 0:
            S = w.S[e, b]
            U = IA @ S
            D = S.dot(U) + m.armature[e, b] + w.dimp[e, b]
            u = w.tau[e, b] - S.dot(pA)
            Ia = IA - U.outer_product(U) / D
            w.Ia[e, b] = Ia
            w.pa[e, b] = pA + Ia @ w.c[e, b] + U * (u / D)
            w.U[e, b] = U
            w.D[e, b] = D
            w.u[e, b] = u
        else:
            a0 = sp.vec6(0.0)
            if ti.static(floating):
                a0 = -sp.solve6(IA, pA)
            w.a[e, 0] = a0
    for b in range(1, nb):
        ap = w.a[e, m.parent[b]] + w.c[e, b]
        qdd = (w.u[e, b] - w.U[e, b].dot(ap)) / w.D[e, b]
        w.qdd[e, b] = qdd
        w.a[e, b] = ap + w.S[e, b] * qdd
