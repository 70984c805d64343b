"""Beyond the paper: does the ULR's C become SO(2) on the TWOWHEELED, and does a circular
pattern appear, for other readings of the parameters the paper leaves open? One factor at a
time around two base settings: the Fig. 4 setting (measured delta x_{t+1}, eps = 0.001) and the
propagated reading at eps = 0.01, where C grows a rotation part (Fig. 5).

Factors: the perturbations the rule pairs (delta_x 1-3, docs/learning.md; first base only),
beta, sensor noise strength and colour, s4avg, the model rate eps_A, c_init, eps and the
control period dt (a separate batch per dt, since dt is shared by a batch). A last batch runs the same rule on an
ideal plant without any body, x' = y + noise in two uncoupled channels (the 'autistic' map
world with channels = 2), for delta_x 0, 2, 3 and eps = 0.001, 0.01, 0.1: what the rule does
on its own. Per condition, SEEDS seeds; counted over the last third of each run:
  SO(2)        so2_index < 0.1, |alpha| > 0.05 rad and rho > 0.5 (Fig. 5's test)
  labels       metrics.classify
and the medians of the sizes of the symmetric and antisymmetric parts of C's off-diagonal,
|C12 + C21| / 2 and |C21 - C12| / 2 (SO(2): the symmetric part vanishes; their signs differ
from seed to seed, so the JSON gives the signed medians too).

    taichi-so figure so2_sensitivity [--smoke] [--seeds K] [--seconds S] [--out DIR]
"""
import argparse

import numpy as np

from taichi_so.figures import _twowheeled as tw

NAME = "so2_sensitivity"
BASES = {"measured": dict(), "propagated eps=0.01": dict(eps=0.01, delta_x=2)}
FACTORS = {
    "delta_x": [1, 2, 3],
    "eps": [0.01, 0.003],
    "beta": [1.0, 2.0, 3.0],
    "noise": [0.01, 0.03, 0.3],
    "noise_tau": [0.1],
    "s4avg": [5.0, 15.0],
    "eps_A": [0.01, 0.5],
    "c_init": [0.0, 0.5, 1.2],
}
DTS = [0.02, 0.05]
IDEAL = [(d, e) for d in (0, 2, 3) for e in (0.001, 0.01, 0.1)]


def conditions():
    conds = []
    for base, over in BASES.items():
        conds.append(dict(over, key=f"{base}: base"))
        for name, values in FACTORS.items():
            if name in over or (name == "delta_x" and over):
                continue
            conds += [dict(over, key=f"{base}: {name}={v:g}", **{name: v}) for v in values]
    return conds


def summarise(res, rows, out):
    C = out["C"]
    so2 = tw.so2_test(res)
    table = {}
    for key, s in rows.items():
        c = tw.condition_summary(res, s, s.stop - s.start)
        c["so2"] = int(so2[s].sum())
        c["C_env0"] = np.round(C[-1, s.start], 4).tolist()
        table[key] = c
    return table


def ideal_plant(seeds, seconds, seed, conditions):
    """The ULR on x' = y + noise (two uncoupled channels), SEEDS seeds per (delta_x, eps), in
    one batch."""
    import taichi_so as ts
    from taichi_so.figures._twowheeled import SETTING

    p = {k: SETTING[k] for k in ("c_init", "beta", "eps_A", "noise", "noise_tau", "dt")}
    sim = ts.Simulation("autistic", envs=len(conditions) * seeds, seed=np.tile(ts.env_seeds(seed, seeds), len(conditions)),
                        controller="ulr", params=dict(p, channels=2, a=1.0,
                                                      delta_x=np.repeat([d for d, _ in conditions], seeds),
                                                      eps=np.repeat([e for _, e in conditions], seeds)))
    out = sim.run(seconds=seconds, record=("controller",), record_every=max(1, int(round(1.0 / sim.dt))))
    start = 2 * len(out["time"]) // 3
    C = out["C"][start:]
    res = tw.controller_structure(C)
    so2 = tw.so2_test(res)
    table = {}
    for i, (dx, eps) in enumerate(conditions):
        s = slice(i * seeds, (i + 1) * seeds)
        table[f"ideal delta_x={dx} eps={eps:g}"] = dict(
            seeds=seeds, so2=int(so2[s].sum()), labels={}, C_env0=np.round(C[-1, s.start], 4).tolist(),
            median=tw.structure_medians(res, np.arange(s.start, s.stop)))
    return table


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    tw.add_args(ap)
    args = ap.parse_args(argv)
    seeds, seconds = tw.sizes(args)
    if args.seeds is None and not args.smoke:
        seeds = 8

    conds = conditions()
    if args.smoke:      # the setting and one factor
        conds = conds[:2]
    sim = tw.batch([{k: v for k, v in c.items() if k != "key"} for c in conds], seeds, seed=args.seed)
    out, start = tw.run(sim, seconds)
    rows = {c["key"]: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(conds)}
    table = summarise(tw.measure(out, start), rows, out)
    diverged = {"main": {**sim.diverged}}
    for dt in DTS[:1] if args.smoke else DTS:
        sim = tw.batch([dict(over, dt=dt, substeps=int(round(dt / 0.001))) for over in BASES.values()], seeds,
                       seed=args.seed)
        o, st = tw.run(sim, seconds)
        dt_rows = {f"{base}: dt={dt:g}": slice(i * seeds, (i + 1) * seeds) for i, base in enumerate(BASES)}
        table.update(summarise(tw.measure(o, st), dt_rows, o))
        diverged[f"dt={dt:g}"] = {**sim.diverged}
    ideal = ideal_plant(seeds, seconds, args.seed, IDEAL[3:4] if args.smoke else IDEAL)
    table.update(ideal)
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, conditions=table, diverged=diverged)
    tw.write(args.out, NAME, result, plot(table))
    print(f"{'condition':>34s} {'SO(2)':>6s} {'|sym|':>7s} {'|anti|':>7s}  labels (median |(C12 + C21)/2|, |(C21 - C12)/2|)")
    for k, c in table.items():
        m = c["median"]
        print(f"{k:>34s} {c['so2']:>3d}/{c['seeds']:<2d} {m['abs_off_diagonal_symmetric']:7.3f} "
              f"{m['abs_off_diagonal_antisymmetric']:7.3f}  {c['labels']}")
    return result


def plot(table):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(table)
    fig, ax = plt.subplots(1, 2, figsize=(15, 5))
    x = np.arange(len(keys))
    ax[0].bar(x - 0.2, [table[k]["median"]["abs_off_diagonal_symmetric"] for k in keys], 0.4, label="|C12 + C21| / 2")
    ax[0].bar(x + 0.2, [table[k]["median"]["abs_off_diagonal_antisymmetric"] for k in keys], 0.4,
              label="|C21 - C12| / 2 (the SO(2) part)")
    ax[0].set_xticks(x, keys, rotation=60, ha="right", fontsize=8)
    ax[0].set_yscale("symlog", linthresh=0.01)
    ax[0].set(title="median |off-diagonal parts| of C, last third")
    ax[0].legend(fontsize=8)
    tw.label_bars(ax[1], table, [k for k in keys if table[k]["labels"]])   # the ideal plant has no path
    return fig


if __name__ == "__main__":
    main()
