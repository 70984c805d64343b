"""The Model: a batch of robots as numpy arrays, built from one body description per env.

Topology (parent array, joint types, which joints carry motors, which sensors exist) is
shared by the batch; every continuous number (masses, sizes, stiffnesses, gains, the
initial pose) has a leading env axis, so a batch can sweep body parameters. The Model is
constant during a run (MuJoCo's mjModel); `kernels/fields.py` copies it into Taichi fields.

`compile_model` also checks the two orderings that make the mirror symmetry exact:
bodies in breadth-first topological order, so the children of a
segment are contiguous; and every pairwise sum tree the kernels use (children into a
parent, contact wrenches on a segment, sensor channels in the controller) mapped onto
itself by each declared mirror. It derives the mirror maps (partners and signs) of
segments, joints, sensors and motors from the geometry and checks them exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import builder as B
from . import enums
from .errors import BodyError

MIRROR_DIAG = {"y": np.array([1.0, -1.0, 1.0]), "x": np.array([-1.0, 1.0, 1.0])}


def tree_nodes(n: int) -> list[frozenset]:
    """Leaf sets of the pairwise (stride-doubling) sum tree that `kernels/spatial.py` uses."""
    nodes = [frozenset([i]) for i in range(n)]
    s = 1
    while s < n:
        for i in range(0, n, 2 * s):
            if i + s < n:
                nodes.append(frozenset(range(i, min(i + 2 * s, n))))
        s *= 2
    return nodes


def tree_is_mirror_closed(perm: list[int]) -> bool:
    nodes = set(tree_nodes(len(perm)))
    return all(frozenset(perm[i] for i in node) in nodes for node in nodes)


@dataclass
class MirrorMap:
    """Signed permutations of one mirror plane: x_partner[i] = sign[i] * x[i]."""
    plane: str
    body_partner: np.ndarray
    joint_sign: np.ndarray
    sensor_partner: np.ndarray
    sensor_sign: np.ndarray
    motor_partner: np.ndarray
    motor_sign: np.ndarray


@dataclass
class Model:
    name: str
    envs: int
    floating: bool
    segment_names: list
    sensor_names: list
    motor_names: list
    # shared topology
    parent: np.ndarray
    jtype: np.ndarray
    child_start: np.ndarray
    child_count: np.ndarray
    contact_start: np.ndarray
    contact_count: np.ndarray
    act_type: np.ndarray
    has_limit: np.ndarray
    motor_joint: np.ndarray
    sensor_kind: np.ndarray
    sensor_seg: np.ndarray
    rope_seg: np.ndarray
    map_n: int = 0            # > 0: a map world (no rigid-body physics), see BodyBuilder.map_world
    reward_kind: int = -1     # sensor kind of the reward channel; -1: the body has no reward
    reward_seg: int = 0
    # per env (leading axis E)
    arrays: dict = field(default_factory=dict)
    mirrors: dict = field(default_factory=dict)
    mirror_errors: dict = field(default_factory=dict)
    # visual geometry, host-only (not uploaded): kind, seg (S,), a, b (E, S, 3), radius (E, S)
    shapes: dict = field(default_factory=dict)

    @property
    def nb(self):
        return len(self.parent)

    @property
    def nc(self):
        return int(self.contact_count.sum())

    @property
    def ns(self):
        return len(self.sensor_kind)

    @property
    def nm(self):
        return len(self.motor_joint)

    @property
    def nr(self):
        return len(self.rope_seg)

    def total_mass(self):
        return self.arrays["mass"].sum(axis=1)


def _rot_to_quat(R):
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd: divide by the largest of
    4w^2, 4x^2, 4y^2, 4z^2, so half-turns about any axis come out right)."""
    R = np.asarray(R, float)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-12) or np.linalg.det(R) < 0:
        raise BodyError("base orientation must be a rotation matrix")
    t = np.trace(R)
    d = np.array([t, R[0, 0], R[1, 1], R[2, 2]])
    i = int(np.argmax(d))
    if i == 0:
        w = np.sqrt(1.0 + t) / 2
        q = [w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)]
    elif i == 1:
        x = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) / 2
        q = [(R[2, 1] - R[1, 2]) / (4 * x), x, (R[0, 1] + R[1, 0]) / (4 * x), (R[0, 2] + R[2, 0]) / (4 * x)]
    elif i == 2:
        y = np.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2]) / 2
        q = [(R[0, 2] - R[2, 0]) / (4 * y), (R[0, 1] + R[1, 0]) / (4 * y), y, (R[1, 2] + R[2, 1]) / (4 * y)]
    else:
        z = np.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2]) / 2
        q = [(R[1, 0] - R[0, 1]) / (4 * z), (R[0, 2] + R[2, 0]) / (4 * z), (R[1, 2] + R[2, 1]) / (4 * z), z]
    q = np.array(q)
    if q[0] < 0:
        q = -q
    return q / np.linalg.norm(q)


def _topology(spec: B.BodySpec):
    segs = spec.segments
    parent = np.array([s.parent for s in segs], dtype=np.int32)
    return (tuple(parent), tuple(s.joint for s in segs), tuple(s.actuator["type"] if s.actuator else 0 for s in segs),
            tuple(s.limit is not None for s in segs), tuple(c[0] for c in spec.contacts),
            tuple(spec.motors), tuple((d["kind"], d["segment"]) for d in spec.sensors),
            tuple(r["segment"] for r in spec.ropes), spec.floating, tuple(spec.sensor_names),
            tuple(spec.motor_names), None if spec.reward is None else (spec.reward["kind"], spec.reward["segment"]),
            None if spec.map_world is None else spec.map_world["n"], tuple(sh[:2] for sh in spec.shapes))


def _shapes(specs):
    """The visual shapes of every env (kinds and segments shared: they are part of the topology)."""
    sh = specs[0].shapes
    return dict(kind=np.array([k for k, *_ in sh], np.int32), seg=np.array([g for _, g, *_ in sh], np.int32),
                a=np.array([[x[2] for x in s.shapes] for s in specs]).reshape(len(specs), len(sh), 3),
                b=np.array([[x[3] for x in s.shapes] for s in specs]).reshape(len(specs), len(sh), 3),
                radius=np.array([[x[4] for x in s.shapes] for s in specs]).reshape(len(specs), len(sh)))


def _ranges(owner, nb):
    """(start, count) per segment b of the contiguous run of items with owner == b (start 0 if none)."""
    start, count = np.zeros(nb, np.int32), np.zeros(nb, np.int32)
    for b in range(nb):
        idx = np.nonzero(owner == b)[0]
        count[b] = len(idx)
        start[b] = idx[0] if len(idx) else 0
    return start, count


def build_model(body, params: dict, envs: int) -> Model:
    """The Model of `envs` robots of `body` (a body module or object) for resolved parameters
    (name -> (envs,) array, as params.resolve gives them): one description per distinct parameter
    set (a body's build is a function of its parameters), one per env in the stack, compiled."""
    source = f"body '{body.NAME}'"
    specs, built = [], {}        # envs with equal parameters share one description (built once)
    for e in range(envs):
        p = {k: float(params[k][e]) for k in body.PARAMS}
        key = np.array(list(p.values()), np.float64).tobytes()      # exact: -0.0 is not 0.0 here
        if key not in built:
            b = B.BodyBuilder(body.NAME, source)
            body.build(p, b)
            built[key] = b.spec
        specs.append(built[key])
    ground = {k: params["ground_" + k] for k in ("hardness", "elasticity", "roughness", "slip")}
    return compile_model(body.NAME, specs, source, ground)


def compile_model(name: str, specs: list[B.BodySpec], source: str, ground: dict) -> Model:
    """Stack one BodySpec per env into a Model. `ground` maps the ground material's fields
    (hardness, elasticity, roughness, slip) to per-env arrays."""
    E = len(specs)
    s0 = specs[0]
    topo = _topology(s0)
    for e, s in enumerate(specs[1:], 1):
        if _topology(s) != topo:
            raise BodyError(f"{source}: env {e} has another topology than env 0; only continuous "
                            f"parameters may differ within a batch")
    segs = s0.segments
    nb = len(segs)
    parent = np.array([s.parent for s in segs], dtype=np.int32)
    _check_bfs(parent, [s.name for s in segs], source)
    child_start, child_count = _ranges(parent, nb)

    # contacts sorted by segment (stable: the description's order within a segment)
    corder = sorted(range(len(s0.contacts)), key=lambda i: s0.contacts[i][0])
    contact_body = np.array([s0.contacts[i][0] for i in corder], dtype=np.int32)
    contact_start, contact_count = _ranges(contact_body, nb)

    A = {}

    def stack(key, fn, dtype=np.float64):
        A[key] = np.array([fn(s) for s in specs], dtype=dtype)

    stack("joint_axis", lambda s: [g.axis for g in s.segments])
    stack("joint_anchor", lambda s: [g.anchor if g.parent >= 0 else np.zeros(3) for g in s.segments])
    stack("joint_rot", lambda s: [g.rot if g.parent >= 0 else np.eye(3) for g in s.segments])
    stack("mass", lambda s: [g.mass for g in s.segments])
    stack("com", lambda s: [g.com for g in s.segments])
    stack("inertia", lambda s: [g.inertia for g in s.segments])
    stack("armature", lambda s: [g.armature for g in s.segments])
    stack("limit_lo", lambda s: [g.limit[0] if g.limit else 0.0 for g in s.segments])
    stack("limit_hi", lambda s: [g.limit[1] if g.limit else 0.0 for g in s.segments])
    stack("spring_k", lambda s: [g.spring[0] for g in s.segments])
    stack("spring_c", lambda s: [g.spring[1] for g in s.segments])
    stack("spring_q0", lambda s: [g.spring[2] for g in s.segments])
    for key in ("scale", "cap", "gain", "damp", "ki", "vmax"):
        stack("act_" + key, lambda s, key=key: [g.actuator[key] if g.actuator else 0.0 for g in s.segments])
    # servo target range as centre and half width, so that mirrored joints compute exactly -target
    stack("act_center", lambda s: [(g.actuator["hi"] + g.actuator["lo"]) / 2 if g.actuator else 0.0 for g in s.segments])
    stack("act_halfwidth", lambda s: [(g.actuator["hi"] - g.actuator["lo"]) / 2 if g.actuator else 0.0 for g in s.segments])
    stack("act_lo", lambda s: [g.actuator["lo"] if g.actuator else 0.0 for g in s.segments])
    stack("act_hi", lambda s: [g.actuator["hi"] if g.actuator else 0.0 for g in s.segments])
    stack("q0", lambda s: [g.q0 for g in s.segments])
    stack("base_pos0", lambda s: s.segments[0].anchor)
    stack("base_quat0", lambda s: _rot_to_quat(s.segments[0].rot))

    stack("contact_pos", lambda s: [s.contacts[i][1] for i in corder] or np.zeros((0, 3)))
    stack("contact_radius", lambda s: [s.contacts[i][2] for i in corder])
    kc = np.zeros((E, len(corder), 4))
    for e, s in enumerate(specs):
        g = B.Material(roughness=ground["roughness"][e], slip=ground["slip"][e],
                       hardness=ground["hardness"][e], elasticity=ground["elasticity"][e])
        for j, i in enumerate(corder):
            kc[e, j] = B.contact_params(s.contacts[i][3], g)
    A["contact_k"], A["contact_c"], A["contact_mu"], A["contact_slip"] = (kc[..., i] for i in range(4))

    mw = s0.map_world
    stack("map_gain", lambda s: s.map_world["gain"] if mw else 0.0)
    stack("map_noise", lambda s: s.map_world["noise"] if mw else 0.0)
    stack("map_x0", lambda s: s.map_world["x0"] if mw else np.zeros(0))
    rw = s0.reward
    stack("reward_scale", lambda s: s.reward["scale"] if rw else 0.0)
    stack("reward_center", lambda s: s.reward["center"] if rw else 0.0)
    stack("reward_axis", lambda s: s.reward["axis"] if rw else np.zeros(3))
    stack("sensor_scale", lambda s: [d["scale"] for d in s.sensors])
    stack("sensor_axis", lambda s: [d["axis"] for d in s.sensors] or np.zeros((0, 3)))
    stack("sensor_center", lambda s: [d["center"] for d in s.sensors])
    for key in ("point", "anchor", "dims"):
        stack("rope_" + key, lambda s, key=key: [r[key] for r in s.ropes] or np.zeros((0, 3)))
    for key in ("k", "c", "rest"):
        stack("rope_" + key, lambda s, key=key: [r[key] for r in s.ropes])

    for key in ("mass", "armature", "contact_radius"):
        if np.any(A[key] < 0):
            raise BodyError(f"{source}: '{key}' must be >= 0")
    for b in range(1, nb):
        if segs[b].joint == enums.JOINT_REVOLUTE and np.any(A["armature"][:, b] <= 0) and np.any(A["mass"][:, b] == 0):
            raise BodyError(f"{source}: massless segment '{segs[b].name}' needs armature > 0")

    model = Model(
        name=name, envs=E, floating=s0.floating, segment_names=[g.name for g in segs],
        sensor_names=list(s0.sensor_names), motor_names=list(s0.motor_names),
        parent=parent, jtype=np.array([g.joint for g in segs], np.int32), child_start=child_start,
        child_count=child_count, contact_start=contact_start, contact_count=contact_count,
        act_type=np.array([g.actuator["type"] if g.actuator else 0 for g in segs], np.int32),
        has_limit=np.array([g.limit is not None for g in segs], np.int32),
        motor_joint=np.array(s0.motors, np.int32),
        sensor_kind=np.array([d["kind"] for d in s0.sensors], np.int32),
        sensor_seg=np.array([d["segment"] for d in s0.sensors], np.int32),
        rope_seg=np.array([r["segment"] for r in s0.ropes], np.int32),
        map_n=mw["n"] if mw else 0, reward_kind=rw["kind"] if rw else -1, reward_seg=rw["segment"] if rw else 0,
        arrays=A, shapes=_shapes(specs))
    for plane, pairs in s0.mirrors.items():
        try:
            model.mirrors[plane] = _mirror_map(model, plane, pairs, contact_body, source)
        except BodyError as err:  # e.g. fore-aft symmetry with a wheel offset: not a symmetry of this batch
            model.mirror_errors[plane] = str(err)
    return model


def _check_bfs(parent, names, source):
    if len(parent) == 0 or parent[0] != -1:
        raise BodyError(f"{source}: the first segment must be the base")
    for b in range(1, len(parent)):
        if not (0 <= parent[b] < b):
            raise BodyError(f"{source}: segment '{names[b]}' comes before its parent")
        if parent[b] < parent[b - 1]:
            raise BodyError(f"{source}: segments must be in breadth-first order (children of one parent "
                            f"contiguous); '{names[b]}' breaks it")


def _close(a, b):
    return np.array_equal(np.asarray(a), np.asarray(b))


def _mirror_map(model: Model, plane: str, pairs, contact_body, source) -> MirrorMap:
    """Derive and check the signed permutations of `plane` (exactly: the right side must be
    the bitwise mirror of the left, as the builders generate it)."""
    M = MIRROR_DIAG[plane]
    Mm = np.outer(M, M)
    A = model.arrays
    nb = model.nb
    partner = np.arange(nb, dtype=np.int32)
    for a, b in pairs:
        partner[a], partner[b] = b, a
    names = model.segment_names

    def fail(msg):
        raise BodyError(f"{source}: mirror '{plane}': {msg}")

    if partner[0] != 0:
        fail("the base must map onto itself")
    jsign = np.ones(nb)
    for b in range(nb):
        p = partner[b]
        if partner[p] != b:
            fail(f"segment '{names[b]}' is listed in two pairs")
        if b > 0 and model.parent[p] != partner[model.parent[b]]:
            fail(f"partners '{names[b]}' and '{names[p]}' hang from parents that are not partners")
        if model.jtype[b] != model.jtype[p] or model.act_type[b] != model.act_type[p]:
            fail(f"partners '{names[b]}' and '{names[p]}' differ in joint or actuator type")
        checks = {"mass": (A["mass"][:, b], A["mass"][:, p]), "com": (M * A["com"][:, b], A["com"][:, p]),
                  "inertia": (Mm * A["inertia"][:, b], A["inertia"][:, p]),
                  "armature": (A["armature"][:, b], A["armature"][:, p])}
        if b > 0:
            checks["anchor"] = (M * A["joint_anchor"][:, b], A["joint_anchor"][:, p])
            checks["rot"] = (Mm * A["joint_rot"][:, b], A["joint_rot"][:, p])
        for key, (x, y) in checks.items():
            if not _close(x, y):
                fail(f"'{names[p]}'.{key} is not the mirror image of '{names[b]}'.{key}")
        if b == 0:
            continue
        k, kp = A["joint_axis"][:, b], A["joint_axis"][:, p]
        same_as_mk = _close(M * k, kp)
        minus_mk = _close(-M * k, kp)
        if not (same_as_mk or minus_mk):
            fail(f"joint axis of '{names[p]}' is not +-mirror of the axis of '{names[b]}'")
        if model.jtype[b] == enums.JOINT_REVOLUTE:
            s = -1.0 if same_as_mk else 1.0
        else:
            s = 1.0 if same_as_mk else -1.0
        jsign[b] = s
        lim = (A["limit_lo"][:, b], A["limit_hi"][:, b])
        lim_p = (A["limit_lo"][:, p], A["limit_hi"][:, p])
        if s < 0:
            lim = (-lim[1], -lim[0])
        if model.has_limit[b] != model.has_limit[p] or model.has_limit[b] and not (_close(lim[0], lim_p[0]) and _close(lim[1], lim_p[1])):
            fail(f"joint limits of '{names[p]}' do not mirror those of '{names[b]}'")
        for key, sg in (("spring_k", 1), ("spring_c", 1), ("spring_q0", s), ("act_scale", 1), ("act_cap", 1),
                        ("act_gain", 1), ("act_damp", 1), ("act_ki", 1), ("act_vmax", 1),
                        ("act_center", s), ("act_halfwidth", 1)):
            if not _close(sg * A[key][:, b], A[key][:, p]):
                fail(f"'{names[p]}'.{key} is not the mirror of '{names[b]}'.{key}")
        if model.act_type[b] == enums.ACT_POSITION and A["act_scale"][0, b] == 0 and s < 0:
            if not (_close(-A["act_hi"][:, b], A["act_lo"][:, p])):
                fail(f"servo range of '{names[p]}' does not mirror that of '{names[b]}'")

    # contacts: partner on the partner segment with the mirrored position
    nc = len(contact_body)
    cpart = np.arange(nc)
    for c in range(nc):
        b = contact_body[c]
        cands = [d for d in range(nc) if contact_body[d] == partner[b]
                 and _close(M * A["contact_pos"][:, c], A["contact_pos"][:, d])
                 and _close(A["contact_radius"][:, c], A["contact_radius"][:, d])
                 and all(_close(A[k][:, c], A[k][:, d]) for k in ("contact_k", "contact_c", "contact_mu", "contact_slip"))]
        if not cands:
            fail(f"contact {c} on '{names[b]}' has no mirror image on '{names[partner[b]]}'")
        cpart[c] = cands[0]
    # the pairwise sum trees must map onto themselves
    for b in range(nb):
        cs, n = model.child_start[b], model.child_count[b]
        if n and not tree_is_mirror_closed([int(partner[cs + i] - model.child_start[partner[b]]) for i in range(n)]):
            fail(f"children of '{names[b]}' are not ordered with mirror partners adjacent")
        cs, n = model.contact_start[b], model.contact_count[b]
        if n and not tree_is_mirror_closed([int(cpart[cs + i] - model.contact_start[partner[b]]) for i in range(n)]):
            fail(f"contacts of '{names[b]}' are not ordered so that mirror partners pair up")

    # sensors and motors
    ns, nm = model.ns, model.nm
    spart, ssign = np.arange(ns, dtype=np.int32), np.ones(ns)
    for i in range(ns):
        kind, b = model.sensor_kind[i], model.sensor_seg[i]
        found = False
        if kind == enums.SENSOR_MAP:   # a map world's only symmetry: x -> -x
            spart[i], ssign[i] = i, -1.0
            continue
        for j in range(ns):
            if model.sensor_kind[j] != kind or model.sensor_seg[j] != partner[b]:
                continue
            if not _close(A["sensor_scale"][:, i], A["sensor_scale"][:, j]):
                continue
            if kind in (enums.SENSOR_JOINT_ANGLE, enums.SENSOR_JOINT_RATE):
                s = jsign[b]
                if kind == enums.SENSOR_JOINT_ANGLE and not _close(s * A["sensor_center"][:, i], A["sensor_center"][:, j]):
                    continue
            else:
                ax, axj = A["sensor_axis"][:, i], A["sensor_axis"][:, j]
                if _close(M * ax, axj):
                    s = -1.0 if kind == enums.SENSOR_BODY_ANGVEL else 1.0
                elif _close(-M * ax, axj):
                    s = 1.0 if kind == enums.SENSOR_BODY_ANGVEL else -1.0
                else:
                    continue
            spart[i], ssign[i], found = j, s, True
            break
        if not found:
            fail(f"sensor '{model.sensor_names[i]}' has no mirror partner")
    mpart, msign = np.arange(nm, dtype=np.int32), np.ones(nm)
    for i in range(nm):
        b = model.motor_joint[i]
        if b < 0:
            mpart[i], msign[i] = i, -1.0
            continue
        j = np.nonzero(model.motor_joint == partner[b])[0]
        if len(j) != 1:
            fail(f"motor '{model.motor_names[i]}' has no mirror partner")
        mpart[i], msign[i] = j[0], jsign[b]
    if ns and not tree_is_mirror_closed(list(spart)):
        fail("sensor channels are not ordered so that mirror partners pair up in sums")
    if nm and not tree_is_mirror_closed(list(mpart)):
        fail("motor channels are not ordered so that mirror partners pair up in sums")
    return MirrorMap(plane, partner, jsign, spart, ssign, mpart, msign)
