"""Render speed: 60 s of video of one robot at 640x480 and 30 fps (1800 frames), per body.

For each body a 60-s run is simulated once (not timed here), then timed:
  ray-cast   the frames alone (taichi_so/render.py, kernels/raycast.py), no encoding
  mp4        `taichi-so animate --out x.mp4` as a user runs it: scene, frames, labels, H.264
  mp4+panel  the same with the brain panel under the view (640x720)
  gif        the same as GIF (Pillow; palette per frame)
The target is 120 s for the mp4 on 2 cores; the table gives each time and target / time.

    python benchmarks/render_speed.py [--seconds 60] [--bodies twowheeled hexapod humanoid] [--out DIR]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

import taichi_so as ts
from taichi_so.logs import write_log
from taichi_so.render import Renderer, camera_path
from taichi_so.scene import Scene
from taichi_so.video import write_video

SETUP = {   # body -> controller and parameters of a run that moves
    "twowheeled": ("so2", {}),
    "hexapod": ("sine", {"amplitude": 0.8, "frequency": 1.0, "phase": 1.0}),
    "humanoid": ("fixed", {"c": -1.2, "s4avg": 15, "noise": 0.05, "noise_seconds": 0.5}),
}
TARGET_S, FPS, SIZE = 120.0, 30.0, (640, 480)


def make_log(body, seconds, out):
    ctrl, params = SETUP[body]
    sim = ts.Simulation(body, controller=ctrl, params=params)
    every = max(1, int(round(1.0 / (FPS * sim.dt))))
    t0 = time.perf_counter()
    series = sim.run(steps=int(round(seconds / sim.dt)) // every * every,
                     record=("base", "joints", "sensors", "motors", "controller"), record_every=every)
    path = os.path.join(out, f"{body}.npz")
    write_log(path, sim, series)
    return path, time.perf_counter() - t0


def time_raycast(log, seconds):
    scene = Scene(log, fps=FPS, seconds=seconds)
    r = Renderer(scene)
    cams = camera_path(scene, 0, "follow", aspect=SIZE[0] / SIZE[1])
    r.views([0], [0], cams[:1], SIZE)                # compile (or load from the offline cache)
    t0 = time.perf_counter()
    n = len(scene.times)
    for f0 in range(0, n, 64):
        f = list(range(f0, min(n, f0 + 64)))
        r.views([0] * len(f), f, cams[f], SIZE)
    return n, time.perf_counter() - t0


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--bodies", nargs="+", default=list(SETUP), choices=list(SETUP))
    ap.add_argument("--out", default=None, help="keep the logs and videos here (default: a temporary folder)")
    args = ap.parse_args(argv)
    ts.init()
    out = args.out or tempfile.mkdtemp(prefix="render_speed_")
    os.makedirs(out, exist_ok=True)
    rows = []
    for body in args.bodies:
        log, sim_s = make_log(body, args.seconds, out)
        n, cast_s = time_raycast(log, args.seconds)
        mp4 = timed(lambda: write_video(log, os.path.join(out, f"{body}.mp4"), fps=FPS, size=SIZE))
        panel = timed(lambda: write_video(log, os.path.join(out, f"{body}_panel.mp4"), fps=FPS, size=SIZE, panel=True))
        gif = timed(lambda: write_video(log, os.path.join(out, f"{body}.gif"), fps=FPS, size=SIZE))
        mb = os.path.getsize(os.path.join(out, f"{body}.mp4")) / 1e6
        rows.append((body, n, sim_s, cast_s, mp4, panel, gif, mb))
        print(f"{body}: done", flush=True)
    print(f"\n{args.seconds:g} s of video at {SIZE[0]}x{SIZE[1]}, {FPS:g} fps, "
          f"{os.cpu_count()} cores; target {TARGET_S:g} s for the mp4\n")
    head = ("body", "frames", "simulate s", "ray-cast s", "frames/s", "mp4 s", "mp4+panel s", "gif s", "mp4 MB",
            "target/mp4")
    print(" | ".join(f"{h:>11}" for h in head))
    for body, n, sim_s, cast_s, mp4, panel, gif, mb in rows:
        vals = (body, n, f"{sim_s:.1f}", f"{cast_s:.1f}", f"{n / cast_s:.0f}", f"{mp4:.1f}", f"{panel:.1f}",
                f"{gif:.1f}", f"{mb:.1f}", f"{TARGET_S / mp4:.2f}x")
        print(" | ".join(f"{v:>11}" for v in vals))
    return rows


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
