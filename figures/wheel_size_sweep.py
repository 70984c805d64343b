"""Beyond the paper: which pattern the TWOWHEELED develops under the ULR (eps = 0.001,
c_init = 1.2, Fig. 7's setting) for wheel sizes from 1.0 to 1.2, for both readings of
delta x_{t+1} (_twowheeled.READINGS), SEEDS seeds each, all in one batch.

Each env's last third is labelled by metrics.classify; the figure stacks the label counts per
wheel size (one panel per reading) and plots the median speed, elongation and recurrence. The
JSON holds the counts and every env's numbers.

    taichi-so figure wheel_size_sweep [--smoke] [--seeds K] [--seconds S] [--out DIR]
"""
import argparse

import numpy as np

from taichi_so import metrics
from taichi_so.figures import _twowheeled as tw

NAME = "wheel_size_sweep"
SIZES = np.round(np.linspace(1.0, 1.2, 9), 4)
C_INIT = 1.2


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    tw.add_args(ap)
    args = ap.parse_args(argv)
    seeds, seconds = tw.sizes(args)
    sizes = SIZES[::4] if args.smoke else SIZES

    conds = [(r, float(s)) for r in tw.READINGS for s in sizes]
    sim = tw.batch([dict(eps=0.001, c_init=C_INIT, wheel_size=s, **tw.READINGS[r]) for r, s in conds], seeds, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    rows = {f"{r} {s}": slice(i * seeds, (i + 1) * seeds) for i, (r, s) in enumerate(conds)}
    table = {k: tw.condition_summary(res, r, seeds) for k, r in rows.items()}
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, c_init=C_INIT, wheel_sizes=[float(s) for s in sizes],
                  readings=list(tw.READINGS), by_condition=table,
                  per_env={k: tw.per_env(res, range(r.start, r.stop)) for k, r in rows.items()},
                  diverged={**sim.diverged})
    tw.write(args.out, NAME, result, plot(table, sizes))
    print(f"{'reading, wheel size':>22s}  " + "  ".join(f"{lab:>16s}" for lab in metrics.LABELS))
    for k in rows:
        c = table[k]["labels"]
        print(f"{k:>22s}  " + "  ".join(f"{c.get(lab, 0):16d}" for lab in metrics.LABELS))
    return result


def plot(table, sizes):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    readings = list(tw.READINGS)
    fig, ax = plt.subplots(1, len(readings) + 1, figsize=(6.5 * (len(readings) + 1), 4.8))
    width = 0.8 * (sizes[1] - sizes[0]) if len(sizes) > 1 else 0.02
    colour = {lab: plt.cm.tab10(i) for i, lab in enumerate(metrics.LABELS)}
    for a, r in zip(ax, readings):
        keys = [f"{r} {float(s)}" for s in sizes]
        bottom = np.zeros(len(keys))
        for lab in metrics.LABELS:
            n = np.array([table[k]["labels"].get(lab, 0) for k in keys])
            if n.any():
                a.bar(sizes, n, width=width, bottom=bottom, label=lab, color=colour[lab])
                bottom += n
        a.set(xlabel="wheel size", ylabel="seeds", title=f"{r}: pattern of the last third")
        a.legend(fontsize=8)
    for r, mk in zip(readings, ("o", "s")):
        keys = [f"{r} {float(s)}" for s in sizes]
        for k, ls in (("speed", "-"), ("elongation", "--"), ("recurrence", ":")):
            ax[-1].plot(sizes, [table[c]["median"][k] for c in keys], ls + mk, label=f"{r}: median {k}")
    ax[-1].set(xlabel="wheel size", title="median numbers (speed in m/s)")
    ax[-1].set_yscale("log")
    ax[-1].legend(fontsize=7)
    return fig


if __name__ == "__main__":
    main()
