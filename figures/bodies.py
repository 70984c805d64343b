"""Gallery of the bodies, drawn by the ray-cast renderer (taichi_so/render.py): per body a PNG of
its initial pose and a short animation under a simple controller, and one montage of all
initial poses (the README's picture), written to figures/out/.

Every visual shape is drawn as it is declared (capsules, boxes, spheres), one colour per body
part. Map worlds (the autistic vehicle) have no geometry and are left out.

    python figures/bodies.py [--bodies twowheeled hexapod ...] [--seconds 4] [--frames 40] [--smoke]
"""
import os

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli

OUT = os.path.join("figures", "out")
SHOW = {  # body -> (controller, params) for the animation
    "rail_wheel": ("fixed", {"c": 1.3, "noise": 0.1, "noise_seconds": 0.5}),
    "twowheeled": ("so2", {}),
    "chain": ("fixed", {"c": 1.3, "noise": 0.1, "noise_seconds": 0.5}),
    "humanoid": ("fixed", {"c": -1.2, "noise": 0.05, "noise_seconds": 0.5}),
    "hexapod": ("sine", {"amplitude": 0.8, "frequency": 1.0, "phase": 1.0}),
}
SIZE = (480, 360)


def body_log(name, seconds, frames, out):
    """Simulate `name` for `seconds` under its SHOW controller, recording `frames` frames (the
    initial pose first); write the log and return its path."""
    from taichi_so.logs import write_log

    ctrl, params = SHOW.get(name, ("fixed", {}))
    sim = ts.Simulation(name, controller=ctrl, params=params)
    if sim.model.map_n:
        return None
    every = max(1, int(round(seconds / sim.dt / max(1, frames - 1))))
    first = sim.run(steps=1, record=("base", "joints"))
    rest = sim.run(steps=every * (frames - 1), record=("base", "joints"), record_every=every)
    series = {k: np.concatenate([first[k], rest[k]]) for k in first}
    log = os.path.join(out, f"body_{name}.npz")
    write_log(log, sim, series)
    return log


def first_frame(log, size=SIZE):
    """(H, W, 3) uint8: the body at the log's first record, from the follow camera."""
    from taichi_so.render import Renderer, camera_path
    from taichi_so.scene import Scene

    scene = Scene(log, every_record=True)
    cam = camera_path(scene, 0, "follow", aspect=size[0] / size[1])[:1]
    return Renderer(scene).views([0], [0], cam, size)[0]


def gallery(names, seconds, frames, out):
    from PIL import Image, ImageDraw

    from taichi_so.video import write_video

    os.makedirs(out, exist_ok=True)
    written, tiles = [], []
    for name in names:
        log = body_log(name, seconds, frames, out)
        if log is None:
            continue
        png = os.path.join(out, f"body_{name}.png")
        img = Image.fromarray(first_frame(log))
        ImageDraw.Draw(img).text((6, 4), name, fill=(20, 20, 20))
        _cli.atomic_image(img, png)
        gif = write_video(log, os.path.join(out, f"body_{name}.gif"), fps=10.0, size=SIZE, every_record=True)
        tiles.append(img)
        written += [png, gif]
        print(f"{name}: {png}, {gif}")
    if len(tiles) > 1:
        cols = 3
        rows = -(-len(tiles) // cols)
        sheet = Image.new("RGB", (cols * SIZE[0], rows * SIZE[1]), (255, 255, 255))
        for k, im in enumerate(tiles):
            sheet.paste(im, ((k % cols) * SIZE[0], (k // cols) * SIZE[1]))
        montage = os.path.join(out, "bodies.png")
        _cli.atomic_image(sheet, montage)
        written.append(montage)
        print(f"montage: {montage}")
    return written


def main(argv=None):
    ap = _cli.parser(__doc__, out=OUT, smoke="one body, 0.2 s, 2 frames (for the tests)", resumes=False)
    ap.add_argument("--bodies", nargs="*", default=[b for b in SHOW if b in ts.body_names()])
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated seconds of each animation (default 4)")
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args(argv)
    seconds = args.seconds
    if args.smoke:
        args.bodies, seconds, args.frames = ["twowheeled"], 0.2, 2
    return gallery(args.bodies, seconds, args.frames, args.out)


if __name__ == "__main__":
    main()
