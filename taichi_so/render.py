"""Shaded 3-D images of a Scene (taichi_so/scene.py): cameras, the trail texture, and the calls
of the ray caster (kernels/raycast.py), which runs headless on whatever arch taichi_so.init
chose.

Cameras (`CAMERAS`):
  follow  looks at the body from behind-left and above, following its centre (averaged over 1 s)
  fixed   one pose for the whole video, framing the whole base path and the body
  top     straight down over the whole base path (the TWOWHEELED patterns are paths)
`frames(scene, ...)` yields (F, H, W, 3) uint8 batches for one env or a grid of envs.
"""
from __future__ import annotations

import numpy as np

from .enums import SHAPE_BOX, SHAPE_CAPSULE
from .errors import ParamError

CAMERAS = ("follow", "fixed", "top")
FOV_Y = np.radians(45.0)
LIGHT = np.array([0.45, 0.30, 0.84]) / np.linalg.norm([0.45, 0.30, 0.84])
NEVER = np.iinfo(np.int32).max


def look_at(eye, target, up=(0.0, 0.0, 1.0), fov_y=FOV_Y):
    """(..., 13) camera rows: eye, forward, right, up, tan(fov_y / 2)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    fwd = target - eye
    fwd /= np.linalg.norm(fwd, axis=-1, keepdims=True)
    right = np.cross(fwd, np.broadcast_to(up, fwd.shape))
    right /= np.linalg.norm(right, axis=-1, keepdims=True)
    upv = np.cross(right, fwd)
    tan = np.full(fwd.shape[:-1] + (1,), np.tan(fov_y / 2))
    return np.concatenate([eye, fwd, right, upv, tan], axis=-1)


def _smooth(x, n):
    """Centred moving average along axis 0 over ~n frames (shorter at the ends): the camera
    keeps the body in the middle of the picture without lagging behind it."""
    if n <= 1 or len(x) < 2:
        return x
    h = n // 2
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, axis=0)])
    k = np.arange(len(x))
    lo, hi = np.maximum(0, k - h), np.minimum(len(x), k + h + 1)
    return (c[hi] - c[lo]) / (hi - lo)[:, None]


def camera_path(scene, i, mode="follow", aspect=4 / 3, azimuth=-125.0, elevation=22.0, distance=None):
    """(F, 13) cameras for env slot i of `scene` over its frames."""
    if mode not in CAMERAS:
        raise ParamError(f"camera: unknown camera '{mode}'; allowed: {', '.join(CAMERAS)}")
    bnd = scene.body_bounds[i]
    F = len(bnd)
    size = max(float(np.median(bnd[:, 3])), 0.05)
    az, el = np.radians(azimuth), np.radians(elevation)
    view = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    if mode == "follow":
        fps = 1.0 / (scene.times[1] - scene.times[0]) if F > 1 else 1.0
        target = _smooth(bnd[:, :3], int(round(fps)))
        dist = distance or 1.9 * size / np.tan(FOV_Y / 2)
        return look_at(target + dist * view, target)
    pts = np.concatenate([scene.trail[i][:, :2], bnd[:, :2] - size, bnd[:, :2] + size])
    lo, hi = pts.min(0), pts.max(0)
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, float(np.median(bnd[:, 2]))])
    half = max((hi - lo).max() / 2, 1.5 * size)
    if mode == "top":
        dist = distance or 1.15 * half / np.tan(FOV_Y / 2) / min(1.0, aspect) + size
        eye = centre + [0.0, 0.0, dist]
        return np.repeat(look_at(eye, centre, up=(0.0, 1.0, 0.0))[None], F, 0)
    dist = distance or 1.4 * half / np.tan(FOV_Y / 2) + 2 * size
    return np.repeat(look_at(centre + dist * view, centre)[None], F, 0)


def pack_shapes(sh):
    """(F, S, 20) geometry rows of one env's world shapes (kernels/raycast.py's layout)."""
    a, b, R, r, kind = sh["a"], sh["b"], sh["rot"], sh["radius"], sh["kind"]
    F, S = a.shape[:2]
    cap, box = kind == SHAPE_CAPSULE, kind == SHAPE_BOX
    bc = np.where(cap[None, :, None], (a + b) / 2, a)
    br = np.where(cap, np.linalg.norm(b - a, axis=-1) / 2 + r, np.where(box, np.linalg.norm(b, axis=-1), r))
    geo = np.empty((F, S, 20))
    geo[..., 0:3], geo[..., 3:6], geo[..., 6] = a, b, r
    geo[..., 7:16] = R.reshape(F, S, 9)
    geo[..., 16:19], geo[..., 19] = bc, br * (1 + 1e-9) + 1e-12
    return geo


def trail_texture(path, index, width):
    """(texture (NX, NY) i32, x0, y0, cell): for each ground cell the first record index at
    which the base path (T, 3) passed within `width` of it."""
    xy = path[:, :2]
    cell = max(width / 1.5, float(np.ptp(xy, axis=0).max()) / 2048, 1e-4)
    pad = width + 2 * cell
    x0, y0 = xy.min(0) - pad
    n = np.ceil((xy.max(0) + pad - (x0, y0)) / cell).astype(int) + 1
    tex = np.full(n, NEVER, np.int32)
    seg = np.diff(xy, axis=0)
    steps = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / (cell / 2)).astype(int))
    rep = np.repeat(np.arange(len(seg)), steps)
    frac = (np.arange(len(rep)) - np.repeat(np.cumsum(steps) - steps, steps)) / np.repeat(steps, steps)
    pts = np.concatenate([xy[:-1][rep] + seg[rep] * frac[:, None], xy[-1:]])
    when = np.concatenate([rep, [len(xy) - 1]]).astype(np.int32)
    k = int(np.ceil(width / cell))
    for dx in range(-k, k + 1):
        for dy in range(-k, k + 1):
            if (dx * dx + dy * dy) * cell * cell <= width * width:
                ij = np.floor((pts - (x0, y0)) / cell).astype(int) + (dx, dy)
                ok = (ij >= 0).all(1) & (ij < n).all(1)
                np.minimum.at(tex, (ij[ok, 0], ij[ok, 1]), when[ok])
    return tex, float(x0), float(y0), float(cell)


class Renderer:
    """Renders views of a Scene: `views(slots, frames, cams, size)` -> (V, H, W, 3) uint8."""

    def __init__(self, scene, trail=True):
        self.scene = scene
        self.geo = [pack_shapes(sh) for sh in scene.shapes]
        self.kind = scene.shapes[0]["kind"].astype(np.int32)
        self.color = np.ascontiguousarray(scene.shapes[0]["color"], dtype=np.float64)
        size = max(float(np.median(np.concatenate([b[:, 3] for b in scene.body_bounds]))), 0.05)
        self.world = world_row(scene.ground_z[0], _checker(size), fog=40.0 * size)
        self.tex_meta = []
        texs = []
        for i in range(len(scene.envs)):
            if trail:
                extent = float(np.ptp(scene.trail[i][:, :2], axis=0).max())
                width = max(0.03 * size, extent / 250)    # seen from afar too (the fixed and top cameras)
                tex, x0, y0, cell = trail_texture(scene.trail[i], scene.index, width)
                self.tex_meta.append((len(texs), x0, y0, cell))
                texs.append(tex)
            else:
                self.tex_meta.append((-1, 0.0, 0.0, 1.0))
        shape = np.max([t.shape for t in texs], axis=0) if texs else (1, 1)
        self.trail = np.full((max(1, len(texs)), *shape), NEVER, np.int32)
        for k, t in enumerate(texs):
            self.trail[k, :t.shape[0], :t.shape[1]] = t

    def views(self, slots, frames, cams, size):
        """Views of env slots `slots` at scene frames `frames` (V each) from cameras (V, 13)."""
        geo = np.stack([self.geo[s][f] for s, f in zip(slots, frames)])
        bound = np.stack([self.scene.bounds[s][f] for s, f in zip(slots, frames)])
        meta = np.array([(*self.tex_meta[s], self.scene.index[f]) for s, f in zip(slots, frames)], float)
        return cast(geo, self.kind, self.color, bound, cams, size, self.world, self.trail, meta)


def world_row(ground_z=0.0, checker=1.0, fog=1e9, light=LIGHT):
    """The ray caster's world row: ground height, checker cell, light direction, fog distance."""
    return np.array([ground_z, checker, *light, fog, 0.0, 0.0])


def cast(geo, kind, color, bound, cams, size, world, trail=None, meta=None):
    """(V, H, W, 3) uint8 views: geo (V, S, 20) from pack_shapes, kind (S,), color (S, 3),
    bound (V, 4), cams (V, 13), size (W, H), world from world_row; trail textures (K, NX, NY)
    with their meta (V, 5) (none: no trail)."""
    from . import runtime
    from .kernels.raycast import render
    runtime.ensure_init()
    W, H = size
    V = len(cams)
    if trail is None:
        trail, meta = np.full((1, 1, 1), NEVER, np.int32), np.tile([-1.0, 0.0, 0.0, 1.0, 0.0], (V, 1))
    img = np.zeros((V, H, W, 3), np.uint8)
    render(img, np.ascontiguousarray(cams, dtype=np.float64), np.ascontiguousarray(geo, dtype=np.float64),
           np.ascontiguousarray(kind, dtype=np.int32), np.ascontiguousarray(color, dtype=np.float64),
           np.ascontiguousarray(bound, dtype=np.float64), trail, np.ascontiguousarray(meta, dtype=np.float64),
           np.ascontiguousarray(world, dtype=np.float64))
    return img


def _checker(size):
    """A checker cell of a round length near half the body's size."""
    size = size / 2
    c = 10.0 ** np.floor(np.log10(size))
    for m in (1, 2, 5, 10):
        if m * c >= size:
            return m * c
    return 10 * c
