"""Default plots of a run (the trajectory in the plane, sensors and motors over time) and of a
sweep (patterns and a metric over the grid, the label map). Videos: taichi_so/video.py."""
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
