"""Videos of run logs: MP4 (H.264, through the ffmpeg binary that the pip package imageio-ffmpeg
ships) or GIF (Pillow), of one env or a grid of envs, optionally with the controller's brain
under the 3-D view (what LPZRobots' guilogger and matrixviz show): C as a heat map, h, and the
sensor and motor traces of the last seconds, synchronised with the frames.

`write_video(log, out, ...)` is what `taichi-so animate` calls. Frames come from
taichi_so/render.py; the panel, labels and tiles are drawn here with Pillow. The file is written
to a temporary name and renamed when complete.
"""
from __future__ import annotations

import os

import numpy as np

from .errors import ParamError, SnapshotError

FORMATS = (".mp4", ".gif")
PANEL_SECONDS = 10.0
TRACE_COLORS = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14), (23, 190, 207)]


def parse_size(text):
    """'640x480' -> (640, 480); even numbers (H.264's 4:2:0 needs them), 32..4096."""
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise ParamError(f"size: expected WxH such as 640x480, got '{text}'") from None
    if not (32 <= w <= 4096 and 32 <= h <= 4096) or w % 2 or h % 2:
        raise ParamError(f"size: width and height must be even numbers in 32..4096, got '{text}'")
    return w, h


def parse_grid(text):
    """'4x4' -> (columns, rows)."""
    try:
        nx, ny = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise ParamError(f"grid: expected CxR such as 4x4, got '{text}'") from None
    if not (1 <= nx <= 16 and 1 <= ny <= 16):
        raise ParamError(f"grid: columns and rows must be in 1..16, got '{text}'")
    return nx, ny


def _ffmpeg():
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ParamError("out: MP4 needs the imageio-ffmpeg package: pip install 'taichi-so[video]' "
                         "(or write a .gif)") from None
    return imageio_ffmpeg


class _Writer:
    """Frames in, one file out (temporary name, renamed on close)."""

    def __init__(self, out, size, fps):
        self.out, self.ext = out, os.path.splitext(out)[1].lower()
        self.tmp = out + ".tmp" + self.ext
        if self.ext == ".mp4":
            iio = _ffmpeg()
            self.gen = iio.write_frames(self.tmp, size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                        macro_block_size=2, quality=None, ffmpeg_log_level="error",
                                        output_params=["-preset", "veryfast", "-crf", "20"])
            self.gen.send(None)
        else:
            self.frames, self.fps = [], fps

    def add(self, frame):
        if self.ext == ".mp4":
            self.gen.send(np.ascontiguousarray(frame))
        else:
            from PIL import Image
            self.frames.append(Image.fromarray(frame).quantize(colors=255, method=Image.Quantize.MEDIANCUT))

    def close(self):
        if self.ext == ".mp4":
            self.gen.close()
        else:
            self.frames[0].save(self.tmp, save_all=True, append_images=self.frames[1:], loop=0,
                                duration=int(round(1000 / self.fps)), optimize=False)
        os.replace(self.tmp, self.out)

    def abort(self):
        try:
            if self.ext == ".mp4":
                self.gen.close()
        finally:
            if os.path.exists(self.tmp):
                os.remove(self.tmp)


def _text(draw, xy, text, fill=(20, 20, 20), box=True):
    if box:
        l, t, r, b = draw.textbbox(xy, text)
        draw.rectangle((l - 3, t - 2, r + 3, b + 2), fill=(255, 255, 255))
    draw.text(xy, text, fill=fill)


_LUT = []


def _colormap(v, vmax):
    """Diverging colours (matplotlib's RdBu_r: red positive) of v / vmax in [-1, 1]."""
    if not _LUT:
        import matplotlib
        _LUT.append((matplotlib.colormaps["RdBu_r"](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8))
    k = np.clip(np.round((np.asarray(v) / max(vmax, 1e-12) + 1) * 127.5), 0, 255).astype(int)
    return _LUT[0][k]


class Panel:
    """The brain under the 3-D view: C (motors x sensors) and h as heat maps on a fixed scale,
    the sensor (solid) and motor (dashed: lighter) traces of the last PANEL_SECONDS."""

    def __init__(self, scene, width, height):
        if "x" not in scene.series and "C" not in scene.series:
            raise SnapshotError(f"{scene.path}: the panel needs recorded 'sensors', 'motors' or 'controller' series")
        self.scene, self.W, self.H = scene, width, height
        s = scene.series
        self.C = s["C"][:, 0] if "C" in s else None
        self.h = s["h"][:, 0] if "h" in s else None
        self.x = s["x"][:, 0] if "x" in s else None
        self.y = s["y"][:, 0] if "y" in s else None
        self.cmax = float(np.abs(self.C).max()) if self.C is not None else 1.0
        self.hmax = float(np.abs(self.h).max()) if self.h is not None else 1.0

    def draw(self, f):
        from PIL import Image, ImageDraw
        img = Image.new("RGB", (self.W, self.H), (255, 255, 255))
        d = ImageDraw.Draw(img)
        k = self.scene.index[f]
        x0 = 6
        if self.C is not None:
            nm, ns = self.C.shape[1:]
            cell = max(2, min((self.H - 30) // nm, (self.W // 3) // (ns + 2)))
            rgb = _colormap(self.C[k], self.cmax)
            block = np.repeat(np.repeat(rgb, cell, 0), cell, 1)
            img.paste(Image.fromarray(block), (x0, 20))
            _text(d, (x0, 4), f"C  (|C| max {self.cmax:.2g})", box=False)
            if self.h is not None:
                hb = np.repeat(np.repeat(_colormap(self.h[k], self.hmax)[:, None], cell, 0), cell, 1)
                img.paste(Image.fromarray(hb), (x0 + ns * cell + cell, 20))
                _text(d, (x0 + ns * cell + cell, 4), "h", box=False)
            x0 += (ns + 2) * cell + 12
        self._traces(d, f, x0)
        return np.asarray(img)

    def _traces(self, d, f, x0):
        sc = self.scene
        t_all, k = sc.time_all, sc.index[f]
        lo = np.searchsorted(t_all, t_all[k] - PANEL_SECONDS)
        left, right, top, bottom = x0 + 4, self.W - 8, 18, self.H - 14
        d.rectangle((left, top, right, bottom), outline=(160, 160, 160))
        mid = (top + bottom) / 2
        d.line((left, mid, right, mid), fill=(220, 220, 220))
        span = max(1, right - left)

        def px(t):
            return right - (t_all[k] - t) / PANEL_SECONDS * span

        legend = []
        for name, data, names, light in (("x", self.x, sc.sensor_names, False), ("y", self.y, sc.motor_names, True)):
            if data is None:
                continue
            for c in range(min(3, data.shape[1])):
                col = TRACE_COLORS[c % len(TRACE_COLORS)]
                if light:
                    col = tuple(int(v + (255 - v) * 0.5) for v in col)
                seg = data[lo:k + 1, c]
                step = max(1, len(seg) // span)
                ts, vs = t_all[lo:k + 1:step], np.clip(seg[::step], -1.2, 1.2)
                pts = list(zip(px(ts), mid - vs / 1.2 * (bottom - top) / 2))
                if len(pts) > 1:
                    d.line(pts, fill=col, width=1)
                label = names[c] if c < len(names) else str(c)
                legend.append((f"{name}: {label}", col))
        xl = left + 4
        for text, col in legend:
            d.text((xl, bottom + 1), text, fill=col)
            xl += d.textlength(text) + 10
        d.text((left, 3), f"last {PANEL_SECONDS:g} s  (x solid, y light)", fill=(60, 60, 60))


def write_video(log, out=None, camera="follow", env=0, grid=None, fps=30.0, size=(640, 480), seconds=None,
                start=None, panel=False, trail=True, frames=None, every_record=False, progress=None):
    """Write a video of run log `log` to `out` (.mp4 or .gif; default: the log's name, .mp4)
    and return its path. `grid` = (columns, rows) tiles envs env, env+1, ... with their labels;
    every_record draws each record once (played at fps) instead of sampling the time at fps."""
    from PIL import Image, ImageDraw

    from .render import CAMERAS, Renderer, camera_path
    from .scene import Scene, log_envs

    out = os.fspath(out) if out else os.path.splitext(os.fspath(log))[0] + ".mp4"
    ext = os.path.splitext(out)[1].lower()
    if ext not in FORMATS:
        raise ParamError(f"out: unknown video format '{ext or out}'; allowed: {', '.join(FORMATS)}")
    if ext == ".mp4":
        _ffmpeg()
    if not fps > 0:
        raise ParamError(f"fps: must be > 0, got {fps}")
    if camera not in CAMERAS:
        raise ParamError(f"camera: unknown camera '{camera}'; allowed: {', '.join(CAMERAS)}")
    nx, ny = grid or (1, 1)
    if panel and (nx, ny) != (1, 1):
        raise ParamError("panel: the brain panel draws one env; leave out --grid or --panel")
    W, H = size
    tw, th = (W // nx) // 2 * 2, (H // ny) // 2 * 2
    if tw < 16 or th < 16:
        raise ParamError(f"grid: {nx}x{ny} tiles of {W}x{H} pixels are smaller than 16x16; pass a larger --size")
    envs = list(range(env, env + nx * ny))
    n_env = log_envs(log)
    if env < 0 or envs[-1] >= n_env:
        what = f"grid: {nx}x{ny} needs envs {env}..{envs[-1]}" if grid else f"env: env {env} is not in the log"
        raise ParamError(f"{what}; the log has {n_env} envs (0..{n_env - 1})")
    scene = Scene(log, envs=envs, fps=fps, seconds=seconds, start=start, every_record=every_record)
    n = len(scene.times) if frames is None else min(frames, len(scene.times))
    renderer = Renderer(scene, trail=trail)
    cams = [camera_path(scene, i, camera, aspect=tw / th) for i in range(len(envs))]
    brain = Panel(scene, W, H // 2 // 2 * 2) if panel else None
    out_h = H + (brain.H if brain else 0)
    writer = _Writer(out, (W, out_h), fps)
    chunk = max(1, 64 // len(envs))
    try:
        for f0 in range(0, n, chunk):
            fr = list(range(f0, min(n, f0 + chunk)))
            slots = [i for _ in fr for i in range(len(envs))]
            fidx = [f for f in fr for _ in envs]
            views = renderer.views(slots, fidx, np.stack([cams[i][f] for i, f in zip(slots, fidx)]), (tw, th))
            for a, f in enumerate(fr):
                frame = np.full((out_h, W, 3), 255, np.uint8)
                for i in range(len(envs)):
                    r, c = divmod(i, nx)
                    frame[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = views[a * len(envs) + i]
                img = Image.fromarray(frame)
                d = ImageDraw.Draw(img)
                for i in range(len(envs)):
                    r, c = divmod(i, nx)
                    _text(d, (c * tw + 4, r * th + 4), scene.labels[i] if nx * ny > 1 else
                          f"{scene.config['body']}  {scene.labels[i]}")
                stamp = f"t = {scene.times[f]:.1f} s"
                _text(d, (W - 8 - d.textlength(stamp), 4), stamp)
                frame = np.asarray(img).copy()
                if brain:
                    frame[H:] = brain.draw(f)
                writer.add(frame)
            if progress:
                progress(fr[-1] + 1, n)
    except BaseException:
        writer.abort()
        raise
    writer.close()
    return out
