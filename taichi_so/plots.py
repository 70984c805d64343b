"""Default plots of a run: the trajectory in the plane, and sensors/motors over time."""
from __future__ import annotations

import os

import numpy as np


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
    fig.tight_layout()
    tmp = os.fspath(path) + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return os.fspath(path)
