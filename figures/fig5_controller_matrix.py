"""Fig. 5: the controller matrix C, the bias h and the two wheel velocities over time for the
TWOWHEELED under the learning rule (default the ULR); the paper (eps = 0.001): in the circular
pattern C is nearly SO(2) (C11 = C22, C12 = -C21) with small modulations, h periodic with a
slight bias.

One batch, SEEDS seeds per condition: the rule's two readings (_twowheeled.RULES; for the ULR
'measured' and 'propagated' delta x_{t+1}) at eps = 0.001 (Fig. 4's condition B, same seeds),
and the second reading at eps = 0.01, where (ULR) a rotation part of C grows within the run.
eps is the rule's rate parameter (urate for DEP). Measured over the last third of each run:
  SO(2)         _twowheeled.so2_test: so2_index (|C11 - C22| + |C12 + C21|) / ||C|| < 0.1,
                a real rotation |alpha| > 0.05 rad (c I has index 0 and alpha 0) and
                rho = ||C|| / sqrt 2 > 0.5
  off-diagonal  the symmetric and antisymmetric parts (C12 + C21) / 2 and (C21 - C12) / 2
  periodicity   the highest autocorrelation peak (lags 1-60 s) of h and of the wheel sensors
  alive         learning alive in the last third (_twowheeled.liveness)
The figure shows env 0 of each condition (always the first seed) and, after the run, 20 s of
its wheel sensors at full rate.

    taichi-so figure fig5_controller_matrix [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                            [--controller ulr|pimax|dep] [--protocol paper|noisy]
"""

import numpy as np

from taichi_so import metrics
from taichi_so.figures import _twowheeled as tw

NAME = "fig5_controller_matrix"


def conditions(cfg):
    """[(key, params)]: both readings at eps = 0.001 (the paper's), the second at eps = 0.01."""
    first, second = cfg.reading_names[:2]
    return [(f"{first} {cfg.rate_key(0.001)}", dict(eps=0.001, **cfg.readings[first])),
            (f"{second} {cfg.rate_key(0.001)}", dict(eps=0.001, **cfg.readings[second])),
            (f"{second} {cfg.rate_key(0.01)}", dict(eps=0.01, **cfg.readings[second]))]


def main(argv=None):
    args, seeds, seconds, cfg = tw.setup(__doc__, argv)

    conds = conditions(cfg)
    paper = [k for k, _ in conds[:2]]
    sim = tw.batch([dict(p, key=k) for k, p in conds], seeds, cfg, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    detail = sim.run(seconds=20.0, record=("sensors",), record_every=1)
    rows = {k: slice(i * seeds, (i + 1) * seeds) for i, (k, _) in enumerate(conds)}

    sym, anti = res["off_diagonal_symmetric"], res["off_diagonal_antisymmetric"]
    h_per = res["h_periodicity"]
    so2 = tw.so2_test(res)
    periodic = metrics.THRESHOLDS["periodic"]
    tests = {"C nearly SO(2) with a real rotation": so2, "h periodic": h_per > periodic,
             "wheel sensors periodic": res["sensor_periodicity"] > periodic,
             "in a circular pattern (Fig. 4 claim B)": np.array([lab == "circular pattern" for lab in res["label"]]),
             tw.ALIVE_CLAIM: res["alive"]}
    claims, conditions_ = {}, {}
    for key, s in rows.items():
        for name, ok in tests.items():
            f = dict(holds=int(ok[s].sum()), of=seeds, fraction=round(float(ok[s].mean()), 3))
            verdict = tw.alive_verdict(f) if name == tw.ALIVE_CLAIM else tw.verdict(f)
            claims[f"{name}: {key}"] = dict(f, verdict=verdict, paper_condition=key in paper)
        conditions_[key] = tw.condition_summary(res, s, seeds)
    per_env = {key: [dict(row, off_diagonal_symmetric=round(float(sym[e]), 4), off_diagonal_antisymmetric=round(float(anti[e]), 4),
                          C_mean=np.round(res["C_mean"][e], 4).tolist(), h_mean=np.round(res["h_mean"][e], 4).tolist(),
                          h_periodicity=round(float(h_per[e]), 3), sensor_periodicity=round(float(res["sensor_periodicity"][e]), 3))
                     for e, row in zip(range(s.start, s.stop), tw.per_env(res, range(s.start, s.stop)))]
               for key, s in rows.items()}
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, so2_index_max=tw.SO2_INDEX_MAX,
                  alpha_min_rad=tw.ALPHA_MIN, rho_min=tw.RHO_MIN, claims=claims, conditions=conditions_,
                  per_env=per_env, diverged={**sim.diverged})
    tw.write(args.out, NAME, result, cfg, plot(out, start, detail, rows))
    tw.print_liveness(conditions_)
    for k, c in claims.items():
        print(f"claim: {k}: {c['verdict']}")
    return result


def plot(out, start, detail, rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(len(rows), 4, figsize=(19, 4.0 * len(rows)), squeeze=False)
    t = out["time"]
    for r, (key, s) in enumerate(rows.items()):
        e = s.start
        C, h = out["C"][:, e], out["h"][:, e]
        a = ax[r]
        a[0].plot(t, C[:, 0, 0], label="C11")
        a[0].plot(t, C[:, 1, 1], "--", label="C22")
        a[1].plot(t, C[:, 0, 1], label="C12")
        a[1].plot(t, -C[:, 1, 0], "--", label="-C21")
        a[0].set(xlabel="t [s]", ylabel=f"{key}, env {e}", title="diagonal of C (SO(2): C11 = C22)")
        a[1].set(xlabel="t [s]", title="off-diagonal (SO(2): C12 = -C21)")
        a[2].plot(t, h[:, 0], label="h1")
        a[2].plot(t, h[:, 1], "--", label="h2")
        a[2].set(xlabel="t [s]", title="bias h")
        for b in a[:3]:
            b.axvline(t[start], color="gray", lw=0.6)
            b.legend(fontsize=8)
        td, x = detail["time"], detail["x"][:, e]
        a[3].plot(td, x[:, 0], lw=0.7, label="x1 (left wheel)")
        a[3].plot(td, x[:, 1], lw=0.7, label="x2 (right wheel)")
        a[3].set(xlabel="t [s]", title="wheel sensors, 20 s after the run (full rate)")
        a[3].legend(fontsize=8)
    return fig


if __name__ == "__main__":
    main()
