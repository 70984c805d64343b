"""Beyond the paper: which pattern the TWOWHEELED develops under the learning rule (default the
ULR; eps = 0.001, c_init = 1.2, Fig. 7's setting, c_init passed to every rule) for wheel sizes
from 1.0 to 1.2, for the rule's two readings (_twowheeled.RULES; for the ULR 'measured' and
'propagated' delta x_{t+1}), SEEDS seeds each, all in one batch; eps is the rule's rate
parameter (urate for DEP).

Each env's last third is labelled by metrics.classify and tested for learning alive
(_twowheeled.liveness); the figure stacks the label counts per wheel size (one panel per
reading) and plots the median speed, elongation and recurrence. The JSON holds the counts and
every env's numbers.

    taichi-so figure wheel_size_sweep [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                      [--controller ulr|pimax|dep] [--protocol paper|noisy]
"""

import numpy as np

from taichi_so import metrics
from taichi_so.figures import _twowheeled as tw

NAME = "wheel_size_sweep"
SIZES = np.round(np.linspace(1.0, 1.2, 9), 4)
C_INIT = 1.2


def main(argv=None):
    args, seeds, seconds, cfg = tw.setup(__doc__, argv)
    sizes = SIZES[::4] if args.smoke else SIZES

    conds = [(r, float(s)) for r in cfg.readings for s in sizes]
    sim = tw.batch([dict(eps=0.001, c_init=C_INIT, wheel_size=s, key=f"{r} {s}", **cfg.readings[r]) for r, s in conds],
                   seeds, cfg, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    rows = {f"{r} {s}": slice(i * seeds, (i + 1) * seeds) for i, (r, s) in enumerate(conds)}
    table = {k: tw.condition_summary(res, r, seeds) for k, r in rows.items()}
    claims = tw.alive_claims(res, rows)
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, c_init=C_INIT, wheel_sizes=[float(s) for s in sizes],
                  readings=list(cfg.readings), by_condition=table, claims=claims,
                  per_env={k: tw.per_env(res, range(r.start, r.stop)) for k, r in rows.items()},
                  diverged={**sim.diverged})
    tw.write(args.out, NAME, result, cfg, plot(table, sizes, list(cfg.readings)))
    print(f"{'reading, wheel size':>22s}  " + "  ".join(f"{lab:>16s}" for lab in metrics.LABELS) + f"  {'alive':>6s}")
    for k in rows:
        c, a = table[k]["labels"], table[k]["alive"]
        print(f"{k:>22s}  " + "  ".join(f"{c.get(lab, 0):16d}" for lab in metrics.LABELS) + f"  {a['holds']:>3d}/{a['of']:<2d}")
    tw.print_liveness(table)
    return result


def plot(table, sizes, readings):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
