"""The atlas's maps: label shares per rule reading (rate against perturbation, facets c_init x
wheel size), the chirality map, the basin stage's CP map and the lambda_J map, from an atlas's
results.csv (taichi-so atlas) and, where given, chirality_growth.json; plus the candidate cells
for confirmation.

A candidate cell is a cell of the atlas (stage, rule, reading, rate, perturbation, axes) where a
claim of the paper holds in more than half of its seeds (issue 29: > 4 of 8); the claims and
their labels are taichi_so.atlas.CLAIMS, fixed before any atlas run was read:
  CP         label 'circular pattern' (Figs. 4 B, 5, 7 at size 1.15), any cell
  aligned    label 'aligned pattern' (Fig. 7 at size 1.1), any cell
  irregular  label 'irregular' at rate > 0.01 (Fig. 4 A), the main stage
Written: OUT/atlas_maps.png (label shares), OUT/atlas_chirality.png (|chirality| and the basin's
CP share), OUT/atlas_lambda.png (lambda_J, from --growth), OUT/atlas_maps.json (shares, the
candidate cells, counts) and OUT/atlas_tables.md (the tables of docs/atlas.md).

    taichi-so figure atlas_maps --atlas runs/atlas [--growth figures/out/chirality_growth.json] [--out DIR]
    taichi-so figure atlas_maps --smoke        # runs the atlas's smoke preset first, then draws it
"""
from __future__ import annotations

import collections
import os

import numpy as np

from taichi_so.figures import _cli

NAME = "atlas_maps"
LABELS = ("rest", "spin", "circle", "straight", "circular pattern", "aligned pattern", "irregular")
COLOURS = ("0.75", "tab:purple", "tab:blue", "tab:green", "tab:red", "tab:orange", "k")


def candidates(rows, body="twowheeled"):
    """taichi_so.atlas.candidates: the cells where a claim holds in more than half the seeds."""
    from taichi_so.atlas import candidates as found

    return found(rows, body)


def shares(rows):
    """Per stage, rule and reading: envs, the share of each label, alive envs, the |chirality| median."""
    out = []
    groups = collections.OrderedDict()
    for r in rows:
        groups.setdefault((r["stage"], r["rule"], r["reading"]), []).append(r)
    for (stage, rule, reading), rs in groups.items():
        lab = collections.Counter(r["pattern"] for r in rs)
        chi = [abs(float(r["chirality"])) for r in rs if r.get("chirality") not in (None, "", "nan")]
        out.append(dict(stage=stage, rule=rule, reading=reading, envs=len(rs),
                        labels={k: lab[k] / len(rs) for k in LABELS},
                        alive=sum(r["alive"] == "True" for r in rs),
                        diverged=sum(int(r["diverged_step"]) >= 0 for r in rs),
                        chirality_median=float(np.median(chi)) if chi else None))
    return out


def _readings(rows, stage):
    return list(dict.fromkeys((r["rule"], r["reading"]) for r in rows if r["stage"] == stage))


def plot_shares(rows, path):
    """One panel per rule reading and facet (c_init x wheel size): a stacked bar of the label
    shares per (rate, perturbation) cell."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from taichi_so.plots import save_figure

    main = [r for r in rows if r["stage"] == "main"]
    readings = _readings(main, "main")
    facets = list(dict.fromkeys((r.get("c_init", ""), r.get("wheel_size", "")) for r in main))
    fig, axs = plt.subplots(len(readings), max(1, len(facets)), figsize=(4.2 * max(1, len(facets)),
                                                                          1.9 * len(readings) + 0.6),
                            squeeze=False)
    for i, (rule, reading) in enumerate(readings):
        for j, (c, w) in enumerate(facets):
            ax = axs[i][j]
            sub = [r for r in main if (r["rule"], r["reading"]) == (rule, reading)
                   and (r.get("c_init", ""), r.get("wheel_size", "")) == (c, w)]
            groups = collections.OrderedDict()
            for r in sub:
                groups.setdefault((r["perturbation"], float(r["eps"])), []).append(r["pattern"])
            keys = sorted(groups, key=lambda k: (list(dict.fromkeys(r["perturbation"] for r in sub)).index(k[0]),
                                                 -k[1]))
            bottom = np.zeros(len(keys))
            for lab, col in zip(LABELS, COLOURS):
                h = np.array([groups[k].count(lab) / len(groups[k]) for k in keys])
                ax.bar(np.arange(len(keys)), h, bottom=bottom, color=col, width=0.9,
                       label=lab if (i, j) == (0, 0) else None)
                bottom += h
            ax.set_xticks(np.arange(len(keys)), [f"{p}\n{e:g}" for p, e in keys], fontsize=4, rotation=90)
            ax.set_yticks([])
            ax.set_title(f"{rule} {reading}, c_init {c} wheel {w}", fontsize=7)
    fig.legend(loc="upper center", ncol=len(LABELS), fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return save_figure(fig, path)


def plot_chirality(rows, path):
    """Left: median |chirality| of the main stage per rule reading (rows) and (perturbation, rate)
    (columns). Right: the basin stage's share of 'circular pattern' per rule reading, rho x alpha."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from taichi_so.plots import save_figure

    fig, axs = plt.subplots(1, 2, figsize=(16, 5))
    main = [r for r in rows if r["stage"] == "main"]
    readings = _readings(main, "main")
    cols = list(dict.fromkeys((r["perturbation"], float(r["eps"])) for r in main))
    M = np.full((len(readings), len(cols)), np.nan)
    for i, rr in enumerate(readings):
        for j, (p, e) in enumerate(cols):
            v = [abs(float(r["chirality"])) for r in main if (r["rule"], r["reading"]) == rr
                 and r["perturbation"] == p and float(r["eps"]) == e and r.get("chirality") not in (None, "", "nan")]
            M[i, j] = np.median(v) if v else np.nan
    im = axs[0].imshow(M, aspect="auto", cmap="viridis", vmin=0, vmax=1 / np.sqrt(2))
    axs[0].set_yticks(np.arange(len(readings)), [f"{a} {b}" for a, b in readings], fontsize=7)
    axs[0].set_xticks(np.arange(len(cols)), [f"{p} {e:g}" for p, e in cols], fontsize=5, rotation=90)
    axs[0].set_title("main stage: median |C_J| / ||C|| over the last third")
    fig.colorbar(im, ax=axs[0])
    basin = [r for r in rows if r["stage"] == "basin"]
    if basin:
        readings_b = _readings(basin, "basin")
        bc = list(dict.fromkeys((float(r["eps"]), float(r["c_init"]), float(r["c_angle"])) for r in basin))
        B = np.full((len(readings_b), len(bc)), np.nan)
        for i, rr in enumerate(readings_b):
            for j, (e, c, a) in enumerate(bc):
                v = [r["pattern"] == "circular pattern" for r in basin if (r["rule"], r["reading"]) == rr
                     and (float(r["eps"]), float(r["c_init"]), float(r["c_angle"])) == (e, c, a)]
                B[i, j] = np.mean(v) if v else np.nan
        im = axs[1].imshow(B, aspect="auto", cmap="magma", vmin=0, vmax=1)
        axs[1].set_yticks(np.arange(len(readings_b)), [f"{a} {b}" for a, b in readings_b], fontsize=7)
        axs[1].set_xticks(np.arange(len(bc)), [f"{e:g} {c:g}R({a:g})" for e, c, a in bc], fontsize=4, rotation=90)
        axs[1].set_title("basin stage: share of 'circular pattern' (rate, rho R(alpha))")
        fig.colorbar(im, ax=axs[1])
    fig.tight_layout()
    return save_figure(fig, path)


def plot_lambda(growth, path):
    """lambda_J [1/s] per rule and operating point from chirality_growth.json, both bodies."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from taichi_so.plots import save_figure

    rows = growth["rows"]
    dt = growth.get("dt", 0.01)
    fig, axs = plt.subplots(1, 2, figsize=(16, 6))
    for ax, body in zip(axs, ("autistic", "twowheeled")):
        rr = [r for r in rows if r["body"] == body]
        ys = list(dict.fromkeys((r["rule"], r["rate"]) for r in rr))
        xs = list(dict.fromkeys((r["perturbation"], r["c_init"]) for r in rr))
        M = np.full((len(ys), len(xs)), np.nan)
        for r in rr:
            v = r.get("lambda_J_cmp") if r.get("lambda_J_cmp") is not None else r["lambda_J"]
            if v is not None:
                M[ys.index((r["rule"], r["rate"])), xs.index((r["perturbation"], r["c_init"]))] = v / dt
        lim = np.nanpercentile(np.abs(M), 95) if np.isfinite(M).any() else 1.0
        im = ax.imshow(M, aspect="auto", cmap="RdBu_r", vmin=-lim, vmax=lim)
        ax.set_yticks(np.arange(len(ys)), [f"{a} {b:g}" for a, b in ys], fontsize=6)
        ax.set_xticks(np.arange(len(xs)), [f"{p}, c {c:g}" for p, c in xs], fontsize=6, rotation=60)
        ax.set_title(f"{'ideal plant' if body == 'autistic' else body}: lambda_J [1/s] (red: C_J grows)")
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    return save_figure(fig, path)


def tables(rows, found, info):
    """Markdown: label shares per rule reading and stage; candidate cells."""
    out = ["| stage | rule | reading | envs | " + " | ".join(LABELS) + " | alive | diverged | median abs chirality |",
           "|" + "---|" * (len(LABELS) + 7)]
    for s in shares(rows):
        out.append(f"| {s['stage']} | {s['rule']} | {s['reading']} | {s['envs']} | "
                   + " | ".join(f"{s['labels'][k]:.3f}" for k in LABELS)
                   + f" | {s['alive']} | {s['diverged']} | "
                   + ("n/a" if s["chirality_median"] is None else f"{s['chirality_median']:.2g}") + " |")
    from taichi_so.atlas import CELL_AXES, CELL_KEYS, MAJORITY

    out += ["", f"Candidate cells (a claim in more than {MAJORITY:g} of the seeds): {len(found)}", ""]
    if found:
        keys = [k for k in CELL_KEYS + CELL_AXES if any(k in f["cell"] for f in found)]
        out += ["| claim | " + " | ".join(keys) + " | holds |", "|" + "---|" * (len(keys) + 2)]
        for f in found:
            out.append(f"| {f['claim']} | " + " | ".join(f["cell"].get(k, "") for k in keys) + f" | {f['holds']}/{f['of']} |")
    if info:
        out += ["", "| stage | rule | envs | batches run | wall [s] | env-steps/s |", "|---|---|---|---|---|---|"]
        for i in info:
            rate = i.get("env_steps_per_s")
            out.append(f"| {i['stage']} | {i['rule']} | {i['envs']} | {i['ran']} | {i['wall']:.0f} | "
                       + ("n/a" if not rate else f"{rate:.3g}") + " |")
    return out


def main(argv=None):
    import json

    ap = _cli.parser(__doc__, out=None, smoke="run the atlas's smoke preset (~20 s) into OUT/atlas_smoke, then draw it",
                     resumes=False)
    ap.add_argument("--atlas", default=None, help="an atlas folder (holds results.csv; default out/atlas_twowheeled)")
    ap.add_argument("--growth", default=None, help="chirality_growth.json for the lambda_J map (optional)")
    args = ap.parse_args(argv)
    rows, body, out = _cli.atlas_input(args, NAME, default=os.path.join("out", "atlas_twowheeled"))
    found = candidates(rows, body)
    info = []
    summ = os.path.join(args.atlas, "summary.json")
    if os.path.exists(summ):
        with open(summ) as fh:
            info = json.load(fh).get("sweeps", [])
    plot_shares(rows, os.path.join(out, NAME + ".png"))
    plot_chirality(rows, os.path.join(out, "atlas_chirality.png"))
    if args.growth:
        with open(args.growth) as fh:
            plot_lambda(json.load(fh), os.path.join(out, "atlas_lambda.png"))
    lines = tables(rows, found, info)
    _cli.write_text(os.path.join(out, "atlas_tables.md"), "\n".join(lines) + "\n")
    for line in lines:
        print(line)
    from taichi_so.atlas import CLAIMS, MAJORITY

    counts = collections.Counter(f["claim"] for f in found)
    result = dict(figure=NAME, atlas=args.atlas, envs=len(rows), shares=shares(rows), candidates=found,
                  claims={k: dict(claim=f"cells where '{k}' holds in more than {MAJORITY:g} of the seeds",
                                  text=str(counts.get(k, 0))) for k in CLAIMS[body]})
    return _cli.finish(out, NAME, result)


if __name__ == "__main__":
    main()
