"""Reference rigid multibody dynamics in plain numpy float64, for checking the engine.

This module is deliberately independent of `kernels/`: the engine runs Featherstone's
articulated-body algorithm in WORLD coordinates about the origin; here the dynamics are
written as recursive Newton-Euler inverse dynamics (RNEA) in BODY-LOCAL coordinates with
6x6 Pluecker transforms (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2 and 5).
The joint-space mass matrix is built column by column from RNEA with unit accelerations
(no velocity, no gravity), the bias from RNEA with zero acceleration, and the forward
dynamics solves M qdd = tau - bias with numpy.linalg.solve. Readable, not fast.

Conventions (those of taichi_so): world z up, gravity (0, 0, g); bodies in topological
order, body 0 the base (floating or fixed). Revolute joint b: R_b = R_p J Rot(k, q_b),
p_b = p_p + R_p o; prismatic: R_b = R_p J, p_b = p_p + R_p (o + J k q_b). Spatial vectors
are (angular; linear). A floating base's generalized velocity is its spatial velocity in
world coordinates about the world origin, V = (w; v_O) with v_O = v_p0 - w x p0, and its
generalized acceleration is dV/dt. Generalized coordinates: [V (6, floating only), qd[1:]].
Joint armature adds armature * qdd_b to joint b's torque (and 1/2 armature qd_b^2 to the
kinetic energy, which makes the energy the one these equations conserve).
"""
import numpy as np


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rodrigues(k, q):
    K = skew(k)
    return np.eye(3) + np.sin(q) * K + (1.0 - np.cos(q)) * (K @ K)


def quat_to_rot(quat):
    w, x, y, z = np.asarray(quat, float) / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def plucker(E, r):
    """Motion transform from frame A to frame B, where B's axes are E (coordinates
    x_B = E x_A) and B's origin is r in A coordinates. Forces: f_A = X^T f_B."""
    X = np.zeros((6, 6))
    X[:3, :3] = E
    X[3:, 3:] = E
    X[3:, :3] = -E @ skew(r)
    return X


def crm(v):
    """Motion cross product matrix: v x_m u = crm(v) u."""
    X = np.zeros((6, 6))
    X[:3, :3] = skew(v[:3])
    X[3:, 3:] = skew(v[:3])
    X[3:, :3] = skew(v[3:])
    return X


def crf(v):
    """Force cross product matrix: v x_f f = crf(v) f."""
    return -crm(v).T


def body_inertia(m, c, Ic):
    """Spatial inertia about the body origin in body coordinates (com c, inertia Ic about com)."""
    C = skew(c)
    I = np.zeros((6, 6))
    I[:3, :3] = Ic + m * C @ C.T
    I[:3, 3:] = m * C
    I[3:, :3] = m * C.T
    I[3:, 3:] = m * np.eye(3)
    return I


def kinematics(model, e, base_pos, base_quat, q):
    """Per body: Xup (parent -> body motion transform; for body 0 world(O) -> base), S (motion
    subspace in body coordinates), I (spatial inertia in body coordinates), and the world
    pose R (body-to-world), p (origin)."""
    A, nb = model.arrays, model.nb
    Xup, S, I, R, p = [None] * nb, [None] * nb, [None] * nb, [None] * nb, [None] * nb
    R[0] = quat_to_rot(base_quat)
    p[0] = np.asarray(base_pos, float)
    Xup[0] = plucker(R[0].T, p[0])
    for b in range(nb):
        I[b] = body_inertia(A["mass"][e, b], A["com"][e, b], A["inertia"][e, b])
        if b == 0:
            continue
        lam = model.parent[b]
        J, k, o = A["joint_rot"][e, b], A["joint_axis"][e, b], A["joint_anchor"][e, b]
        if model.jtype[b] == 1:            # revolute: axis k in the child frame, origin on it
            Rrel, r, S[b] = J @ rodrigues(k, q[b]), o, np.concatenate([k, np.zeros(3)])
        elif model.jtype[b] == 2:          # prismatic: slide along J k (parent) = k (child)
            Rrel, r, S[b] = J, o + J @ k * q[b], np.concatenate([np.zeros(3), k])
        else:
            raise ValueError(f"unknown joint type {model.jtype[b]}")
        Xup[b] = plucker(Rrel.T, r)
        R[b] = R[lam] @ Rrel
        p[b] = p[lam] + R[lam] @ r
    return Xup, S, I, R, p


def body_velocities(model, Xup, S, base_vel, qd):
    """Spatial velocities of all bodies in their own coordinates."""
    nb = model.nb
    v = [None] * nb
    v[0] = Xup[0] @ np.asarray(base_vel, float) if model.floating else np.zeros(6)
    for b in range(1, nb):
        v[b] = Xup[b] @ v[model.parent[b]] + S[b] * qd[b]
    return v


def rnea(model, e, base_pos, base_quat, base_vel, q, qd, base_acc, qdd, gravity):
    """Inverse dynamics: the generalized forces [base wrench about O in world coords (6,
    floating only); joint forces for bodies 1..NB-1] that produce the given accelerations."""
    nb = model.nb
    Xup, S, I, _, _ = kinematics(model, e, base_pos, base_quat, q)
    v = body_velocities(model, Xup, S, base_vel, qd)
    a_grav = np.array([0.0, 0.0, 0.0, 0.0, 0.0, gravity])    # world, same at every point
    a0 = np.asarray(base_acc, float) if model.floating else np.zeros(6)
    a = [None] * nb
    a[0] = Xup[0] @ (a0 - a_grav)                             # gravity as a fictitious base acceleration
    for b in range(1, nb):
        a[b] = Xup[b] @ a[model.parent[b]] + S[b] * qdd[b] + crm(v[b]) @ (S[b] * qd[b])
    f = [I[b] @ a[b] + crf(v[b]) @ (I[b] @ v[b]) for b in range(nb)]
    tau = np.zeros(nb)
    arm = model.arrays["armature"][e]
    for b in range(nb - 1, 0, -1):
        tau[b] = S[b] @ f[b] + arm[b] * qdd[b]
        f[model.parent[b]] = f[model.parent[b]] + Xup[b].T @ f[b]
    if model.floating:
        return np.concatenate([Xup[0].T @ f[0], tau[1:]])
    return tau[1:]


def _split(model, x):
    """Generalized vector -> (base 6-vector, per-body joint vector with index 0 unused)."""
    nb = model.nb
    joints = np.zeros(nb)
    if model.floating:
        joints[1:] = x[6:]
        return x[:6], joints
    joints[1:] = x
    return np.zeros(6), joints


def mass_matrix_and_bias(model, e, base_pos, base_quat, base_vel, q, qd, gravity):
    """M (n x n, n = 6 + NB - 1 floating or NB - 1 fixed) and the bias C(q, qd, g) with
    M xdd + C = generalized forces, built from RNEA with unit accelerations."""
    n = (6 if model.floating else 0) + model.nb - 1
    zeros_nb = np.zeros(model.nb)
    bias = rnea(model, e, base_pos, base_quat, base_vel, q, qd, np.zeros(6), zeros_nb, gravity)
    M = np.zeros((n, n))
    for j in range(n):
        a0, qdd = _split(model, np.eye(n)[j])
        M[:, j] = rnea(model, e, base_pos, base_quat, np.zeros(6), q, zeros_nb, a0, qdd, 0.0)
    return M, bias


def accelerations(model, e, base_pos, base_quat, base_vel, q, qd, tau, gravity):
    """Forward dynamics under gravity and joint forces tau (length NB, index 0 unused); no
    contacts, springs or actuators. Returns a0 (6,): the base's spatial acceleration at O in
    world coordinates (zeros for a fixed base), and qdd (NB,) with qdd[0] = 0."""
    M, bias = mass_matrix_and_bias(model, e, base_pos, base_quat, base_vel, q, qd, gravity)
    rhs = -bias
    rhs[len(rhs) - (model.nb - 1):] += np.asarray(tau, float)[1:]
    return _split(model, np.linalg.solve(M, rhs))


def energy(model, e, base_pos, base_quat, base_vel, q, qd, gravity):
    """(kinetic, potential); potential = sum_b m_b (-g) z_com_b (grows with height), kinetic
    includes 1/2 armature qd^2 of every joint."""
    A = model.arrays
    Xup, S, I, R, p = kinematics(model, e, base_pos, base_quat, q)
    v = body_velocities(model, Xup, S, base_vel, qd)
    kin = sum(0.5 * v[b] @ I[b] @ v[b] for b in range(model.nb))
    kin += 0.5 * sum(A["armature"][e, b] * qd[b] ** 2 for b in range(1, model.nb))
    pot = sum(A["mass"][e, b] * (-gravity) * (p[b] + R[b] @ A["com"][e, b])[2] for b in range(model.nb))
    return float(kin), float(pot)


def momentum(model, e, base_pos, base_quat, base_vel, q, qd):
    """(linear (3,), angular about the world origin (3,)), world frame."""
    Xup, S, I, R, p = kinematics(model, e, base_pos, base_quat, q)
    v = body_velocities(model, Xup, S, base_vel, qd)
    h = np.zeros(6)
    for b in range(model.nb):
        h += plucker(R[b].T, p[b]).T @ (I[b] @ v[b])   # body momentum -> world, about O
    return h[3:], h[:3]
