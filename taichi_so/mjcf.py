"""MJCF export: any taichi-so body as a MuJoCo model, for cross-checks and speed comparisons.

    xml = export("hexapod", {"coxa_power": 2.0})
    model = mujoco.MjModel.from_xml_string(xml)     # keyframe "start" = our initial state

This module owns the translation of one body description (`BodySpec`, taichi_so/builder.py) plus
the physical run parameters (gravity, ground material, contact_layer, slip_min, limit_k,
limit_c, dt, substeps) into MJCF text. It needs no MuJoCo itself and compiles no Taichi
kernel. `describe(body, params)` returns the resolved parameters and the `BodySpec` that the
export is made of; `start_ctrl` and `command_to_ctrl` map our motor commands u in [-1, 1] to
MuJoCo's ctrl vector.

What maps exactly
  * Segments -> nested <body>, in our tree; frames as ours (origin at the joint, `pos` = anchor,
    `quat` = rot). Our kinematics is R_child = R_parent rot Rot(axis, q) (revolute) and
    p_child = p_parent + R_parent (anchor + rot axis q) (prismatic, R_child = R_parent rot),
    so the joint axis is `axis` in the child frame, which is where MuJoCo puts a joint's axis.
    The base has a <freejoint/> when floating, else it is welded to the world at its start pose.
    MuJoCo numbers bodies and joints depth-first, we breadth-first: joints and bodies carry our
    segment names, actuators our motor names (look them up by name, not by index).
  * q = 0 is MuJoCo's qpos0; our initial state (base pose, q0) is the keyframe "start", whose
    ctrl is the command u = 0 (the centre of each servo range).
  * Mass, centre of mass and inertia about the com (segment frame) -> <inertial fullinertia>;
    armature -> joint armature; passive springs (k, c, q_rest) -> joint stiffness, damping,
    springref; gravity -> option gravity; the physics step dt/substeps -> option timestep.
  * Actuators, in the order of spec.motors: ACT_VELOCITY -> <velocity kv=gain>, ctrl = target
    rate (ctrlrange +-scale); ACT_POSITION -> <position kp=gain kv=damp>, ctrl = target angle
    (ctrlrange: the targets of u in [-1, 1]); ACT_MOTOR -> <general gainprm=1 biasprm="0 0 -damp">,
    ctrl = target torque; torque caps -> forcerange (none where the cap is infinite).
  * The ground onset: our contact pushes once a sphere is contact_layer below z = 0, so the
    MuJoCo ground plane sits at z = -contact_layer (exact, no margin needed).
  * Contacts act against the ground only (no self-collision, as in our engine): every geom has
    contype = conaffinity = 0 and each contact sphere gets an explicit <pair> with the ground.

Approximations (each also noted in a comment in the MJCF text)
  * Massless segments (the links of universal joints) and zero principal inertias: MuJoCo
    needs a positive mass and inertia for every moving body, so they get PLACEHOLDER_MASS
    (1e-9 kg) and PLACEHOLDER_INERTIA (1e-9 kg m^2) principal moments; every total mass is off
    by 1e-9 kg per massless segment. A principal inertia below the floor (e.g. the point-mass
    pendulum bob) is raised to it. Inertias that violate the triangle inequality (no rigid body
    has them; the random test rig `tree` draws them) are rejected by MuJoCo: the export raises
    a BodyError instead of "balancing" them.
  * ACT_SERVO_VEL (desired rate (vmax/2) e through a damper of gain `gain`, cap
    power tanh(|e|/halfwidth + damp)) -> <position kp=gain vmax/2 kv=gain forcerange=+-power>:
    the same torque while unsaturated; the tanh shaping of the cap and the |e|/h rate clip are
    dropped (the cap is the constant power). The position servo's integral term (ki) is dropped.
  * Ground contact. Ours: per sphere a penalty spring k [N/m] and damper c [N s/m]
    (LPZRobots' material formulas, taichi_so.builder.contact_params), friction
    F_t = -v_t / slip_eff (slip_eff = max(slip, slip_min)) capped at mu F_n; no self-collision.
    MuJoCo's contacts are soft constraints at acceleration level,
    a1 + d (b v + k' r) = (1 - d) a0, with the impedance d (solimp) and the reference
    a_ref = -b v - k' r (solref). The export maps our spring-damper into a_ref per unit mass:
    m_c = 1 / (translational body_invweight0 of the sphere's body at qpos0, computed here the
    way MuJoCo does; MuJoCo's R = (1-d)/d A^ uses the same A^), solref (timeconst, dampratio) =
    (2 m_c / c, c / (2 sqrt(k m_c))), i.e. a_ref = -(c/m_c) v - (k/m_c) r -- the same as the
    direct solref (-k/m_c, -c/m_c). Where 2 m_c / c is below 2 timestep the contact would be
    unstable at that step: it gets timeconst 2 timestep and dampratio min(ratio, 1) instead,
    the stiffest reference MuJoCo's refsafe lets through (softer than ours; the MJCF comment
    lists them; friction likewise, timeconst >= 2 timestep). Friction: solreffriction
    timeconst 2 slip_eff m_c, i.e. the viscous part -v_t / slip_eff of ours; MuJoCo's elliptic
    cone caps |F_t| at mu F_n like ours (cone="elliptic", condim 3: no torsional or rolling
    friction; pair friction (mu, mu, 0.005, 1e-4, 1e-4), mu = our r_body r_ground). The
    explicit pairs set these per contact, so the max/priority mixing of geom friction does not
    enter (the geoms carry mu only for information).
    The impedance d is constant, `contact_impedance` (default CONTACT_IMPEDANCE = 0.9):
      d = 0.9 (default; MuJoCo's usual regime, cf. its default solimp 0.9 0.95): besides our
        spring, each contact cancels 90 % of the unconstrained acceleration into it, so a
        resting body sinks (1 - d) = 10 % of our m g / k, and the friction is mostly rigid
        (creep (1 - d) of the tangential load, plus our viscous term); robust at ms steps.
      d small (e.g. 0.01): the force is our penalty law, k depth - c v and -v_t / slip_eff
        (sinking 99 % of ours; tested with the sphere to 1e-6), with the coupling between
        contacts through A and m_c (a mean over directions at qpos0, not the effective mass at
        the contact point now) left over; it inherits our explicit step limits (the 4 g
        hexapod feet need <= 0.1 ms, as in our engine).
    While a contact slides hard (-v_t / slip_eff > mu F_n) MuJoCo's soft elliptic cone raises
    the normal force (towards (F_n + mu F_t*) / (1 + mu^2), F_t* the unclipped friction);
    ours clips F_t at mu F_n and keeps F_n.
  * Box corners (radius 0) become spheres of radius MIN_RADIUS (1 mm) about the same centre:
    they touch the ground 1 mm earlier than ours.
  * Contacts on a base welded to the world get their sphere geoms but no pair: a fixed base
    does not move, and our engine ignores forces on it.
  * Joint limits: ours is a one-sided spring-damper (limit_k [N m/rad], limit_c [N m s/rad])
    integrated implicitly. MuJoCo: solreflimit from (limit_k / I_j, limit_c / I_j) in the same
    positive format, I_j = 1 / dof_invweight0 (the joint's effective inertia at qpos0,
    armature included), with MuJoCo's default impedance solimplimit (0.9 0.95 0.001 0.5 2):
    the stops are harder than ours (the impedance cancels most of the acceleration into the
    stop), and where the stop's time constant is below 2 timestep (most stops of light
    segments at ms steps) it gets timeconst 2 timestep, dampratio min(ratio, 1), as contacts.
    limit_k = limit_c = 0 (no stop force) exports the joint unlimited.
  * Ropes (tension only, world anchor, damper on the length rate, dims mask) -> a spatial
    tendon from a world site to a site on the segment with stiffness k, damping c and a
    dead-band springlength (0, rest): tension only beyond the rest length. MuJoCo's tendon
    damper also acts while the rope is slack (ours does not). A mask with all three axes is
    exact. A single-axis mask (the humanoid bungee, z only) is made by moving the anchor
    FAR_ANCHOR (1e4 m) further along that axis and lengthening the rest length by the same:
    the axial force is then exactly ours, and the leftover pull across the axis is
    k (z_anchor - z) / 1e4 per metre (6e-3 N/m for the bungee instead of 0); the rope goes
    slack beyond the anchor, where ours would pull back. Two-axis masks keep the plain anchor
    (that rope then also pulls along the third axis). Ropes with k = c = 0 are left out.
  * Integrator: MuJoCo's implicitfast: joint damping and actuator kv are implicit (MuJoCo 4.1
    leaves a force-saturated actuator out of the implicit term, as ours applies a capped law
    as an explicit constant); joint springs, actuator kp, limits and contacts are not (ours
    integrates springs, kp and limits implicitly, and the contacts per contact_implicit).
Not exported: sensors, the reward channel, mirror maps, noise, controllers; run parameters
without a MuJoCo counterpart (noise*, contact_implicit) are accepted and ignored. A map-world
body (the autistic vehicle) has no rigid bodies and raises a BodyError.
"""
from __future__ import annotations

import os

import numpy as np

from . import builder as B
from . import enums
from .errors import BodyError, ParamError
from .model import MIRROR_DIAG, tree_is_mirror_closed
from .params import RUN_PARAMS, Param, resolve, tables_of

PLACEHOLDER_MASS = 1e-9
PLACEHOLDER_INERTIA = 1e-9
MIN_RADIUS = 1e-3
CONTACT_IMPEDANCE = 0.9
LIMIT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
FAR_ANCHOR = 1e4
TORSION_FRICTION, ROLLING_FRICTION = 0.005, 1e-4


# -- the description ---------------------------------------------------------------------------
def describe(body, params=None):
    """(body object, resolved params {name: float}, BodySpec) -- what `export` writes.
    `params`: body parameters and run parameters (scalars); the body's RUN_DEFAULTS first."""
    from . import bodies as registry

    body = registry.get(body)
    merged = {**getattr(body, "RUN_DEFAULTS", {}), **(params or {})}
    resolved = resolve(merged, tables_of(body), 1)
    p = {k: float(v[0]) for k, v in resolved.items()}
    source = f"body '{body.NAME}'"
    b = B.BodyBuilder(body.NAME, source)
    body.build({k: p[k] for k in body.PARAMS}, b)
    spec = b.spec
    if spec.map_world is not None:
        raise BodyError(f"{source}: a map world has no rigid bodies to export")
    from .model import compile_model      # the engine's own checks (order, armature of massless links)
    compile_model(body.NAME, [spec], source, {k: np.array([p["ground_" + k]])
                                             for k in ("hardness", "elasticity", "roughness", "slip")})
    return body, p, spec


def _poses(spec, q):
    """World rotation and origin of every segment at joint positions q (q[0] unused)."""
    from .scene import kinematics

    segs = spec.segments
    R, p = kinematics([s.parent for s in segs], [s.joint for s in segs], [s.rot for s in segs],
                      [s.axis for s in segs], [s.anchor for s in segs], np.asarray(segs[0].rot, float)[None],
                      np.asarray(segs[0].anchor, float)[None], np.asarray(q, float)[None])
    return R[0], p[0]


def _jacobians(spec, q, R, p):
    """Per segment: (Jv of its com, Jw), world frame, in the coordinates [v of the base origin,
    omega (world); qd of segments 1..]. The base columns only exist for a floating base."""
    segs = spec.segments
    nb = len(segs)
    nbase = 6 if spec.floating else 0
    n = nbase + nb - 1
    axes, chain = [None] * nb, [[] for _ in range(nb)]
    for b in range(1, nb):
        s = segs[b]
        axes[b] = R[s.parent] @ s.rot @ s.axis
        chain[b] = chain[s.parent] + [b]
    out = []
    for b in range(nb):
        c = p[b] + R[b] @ segs[b].com
        Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
        if nbase:
            Jv[:, :3] = np.eye(3)
            d = c - p[0]
            Jv[:, 3:6] = -np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
            Jw[:, 3:6] = np.eye(3)
        for j in chain[b]:
            col = nbase + j - 1
            if segs[j].joint == enums.JOINT_REVOLUTE:
                Jv[:, col] = np.cross(axes[j], c - p[j])
                Jw[:, col] = axes[j]
            else:
                Jv[:, col] = axes[j]
        out.append((Jv, Jw))
    return out, n, nbase


def _mass_matrix(spec, q, with_placeholders=True):
    """Joint-space mass matrix in the coordinates of `_jacobians` (armature on the joint diagonal);
    with_placeholders: as MuJoCo sees it (placeholder mass/inertia where ours is zero)."""
    R, p = _poses(spec, q)
    jac, n, nbase = _jacobians(spec, q, R, p)
    M = np.zeros((n, n))
    for b, (Jv, Jw) in enumerate(jac):
        s = spec.segments[b]
        m, I = _inertial(s) if with_placeholders else (s.mass, s.inertia)
        Iw = R[b] @ I @ R[b].T
        M += m * Jv.T @ Jv + Jw.T @ Iw @ Jw
    for b in range(1, len(spec.segments)):
        M[nbase + b - 1, nbase + b - 1] += spec.segments[b].armature
    return M, jac, nbase


def _inertial(seg):
    """(mass, inertia about the com, segment frame) as exported: placeholders where ours is zero."""
    mass = seg.mass if seg.mass > 0 else PLACEHOLDER_MASS
    I = np.asarray(seg.inertia, float)
    w, V = np.linalg.eigh(0.5 * (I + I.T))
    if w.min() < PLACEHOLDER_INERTIA:
        I = V @ np.diag(np.maximum(w, PLACEHOLDER_INERTIA)) @ V.T
    return mass, I


def invweights(spec):
    """MuJoCo's body_invweight0 (translational, rotational) per segment and dof_invweight0 per
    joint (index 1..), at qpos0 (all q = 0, the base at its start pose), computed like MuJoCo
    (mean diagonal of J M^-1 J^T for the body's com; M^-1 diagonal for a hinge or slide)."""
    nb = len(spec.segments)
    M, jac, nbase = _mass_matrix(spec, np.zeros(nb))
    Minv = np.linalg.inv(M)
    body = np.zeros((nb, 2))
    for b, (Jv, Jw) in enumerate(jac):
        if b == 0 and not spec.floating:
            continue
        body[b, 0] = np.trace(Jv @ Minv @ Jv.T) / 3.0
        body[b, 1] = np.trace(Jw @ Minv @ Jw.T) / 3.0
    dof = np.zeros(nb)
    for b in range(1, nb):
        dof[b] = Minv[nbase + b - 1, nbase + b - 1]
    return body, dof


# -- controls ----------------------------------------------------------------------------------
def _ctrl_range(act):
    if act["type"] == enums.ACT_MOTOR:
        return min(act["lo"], act["hi"]), max(act["lo"], act["hi"])
    if act["type"] == enums.ACT_VELOCITY:
        return -act["scale"], act["scale"]
    if act["type"] == enums.ACT_POSITION and act["scale"] == 0.0:       # u*hi for u > 0, -u*lo for u < 0
        lo, hi = act["lo"], act["hi"]
        return min(lo, hi, 0.0), max(lo, hi, 0.0)
    return act["lo"], act["hi"]


def command_to_ctrl(spec, u):
    """Our motor commands u (..., n_motors), clipped to [-1, 1], as MuJoCo ctrl (target rates or angles)."""
    u = np.clip(np.asarray(u, float), -1.0, 1.0)
    out = np.zeros(u.shape)
    for i, b in enumerate(spec.motors):
        a = spec.segments[b].actuator
        ui = u[..., i]
        if a["type"] == enums.ACT_VELOCITY:
            out[..., i] = a["scale"] * ui
        elif a["type"] == enums.ACT_POSITION and a["scale"] == 0.0:
            out[..., i] = np.where(ui > 0.0, ui * a["hi"], -ui * a["lo"])
        else:
            out[..., i] = (a["hi"] + a["lo"]) / 2 + ui * (a["hi"] - a["lo"]) / 2
    return out


def start_ctrl(spec):
    return command_to_ctrl(spec, np.zeros(len(spec.motors)))


# -- writing -----------------------------------------------------------------------------------
def _f(x):
    """Shortest text that reads back as the same double."""
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r


def _v(a):
    return " ".join(_f(x) for x in np.ravel(a))


def _quat(R, what):
    R = np.asarray(R, float)
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise BodyError(f"{what}: rot must be a rotation matrix")
    t = np.trace(R)                       # Shepperd: divide by the largest of 4 w^2, 4 x^2, 4 y^2, 4 z^2
    k = int(np.argmax([t, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        r = np.sqrt(1.0 + t) * 2
        q = np.array([r / 4, (R[2, 1] - R[1, 2]) / r, (R[0, 2] - R[2, 0]) / r, (R[1, 0] - R[0, 1]) / r])
    elif k == 1:
        r = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = np.array([(R[2, 1] - R[1, 2]) / r, r / 4, (R[0, 1] + R[1, 0]) / r, (R[0, 2] + R[2, 0]) / r])
    elif k == 2:
        r = np.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2]) * 2
        q = np.array([(R[0, 2] - R[2, 0]) / r, (R[0, 1] + R[1, 0]) / r, r / 4, (R[1, 2] + R[2, 1]) / r])
    else:
        r = np.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2]) * 2
        q = np.array([(R[1, 0] - R[0, 1]) / r, (R[0, 2] + R[2, 0]) / r, (R[1, 2] + R[2, 1]) / r, r / 4])
    if q[0] < 0:
        q = -q
    return q / np.linalg.norm(q)


def _solref(K, Bd, h):
    """solref of a_ref = -Bd v - K r: (values, softened). Positive (timeconst, dampratio) =
    (2/Bd, Bd/(2 sqrt K)) where both are > 0; where that timeconst is below 2 h (what MuJoCo's
    refsafe would clamp, keeping the damping ratio), timeconst 2 h and dampratio min(ratio, 1):
    the stiffest stable reference. Else the direct (-K, -Bd) format."""
    if K > 0 and Bd > 0:
        tc, zeta = 2.0 / Bd, Bd / (2.0 * np.sqrt(K))
        if tc < 2.0 * h:
            return (2.0 * h, min(zeta, 1.0)), True
        return (tc, zeta), False
    return (-K, -Bd), False


def export(body, params=None, *, contact_impedance: float = CONTACT_IMPEDANCE) -> str:
    """MJCF text of `body` (a name for taichi_so.bodies.get, or a body object) with `params`
    (scalars: body and run parameters). `contact_impedance`: MuJoCo's constant contact impedance
    d (solimp) in [1e-4, 0.9999]; 0.9 (default) is MuJoCo's usual stiff, robust regime, small d
    (0.01) makes the contacts our penalty law (see the module docstring)."""
    if not (isinstance(contact_impedance, (int, float)) and 1e-4 <= contact_impedance <= 0.9999):
        raise ParamError(f"mjcf.export: contact_impedance must be a number in [0.0001, 0.9999], got {contact_impedance!r}")
    body, p, spec = describe(body, params)
    segs = spec.segments
    nb = len(segs)
    name = body.NAME
    source = f"body '{name}'"
    h = p["dt"] / p["substeps"]
    ground = B.Material(roughness=p["ground_roughness"], slip=p["ground_slip"],
                        hardness=p["ground_hardness"], elasticity=p["ground_elasticity"])
    for s in segs:
        m, I = _inertial(s)
        ev = np.sort(np.linalg.eigvalsh(I))
        if ev[0] + ev[1] < ev[2] * (1.0 - 1e-9):
            raise BodyError(f"{source}: segment '{s.name}': principal inertias {ev[0]:.4g}, {ev[1]:.4g}, "
                            f"{ev[2]:.4g} violate a + b >= c (no rigid body has them); MuJoCo rejects them")
    body_iw, dof_iw = invweights(spec)
    children = [[] for _ in range(nb)]
    for b in range(1, nb):
        children[segs[b].parent].append(b)
    contacts_of = [[] for _ in range(nb)]
    for i, c in enumerate(spec.contacts):
        contacts_of[c[0]].append(i)

    notes = []
    soft = []
    lines = []
    joint_order = []          # depth-first, as MuJoCo numbers them

    lim_on = p["limit_k"] > 0 or p["limit_c"] > 0

    def joint_xml(b, ind):
        s = segs[b]
        attrs = [f'name="{s.name}"', 'type="hinge"' if s.joint == enums.JOINT_REVOLUTE else 'type="slide"',
                 f'axis="{_v(s.axis)}"']
        if s.armature > 0:
            attrs.append(f'armature="{_f(s.armature)}"')
        k, c, q_rest = s.spring
        if k != 0.0 or c != 0.0:
            attrs += [f'stiffness="{_f(k)}"', f'damping="{_f(c)}"', f'springref="{_f(q_rest)}"']
        if s.limit is not None:
            attrs.append(f'range="{_f(s.limit[0])} {_f(s.limit[1])}"')
            if lim_on:
                inert = 1.0 / dof_iw[b]
                ref, softened = _solref(p["limit_k"] / inert, p["limit_c"] / inert, h)
                if softened:
                    soft.append(f"limit {s.name} (timeconst {2 * inert / p['limit_c']:.3g} s)")
                attrs += ['limited="true"', f'solreflimit="{_v(ref)}"', f'solimplimit="{_v(LIMIT_SOLIMP)}"']
            else:
                attrs.append('limited="false"')
        joint_order.append(b)
        return f'{ind}<joint {" ".join(attrs)}/>'

    def body_xml(b, depth):
        s = segs[b]
        ind = "  " * (depth + 2)
        pos, rot = s.anchor, s.rot
        lines.append(f'{ind}<body name="{s.name}" pos="{_v(pos)}" quat="{_v(_quat(rot, f"{source}: segment {s.name!r}"))}">')
        if b == 0:
            if spec.floating:
                lines.append(f'{ind}  <freejoint name="{s.name}"/>')
        else:
            lines.append(joint_xml(b, ind + "  "))
        m, I = _inertial(s)
        if s.mass <= 0 or not np.allclose(I, s.inertia, rtol=0, atol=0):
            lines.append(f'{ind}  <!-- placeholder: ours is mass {s.mass:g} kg; MuJoCo needs a positive mass and '
                         f'inertia ({PLACEHOLDER_MASS:g} kg, principal inertias >= {PLACEHOLDER_INERTIA:g}) -->')
        full = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        lines.append(f'{ind}  <inertial pos="{_v(s.com)}" mass="{_f(m)}" fullinertia="{_v(full)}"/>')
        for i in contacts_of[b]:
            _, cpos, r, mat = spec.contacts[i]
            mu = B.contact_params(mat, ground)[2]
            if r < MIN_RADIUS:
                lines.append(f'{ind}  <!-- contact {i}: radius {r:g} -> {MIN_RADIUS:g} m (MuJoCo spheres need r > 0) -->')
            lines.append(f'{ind}  <geom name="contact{i}" type="sphere" size="{_f(max(r, MIN_RADIUS))}" '
                         f'pos="{_v(cpos)}" contype="0" conaffinity="0" '
                         f'friction="{_f(mu)} {_f(TORSION_FRICTION)} {_f(ROLLING_FRICTION)}" rgba="0.3 0.5 0.8 0.5"/>')
        for r_i, rope in enumerate(spec.ropes):
            if rope["segment"] == b and (rope["k"] > 0 or rope["c"] > 0):
                lines.append(f'{ind}  <site name="rope{r_i}_point" pos="{_v(rope["point"])}" size="0.01"/>')
        for c in children[b]:
            body_xml(c, depth + 1)
        lines.append(f"{ind}</body>")

    # world: ground, rope anchors, the tree
    world = []
    world.append('    <!-- ground: our contacts push from contact_layer below z = 0, so the plane sits there -->')
    world.append(f'    <geom name="ground" type="plane" size="0 0 1" pos="0 0 {_f(-p["contact_layer"])}" '
                 f'contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>')
    tendons = []
    for r_i, rope in enumerate(spec.ropes):
        if not (rope["k"] > 0 or rope["c"] > 0):
            notes.append(f"rope {r_i}: k = c = 0, left out")
            continue
        dims = np.asarray(rope["dims"], float) != 0
        anchor, rest = np.array(rope["anchor"], float), rope["rest"]
        if dims.sum() == 1:
            axis = int(np.nonzero(dims)[0][0])
            R0, p0 = _poses(spec, np.array([s.q0 for s in segs]))
            x0 = p0[rope["segment"]] + R0[rope["segment"]] @ rope["point"]
            sign = 1.0 if anchor[axis] >= x0[axis] else -1.0
            anchor[axis] += sign * FAR_ANCHOR
            rest += FAR_ANCHOR
            world.append(f'    <!-- rope {r_i} acts along world axis {"xyz"[axis]} only: its anchor is moved '
                         f'{FAR_ANCHOR:g} m further along it and the rest length grows by as much (axial force '
                         f'exact; cross pull k*(distance to the anchor)/{FAR_ANCHOR:g} per m) -->')
        elif dims.sum() == 2:
            world.append(f'    <!-- rope {r_i}: a two-axis mask is not representable; the tendon pulls in all '
                         f'three axes -->')
        world.append(f'    <site name="rope{r_i}_anchor" pos="{_v(anchor)}" size="0.02"/>')
        tendons.append(f'    <spatial name="rope{r_i}" stiffness="{_f(rope["k"])}" damping="{_f(rope["c"])}" '
                       f'springlength="0 {_f(rest)}" width="0.005">\n'
                       f'      <site site="rope{r_i}_anchor"/>\n      <site site="rope{r_i}_point"/>\n'
                       f'    </spatial>')
    body_xml(0, 0)

    # contact pairs
    pairs = []
    welded = {0} if not spec.floating else set()
    for i, (b, cpos, r, mat) in enumerate(spec.contacts):
        if b in welded:
            notes.append(f"contact {i} is on the fixed base: sphere only, no pair")
            continue
        k, c, mu, slip = B.contact_params(mat, ground)
        m_c = 1.0 / body_iw[b, 0]
        ref, softened = _solref(k / m_c, c / m_c, h)
        slip_eff = max(slip, p["slip_min"])
        tc_f = 2.0 * slip_eff * m_c
        if softened:
            soft.append(f"contact{i} normal (timeconst {2 * m_c / c:.3g} s)")
        if tc_f < 2 * h:
            soft.append(f"contact{i} friction (timeconst {tc_f:.3g} s)")
            tc_f = 2 * h
        d = float(contact_impedance)
        pairs.append(f'    <pair name="pair{i}" geom1="contact{i}" geom2="ground" condim="3" '
                     f'friction="{_f(mu)} {_f(mu)} {_f(TORSION_FRICTION)} {_f(ROLLING_FRICTION)} {_f(ROLLING_FRICTION)}" '
                     f'solref="{_v(ref)}" solreffriction="{_f(tc_f)} 1" solimp="{_f(d)} {_f(d)} 0.001 0.5 2"/>')

    acts = []
    for i, b in enumerate(spec.motors):
        a = segs[b].actuator
        lo, hi = _ctrl_range(a)
        cap = a["cap"]
        common = f'name="{spec.motor_names[i]}" joint="{segs[b].name}" ctrlrange="{_f(lo)} {_f(hi)}"' + \
                 (f' forcerange="{_f(-cap)} {_f(cap)}"' if np.isfinite(cap) else ' forcelimited="false"')
        if a["type"] == enums.ACT_MOTOR:
            acts.append(f'    <general {common} gainprm="1" biastype="affine" biasprm="0 0 {_f(-a["damp"])}"/>')
        elif a["type"] == enums.ACT_VELOCITY:
            acts.append(f'    <velocity {common} kv="{_f(a["gain"])}"/>')
        elif a["type"] == enums.ACT_POSITION:
            if a["ki"] != 0.0:
                acts.append(f'    <!-- {spec.motor_names[i]}: the integral term ki = {a["ki"]:g} is dropped -->')
            acts.append(f'    <position {common} kp="{_f(a["gain"])}" kv="{_f(a["damp"])}"/>')
        else:
            acts.append(f'    <!-- {spec.motor_names[i]}: velocity-controlled servo (desired rate vmax/2 e through a '
                        f'damper of gain {a["gain"]:g}) as a PD servo kp = gain vmax/2, kv = gain; the cap is the '
                        f'constant power (tanh shaping dropped) -->')
            acts.append(f'    <position {common} kp="{_f(a["gain"] * a["vmax"] / 2)}" kv="{_f(a["gain"])}"/>')

    q0 = np.array([s.q0 for s in segs])
    qpos = []
    if spec.floating:
        qpos += list(segs[0].anchor) + list(_quat(segs[0].rot, source))
    qpos += [q0[b] for b in joint_order]
    key = f'    <key name="start" qpos="{_v(qpos)}"' + (f' ctrl="{_v(start_ctrl(spec))}"' if spec.motors else "") + "/>"

    out = [f'<mujoco model="{name}">',
           f'  <!-- exported by taichi_so.mjcf from {source}; approximations: see the taichi_so.mjcf docstring -->']
    params_note = ", ".join(f"{k}={p[k]:g}" for k in sorted(p) if k in body.PARAMS or k in RUN_PARAMS)
    out.append(f"  <!-- parameters: {params_note} -->")
    out.append('  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>')
    out.append(f'  <option timestep="{_f(h)}" gravity="0 0 {_f(p["gravity"])}" integrator="implicitfast" '
               f'cone="elliptic"/>')
    out.append(f'  <!-- contacts: impedance d = {contact_impedance:g}, solref from our k, c and m_c = '
               f'1/body_invweight0; solreffriction from 1/max(slip, slip_min) -->')
    if soft:
        out.append("  <!-- our time constant below 2 timestep, exported as timeconst 2 timestep, dampratio <= 1 "
                   "(softer than ours): " + "; ".join(soft) + " -->")
    for n in notes:
        out.append(f"  <!-- {n} -->")
    out.append("  <worldbody>")
    out += world
    out += lines
    out.append("  </worldbody>")
    if pairs:
        out += ["  <contact>"] + pairs + ["  </contact>"]
    if tendons:
        out += ["  <tendon>"] + tendons + ["  </tendon>"]
    if acts:
        out += ["  <actuator>"] + acts + ["  </actuator>"]
    out += ["  <keyframe>", key, "  </keyframe>", "</mujoco>"]
    return "\n".join(out) + "\n"


# =============================================================================================
# MJCF load: a MuJoCo model as a taichi-so body (docs/mjcf.md)
# =============================================================================================
#
#     ant = load("ant.xml")                        # a body object: Simulation(ant, ...), sweep, gym, ...
#     sim = Simulation(ant, envs=16, controller="dep")
#
# MuJoCo's own compiler reads the file (defaults, childclass, inertiafromgeom, fromto, includes,
# angle units, eulerseq); the compiled mjModel at qpos0 is converted into one BodyBuilder
# description. The engine never calls MuJoCo. What is converted, and how:
#   * Bodies -> segments. A body with n joints is a chain of n segments (the first n - 1
#     massless, the last carries the body); a ball joint is three hinges about the body's x, y and
#     z axes through massless links; a body without joints is welded into its parent's segment
#     (mass, centre of mass and inertia composed, geoms carried over). The floating base is the
#     one world child with a free joint; otherwise the base is the fixed "fixed_base" segment and every
#     world child with joints hangs from it (planar robots: their root slides and hinge).
#   * Frames: every segment frame has its origin at its joint (MuJoCo's xanchor at qpos0) and is
#     parallel to the base frame at q = 0 (the root body's frame; the world for a fixed base), so
#     that a reflection of the base frame is a reflection of every segment frame. Our q = MuJoCo's
#     qpos - qpos0 (joint ref); ranges, springref and position targets are shifted by qpos0.
#   * The ground plane (a horizontal plane on the world that the robot's geoms collide with) is our
#     ground: the world is shifted down by the plane's height, so that it lies at z = 0.
#   * Contacts: MuJoCo's own collision filter (contype/conaffinity, parent filter, exclude, pair)
#     decides which geoms touch the ground. Spheres are one contact sphere, capsules their two end
#     spheres, boxes their 8 corners, each grown by the distance at which MuJoCo's contact force
#     sets in (its includemargin, read off the compiled model: MuJoCo 4.2 sums the two geoms'
#     margins); friction mu = MuJoCo's mixed sliding friction (condim 1: 0). The contact law is
#     ours, scaled by the robot's weight W = M 9.81 (M its mass): per contact sphere a spring
#     k = hardness W, a damper c = 2 (1 - elasticity) sqrt(k M) and regularised Coulomb friction
#     with slip = slip / W (body parameters hardness [1/m], elasticity, slip [m/s]).
#   * Actuators: force = gain ctrl + b0 + b1 length + b2 velocity (MuJoCo's motor, position,
#     velocity and general with fixed gain and affine bias), length = gear q, joint torque =
#     gear force; the motor command u in [-1, 1] is ctrl over ctrlrange (u = 0: its middle).
#     With a position term (b1 < 0) a PD servo toward its target; else a force motor minus an
#     implicit damper (-b2 gear^2). forcerange (symmetric) -> the torque cap gear * force limit.
#   * Sensors: the joint positions of the actuated joints (sensors="joints": of every joint),
#     2 (q - lo) / (hi - lo) - 1 over the joint's range (unlimited hinges q / pi, slides q);
#     velocities=True appends their rates times velocity_scale.
#   * Mirror maps: detected as the reflection of the base frame ('y': y -> -y, 'x') that maps
#     every segment onto one of equal mass, inertia, centre of mass, joint position and axis
#     (relative 1e-9); or declared by names (mirror="names": left/right, _l/_r, l_/r_). Numbers
#     that mirror within that tolerance are made exact mirrors (averaged); the compiler then checks
#     the map exactly, as for every body (a model that is not symmetric keeps the reason in
#     Model.mirror_errors).
# Not supported (one-line error naming the element and its line; ignore_unsupported=True drops
# each one and lists it in body.dropped and a warning): meshes, cylinders, ellipsoids, height
# fields as contact shapes; contacts between the robot's own geoms or with world geoms other
# than the ground plane; tilted planes; active tendons; equality constraints; fluid forces;
# joint friction loss; damping or armature on a free joint; ball-joint limits; actuators other
# than the above (dynamics, non-joint transmissions, asymmetric force ranges); gravity off the z
# axis; mocap bodies; gravity compensation; plugins; flexes; the override flag. Tendons without
# stiffness, damping, limit, friction or actuator have no effect and are dropped with a note.

LOAD_HARDNESS = 1000.0       # [1/m]: a robot resting on one contact sphere sinks 1 mm
LOAD_ELASTICITY = 0.0        # critically damped for the whole robot on one sphere (MuJoCo: dampratio 1)
LOAD_SLIP = 0.01             # [m/s] creep under a tangential load of the robot's weight
WEIGHT_G = 9.81              # the weight that scales the contact law (independent of the run's gravity)
MASSLESS_ARMATURE = 1e-9     # [kg m^2] for a massless link whose MuJoCo joint has no armature
MIRROR_RTOL = 1e-9
_PROBE_MARGIN = 1e4          # every pair MuJoCo's filter lets through touches at this margin
_PROBE_LIFT = 1e3            # [m] the robot lowered so that every ground pair is in contact
_SENSOR_CHOICES = ("actuated", "joints")
_MIRROR_CHOICES = ("auto", "names", "none")


def _no_midphase(mj, pm):
    """Turn MuJoCo's collision midphase off in a probe copy (every geom pair of two bodies is tested)."""
    bit = getattr(mj.mjtDisableBit, "mjDSBL_MIDPHASE", None)
    if bit is not None:
        pm.opt.disableflags |= int(bit)


class MJCFError(BodyError):
    """An MJCF file that cannot be loaded as a taichi-so body (one line: file, line, element, why)."""


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise MJCFError('taichi_so.mjcf.load reads MJCF with MuJoCo\'s compiler: pip install "taichi-so[mjcf]"') from None
    return mujoco


# -- a light scan of the XML for line numbers (MuJoCo's compiled model keeps none) ------------
class _Scan:
    """Elements of the file and its includes in document order: tag, attributes, file, line, the
    top-level section holding it and the <body> (preorder number in the worldbody, 0 = the
    worldbody) it sits in. Only used to name elements in messages; a file the scan cannot read
    gives messages without lines."""

    def __init__(self, path):
        self.elements = []
        self.bodies = [None]                  # preorder <body> elements; [0] = worldbody
        self._stack = []
        try:
            self._parse(path)
        except Exception:                     # noqa: BLE001 (the scan is best effort; MuJoCo has read the file)
            pass

    def _parse(self, path):
        import xml.parsers.expat

        with open(path, "rb") as f:
            data = f.read()
        p = xml.parsers.expat.ParserCreate()
        base = os.path.dirname(path)

        def start(tag, attrs):
            stack = self._stack
            section = stack[1]["tag"] if len(stack) > 1 else (stack[0]["tag"] if stack else tag)
            if tag == "mujoco" and stack:          # the root of an included file: transparent
                stack.append(dict(tag="include-root", transparent=True))
                return
            el = dict(tag=tag, attrs=dict(attrs), file=path, line=p.CurrentLineNumber, section=None,
                      body=self._body_of(stack))
            real = [s for s in stack if not s.get("transparent")]
            el["section"] = real[1]["tag"] if len(real) > 1 else (real[0]["tag"] if real else tag)
            if len(real) == 1:
                el["section"] = tag
            el["parent"] = real[-1] if real else None
            if tag == "body" and el["section"] == "worldbody":
                el["body_index"] = len(self.bodies)
                self.bodies.append(el)
            if tag == "worldbody":
                el["body_index"] = 0
                self.bodies[0] = el
            del section
            self.elements.append(el)
            stack.append(el)
            if tag == "include" and "file" in attrs:
                inc = os.path.join(base, attrs["file"])
                self._parse(inc)

        def end(tag):
            self._stack.pop()

        p.StartElementHandler, p.EndElementHandler = start, end
        p.Parse(data, True)

    @staticmethod
    def _body_of(stack):
        for s in reversed(stack):
            if s.get("tag") in ("body", "worldbody") and "body_index" in s:
                return s["body_index"]
        return None

    def in_section(self, section, tags=None):
        return [e for e in self.elements if e["section"] == section and (tags is None or e["tag"] in tags)
                and e["parent"] is not None and e["parent"]["tag"] == section]

    def of_body(self, tags):
        """{body index: [elements with a tag in `tags` directly in that body (frames included)]}"""
        out = {}
        for e in self.elements:
            if e["tag"] in tags and e["section"] == "worldbody" and e["body"] is not None:
                out.setdefault(e["body"], []).append(e)
        return out


def _where(el, fallback):
    if el is None:
        return fallback
    name = el["attrs"].get("name")
    what = f'<{el["tag"]}' + (f' name="{name}"' if name else "") + ">"
    return f'{el["file"]}:{el["line"]}: {what}'


# -- the loaded body ---------------------------------------------------------------------------
class _Seg:
    """One segment of the conversion, in base-frame coordinates (absolute points)."""

    def __init__(self, name, parent, joint, axis, origin):
        self.name, self.parent, self.joint = name, parent, joint       # joint: None (base), 'revolute', 'prismatic'
        self.axis = np.zeros(3) if axis is None else np.asarray(axis, float)
        self.origin = np.asarray(origin, float)
        self.mass, self.com, self.inertia = 0.0, np.asarray(origin, float).copy(), np.zeros((3, 3))
        self.armature = self.damping = self.stiffness = self.springref = 0.0
        self.limit = None                 # ours (q = qpos - qpos0), margin included
        self.range = None                 # ours, without the margin (for the sensor scaling)
        self.qpos0 = 0.0
        self.mj_joint, self.mj_component = None, 0
        self.bodies = []                  # MuJoCo body ids carried (composite)
        self.contacts = []                # [pos (base frame), radius, mu]
        self.shapes = []                  # (kind, a, b, r), base-frame points
        self.actuator = None
        self.children = []

    def add_inertial(self, m, c, inertia):
        if m <= 0:
            return
        M = self.mass + m
        com = (self.mass * self.com + m * c) / M
        Inew = np.zeros((3, 3))
        for mm, cc, II in ((self.mass, self.com, self.inertia), (m, c, inertia)):
            d = cc - com
            Inew += II + mm * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        self.mass, self.com, self.inertia = M, com, 0.5 * (Inew + Inew.T)


class MJCFBody:
    """A MuJoCo model as a taichi-so body (NAME, DOC, PARAMS, RUN_DEFAULTS, build(p, b)),
    made by `load`. Besides: `source` (the file), `dropped` (unsupported elements left out, with
    ignore_unsupported=True), `notes` (tendons without effect and other remarks), `mirror_pairs`
    (plane -> segment name pairs), `segment_bodies` (segment -> MuJoCo body names it carries;
    `segment_body_ids`: their ids),
    `joint_segment` (MuJoCo joint name -> (segment, component) of its dof), `motor_actuators`
    (MuJoCo actuator names in motor order), `qpos0`, `plane_z`; `state_from_mujoco` and
    `mujoco_from_state` map states between the two."""

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def build(self, p, b):
        segs = self._segs
        ms = p["mass_scale"]
        scale = {s.name: ms * p.get(f"mass_{_pname(s.name)}", 1.0) for s in segs}
        M = sum(s.mass * scale[s.name] for s in segs if not (s.parent is None and not self.floating))
        W = M * WEIGHT_G
        k = p["hardness"] * W
        c = 2.0 * (1.0 - p["elasticity"]) * np.sqrt(k * M)
        slip = p["slip"] / W if W > 0 else 0.0
        for s in segs:
            f = scale[s.name]
            mass, inertia, com = s.mass * f, s.inertia * f, s.com - s.origin
            if s.parent is None:
                if self.floating:
                    b.base(s.name, mass=mass, inertia=inertia, com=com, pos=self.base_pos, rot=self.base_rot)
                else:
                    b.base(s.name, mass=1.0, inertia=np.eye(3), pos=self.base_pos, rot=self.base_rot, floating=False)
                continue
            arm = s.armature * p["armature_scale"]
            if s.mass == 0 and s.joint == "revolute" and arm <= 0:
                arm = MASSLESS_ARMATURE
            spring = (s.stiffness * p["stiffness_scale"], s.damping * p["damping_scale"], s.springref)
            b.link(s.name, segs[s.parent].name, joint=s.joint, axis=s.axis, anchor=s.origin - segs[s.parent].origin,
                   mass=mass, inertia=inertia, com=com, armature=arm, limit=s.limit, spring=spring)
        for s in segs:
            for pos, r, mu in s.contacts:
                mat = B.Material(roughness=mu, slip=slip, hardness=1.0, elasticity=0.0, k=k, c=c)
                b.sphere_contact(s.name, pos - s.origin, r, mat, visual=False)
            for kind, a, q, r in s.shapes:
                if kind == "sphere":
                    b.visual_sphere(s.name, a - s.origin, r)
                elif kind == "capsule":
                    b.visual_capsule(s.name, a - s.origin, q - s.origin, r)
                else:
                    b.visual_box(s.name, q, a - s.origin)
        for i in self._motor_order:
            s = segs[i]
            a = s.actuator
            G = p[f"gear_{a['param']}"]
            kp, kd = -G * G * a["b1"], -G * G * a["b2"]
            lo, hi = a["ctrl"]
            cc, cw = (lo + hi) / 2, (hi - lo) / 2
            ff0 = G * (a["gain"] * cc + a["b0"] + G * a["b1"] * s.qpos0)
            ff1 = G * a["gain"] * cw
            cap = abs(G) * a["force"] if np.isfinite(a["force"]) else np.inf
            if a["jnt_force"] is not None:
                cap = min(cap, a["jnt_force"])
            if kp > 0:
                center, half = ff0 / kp, ff1 / kp
                b.position_servo(s.name, center - half, center + half, kp=kp, kd=kd, cap=cap, centered=True)
            else:
                b.force_motor(s.name, ff0 - ff1, ff0 + ff1, cap=cap, damp=kd)
        for i, kind in self._sensor_order:
            s = segs[i]
            label = self._joint_label[i]
            if kind == "angle":
                if s.range is not None:
                    lo, hi = s.range
                    b.sensor(label, "joint_angle", s.name, scale=2.0 / (hi - lo), center=(hi + lo) / 2)
                else:
                    b.sensor(label, "joint_angle", s.name, scale=1.0 / np.pi if s.joint == "revolute" else 1.0)
            else:
                b.sensor(label + "_rate", "joint_rate", s.name, scale=self.velocity_scale)
        for plane, pairs in self.mirror_pairs.items():
            b.mirror(plane, pairs=pairs)

    # -- states in MuJoCo's coordinates ---------------------------------------------------------
    def state_from_mujoco(self, qpos, qvel=None):
        """(base_pos, base_quat, base_vel, q, qd) of one env (our conventions: base_vel =
        (omega, velocity of the base origin), world; q, qd per segment) from MuJoCo's qpos, qvel.
        A ball joint's quaternion becomes its three hinge angles (x, y, z in turn)."""
        nb = len(self._segs)
        qpos = np.asarray(qpos, float)
        qvel = np.zeros(self._nv) if qvel is None else np.asarray(qvel, float)
        q, qd = np.zeros(nb), np.zeros(nb)
        base_pos, base_quat, base_vel = np.array(self.base_pos, float), _rot_quat(self.base_rot), np.zeros(6)
        for j, (kind, qa, da, segs) in self._joints.items():
            if kind == "free":
                base_pos = qpos[qa:qa + 3] - np.array([0.0, 0.0, self.plane_z])
                base_quat = qpos[qa + 3:qa + 7] / np.linalg.norm(qpos[qa + 3:qa + 7])
                R = _quat_rot(base_quat)
                base_vel = np.concatenate([R @ qvel[da + 3:da + 6], qvel[da:da + 3]])
            elif kind == "ball":
                ang = _euler_xyz(_quat_rot(qpos[qa:qa + 4]))
                rates = np.linalg.solve(_euler_xyz_jacobian(ang), qvel[da:da + 3])
                for k, i in enumerate(segs):
                    q[i], qd[i] = ang[k], rates[k]
            else:
                q[segs[0]] = qpos[qa] - self._segs[segs[0]].qpos0
                qd[segs[0]] = qvel[da]
        return base_pos, base_quat, base_vel, q, qd

    def mujoco_from_state(self, base_pos, base_quat, base_vel, q, qd):
        """MuJoCo's (qpos, qvel) of one env's state; the inverse of state_from_mujoco."""
        qpos, qvel = np.zeros(self._nq), np.zeros(self._nv)
        for j, (kind, qa, da, segs) in self._joints.items():
            if kind == "free":
                qpos[qa:qa + 3] = np.asarray(base_pos, float) + np.array([0.0, 0.0, self.plane_z])
                qpos[qa + 3:qa + 7] = base_quat
                R = _quat_rot(np.asarray(base_quat, float))
                qvel[da:da + 3] = base_vel[3:6]
                qvel[da + 3:da + 6] = R.T @ np.asarray(base_vel[:3], float)
            elif kind == "ball":
                ang = np.array([q[i] for i in segs])
                qpos[qa:qa + 4] = _rot_quat(_rx(ang[0]) @ _ry(ang[1]) @ _rz(ang[2]))
                qvel[da:da + 3] = _euler_xyz_jacobian(ang) @ np.array([qd[i] for i in segs])
            else:
                qpos[qa] = q[segs[0]] + self._segs[segs[0]].qpos0
                qvel[da] = qd[segs[0]]
        return qpos, qvel


# -- small rotation helpers --------------------------------------------------------------------
def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _quat_rot(q):
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _rot_quat(R):
    return _quat(R, "rotation")


def _euler_xyz(R):
    """Angles (a, b, c) with R = Rx(a) Ry(b) Rz(c)."""
    b = np.arcsin(np.clip(R[0, 2], -1.0, 1.0))
    a = np.arctan2(-R[1, 2], R[2, 2])
    c = np.arctan2(-R[0, 1], R[0, 0])
    return np.array([a, b, c])


def _euler_xyz_jacobian(ang):
    """omega (in the final frame) = J @ (da, db, dc) for R = Rx(a) Ry(b) Rz(c)."""
    a, b, c = ang
    Rz_, Ry_ = _rz(c), _ry(b)
    return np.column_stack([Rz_.T @ Ry_.T @ np.array([1.0, 0, 0]), Rz_.T @ np.array([0, 1.0, 0]),
                            np.array([0, 0, 1.0])])


def _swap_side(name):
    """The mirror partner's name by the rule left/right, _l/_r, l_/r_ (any case); None if none applies."""
    import re

    for a, b in (("left", "right"), ("Left", "Right"), ("LEFT", "RIGHT")):
        if a in name:
            return name.replace(a, b)
        if b in name:
            return name.replace(b, a)
    swap = {"l": "r", "r": "l", "L": "R", "R": "L"}
    mt = re.match(r"^([lrLR])_", name)
    if mt:
        return swap[mt.group(1)] + name[1:]
    mt = re.search(r"_([lrLR])(?=$|_)", name)
    if mt:
        return name[:mt.start(1)] + swap[mt.group(1)] + name[mt.end(1):]
    return None


def _pname(name):
    """A MuJoCo name as part of a parameter name (letters, digits, _)."""
    import re

    return re.sub(r"\W", "_", name)


# -- the conversion ----------------------------------------------------------------------------
def load(path, ignore_unsupported=False, *, sensors="actuated", velocities=False, velocity_scale=0.1,
         mirror="auto", mirror_plane="y", substeps=None, name=None):
    """A MuJoCo model (MJCF file) as a taichi-so body: `Simulation(load("ant.xml"), ...)`.

    ignore_unsupported: drop what is not supported (listed in body.dropped and a warning)
        instead of raising a one-line MJCFError naming it (file:line).
    sensors: "actuated" (default: one sensor per motor, on its joint) or "joints" (every hinge
        and slide); joint positions scaled to [-1, 1] over their ranges. velocities: also the
        joint rates times velocity_scale.
    mirror: "auto" (detect the base frame's reflections 'y' and 'x' that map every segment onto
        one of equal mass and inertia), "names" (pairs by the names left/right, _l/_r, l_/r_, as
        plane `mirror_plane`) or "none".
    substeps: physics steps (of the model's timestep) per control step; default the number that
        makes the control period nearest 0.01 s (at least 1).
    name: the body's NAME (default: the path, plus the non-default options as ?key=value, so
        that `taichi_so.bodies.get(NAME)` loads the same body again, e.g. from a saved run)."""
    import warnings

    mujoco = _mujoco()
    path = os.fspath(path)
    if sensors not in _SENSOR_CHOICES:
        raise ParamError(f"mjcf.load: sensors must be one of {', '.join(_SENSOR_CHOICES)}, got {sensors!r}")
    if mirror is None:
        mirror = "none"
    if mirror not in _MIRROR_CHOICES:
        raise ParamError(f"mjcf.load: mirror must be one of {', '.join(_MIRROR_CHOICES)}, got {mirror!r}")
    if mirror_plane not in ("x", "y"):
        raise ParamError(f"mjcf.load: mirror_plane must be 'x' or 'y', got {mirror_plane!r}")
    if not (isinstance(velocity_scale, (int, float)) and np.isfinite(velocity_scale) and velocity_scale > 0):
        raise ParamError(f"mjcf.load: velocity_scale must be a positive number, got {velocity_scale!r}")
    if substeps is not None and not (isinstance(substeps, (int, np.integer)) and 1 <= substeps <= 1000):
        raise ParamError(f"mjcf.load: substeps must be an integer in [1, 1000], got {substeps!r}")
    if not os.path.isfile(path):
        raise MJCFError(f"{path}: no such file")
    try:
        m = mujoco.MjModel.from_xml_path(path)
    except Exception as err:      # noqa: BLE001 (MuJoCo raises ValueError, sometimes others)
        raise MJCFError(f"{path}: MuJoCo cannot compile it: {' '.join(str(err).split())}") from None
    conv = _Converter(mujoco, m, path, _Scan(path), sensors, bool(velocities), float(velocity_scale), mirror,
                      mirror_plane)
    conv.run()
    if conv.problems and not ignore_unsupported:
        first = conv.problems[0]
        more = f" ({len(conv.problems) - 1} more)" if len(conv.problems) > 1 else ""
        raise MJCFError(f"{first}{more}; ignore_unsupported=True drops what is not supported")
    options = dict(ignore_unsupported=bool(ignore_unsupported), sensors=sensors, velocities=bool(velocities),
                   velocity_scale=float(velocity_scale), mirror=mirror, mirror_plane=mirror_plane, substeps=substeps)
    if name is None:
        name = path + _options_query(options)
    body = conv.body(name, substeps)
    body.options = options
    if body.mirror_pairs:                     # what the compiler's exact checks say of the detected maps
        from .model import build_model
        from .params import resolve, tables_of

        try:
            model = build_model(body, resolve(dict(body.RUN_DEFAULTS), tables_of(body), 1), 1)
        except BodyError:
            model = None                      # (reported when a Simulation builds it)
        for plane, why in ({} if model is None else model.mirror_errors).items():
            reason = why.split(f"mirror '{plane}': ", 1)[-1]
            body.mirror_info[plane] = f"detected, but not an exact symmetry: {reason}"
            body.DOC = body.DOC.replace(f"  mirror '{plane}': declared", f"  mirror '{plane}': {body.mirror_info[plane]}")
    if conv.problems:
        body.dropped = list(conv.problems)
        warnings.warn(f"{path}: dropped {len(conv.problems)} unsupported element(s):\n  " + "\n  ".join(conv.problems),
                      stacklevel=2)
    return body


_DEFAULT_OPTIONS = dict(ignore_unsupported=False, sensors="actuated", velocities=False, velocity_scale=0.1,
                        mirror="auto", mirror_plane="y", substeps=None)


def _options_query(options):
    diff = [(k, v) for k, v in options.items() if _DEFAULT_OPTIONS[k] != v]
    if not diff:
        return ""
    return "?" + "&".join(f"{k}={int(v) if isinstance(v, bool) else v}" for k, v in diff)


def load_name(name):
    """The body of a NAME that `load` gave (a path ending in .xml, optionally ?key=value&...)."""
    path, _, query = str(name).partition("?")
    options = {}
    for item in filter(None, query.split("&")):
        k, _, v = item.partition("=")
        if k not in _DEFAULT_OPTIONS:
            raise ParamError(f"body '{name}': unknown load option '{k}'; allowed: {', '.join(_DEFAULT_OPTIONS)}")
        d = _DEFAULT_OPTIONS[k]
        try:
            options[k] = (bool(int(v)) if isinstance(d, bool) else float(v) if isinstance(d, float)
                          else int(v) if k == "substeps" else v)
        except ValueError:
            raise ParamError(f"body '{name}': load option {k}={v!r} is not valid") from None
    return load(path, name=str(name), **options)


class _Converter:
    def __init__(self, mujoco, m, path, scan, sensors, velocities, velocity_scale, mirror, mirror_plane):
        self.mj, self.m, self.path, self.scan = mujoco, m, path, scan
        self.sensor_mode, self.velocities, self.velocity_scale = sensors, velocities, velocity_scale
        self.mirror_mode, self.mirror_plane = mirror, mirror_plane
        self.problems, self.notes = [], []
        self._geom_el, self._joint_el, self._body_el = self._map_elements()

    # -- names and places -----------------------------------------------------------------------
    def _map_elements(self):
        m, mj = self.m, self.mj
        geoms, joints = {}, {}
        per_geom = self.scan.of_body(("geom",))
        per_joint = self.scan.of_body(("joint", "freejoint"))
        bodies = {i: el for i, el in enumerate(self.scan.bodies) if el is not None}
        ok = len(self.scan.bodies) == m.nbody
        if ok:
            for b in range(m.nbody):
                gs, js = per_geom.get(b, []), per_joint.get(b, [])
                if len(gs) != m.body_geomnum[b] or len(js) != m.body_jntnum[b]:
                    ok = False
                    break
                for k, el in enumerate(gs):
                    geoms[m.body_geomadr[b] + k] = el
                for k, el in enumerate(js):
                    joints[m.body_jntadr[b] + k] = el
        if not ok:                          # fall back to names
            geoms, joints, bodies = {}, {}, {}
            for kind, out, tags in ((mj.mjtObj.mjOBJ_GEOM, geoms, ("geom",)), (mj.mjtObj.mjOBJ_JOINT, joints,
                                                                            ("joint", "freejoint")),
                                    (mj.mjtObj.mjOBJ_BODY, bodies, ("body",))):
                n = {mj.mjtObj.mjOBJ_GEOM: m.ngeom, mj.mjtObj.mjOBJ_JOINT: m.njnt, mj.mjtObj.mjOBJ_BODY: m.nbody}[kind]
                for i in range(n):
                    nm = mj.mj_id2name(m, kind, i)
                    if nm:
                        el = [e for e in self.scan.elements if e["tag"] in tags and e["attrs"].get("name") == nm]
                        if el:
                            out[i] = el[0]
        return geoms, joints, bodies

    def name(self, kind, i, fallback):
        nm = self.mj.mj_id2name(self.m, kind, i)
        return nm if nm else fallback

    def where(self, what, i=None, tag=None):
        """'file:line: <tag name="...">' of a compiled element (what: geom, joint, body, actuator,
        tendon, equality, option)."""
        el = None
        if what == "geom":
            el = self._geom_el.get(i)
        elif what == "joint":
            el = self._joint_el.get(i)
        elif what == "body":
            el = self._body_el.get(i)
        elif what in ("actuator", "tendon", "equality", "contact"):
            els = self.scan.in_section(what)
            if what == "tendon":
                els = [e for e in els if e["tag"] in ("spatial", "fixed")]
            el = els[i] if i is not None and i < len(els) else None
        elif what == "option":
            els = [e for e in self.scan.elements if e["tag"] == (tag or "option")]
            el = els[0] if els else None
        return _where(el, f"{self.path}: {what}" + ("" if i is None else f" {i}"))

    def problem(self, where, what):
        self.problems.append(f"{where}: {what}")

    # -- the steps ------------------------------------------------------------------------------
    def run(self):
        mj, m = self.mj, self.m
        d = mj.MjData(m)
        d.qpos[:] = m.qpos0
        mj.mj_kinematics(m, d)
        self.d = d
        self._check_global()
        self._tree()
        self._contacts()
        self._actuators()
        self._sensors()
        self._mirror()
        self._order()

    def _check_global(self):
        mj, m = self.mj, self.m
        o = m.opt
        D = mj.mjtDisableBit
        self.disabled = {k: bool(o.disableflags & int(getattr(D, "mjDSBL_" + k))) for k in
                         ("CONSTRAINT", "CONTACT", "LIMIT", "SPRING", "DAMPER", "GRAVITY", "ACTUATION")}
        g = np.zeros(3) if self.disabled["GRAVITY"] else np.array(o.gravity, float)
        if abs(g[0]) > 0 or abs(g[1]) > 0:
            self.problem(self.where("option"), f"gravity {tuple(float(x) for x in g)} is not along z (our gravity "
                                               f"acts along world z only): its x, y parts are dropped")
        self.gravity = float(g[2])
        if o.density > 0 or o.viscosity > 0 or np.any(o.wind != 0):
            self.problem(self.where("option"), "fluid forces (density, viscosity, wind) are not supported")
        if o.enableflags & int(mj.mjtEnableBit.mjENBL_OVERRIDE):
            self.problem(self.where("option", tag="flag"), "the contact override flag is not supported")
        if m.nplugin:
            self.problem(f"{self.path}: plugin", "plugins are not supported")
        if getattr(m, "nflex", 0):
            self.problem(f"{self.path}: flex", "flexes (deformable bodies) are not supported")
        for i in range(m.neq):
            self.problem(self.where("equality", i), "equality constraints are not supported")
        for t in range(m.ntendon):
            active = (m.tendon_stiffness[t] != 0 or m.tendon_damping[t] != 0 or m.tendon_limited[t]
                      or m.tendon_frictionloss[t] != 0
                      or any(m.actuator_trntype[a] == mj.mjtTrn.mjTRN_TENDON and m.actuator_trnid[a, 0] == t
                             for a in range(m.nu)))
            if active:
                self.problem(self.where("tendon", t), "active tendons (stiffness, damping, limit, friction or an "
                                                      "actuator) are not supported")
            else:
                self.notes.append(f"{self.where('tendon', t)}: has no stiffness, damping, limit, friction or "
                                  f"actuator, so no effect: dropped")
        for b in range(1, m.nbody):
            if m.body_mocapid[b] >= 0:
                self.problem(self.where("body", b), "mocap bodies are not supported")
            if m.body_gravcomp[b] != 0:
                self.problem(self.where("body", b), "gravity compensation is not supported")
        if self.disabled["CONSTRAINT"]:
            self.disabled["CONTACT"] = self.disabled["LIMIT"] = True

    # the tree: segments in base-frame coordinates
    def _tree(self):
        mj, m, d = self.mj, self.m, self.d
        J = mj.mjtJoint
        weld, parent_of = m.body_weldid, m.body_parentid
        moving_roots = [b for b in range(1, m.nbody) if weld[b] != 0 and weld[parent_of[b]] == 0]
        free_roots = [b for b in moving_roots if m.body_jntnum[b] == 1 and m.jnt_type[m.body_jntadr[b]] == J.mjJNT_FREE]
        self.floating = len(moving_roots) == 1 and len(free_roots) == 1
        for j in range(m.njnt):
            if m.jnt_type[j] == J.mjJNT_FREE and not (self.floating and m.jnt_bodyid[j] == free_roots[0]):
                self.problem(self.where("joint", j), "a free joint is supported only as the one floating base "
                                                     "(the only moving body, its only joint)")
        self.plane_z = self._ground_height()
        if self.floating:
            root = free_roots[0]
            self.o0 = np.array(d.xpos[root], float)
            self.R0 = np.array(d.xmat[root], float).reshape(3, 3)
        else:
            root = 0
            self.o0, self.R0 = np.zeros(3), np.eye(3)
        self.root = root
        used = set()

        def unique(n):
            k, out = 1, n
            while out in used:
                k += 1
                out = f"{n}_{k}"
            used.add(out)
            return out

        base = _Seg(unique(self.name(mj.mjtObj.mjOBJ_BODY, root, f"body{root}") if root else "fixed_base"), None, None,
                    None, np.zeros(3))
        segs = [base]
        self.joint_segs = {}                  # MuJoCo joint -> (kind, [segment indices])
        if root:
            seg_of_body = {0: None, root: 0}
            self._carry(base, root)
            j = m.body_jntadr[root]
            self.joint_segs[j] = ("free", [0])
            da = m.jnt_dofadr[j]
            if m.dof_damping[da:da + 6].any() or m.dof_armature[da:da + 6].any():
                self.problem(self.where("joint", j), "damping or armature on the free joint is not supported")
        else:
            seg_of_body = {0: 0}
        for b in range(1, m.nbody):
            if b == root:
                continue
            if weld[b] == 0:                   # static: part of the world (scenery of a floating model)
                seg_of_body[b] = None if root else 0
                if not root:
                    self._carry(base, b, inertial=False)
                continue
            P = seg_of_body.get(parent_of[b])
            if P is None:
                if weld[parent_of[b]] == 0:
                    self.problem(self.where("body", b), "a second moving body is not supported with a floating base")
                seg_of_body[b] = None          # (below a body that was left out)
                continue
            dofs = []                  # (kind, axis world, anchor world, joint id, component)
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                t = m.jnt_type[j]
                if t == J.mjJNT_FREE:
                    continue                       # reported above
                anchor = np.array(d.xanchor[j], float)
                if t == J.mjJNT_BALL:
                    R = np.array(d.xmat[b], float).reshape(3, 3)
                    for k in range(3):
                        dofs.append(("revolute", R[:, k], anchor, j, k))
                    if m.jnt_limited[j]:
                        self.problem(self.where("joint", j), "a ball joint's range (a cone) is not supported")
                else:
                    dofs.append(("revolute" if t == J.mjJNT_HINGE else "prismatic", np.array(d.xaxis[j], float),
                                 anchor, j, 0))
            if not dofs:                       # welded to its parent
                seg_of_body[b] = P
                self._carry(segs[P], b)
                continue
            for n, (kind, axis, anchor, j, comp) in enumerate(dofs):
                jname = self.name(mj.mjtObj.mjOBJ_JOINT, j, f"joint{j}")
                if m.jnt_type[j] == J.mjJNT_BALL:
                    jname = f"{jname}_{'xyz'[comp]}"
                last = n == len(dofs) - 1
                sname = self.name(mj.mjtObj.mjOBJ_BODY, b, jname) if last else jname
                s = _Seg(unique(sname), P, kind, self.R0.T @ axis / np.linalg.norm(axis), self.R0.T @ (anchor - self.o0))
                self._joint(s, j, comp)
                segs[P].children.append(len(segs))
                segs.append(s)
                self.joint_segs.setdefault(j, ("ball" if m.jnt_type[j] == J.mjJNT_BALL else "hinge_slide", []))[1].append(
                    len(segs) - 1)
                P = len(segs) - 1
            seg_of_body[b] = P
            self._carry(segs[P], b)
        self.segs, self.seg_of_body = segs, seg_of_body
        if self.floating and segs[0].mass <= 0:
            self.problem(self.where("body", root), "the floating base has no mass")

    def _ground_height(self):
        """Height of the ground plane: the horizontal world plane(s) that robot geoms collide with."""
        self._probe_pairs()
        zs = sorted({round(float(self.d.geom_xpos[g][2]), 12) for g in self.ground_geoms})
        if len(zs) > 1:
            self.problem(self.where("geom", sorted(self.ground_geoms)[1]),
                         f"ground planes at different heights {zs} are not supported (one ground)")
        return zs[0] if zs else 0.0

    def _probe_pairs(self):
        """Which geom pairs MuJoCo's collision filter lets through (contype/conaffinity, parent
        filter, exclude, pairs): at a margin of 1e4 m every such pair is in contact at qpos0. The
        midphase is off: its bounding-volume tree of a body with several geoms tests their boxes
        without the margin, and would leave out the pairs of such bodies (Humanoid's torso, head
        and lower arms against the ground)."""
        mj = self.mj
        pm = mj.MjModel.from_xml_path(self.path)
        _no_midphase(mj, pm)
        pm.geom_margin[:] = _PROBE_MARGIN
        pm.geom_gap[:] = 0.0
        if pm.npair:
            pm.pair_margin[:] = _PROBE_MARGIN
            pm.pair_gap[:] = 0.0
        pd = mj.MjData(pm)
        pd.qpos[:] = pm.qpos0
        mj.mj_forward(pm, pd)
        full = pd.warning[int(mj.mjtWarning.mjWARN_CONTACTFULL)].number > 0
        pairs = {}
        for i in range(pd.ncon):
            c = pd.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            key = (min(g1, g2), max(g1, g2))
            pairs.setdefault(key, (float(c.friction[0]), int(c.dim)))
        m = self.m
        if full:                                # too many to list: every mask-compatible pair counts
            for g1 in range(m.ngeom):
                for g2 in range(g1 + 1, m.ngeom):
                    if m.body_weldid[m.geom_bodyid[g1]] != m.body_weldid[m.geom_bodyid[g2]] and (
                            m.geom_contype[g1] & m.geom_conaffinity[g2] or m.geom_contype[g2] & m.geom_conaffinity[g1]):
                        pairs.setdefault((g1, g2), (max(m.geom_friction[g1, 0], m.geom_friction[g2, 0]),
                                                    max(m.geom_condim[g1], m.geom_condim[g2])))
        PLANE = mj.mjtGeom.mjGEOM_PLANE
        static = lambda g: m.body_weldid[m.geom_bodyid[g]] == 0      # noqa: E731
        self.ground_geoms = set()
        self.ground_pairs = {}                  # robot geom -> (mu, condim, plane geom)
        self.other_pairs = {}                   # robot geom -> [other geoms]
        self.pairs = pairs
        disabled_contact = bool(m.opt.disableflags & (int(mj.mjtDisableBit.mjDSBL_CONTACT)
                                                     | int(mj.mjtDisableBit.mjDSBL_CONSTRAINT)))
        if disabled_contact:
            return
        for (g1, g2), (mu, dim) in pairs.items():
            for a, b in ((g1, g2), (g2, g1)):
                if static(a) and not static(b):
                    horizontal = np.allclose(np.array(self.d.geom_xmat[a]).reshape(3, 3)[:, 2], (0, 0, 1), atol=1e-12)
                    if m.geom_type[a] == PLANE and horizontal:
                        self.ground_geoms.add(a)
                        self.ground_pairs.setdefault(b, []).append((mu, dim, a))
                    else:
                        self.other_pairs.setdefault(b, []).append(a)
            if not static(g1) and not static(g2):
                self.other_pairs.setdefault(g1, []).append(g2)
                self.other_pairs.setdefault(g2, []).append(g1)

    def _ground_onsets(self):
        """(robot geom, plane) -> the distance at which MuJoCo's contact force sets in (its
        `includemargin`, the constraint's margin), read off the compiled model: the robot is
        lowered by _PROBE_LIFT, so every ground pair is in contact at qpos0. The rule is MuJoCo's
        and may change between versions (MuJoCo 4.2: the sum of the two geoms' margins, the gap
        not subtracted; a <pair> sets its own); where no contact shows, the caller falls back to
        the larger margin minus the larger gap."""
        mj = self.mj
        if not self.ground_pairs:
            return {}
        pm = mj.MjModel.from_xml_path(self.path)
        _no_midphase(mj, pm)
        pd = mj.MjData(pm)
        pd.qpos[:] = pm.qpos0
        for b in range(1, pm.nbody):
            if pm.body_parentid[b] == 0 and pm.body_weldid[b] != 0:     # a moving child of the world
                j = pm.body_jntadr[b]
                if pm.body_jntnum[b] and pm.jnt_type[j] == mj.mjtJoint.mjJNT_FREE:
                    pd.qpos[pm.jnt_qposadr[j] + 2] -= _PROBE_LIFT
                else:
                    pm.body_pos[b, 2] -= _PROBE_LIFT
        mj.mj_forward(pm, pd)
        onset = {}
        for i in range(pd.ncon):
            c = pd.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            for a, b in ((g1, g2), (g2, g1)):
                if a in self.ground_geoms:
                    onset.setdefault((b, a), float(c.includemargin))
        return onset

    def _world_geoms_only(self, b):
        """A static body of a floating model: its geoms are scenery (they may not touch the robot,
        checked with the contacts), nothing to carry."""

    def _joint(self, s, j, comp):
        m = self.m
        dof = m.jnt_dofadr[j] + comp
        s.mj_joint, s.mj_component = j, comp
        s.armature = float(m.dof_armature[dof])
        s.damping = 0.0 if self.disabled["DAMPER"] else float(m.dof_damping[dof])
        s.stiffness = 0.0 if self.disabled["SPRING"] else float(m.jnt_stiffness[j])
        if m.dof_frictionloss[dof] != 0:
            self.problem(self.where("joint", j), "joint friction loss (frictionloss) is not supported")
        if self.mj.mjtJoint(m.jnt_type[j]) == self.mj.mjtJoint.mjJNT_BALL:
            if comp == 0 and (s.armature or s.damping or s.stiffness):
                self.problem(self.where("joint", j), "armature, damping or stiffness on a ball joint is not supported "
                                                     "(MuJoCo applies it to the rotation; dropping keeps it on each "
                                                     "hinge of the x-y-z split)")
            s.qpos0 = 0.0
            s.springref = 0.0
            if s.stiffness and np.any(m.qpos_spring[m.jnt_qposadr[j]:m.jnt_qposadr[j] + 4] != (1, 0, 0, 0)):
                self.problem(self.where("joint", j), "a ball joint's springref other than the identity is not supported")
            return
        qa = m.jnt_qposadr[j]
        s.qpos0 = float(m.qpos0[qa])
        s.springref = float(m.qpos_spring[qa]) - s.qpos0
        if m.jnt_limited[j] and not self.disabled["LIMIT"]:
            lo, hi = (float(x) - s.qpos0 for x in m.jnt_range[j])
            s.range = (lo, hi)
            mg = float(m.jnt_margin[j])
            if hi - lo > 2 * mg:
                s.limit = (lo + mg, hi - mg)
        elif m.jnt_limited[j]:
            lo, hi = (float(x) - s.qpos0 for x in m.jnt_range[j])
            s.range = (lo, hi)

    def _carry(self, s, b, inertial=True):
        """Body b's inertia and geoms onto segment s (base-frame points)."""
        m, d, mj = self.m, self.d, self.mj
        R0, o0 = self.R0, self.o0
        if inertial and m.body_mass[b] > 0:
            Ri = R0.T @ np.array(d.ximat[b], float).reshape(3, 3)
            s.add_inertial(float(m.body_mass[b]), R0.T @ (np.array(d.xipos[b], float) - o0),
                           Ri @ np.diag(m.body_inertia[b]) @ Ri.T)
        if inertial:
            s.bodies.append(b)
        T = mj.mjtGeom
        for g in range(m.body_geomadr[b], m.body_geomadr[b] + m.body_geomnum[b]):
            t = m.geom_type[g]
            p = R0.T @ (np.array(d.geom_xpos[g], float) - o0)
            R = R0.T @ np.array(d.geom_xmat[g], float).reshape(3, 3)
            size = np.array(m.geom_size[g], float)
            if t == T.mjGEOM_SPHERE or t == T.mjGEOM_ELLIPSOID:
                s.shapes.append(("sphere", p, None, float(size[0] if t == T.mjGEOM_SPHERE else size.max())))
            elif t == T.mjGEOM_CAPSULE or t == T.mjGEOM_CYLINDER:
                half = size[1] if t == T.mjGEOM_CAPSULE else max(size[1] - size[0], 0.0)
                s.shapes.append(("capsule", p + R[:, 2] * half, p - R[:, 2] * half, float(size[0])))
            elif t == T.mjGEOM_BOX:
                Ra = np.abs(R)
                if np.allclose(Ra.max(axis=1), 1.0, atol=1e-12):        # axis-aligned in the segment frame
                    s.shapes.append(("box", p, np.abs(R) @ (2 * size), 0.0))
                else:                                                  # drawn as its 12 edges
                    rr = 0.05 * float(size.min())
                    for ax in range(3):
                        o1, o2 = [k for k in range(3) if k != ax]
                        for s1 in (1, -1):
                            for s2 in (1, -1):
                                off = R[:, o1] * size[o1] * s1 + R[:, o2] * size[o2] * s2
                                s.shapes.append(("capsule", p + off + R[:, ax] * size[ax], p + off - R[:, ax] * size[ax], rr))
            s.__dict__.setdefault("geoms", []).append(g)

    # contacts with the ground
    def _contacts(self):
        mj, m, d = self.mj, self.m, self.d
        T = mj.mjtGeom
        self.ngeom_contact = 0
        onset = self._ground_onsets()
        for g, others in sorted(self.other_pairs.items()):
            if self._seg_of_geom(g) is None:
                continue
            names = sorted({self.name(mj.mjtObj.mjOBJ_GEOM, o, f"geom{o}") for o in others})
            self.problem(self.where("geom", g), f"contacts with {len(names)} other geom(s) ({', '.join(names[:3])}"
                                                f"{', ...' if len(names) > 3 else ''}) are not supported (only with "
                                                f"the ground plane)")
        for g, rows in sorted(self.ground_pairs.items()):
            S = self._seg_of_geom(g)
            if S is None:
                continue
            mu, dim, plane = rows[0]
            t = int(m.geom_type[g])
            if t not in (int(T.mjGEOM_SPHERE), int(T.mjGEOM_CAPSULE), int(T.mjGEOM_BOX)):
                kind = {int(T.mjGEOM_MESH): "mesh", int(T.mjGEOM_CYLINDER): "cylinder", int(T.mjGEOM_ELLIPSOID):
                        "ellipsoid", int(T.mjGEOM_HFIELD): "height field"}.get(t, f"type {t}")
                self.problem(self.where("geom", g), f"{kind} geoms as contact shapes are not supported (sphere, "
                                                    f"capsule and box are)")
                continue
            if dim > 3:
                self.problem(self.where("geom", g), f"condim {dim} (torsional or rolling friction) is not supported "
                                                    f"(1 and 3 are)")
            mu = 0.0 if dim == 1 else mu
            margin = max(m.geom_margin[g], m.geom_margin[plane]) - max(m.geom_gap[g], m.geom_gap[plane])
            for i in range(m.npair):
                if {m.pair_geom1[i], m.pair_geom2[i]} == {g, plane}:
                    margin = m.pair_margin[i] - m.pair_gap[i]
                    mu = 0.0 if m.pair_dim[i] == 1 else float(m.pair_friction[i, 0])
            margin = float(onset.get((g, plane), margin))      # MuJoCo's own, where it has one
            p = self.R0.T @ (np.array(d.geom_xpos[g], float) - self.o0)
            R = self.R0.T @ np.array(d.geom_xmat[g], float).reshape(3, 3)
            size = np.array(m.geom_size[g], float)
            seg = self.segs[S]
            if t == T.mjGEOM_SPHERE:
                seg.contacts.append([p, size[0] + margin, mu])
            elif t == T.mjGEOM_CAPSULE:
                for sg in (1, -1):
                    seg.contacts.append([p + sg * R[:, 2] * size[1], size[0] + margin, mu])
            else:
                for sz in (1, -1):
                    for sx in (1, -1):
                        for sy in (1, -1):
                            seg.contacts.append([p + R @ (size * (sx, sy, sz)), max(margin, 0.0), mu])
            self.ngeom_contact += 1
        self.ncontained = 0
        for seg in self.segs:                   # spheres inside another of the same segment never lead
            keep = []
            for i, (p, r, mu) in enumerate(seg.contacts):
                inside = any(np.linalg.norm(p - q) + r <= rq and (r < rq or np.linalg.norm(p - q) > 0 or k < i)
                             for k, (q, rq, _) in enumerate(seg.contacts) if k != i)
                if not inside:
                    keep.append([p, r, mu])
            self.ncontained += len(seg.contacts) - len(keep)
            seg.contacts = keep

    def _seg_of_geom(self, g):
        return self.seg_of_body.get(int(self.m.geom_bodyid[g]))

    def _actuators(self):
        mj, m = self.mj, self.m
        self.motor_segs = []
        if self.disabled["ACTUATION"]:
            return
        for a in range(m.nu):
            where = self.where("actuator", a)
            trn, j = int(m.actuator_trntype[a]), int(m.actuator_trnid[a, 0])
            if trn not in (int(mj.mjtTrn.mjTRN_JOINT), int(mj.mjtTrn.mjTRN_JOINTINPARENT)):
                if trn != int(mj.mjtTrn.mjTRN_TENDON):        # tendon actuators: reported with the tendon
                    self.problem(where, "actuators on anything but a hinge or slide joint are not supported")
                continue
            if int(m.jnt_type[j]) not in (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE)):
                self.problem(where, "actuators on a ball or free joint are not supported")
                continue
            if m.actuator_dyntype[a] != mj.mjtDyn.mjDYN_NONE:
                self.problem(where, "actuator dynamics (dyntype, activation) are not supported")
                continue
            if m.actuator_gaintype[a] != mj.mjtGain.mjGAIN_FIXED or int(m.actuator_biastype[a]) not in (
                    int(mj.mjtBias.mjBIAS_NONE), int(mj.mjtBias.mjBIAS_AFFINE)):
                self.problem(where, "only fixed gains and affine biases are supported (motor, position, velocity, "
                                    "general)")
                continue
            segs = self.joint_segs.get(j, (None, []))[1]
            if not segs:
                continue
            S = segs[0]
            seg = self.segs[S]
            if seg.actuator is not None:
                self.problem(where, f"a second actuator on joint '{self.name(mj.mjtObj.mjOBJ_JOINT, j, str(j))}' is "
                                    f"not supported")
                continue
            gain = float(m.actuator_gainprm[a, 0])
            b0, b1, b2 = (float(x) for x in m.actuator_biasprm[a, :3]) if m.actuator_biastype[a] else (0.0, 0.0, 0.0)
            G = float(m.actuator_gear[a, 0])
            if b1 > 0 or b2 > 0:
                self.problem(where, "a bias that pushes away from its target (positive biasprm[1] or [2]) is not "
                                    "supported")
                continue
            if m.actuator_ctrllimited[a]:
                ctrl = tuple(float(x) for x in m.actuator_ctrlrange[a])
            else:
                ctrl = (-1.0, 1.0)
                self.notes.append(f"{where}: no ctrlrange: the motor command u in [-1, 1] is the control itself")
            force = np.inf
            if m.actuator_forcelimited[a]:
                flo, fhi = (float(x) for x in m.actuator_forcerange[a])
                if flo != -fhi:
                    self.problem(where, f"an asymmetric forcerange ({flo:g}, {fhi:g}) is not supported")
                    continue
                force = fhi
            jnt_force = None
            if m.jnt_actfrclimited[j]:
                flo, fhi = (float(x) for x in m.jnt_actfrcrange[j])
                if flo != -fhi:
                    self.problem(self.where("joint", j), f"an asymmetric actuatorfrcrange ({flo:g}, {fhi:g}) is not "
                                                         f"supported")
                    continue
                jnt_force = fhi
            name = self.name(mj.mjtObj.mjOBJ_ACTUATOR, a, self.name(mj.mjtObj.mjOBJ_JOINT, j, f"actuator{a}"))
            seg.actuator = dict(mj=a, name=name, gain=gain, b0=b0, b1=b1, b2=b2, gear=G, ctrl=ctrl, force=force,
                                jnt_force=jnt_force)
            self.motor_segs.append(S)
        # parameter names of the gears: unique
        seen = set()
        for S in self.motor_segs:
            a = self.segs[S].actuator
            p, k = _pname(a["name"]), 1
            while p in seen:
                k += 1
                p = f"{_pname(a['name'])}_{k}"
            seen.add(p)
            a["param"] = p

    def _sensors(self):
        if self.sensor_mode == "actuated":
            joints = list(self.motor_segs)
        else:
            joints = [i for i, s in enumerate(self.segs) if s.joint is not None]
        self.sensor_items = [(i, "angle") for i in joints]
        if self.velocities:
            self.sensor_items += [(i, "rate") for i in joints]

    # mirror maps
    def _mirror(self):
        self.partners = {}
        self.mirror_info = {}
        if self.mirror_mode == "none":
            return
        planes = ("y", "x") if self.mirror_mode == "auto" else (self.mirror_plane,)
        for plane in planes:
            if self.mirror_mode == "auto":
                part, why = self._detect(plane)
            else:
                part, why = self._by_names(plane)
            if part is None:
                self.mirror_info[plane] = why
                continue
            self._snap(plane, part)
            self.partners[plane] = part
            self.mirror_info[plane] = "declared"

    def _scales(self):
        segs = self.segs
        L = max([1e-3] + [float(np.abs(s.origin).max()) for s in segs] + [float(np.abs(s.com).max()) for s in segs])
        Mm = max([1e-12] + [s.mass for s in segs])
        I = max([1e-15] + [float(np.abs(s.inertia).max()) for s in segs])
        return L, Mm, I

    def _close(self, a, b, scale):
        return np.all(np.abs(np.asarray(a, float) - np.asarray(b, float)) <= MIRROR_RTOL * scale)

    def _seg_match(self, a, b, plane):
        """Do segments a and b look like mirror images (mass, inertia, com, joint place and axis)?"""
        M = MIRROR_DIAG[plane]
        L, Mm, I = self._scales()
        sa, sb = self.segs[a], self.segs[b]
        if sa.joint != sb.joint or len(sa.children) != len(sb.children):
            return False
        if not (self._close(sa.mass, sb.mass, Mm) and self._close(M * sa.com, sb.com, L)
                and self._close(np.outer(M, M) * sa.inertia, sb.inertia, I) and self._close(M * sa.origin, sb.origin, L)):
            return False
        if sa.joint is not None and not (self._close(M * sa.axis, sb.axis, 1.0) or self._close(-M * sa.axis, sb.axis, 1.0)):
            return False
        return True

    def _match_tree(self, a, b, plane):
        """{segment: partner} for the subtrees of a and b, or None."""
        if not self._seg_match(a, b, plane):
            return None
        out = {a: b, b: a}
        free = list(self.segs[b].children)
        for ca in self.segs[a].children:
            if ca in out:                      # (a == b: already the partner of an earlier child)
                continue
            for cb in free:
                sub = self._match_tree(ca, cb, plane)
                if sub is not None:
                    out.update(sub)
                    free.remove(cb)
                    if ca in free:
                        free.remove(ca)
                    break
            else:
                return None
        return out

    def _detect(self, plane):
        part = self._match_tree(0, 0, plane)
        if part is None:
            return None, f"no reflection of the base frame's {plane} axis maps every segment onto one of equal " \
                         f"mass, inertia, centre of mass and joint"
        return np.array([part[i] for i in range(len(self.segs))]), None

    def _by_names(self, plane):
        names = {s.name: i for i, s in enumerate(self.segs)}
        part = np.arange(len(self.segs))
        for i, s in enumerate(self.segs):
            other = _swap_side(s.name)
            if other is not None and other in names:
                part[i] = names[other]
        for i in range(len(part)):
            if part[part[i]] != i:
                return None, f"the name rule pairs '{self.segs[i].name}' inconsistently"
        if np.all(part == np.arange(len(part))):
            return None, "no segment names with left/right, _l/_r or l_/r_"
        return part, None

    def _snap(self, plane, part):
        """Make the numbers of mirror partners exact mirrors where they agree within MIRROR_RTOL
        (averaged, so that each stays as near its MuJoCo value)."""
        M = MIRROR_DIAG[plane]
        Mm = np.outer(M, M)
        L, Ms, I = self._scales()
        segs = self.segs
        done = set()
        for a in range(len(segs)):
            b = int(part[a])
            if (a, b) in done:
                continue
            done.add((a, b))
            done.add((b, a))
            sa, sb = segs[a], segs[b]

            def pair(xa, xb, T, scale):
                """(xa', xb') with xb' = T(xa') exactly, if xb ~ T(xa); else unchanged."""
                xa, xb = np.asarray(xa, float), np.asarray(xb, float)
                if not self._close(T(xa), xb, scale):
                    return xa, xb
                na = (xa + T(xb)) / 2
                return na, T(na)

            flipV = lambda v: M * v              # noqa: E731
            sa.mass, sb.mass = (float(x) for x in pair(sa.mass, sb.mass, lambda x: x, Ms))
            sa.com, sb.com = pair(sa.com, sb.com, flipV, L)
            sa.inertia, sb.inertia = pair(sa.inertia, sb.inertia, lambda x: Mm * x, I)
            sa.origin, sb.origin = pair(sa.origin, sb.origin, flipV, L)
            if sa.joint is not None:
                sg = 1.0 if self._close(M * sa.axis, sb.axis, 1.0) else -1.0
                sa.axis, sb.axis = pair(sa.axis, sb.axis, lambda v: sg * M * v, 1.0)
                js = (-1.0 if sg > 0 else 1.0) if sa.joint == "revolute" else sg     # the joint's mirror sign
                for attr in ("armature", "damping", "stiffness"):
                    va, vb = pair(getattr(sa, attr), getattr(sb, attr), lambda x: x, max(abs(getattr(sa, attr)), 1e-300))
                    setattr(sa, attr, float(va))
                    setattr(sb, attr, float(vb))
                va, vb = pair(sa.springref, sb.springref, lambda x: js * x, 1.0)
                sa.springref, sb.springref = float(va), float(vb)
                for attr in ("limit", "range"):
                    la, lb = getattr(sa, attr), getattr(sb, attr)
                    if la is not None and lb is not None:
                        T = (lambda v: v) if js > 0 else (lambda v: -v[::-1])
                        na, nb = pair(la, lb, T, 1.0)
                        setattr(sa, attr, (float(na[0]), float(na[1])))
                        setattr(sb, attr, (float(nb[0]), float(nb[1])))
            # contacts: partner by mirrored position
            ca, cb = sa.contacts, sb.contacts
            used = set()
            for i, c in enumerate(ca):
                if a == b and i in used:
                    continue
                for k, cc in enumerate(cb):
                    if k in used or (a == b and k < i):
                        continue
                    if self._close(M * c[0], cc[0], L) and self._close(c[1], cc[1], L) and c[2] == cc[2]:
                        used.add(k)
                        used.add(i) if a == b else None
                        npos, mpos = pair(c[0], cc[0], flipV, L)
                        r = (c[1] + cc[1]) / 2
                        c[0], cc[0], c[1], cc[1] = npos, mpos, r, r
                        break
            # shapes: mirrored for a symmetric picture (drawing only)
            if a != b and len(sa.shapes) == len(sb.shapes):
                for i, (kind, pa, qa, r) in enumerate(sa.shapes):
                    kb, pb, qb, rb = sb.shapes[i]
                    if kb == kind and self._close(M * pa, pb, L):
                        sb.shapes[i] = (kind, M * pa, qa if kind == "box" else (None if qa is None else M * qa), r)

    # orders: breadth-first with mirror partners adjacent; channels; contacts
    def _group(self):
        """Group elements (plane sequences) of the declared mirrors."""
        planes = list(self.partners)
        els = [()]
        for p in planes:
            els += [e + (p,) for e in els]
        return els

    def _apply(self, g, i):
        for p in g:
            i = int(self.partners[p][i])
        return i

    def _orbit_order(self, items, perms):
        """items (list) in an order whose pairwise sum tree every perm (dict item -> item) maps onto
        itself: orbits by size (4, 2, 1), each [p, P1 p, P2 p, P1 P2 p]; the given order if it already is."""
        n = len(items)
        pos = {x: k for k, x in enumerate(items)}
        if all(tree_is_mirror_closed([pos[P[x]] for x in items]) for P in perms):
            return list(items)
        seen, orbits = set(), []
        for x in items:
            if x in seen:
                continue
            orb = [x]
            for P in perms:
                orb += [P[y] for y in orb if P[y] not in orb]
            orb = list(dict.fromkeys(orb))
            if len(perms) == 2 and len(orb) == 4:
                P1, P2 = perms
                orb = [x, P1[x], P2[x], P1[P2[x]]]
            seen.update(orb)
            orbits.append(orb)
        orbits.sort(key=lambda o: -len(o))
        out = [x for o in orbits for x in o]
        del n
        return out

    def _order(self):
        segs = self.segs
        planes = list(self.partners)
        order, child_order = [0], {}
        rep_of = {}
        k = 0
        while k < len(order):
            s = order[k]
            k += 1
            kids = segs[s].children
            # the group elements that map s to itself; the first visited member of s's orbit is its rep
            rep, g_rep = None, None
            for g in self._group():
                r = self._apply(g, s)
                if r in child_order and r != s:
                    rep, g_rep = r, g
                    break
            if rep is None:
                stab = [p for p in planes if int(self.partners[p][s]) == s]
                perms = [{c: int(self.partners[p][c]) for c in kids} for p in stab]
                child_order[s] = self._orbit_order(kids, perms) if kids and all(
                    set(P.values()) == set(kids) for P in perms) else list(kids)
            else:
                child_order[s] = [self._apply(g_rep, c) for c in child_order[rep]]
            rep_of[s] = rep
            order.extend(child_order[s])
        self.order = order
        # contacts per segment: orbit order under the planes that fix the segment; partners mapped
        for s in order:
            seg = segs[s]
            rep = rep_of[s]
            if rep is not None:
                continue
            stab = [p for p in planes if int(self.partners[p][s]) == s]
            if not stab or len(seg.contacts) < 2:
                continue
            M = [MIRROR_DIAG[p] for p in stab]
            idx = list(range(len(seg.contacts)))
            perms = []
            L = self._scales()[0]
            for Mp in M:
                P = {}
                for i, c in enumerate(seg.contacts):
                    cand = [j for j, d in enumerate(seg.contacts) if np.array_equal(Mp * c[0], d[0]) and d[1] == c[1]]
                    P[i] = cand[0] if cand else i
                perms.append(P)
            del L
            if all(sorted(P.values()) == idx and all(P[P[i]] == i for i in idx) for P in perms):
                new = self._orbit_order(idx, perms)
                seg.contacts = [seg.contacts[i] for i in new]
        for s in order:
            rep = rep_of[s]
            if rep is None:
                continue
            g = None
            for gg in self._group():
                if self._apply(gg, rep) == s:
                    g = gg
                    break
            Mg = np.ones(3)
            for p in g:
                Mg = Mg * MIRROR_DIAG[p]
            src, dst = segs[rep].contacts, segs[s].contacts
            if len(src) == len(dst):
                new = []
                for c in src:
                    cand = [d for d in dst if np.array_equal(Mg * c[0], d[0]) and d[1] == c[1] and not any(d is x for x in new)]
                    new.append(cand[0] if cand else None)
                if all(x is not None for x in new):
                    segs[s].contacts = new
        # channels: MuJoCo's actuator order where it is mirror-closed, else by orbits
        motor_perms = [{i: int(self.partners[p][i]) for i in self.motor_segs} for p in planes]
        if all(set(P.values()) == set(self.motor_segs) for P in motor_perms):
            self.motor_order = self._orbit_order(list(self.motor_segs), motor_perms)
        else:
            self.motor_order = list(self.motor_segs)
        if self.sensor_mode == "actuated":
            base = list(self.motor_order)
        else:
            base = [s for s in order if segs[s].joint is not None]
            perms = [{i: int(self.partners[p][i]) for i in base} for p in planes]
            if all(set(P.values()) == set(base) for P in perms):
                base = self._orbit_order(base, perms)
        items = [(i, "angle") for i in base] + ([(i, "rate") for i in base] if self.velocities else [])
        perms = [{(i, kd): (int(self.partners[p][i]), kd) for i, kd in items} for p in planes]
        if all(set(P.values()) == set(items) for P in perms):
            items = self._orbit_order(items, perms)
        self.sensor_order = items

    # -- the body ---------------------------------------------------------------------------------
    def body(self, name, substeps):
        mj, m = self.mj, self.m
        segs = self.segs
        old_to_new = {old: new for new, old in enumerate(self.order)}
        new_segs = []
        for old in self.order:
            s = segs[old]
            s.parent = None if s.parent is None else old_to_new[s.parent]
            s.children = [old_to_new[c] for c in s.children]
            new_segs.append(s)
        ts = float(m.opt.timestep)
        if substeps is None:
            substeps = max(1, int(round(0.01 / ts)))
        gear_params = {}
        for old in self.motor_order:
            a = segs[old].actuator
            gear_params[f"gear_{a['param']}"] = Param(a["gear"], -1e9, 1e9, f"gear of actuator '{a['name']}' "
                                                                            f"(MuJoCo: {a['gear']:g})")
        mass_params = {f"mass_{_pname(s.name)}": Param(1.0, 0.01, 100.0, f"scales the mass and inertia of segment "
                                                                          f"'{s.name}'")
                       for s in new_segs if s.mass > 0 and (s.parent is not None or self.floating)}
        params = {
            "hardness": Param(LOAD_HARDNESS, 1.0, 1e7, "contact spring per robot weight [1/m]: k = hardness * M * 9.81 "
                                                       "N/m per contact sphere (M: the robot's mass)"),
            "elasticity": Param(LOAD_ELASTICITY, 0.0, 1.0, "contact damper c = 2 (1 - elasticity) sqrt(k M) "
                                                           "(0: critical for the robot on one sphere)"),
            "slip": Param(LOAD_SLIP, 0.0, 100.0, "friction creep [m/s] under a tangential load of the robot's weight "
                                                 "(slip per N = slip / (M 9.81))"),
            "mass_scale": Param(1.0, 0.01, 100.0, "scales every mass and inertia"),
            "armature_scale": Param(1.0, 0.0, 100.0, "scales every joint armature"),
            "damping_scale": Param(1.0, 0.0, 100.0, "scales every joint damping"),
            "stiffness_scale": Param(1.0, 0.0, 100.0, "scales every joint stiffness"),
            **gear_params, **mass_params,
        }
        dt = float(np.float64(ts) * substeps)
        run_defaults = {"dt": dt, "substeps": int(substeps), "gravity": self.gravity, "ground_roughness": 1.0,
                        "ground_slip": 0.0, "contact_layer": 0.0, "slip_min": 1e-9}
        joints = {}
        for j, (kind, idx) in self.joint_segs.items():
            joints[j] = (kind, int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]), [old_to_new[i] for i in idx])
        joint_label = {}
        for i, s in enumerate(new_segs):
            if s.joint is not None:
                jn = self.name(mj.mjtObj.mjOBJ_JOINT, s.mj_joint, s.name)
                joint_label[i] = jn + (f"_{'xyz'[s.mj_component]}" if self.m.jnt_type[s.mj_joint] == mj.mjtJoint.mjJNT_BALL
                                       else "")
        mirror_pairs = {}
        for plane, part in self.partners.items():
            pairs = []
            for a in range(len(segs)):
                b = int(part[a])
                if a < b:
                    pairs.append((segs[a].name, segs[b].name))
            mirror_pairs[plane] = pairs
        base_pos = self.o0 - np.array([0.0, 0.0, self.plane_z])
        body_names = lambda ids: [self.name(mj.mjtObj.mjOBJ_BODY, b, f"body{b}") for b in ids]   # noqa: E731
        doc = _load_doc(self, name, new_segs, run_defaults)
        return MJCFBody(
            NAME=name, DOC=doc, PARAMS=params, RUN_DEFAULTS=run_defaults, source=self.path, floating=self.floating,
            base_pos=base_pos, base_rot=self.R0.copy(), plane_z=self.plane_z, dropped=[], notes=list(self.notes),
            mirror_pairs=mirror_pairs, mirror_info=dict(self.mirror_info), velocity_scale=self.velocity_scale,
            segment_bodies={s.name: body_names(s.bodies) for s in new_segs},
            segment_body_ids={s.name: [int(i) for i in s.bodies] for s in new_segs},
            joint_segment={self.name(mj.mjtObj.mjOBJ_JOINT, j, str(j)): [(new_segs[i].name, new_segs[i].mj_component)
                                                                       for i in v[3]] for j, v in joints.items()},
            motor_actuators=[segs[i].actuator["name"] for i in self.motor_order],
            qpos0=np.array(m.qpos0, float), timestep=ts,
            _segs=new_segs, _motor_order=[old_to_new[i] for i in self.motor_order],
            _sensor_order=[(old_to_new[i], kd) for i, kd in self.sensor_order], _joint_label=joint_label,
            _joints=joints, _nq=int(m.nq), _nv=int(m.nv))


def _load_doc(conv, name, segs, run_defaults):
    m = conv.m
    lines = [f"MJCF model {conv.path} (taichi_so.mjcf.load; docs/mjcf.md)",
             f"  {m.nbody - 1} MuJoCo bodies -> {len(segs)} segments ({'floating' if conv.floating else 'fixed'} base "
             f"'{segs[0].name}'), {sum(len(s.contacts) for s in segs)} contact spheres on {conv.ngeom_contact} geoms"
             f"{f' ({conv.ncontained} inside others left out)' if conv.ncontained else ''}, "
             f"{len(conv.motor_order)} motors, {len(conv.sensor_order)} sensors",
             f"  timestep {m.opt.timestep:g} s, {run_defaults['substeps']} per control step; gravity "
             f"{run_defaults['gravity']:g}; ground plane at z = {conv.plane_z:g} (ours: 0)"]
    for plane, why in conv.mirror_info.items():
        lines.append(f"  mirror '{plane}': {why}")
    for n in conv.notes:
        lines.append(f"  note: {n}")
    for p in conv.problems:
        lines.append(f"  dropped: {p}")
    return "\n".join(lines)
