"""Forward pass: poses, motion subspaces, velocities and spatial inertias of all bodies.

Positions are relative to the base origin (the spatial reference point is re-centred on the
base every substep, MuJoCo's c-frame idea): precision does not depend on how far the robot
has travelled, and no |p| enters the base integration. For a symmetric state the base origin
lies on the mirror plane, so mirror exactness is kept.

R_b = R_parent J_b Rot(k_b, q_b) (revolute) or R_parent J_b (prismatic), where J_b is the
fixed parent-to-child rotation at q = 0 and k_b the joint axis; body frames sit at their
joints. Writes Scratch R, p, com_w, S, v, c, IA (= the body's own spatial inertia) and pA
(= its velocity-product force v x_f (I v), while the inertia is at hand; kernels/forces.py
subtracts the external wrench). `velocities` recomputes only v, c and pA, for a new base
velocity at unchanged poses (the momentum projection's), with the same operations as the full
pass, so both give the same bits.
"""
import taichi as ti

from . import spatial as sp

from ..enums import JOINT_REVOLUTE


@ti.func
def joint_velocity(w: ti.template(), e, parent, S, qd):
    """(v, c): a body's spatial velocity and its velocity-product acceleration v x (S qd)."""
    vj = S * qd
    v = w.v[e, parent] + vj
    return v, sp.cross_motion(v, vj)


@ti.func
def velocity_bias(m: ti.template(), e, b, I, v):
    """v x_f (I v) of body b, from its stored inertia I (Scratch IA's packed form); 0 without mass."""
    out = sp.vec6(0.0)
    if m.massless[e, b] == 0:
        out = sp.cross_force(v, sp.sym_unpack(I) @ v)
    return out


@ti.func
def velocities(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template()):
    """Scratch v, c and pA from the base velocity and joint rates, at the poses (Scratch S, IA)
    of the last forward_kinematics."""
    v0 = s.base_vel[e]
    w.v[e, 0] = v0
    w.pA[e, 0] = velocity_bias(m, e, 0, w.IA[e, 0], v0)
    for b in range(1, nb):
        v, cb = joint_velocity(w, e, m.parent[b], w.S[e, b], s.qd[e, b])
        w.v[e, b] = v
        w.c[e, b] = cb
        w.pA[e, b] = velocity_bias(m, e, b, w.IA[e, b], v)


@ti.func
def body_inertia(m: ti.template(), e, b, R, cw):
    """Body b's spatial inertia about the base origin at orientation R and world centre of mass
    cw (relative to the base origin); 0 for a frame without mass (e.g. between a hip's two axes)."""
    out = sp.mat6(0.0)
    if m.massless[e, b] == 0:
        out = sp.spatial_inertia(m.mass[e, b], cw, R @ m.inertia[e, b] @ R.transpose())
    return out


@ti.func
def forward_kinematics(m: ti.template(), s: ti.template(), w: ti.template(), e, nb: ti.template()):
    for b in range(nb):
        R = sp.mat3(0.0)
        p = sp.vec3(0.0)
        v = sp.vec6(0.0)
        if b == 0:
            R = sp.quat_to_mat(s.base_quat[e])
            v = s.base_vel[e]          # (w; velocity of the base origin) = spatial velocity about it
            w.S[e, 0] = sp.vec6(0.0)
            w.c[e, 0] = sp.vec6(0.0)
        else:
            lam = m.parent[b]
            Rl = w.R[e, lam]
            J = m.joint_rot[e, b]
            k = m.joint_axis[e, b]
            a = Rl @ (J @ k)
            qb, qdb = s.q[e, b], s.qd[e, b]
            S = sp.vec6(0.0)
            if m.jtype[b] == JOINT_REVOLUTE:
                R = Rl @ J @ sp.rotation(k, qb)
                p = w.p[e, lam] + Rl @ m.joint_anchor[e, b]
                S = sp.join(a, p.cross(a))
            else:
                R = Rl @ J
                p = w.p[e, lam] + Rl @ (m.joint_anchor[e, b] + (J @ k) * qb)
                S = sp.join(sp.vec3(0.0), a)
            v, cb = joint_velocity(w, e, lam, S, qdb)
            w.S[e, b] = S
            w.c[e, b] = cb
        w.R[e, b] = R
        w.p[e, b] = p
        w.v[e, b] = v
        cw = p + R @ m.com[e, b]
        w.com_w[e, b] = cw
        I = sp.sym_pack(body_inertia(m, e, b, R, cw))
        w.IA[e, b] = I
        w.pA[e, b] = velocity_bias(m, e, b, I, v)
