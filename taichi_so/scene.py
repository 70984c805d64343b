"""What the renderer and the viewer draw: a body's visual shapes in world coordinates, frame by
frame, read from a run log.

A body declares its shapes in segment frames (BodyBuilder.visual_*; capsule and box contacts
and contact spheres declare theirs), and the compiler stacks them into Model.shapes. This module
computes every segment's world pose from the recorded base pose and joint angles with the
engine's kinematics (kernels/kinematics.py) in numpy, moves the shapes there, and gathers what
else a view shows: the base path (the trail), the controller's C and h, the sensor and motor
traces, and a label per env with the parameters that vary across the log's envs.
"""
from __future__ import annotations

import numpy as np

from .enums import JOINT_REVOLUTE, SHAPE_BOX, SHAPE_CAPSULE, SHAPE_NAMES
from .errors import SnapshotError
from .metrics import rotation_matrices

# one colour per body part; mirror partners share theirs, so a mirrored state draws the mirrored image
PALETTE = np.array([[0.86, 0.37, 0.24], [0.22, 0.49, 0.72], [0.95, 0.69, 0.20], [0.36, 0.66, 0.35],
                    [0.58, 0.40, 0.74], [0.20, 0.70, 0.70], [0.85, 0.45, 0.65], [0.55, 0.55, 0.30],
                    [0.45, 0.35, 0.25], [0.70, 0.70, 0.75]])


def rodrigues(k, q):
    """(..., 3, 3) rotations by angles q (...) about the unit axis k (3,) (kernels/spatial.rotation)."""
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    q = np.asarray(q, float)[..., None, None]
    return np.eye(3) + np.sin(q) * K + (1.0 - np.cos(q)) * (K @ K)


def kinematics(parent, jtype, joint_rot, joint_axis, joint_anchor, base_R, base_pos, q):
    """The engine's forward kinematics (kernels/kinematics.py) in numpy: world rotations
    (T, nb, 3, 3) and origins (T, nb, 3) of every segment for T poses, from the per-segment
    joint rotation, axis and anchor (nb, ...), base_R (T, 3, 3), base_pos (T, 3) and the joint
    positions q (T, nb) (q[:, 0] unused)."""
    T, nb = len(base_pos), len(parent)
    R = np.empty((T, nb, 3, 3))
    p = np.empty((T, nb, 3))
    R[:, 0], p[:, 0] = base_R, base_pos
    for b in range(1, nb):
        lam, J, k, anchor = parent[b], joint_rot[b], joint_axis[b], joint_anchor[b]
        qb = q[:, b]
        if jtype[b] == JOINT_REVOLUTE:
            R[:, b] = R[:, lam] @ J @ rodrigues(k, qb)
            p[:, b] = p[:, lam] + R[:, lam] @ anchor
        else:
            R[:, b] = R[:, lam] @ J
            p[:, b] = p[:, lam] + np.einsum("tij,tj->ti", R[:, lam], anchor + (J @ k) * qb[:, None])
    return R, p


def segment_poses(model, env, base_pos, base_quat, q):
    """World rotations (T, nb, 3, 3) and origins (T, nb, 3) of every segment of env `env` of
    `model`, for T recorded frames: base_pos (T, 3), base_quat (T, 4), q (T, nb - 1)."""
    A = model.arrays
    q = np.concatenate([np.zeros((len(q), 1)), q], axis=1)
    return kinematics(model.parent, model.jtype, A["joint_rot"][env], A["joint_axis"][env], A["joint_anchor"][env],
                      rotation_matrices(base_quat), base_pos, q)


def shape_colors(model):
    """(S, 3) RGB in [0, 1]: the palette colour of each shape's segment, the same for partners."""
    nb = model.nb
    root = np.arange(nb)
    for mm in model.mirrors.values():
        root = np.minimum(root, mm.body_partner[root])
    order = {b: i for i, b in enumerate(sorted(set(root.tolist())))}
    return PALETTE[[order[root[g]] % len(PALETTE) for g in model.shapes["seg"]]]


def world_shapes(model, env, R, p):
    """The shapes of env `env` at segment poses R (T, nb, 3, 3), p (T, nb, 3): a dict of
    kind (S,), a (T, S, 3) centre or first end, b (T, S, 3) second end (capsule) or half sizes
    (box, in its own axes), rot (T, S, 3, 3) the segment's rotation, radius (S,), color (S, 3)."""
    sh = model.shapes
    seg, kind = sh["seg"], sh["kind"]
    Rs, ps = R[:, seg], p[:, seg]
    a = ps + np.einsum("tsij,sj->tsi", Rs, sh["a"][env])
    b_cap = ps + np.einsum("tsij,sj->tsi", Rs, sh["b"][env])
    b = np.where((kind == SHAPE_CAPSULE)[None, :, None], b_cap, np.broadcast_to(sh["b"][env], a.shape))
    return dict(kind=kind, a=a, b=b, rot=Rs, radius=sh["radius"][env], color=shape_colors(model))


def with_ropes(shapes, model, env, R, p, radius=0.008):
    """`shapes` plus one thin dark capsule per rope, from its point on the segment to its anchor
    (along the coordinates the rope acts in: the bungee hangs straight up)."""
    nr = len(model.rope_seg)
    if nr == 0:
        return shapes
    A = model.arrays
    seg = model.rope_seg
    point = p[:, seg] + np.einsum("trij,rj->tri", R[:, seg], A["rope_point"][env])
    dims = A["rope_dims"][env] > 0
    anchor = np.where(dims[None], A["rope_anchor"][env][None], point)
    T = len(p)
    out = dict(shapes)
    out["kind"] = np.concatenate([shapes["kind"], np.full(nr, SHAPE_CAPSULE, np.int32)])
    out["a"] = np.concatenate([shapes["a"], point], axis=1)
    out["b"] = np.concatenate([shapes["b"], anchor], axis=1)
    out["rot"] = np.concatenate([shapes["rot"], np.broadcast_to(np.eye(3), (T, nr, 3, 3))], axis=1)
    out["radius"] = np.concatenate([shapes["radius"], np.full(nr, radius)])
    out["color"] = np.concatenate([shapes["color"], np.full((nr, 3), 0.25)])
    return out


def bounds(shapes):
    """(T, 4): centre and radius of a sphere around all shapes of each frame."""
    a, b, kind, r = shapes["a"], shapes["b"], shapes["kind"], shapes["radius"]
    box = kind == SHAPE_BOX
    cap = kind == SHAPE_CAPSULE
    half = np.linalg.norm(b, axis=-1)
    lo = np.where(cap[None, :, None], np.minimum(a, b), a) - np.where(box, half, r)[..., None]
    hi = np.where(cap[None, :, None], np.maximum(a, b), a) + np.where(box, half, r)[..., None]
    lo, hi = lo.min(1), hi.max(1)
    return np.concatenate([(lo + hi) / 2, np.linalg.norm(hi - lo, axis=-1, keepdims=True) / 2], axis=-1)


def log_envs(log):
    """The number of envs a run log recorded (one clear error if it is not a log of bodies)."""
    from .logs import read_npz
    d, _ = read_npz(log, "log")
    if "series/base_pos" not in d:
        raise SnapshotError(f"{log}: missing series 'base_pos' (record 'base' and 'joints' to draw the body)")
    return int(d["series/base_pos"].shape[1])


class Scene:
    """The envs `envs` of a run log, ready to draw: per env its world shapes per frame, its
    base path, its label; the times of the frames; the controller's C, h and the traces x, y
    where the log recorded them."""

    def __init__(self, log, envs=(0,), fps=30.0, seconds=None, start=None, every_record=False):
        """Frames every 1/fps s of simulated time from `start` for `seconds` (default: the whole
        log), each showing the latest record at or before it; or, with every_record, one frame
        per record (logs with gaps in time, such as clips of several phases)."""
        from . import bodies
        from .logs import read_log
        from .model import build_model
        from .params import RUN_PARAMS, resolve, tables_of

        series, params, cfg = read_log(log)
        self.path, self.config = str(log), cfg
        for key in ("base_pos", "base_quat", "q"):
            if key not in series:
                raise SnapshotError(f"{log}: missing series '{key}' (record 'base' and 'joints' to draw the body)")
        n_env = series["base_pos"].shape[1]
        self.envs = [int(e) for e in envs]
        for e in self.envs:
            if not 0 <= e < n_env:
                raise SnapshotError(f"{log}: env {e} is not in the log ({n_env} envs)")
        self.body = bodies.get(cfg["body"])
        time = np.asarray(series["time"], float)
        t0, t1 = float(time[0]), float(time[-1])
        lo = t0 if start is None else max(t0, float(start))
        hi = t1 if seconds is None else min(t1, lo + float(seconds))
        if every_record:
            self.index = np.flatnonzero((time >= lo - 1e-9) & (time <= hi + 1e-9))
            self.times = time[self.index]
        else:
            n = max(1, int(np.floor((hi - lo) * fps + 1e-9)) + 1)
            self.times = lo + np.arange(n) / fps
            self.index = np.clip(np.searchsorted(time, self.times + 1e-9, side="right") - 1, 0, len(time) - 1)
        self.time_all = time
        known = {**self.body.PARAMS, **RUN_PARAMS}
        sel = {k: np.asarray(v)[self.envs] for k, v in params.items() if k in known}
        self.params = resolve(sel, tables_of(self.body), len(self.envs), where=str(log))
        self.model = build_model(self.body, self.params, len(self.envs))
        self.ground_z = -self.params["contact_layer"]
        self.shapes, self.trail, self.bounds, self.body_bounds = [], [], [], []
        for i, e in enumerate(self.envs):
            R, p = segment_poses(self.model, i, series["base_pos"][self.index, e], series["base_quat"][self.index, e],
                                 series["q"][self.index, e])
            body = world_shapes(self.model, i, R, p)
            sh = with_ropes(body, self.model, i, R, p)
            self.shapes.append(sh)
            self.bounds.append(bounds(sh))            # all that is drawn (the ray caster's test)
            self.body_bounds.append(bounds(body))     # the body alone (what cameras frame)
            self.trail.append(np.asarray(series["base_pos"][:, e], float))
        self.series = {k: np.asarray(series[k])[:, self.envs] for k in ("C", "h", "x", "y") if k in series}
        self.sensor_names, self.motor_names = cfg.get("sensor_names", []), cfg.get("motor_names", [])
        self.labels = self._labels(params, cfg, n_env)

    def _labels(self, params, cfg, n_env):
        """Per env: 'env k' and the parameters whose values differ across the log's envs."""
        varying = [k for k, v in sorted(params.items()) if np.ndim(v) and len(v) == n_env and np.any(v != v[0])]
        seeds = cfg.get("seed")
        out = []
        for e in self.envs:
            parts = [f"env {e}"]
            if isinstance(seeds, list) and len(seeds) == n_env:
                parts.append(f"seed {seeds[e]}")
            parts += [f"{k}={params[k][e]:.4g}" for k in varying]
            out.append("  ".join(parts))
        return out

    def describe(self):
        """Plain data of the scene (lists and floats), as the HTML viewer embeds it."""
        sh0 = self.shapes[0]
        return dict(body=self.config["body"], times=self.times.tolist(), ground_z=float(self.ground_z[0]),
                    kinds=[SHAPE_NAMES[int(k)] for k in sh0["kind"]], color=sh0["color"].round(3).tolist(),
                    envs=[dict(label=lab, radius=sh["radius"].tolist(), a=sh["a"].round(4).tolist(),
                               b=sh["b"].round(4).tolist(), rot=sh["rot"].round(4).tolist(),
                               trail=self.trail[i][self.index].round(4).tolist())
                          for i, (lab, sh) in enumerate(zip(self.labels, self.shapes))])
