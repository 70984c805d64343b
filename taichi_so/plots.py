"""Default plots of a run: the trajectory in the plane, and sensors/motors over time."""
from __future__ import annotations

import os

import numpy as np


def save_figure(fig, path, dpi=110):
    """Write a figure atomically (to a temporary file, then rename) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    tmp = os.fspath(path) + ".tmp.png"
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    os.replace(tmp, path)
    return os.fspath(path)


def plot_run(series: dict, sim, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = series["time"]
    pos = series["base_pos"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 5), gridspec_kw={"width_ratios": [1, 1.3]})
    for e in range(pos.shape[1]):
        ax.plot(pos[:, e, 0], pos[:, e, 1], lw=0.8 if e else 1.2, alpha=1.0 if e == 0 else 0.4)
    ax.plot(pos[0, 0, 0], pos[0, 0, 1], "ko", ms=4, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{sim.model.name}: base trajectory ({pos.shape[1]} env{'s' if pos.shape[1] > 1 else ''})")
    ax.legend(loc="best", fontsize=8)
    if "x" in series:
        for i, name in enumerate(sim.sensor_names[:6]):
            bx.plot(t, series["x"][:, 0, i], lw=0.8, label=f"x: {name}")
    if "y" in series:
        for i, name in enumerate(sim.motor_names[:6]):
            bx.plot(t, series["y"][:, 0, i], lw=0.8, ls="--", label=f"y: {name}")
    bx.set_xlabel("t [s]")
    bx.set_title("env 0: sensors x and motor commands y")
    bx.legend(loc="upper right", fontsize=7, ncol=2)
    return save_figure(fig, path)


def draw_body(ax, sim, title, trace=None, env=0):
    """Draw env `env` of `sim` on a 3-D axis: the kinematic tree as lines between joint
    origins, contact spheres as circles scaled by their radius, the ground, and an optional
    trace (k x 3) of the base."""
    R, p = sim.body_poses()
    centres, radii = sim.contact_points()
    par = sim.model.parent
    p, c, r = p[env], centres[env], radii[env]
    ax.cla()
    for b in range(1, len(par)):
        a = p[par[b]]
        ax.plot([a[0], p[b][0]], [a[1], p[b][1]], [a[2], p[b][2]], "-", color="tab:blue", lw=2)
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=10, color="k")
    if len(c):
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], s=20 + 3000 * r ** 2, facecolors="none", edgecolors="tab:orange")
    pts = [p] + ([c] if len(c) else [])
    if trace is not None and len(trace):
        ax.plot(trace[:, 0], trace[:, 1], 0 * trace[:, 2], "-", color="tab:green", lw=1)
    allp = np.concatenate(pts)
    mid, span = allp.mean(0), max(0.6, np.ptp(allp, axis=0).max()) / 2 + 0.1
    if trace is not None and len(trace):
        lo, hi = np.minimum(trace.min(0), allp.min(0)), np.maximum(trace.max(0), allp.max(0))
        mid, span = (lo + hi) / 2, max(0.6, (hi - lo)[:2].max()) / 2 + 0.2
    ax.set(xlim=(mid[0] - span, mid[0] + span), ylim=(mid[1] - span, mid[1] + span), zlim=(0, 2 * span),
           xlabel="x", ylabel="y", zlabel="z", title=title)
    xx, yy = np.meshgrid(np.linspace(mid[0] - span, mid[0] + span, 2), np.linspace(mid[1] - span, mid[1] + span, 2))
    ax.plot_surface(xx, yy, 0 * xx, alpha=0.15, color="gray")


def plot_sweep(summary, names, path):
    """Pattern labels (colour) and a metric over the grid: one panel per grid axis (1-D grids)
    or an image of the majority label (2-D grids)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summary["envs"]
    labels = sorted({r["pattern"] for r in rows})
    colour = {lab: plt.cm.tab10(i) for i, lab in enumerate(labels)}
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    xname = names[0]
    metric = "so2_index" if "so2_index" in rows[0] else "recurrence"
    for lab in labels:
        sel = [r for r in rows if r["pattern"] == lab]
        ax[0].scatter([r[xname] for r in sel], [r["seed_index"] for r in sel], color=colour[lab], label=lab, s=25)
        ax[1].scatter([r[xname] for r in sel], [r[metric] for r in sel], color=colour[lab], s=12)
    ax[0].set(xlabel=xname, ylabel="seed", title=f"{summary['body']}: pattern per env")
    ax[0].legend(fontsize=8)
    ax[1].set(xlabel=xname, ylabel=metric, title=f"{metric} (second half of the run)")
    return save_figure(fig, path)


def animate_log(log, out=None, frames=100, env=0):
    """A GIF (or MP4, by the extension of `out`) of a run log: the body in 3-D and its trace."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    from . import bodies
    from .errors import SnapshotError
    from .logs import read_log
    from .simulation import Simulation

    series, params, cfg = read_log(log)
    for key in ("base_pos", "base_quat", "q"):
        if key not in series:
            raise SnapshotError(f"{log}: missing series '{key}' (record 'base' and 'joints' to animate)")
    body = bodies.get(cfg["body"])
    if not 0 <= env < series["base_pos"].shape[1]:
        raise SnapshotError(f"{log}: env {env} is not in the log ({series['base_pos'].shape[1]} envs)")
    sim = Simulation(cfg["body"], controller="constant", params={k: params[k][env] for k in body.PARAMS if k in params})
    out = out or os.path.splitext(os.fspath(log))[0] + ".gif"
    T = series["base_pos"].shape[0]
    idx = np.unique(np.linspace(0, T - 1, min(frames, T)).astype(int))
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    snap = sim.snapshot()

    def frame(i):
        k = idx[i]
        snap["base_pos"][0] = series["base_pos"][k, env]
        snap["base_quat"][0] = series["base_quat"][k, env]
        snap["q"][0, 1:] = series["q"][k, env]
        sim.restore(snap)
        draw_body(ax, sim, f"{cfg['body']}  t = {series['time'][k]:.1f} s", trace=series["base_pos"][: k + 1, env])

    anim = FuncAnimation(fig, frame, frames=len(idx))
    mp4 = out.endswith(".mp4")
    tmp = out + (".tmp.mp4" if mp4 else ".tmp.gif")
    anim.save(tmp, writer=FFMpegWriter(fps=15) if mp4 else PillowWriter(fps=12))
    plt.close(fig)
    os.replace(tmp, out)
    return out


def plot_label_map(rows, names, path):
    """The majority pattern label of each grid cell (over its seeds) as an image over a 1-D or
    2-D grid, with the fraction of seeds that agree written in each cell."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from collections import Counter

    from .errors import ParamError

    if len(names) not in (1, 2):
        raise ParamError(f"plot: a label map needs a 1-D or 2-D grid, got {len(names)} axes ({', '.join(names)})")
    xs = sorted({r[names[0]] for r in rows})
    ys = sorted({r[names[1]] for r in rows}) if len(names) == 2 else [0.0]
    labels = sorted({r["pattern"] for r in rows})
    code = {lab: i for i, lab in enumerate(labels)}
    cells = {}
    for r in rows:
        cells.setdefault((r[names[0]], r[names[1]] if len(names) == 2 else 0.0), []).append(r["pattern"])
    img = np.full((len(ys), len(xs)), np.nan)
    agree = np.zeros_like(img)
    for (x, y), labs in cells.items():
        lab, n = Counter(labs).most_common(1)[0]
        img[ys.index(y), xs.index(x)] = code[lab]
        agree[ys.index(y), xs.index(x)] = n / len(labs)
    cmap = plt.get_cmap("tab10", max(len(labels), 1))
    fig, ax = plt.subplots(figsize=(max(5, 0.35 * len(xs) + 3), max(3, 0.35 * len(ys) + 2)))
    ax.imshow(img, origin="lower", cmap=cmap, vmin=-0.5, vmax=len(labels) - 0.5, aspect="auto")
    if len(xs) * len(ys) <= 400:
        for j in range(len(ys)):
            for i in range(len(xs)):
                ax.text(i, j, f"{agree[j, i]:.0%}", ha="center", va="center", fontsize=6)
    step = max(1, len(xs) // 10)
    ax.set_xticks(range(0, len(xs), step), [f"{v:.3g}" for v in xs[::step]])
    ax.set_xlabel(names[0])
    if len(names) == 2:
        step = max(1, len(ys) // 10)
        ax.set_yticks(range(0, len(ys), step), [f"{v:.3g}" for v in ys[::step]])
        ax.set_ylabel(names[1])
    else:
        ax.set_yticks([])
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(code[lab])) for lab in labels]
    ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("majority pattern per cell (share of seeds that agree)")
    return save_figure(fig, path)
