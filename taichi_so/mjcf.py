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
    (ctrlrange: the targets of u in [-1, 1]); torque caps -> forcerange.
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

import numpy as np

from . import builder as B
from . import enums
from .errors import BodyError, ParamError
from .params import RUN_PARAMS, resolve, tables_of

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
        common = f'name="{spec.motor_names[i]}" joint="{segs[b].name}" ctrlrange="{_f(lo)} {_f(hi)}" ' \
                 f'forcerange="{_f(-cap)} {_f(cap)}"'
        if a["type"] == enums.ACT_VELOCITY:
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
