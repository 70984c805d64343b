"""Gallery of the bodies: each drawn at its initial pose in 3-D, and a short animation (GIF)
of each under a simple controller, written to figures/out/.

Segments are drawn as the kinematic tree (lines between joint origins), contact spheres as
circles scaled by their radius. Map worlds (the autistic vehicle) have no geometry.

    python figures/bodies.py [--bodies twowheeled hexapod ...] [--seconds 4] [--frames 40] [--smoke]
"""
import argparse
import os


import taichi_so as ts
from taichi_so.plots import draw_body as draw

OUT = os.path.join("figures", "out")
SHOW = {  # body -> (controller, params) for the animation
    "rail_wheel": ("fixed", {"c": 1.3, "noise": 0.1, "noise_seconds": 0.5}),
    "twowheeled": ("so2", {}),
    "chain": ("fixed", {"c": 1.3, "noise": 0.1, "noise_seconds": 0.5}),
    "humanoid": ("fixed", {"c": -1.2, "noise": 0.05, "noise_seconds": 0.5}),
    "hexapod": ("sine", {"amplitude": 0.8, "frequency": 1.0, "phase": 1.0}),
}


def gallery(names, seconds, frames, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    os.makedirs(out, exist_ok=True)
    written = []
    for name in names:
        ctrl, params = SHOW.get(name, ("fixed", {}))
        sim = ts.Simulation(name, controller=ctrl, params=params)
        if sim.model.map_n:
            continue
        fig = plt.figure(figsize=(5, 5))
        ax = fig.add_subplot(projection="3d")
        draw(ax, sim, f"{name}: initial pose")
        png = os.path.join(out, f"body_{name}.png")
        fig.savefig(png, dpi=100)
        steps = max(1, int(round(seconds / sim.dt / frames)))

        def frame(i, sim=sim, steps=steps, name=name):
            if i:
                sim.run(steps=steps, record=())
            draw(ax, sim, f"{name}  t = {sim.time:.2f} s")

        anim = FuncAnimation(fig, frame, frames=frames)
        gif = os.path.join(out, f"body_{name}.gif")
        anim.save(gif + ".tmp.gif", writer=PillowWriter(fps=10))
        os.replace(gif + ".tmp.gif", gif)
        plt.close(fig)
        written += [png, gif]
        print(f"{name}: {png}, {gif}")
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bodies", nargs="*", default=[b for b in SHOW if b in ts.body_names()])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--smoke", action="store_true", help="one body, 0.2 s, 2 frames (for the tests)")
    args = ap.parse_args(argv)
    if args.smoke:
        args.bodies, args.seconds, args.frames = ["twowheeled"], 0.2, 2
    return gallery(args.bodies, args.seconds, args.frames, args.out)


if __name__ == "__main__":
    main()
