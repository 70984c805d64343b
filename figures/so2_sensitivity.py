"""Beyond the paper: does the learning rule's C (default the ULR) become SO(2) on the
TWOWHEELED, and does a circular pattern appear, for other readings of the parameters the paper
leaves open? One factor at a time around two base settings: the Fig. 4 setting (the rule's
first reading, for the ULR measured delta x_{t+1}, eps = 0.001) and the second reading at
eps = 0.01 (for the ULR: propagated, where C grows a rotation part, Fig. 5). eps is the rule's
rate parameter (urate for DEP).

Factors: the rule's reading parameter over its other values (the ULR: the perturbations the
rule pairs, delta_x 1-3, docs/learning.md; PiMax: delta_x; DEP: chi_norm; first base only),
beta, sensor noise strength and colour, s4avg, the model rate eps_A, c_init, eps (first base
only), the rule's own open parameters (PiMax: the Σ rate eps_sigma and the whitening ridge
sigma_ridge; DEP: timedist and synboost) and the control period dt = 0.02, 0.05 s, i.e.
LPZRobots' controlinterval 2 and 5 at a 0.01 s physics step (a separate batch per dt, since dt
is shared by a batch; the physics step stays tw.PHYSICS_STEP). A
factor the rule does not have (DEP: beta) is left out with a note. Noise strength and colour
act for the protocol's noise interval (paper: the first 5 s only; noisy: the whole run). A
last batch runs the same rule on an ideal plant without any body, x' = y + noise in two
uncoupled channels (the 'autistic' map world with channels = 2), for the reading parameter at
0, 2, 3 (delta_x; DEP: chi_norm 0, 1) and eps = 0.001, 0.01, 0.1: what the rule does on its
own. Per condition, SEEDS seeds; counted over the last third of each run:
  SO(2)        so2_index < 0.1, |alpha| > 0.05 rad and rho > 0.5 (Fig. 5's test)
  labels       metrics.classify
  alive        learning alive in the last third (_twowheeled.liveness)
and the medians of the sizes of the symmetric and antisymmetric parts of C's off-diagonal,
|C12 + C21| / 2 and |C21 - C12| / 2 (SO(2): the symmetric part vanishes; their signs differ
from seed to seed, so the JSON gives the signed medians too).

    taichi-so figure so2_sensitivity [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                     [--controller ulr|pimax|dep] [--protocol paper|noisy]
"""

import numpy as np

from taichi_so.figures import _twowheeled as tw

NAME = "so2_sensitivity"
READING = "reading"     # FACTORS' stand-in for the rule's reading parameter (delta_x, chi_norm)
FACTORS = {
    READING: None,      # the reading parameter's other integer values (ULR: delta_x 1, 2, 3)
    "eps": [0.01, 0.003],
    "beta": [1.0, 2.0, 3.0],
    "noise": [0.01, 0.03, 0.3],
    "noise_tau": [0.1],
    "s4avg": [5.0, 15.0],
    "eps_A": [0.01, 0.5],
    "c_init": [0.0, 0.5, 1.2],
    # the rule's own open parameters (left out for a rule without them)
    "eps_sigma": [0.001, 0.1],          # PiMax: rate of the running covariance Σ
    "sigma_ridge": [1e-8, 1e-12],       # PiMax: the ridge that ends the whitening's scale-freedom
    "timedist": [2.0, 5.0],             # DEP: θ, the time distance of the product terms
    "synboost": [1.4, 10.0],            # DEP: κ, the gain of the normalised C
}
FIRST_BASE_ONLY = (READING, "eps")
DTS = [0.02, 0.05]
IDEAL_EPS = (0.001, 0.01, 0.1)
IDEAL_DELTA_X = (0, 2, 3)


def reading_param(cfg):
    """The parameter the rule's readings set (delta_x for ulr and pimax, chi_norm for dep)."""
    names = {k for d in cfg.readings.values() for k in d}
    assert len(names) == 1, cfg.readings
    return names.pop()


def bases(cfg):
    first, second = cfg.reading_names[:2]
    return {first: dict(eps=0.001, **cfg.readings[first]),
            f"{second} {cfg.rate_key(0.01)}": dict(eps=0.01, **cfg.readings[second])}


def factor_values(cfg, name, base):
    """The values of factor name for the rule, or None if the rule lacks it."""
    if name == READING:
        param = reading_param(cfg)
        rng = tw.param_range(param, cfg.controller)
        if rng is None:
            return None
        lo, hi = int(np.ceil(rng[0])), int(np.floor(min(rng[1], 10)))
        return [v for v in range(lo, hi + 1) if v != base[param]]
    param = cfg.rate if name == "eps" else name
    if not any(param in t for t in tw._tables(cfg.controller)):
        return None
    return FACTORS[name]


def conditions(cfg):
    conds = []
    for i, (base, over) in enumerate(bases(cfg).items()):
        conds.append(dict(over, key=f"{base}: base"))
        for name in FACTORS:
            if name in FIRST_BASE_ONLY and i > 0:
                continue
            values = factor_values(cfg, name, over)
            if values is None:
                cfg.note(f"controller '{cfg.controller}' has no parameter '{name}': factor left out")
                continue
            param = reading_param(cfg) if name == READING else name
            for v in values:
                label = cfg.rate_key(v) if name == "eps" else f"{param}={v:g}"
                conds.append(dict(over, key=f"{base}: {label}", **{param: v}))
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


def ideal_conditions(cfg):
    param = reading_param(cfg)
    values = IDEAL_DELTA_X if param == "delta_x" else sorted({d[param] for d in cfg.readings.values()})
    return [(param, v, e) for v in values for e in IDEAL_EPS]


def ideal_plant(seeds, seconds, seed, conditions, cfg):
    """The rule on x' = y + noise (two uncoupled channels), SEEDS seeds per (reading, eps), in
    one batch, under the protocol's noise."""
    keys = [f"ideal {param}={v:g} {cfg.rate_key(e)}" for param, v, e in conditions]
    sim = tw.batch([dict(channels=2, a=1.0, eps=e, key=k, **{param: v}) for (param, v, e), k in zip(conditions, keys)],
                   seeds, cfg, seed=seed, body="autistic")
    out = sim.run(seconds=seconds, record=("sensors", "controller"), record_every=max(1, int(round(1.0 / sim.dt))))
    start = 2 * len(out["time"]) // 3
    C = out["C"][start:]
    res = dict(tw.controller_structure(C), **tw.liveness(out, start))
    so2 = tw.so2_test(res)
    table = {}
    for i, key in enumerate(keys):
        s = slice(i * seeds, (i + 1) * seeds)
        c = tw.condition_summary(res, s, seeds)
        c["so2"] = int(so2[s].sum())
        c["C_env0"] = np.round(C[-1, s.start], 4).tolist()
        table[key] = c
    return table


def main(argv=None):
    args, seeds, seconds, cfg = tw.setup(__doc__, argv)
    if args.seeds is None and not args.smoke:
        seeds = 8

    conds = conditions(cfg)
    if args.smoke:      # the setting and one factor
        conds = conds[:2]
    sim = tw.batch(conds, seeds, cfg, seed=args.seed)
    out, start = tw.run(sim, seconds)
    rows = {c["key"]: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(conds)}
    table = summarise(tw.measure(out, start), rows, out)
    diverged = {"main": {**sim.diverged}}
    for dt in DTS[:1] if args.smoke else DTS:
        dt_conds = [dict(over, dt=dt, substeps=int(round(dt / tw.PHYSICS_STEP)), key=f"{base}: dt={dt:g}")
                    for base, over in bases(cfg).items()]
        sim = tw.batch(dt_conds, seeds, cfg, seed=args.seed)
        o, st = tw.run(sim, seconds)
        dt_rows = {c["key"]: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(dt_conds)}
        table.update(summarise(tw.measure(o, st), dt_rows, o))
        diverged[f"dt={dt:g}"] = {**sim.diverged}
    ideal = ideal_conditions(cfg)
    table.update(ideal_plant(seeds, seconds, args.seed, ideal[3:4] if args.smoke else ideal, cfg))
    claims = {f"{tw.ALIVE_CLAIM}: {k}": dict(c["alive"], claim=tw.ALIVE_CLAIM, verdict=tw.alive_verdict(c["alive"]))
              for k, c in table.items()}
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, conditions=table, claims=claims, diverged=diverged)
    tw.write(args.out, NAME, result, cfg, plot(table))
    print(f"{'condition':>34s} {'SO(2)':>6s} {'|sym|':>7s} {'|anti|':>7s} {'alive':>6s}  labels "
          f"(median |(C12 + C21)/2|, |(C21 - C12)/2|)")
    for k, c in table.items():
        m, a = c["median"], c["alive"]
        print(f"{k:>34s} {c['so2']:>3d}/{c['seeds']:<2d} {m['abs_off_diagonal_symmetric']:7.3f} "
              f"{m['abs_off_diagonal_antisymmetric']:7.3f} {a['holds']:>3d}/{a['of']:<2d}  {c['labels']}")
    tw.print_liveness(table)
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
