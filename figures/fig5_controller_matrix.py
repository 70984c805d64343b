"""Fig. 5: the controller matrix C, the bias h and the two wheel velocities over time for the
TWOWHEELED under the ULR; the paper (eps = 0.001): in the circular pattern C is nearly SO(2)
(C11 = C22, C12 = -C21) with small modulations, h periodic with a slight bias.

One batch, SEEDS seeds per condition: both readings of delta x_{t+1} (_twowheeled.READINGS) at
eps = 0.001 (Fig. 4's condition B, same seeds), and the 'propagated' reading at eps = 0.01,
where a rotation part of C grows within the run. Measured over the last third of each run:
  SO(2)         _twowheeled.so2_test: so2_index (|C11 - C22| + |C12 + C21|) / ||C|| < 0.1,
                a real rotation |alpha| > 0.05 rad (c I has index 0 and alpha 0) and
                rho = ||C|| / sqrt 2 > 0.5
  off-diagonal  the symmetric and antisymmetric parts (C12 + C21) / 2 and (C21 - C12) / 2
  periodicity   the highest autocorrelation peak (lags 1-60 s) of h and of the wheel sensors
The figure shows env 0 of each condition (always the first seed) and, after the run, 20 s of
its wheel sensors at full rate.

    taichi-so figure fig5_controller_matrix [--smoke] [--seeds K] [--seconds S] [--out DIR]
"""
import argparse

import numpy as np

from taichi_so import metrics
from taichi_so.figures import _twowheeled as tw

NAME = "fig5_controller_matrix"
CONDITIONS = [dict(key="measured eps=0.001", eps=0.001, **tw.READINGS["measured"]),
              dict(key="propagated eps=0.001", eps=0.001, **tw.READINGS["propagated"]),
              dict(key="propagated eps=0.01", eps=0.01, **tw.READINGS["propagated"])]
PAPER = ("measured eps=0.001", "propagated eps=0.001")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    tw.add_args(ap)
    args = ap.parse_args(argv)
    seeds, seconds = tw.sizes(args)

    sim = tw.batch([{k: v for k, v in c.items() if k != "key"} for c in CONDITIONS], seeds, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    detail = sim.run(seconds=20.0, record=("sensors",), record_every=1)
    rows = {c["key"]: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(CONDITIONS)}

    w = slice(start, None)
    C = out["C"][w]
    dt = float(np.median(np.diff(out["time"][w])))
    sym, anti = res["off_diagonal_symmetric"], res["off_diagonal_antisymmetric"]
    h_per = metrics.periodicity(metrics.smooth(out["h"][w], round(1 / dt)), int(1 / dt),
                                min(int(60 / dt), C.shape[0] // 2 - 2))[0]
    so2 = tw.so2_test(res)
    periodic = metrics.THRESHOLDS["periodic"]
    tests = {"C nearly SO(2) with a real rotation": so2, "h periodic": h_per > periodic,
             "wheel sensors periodic": res["sensor_periodicity"] > periodic,
             "in a circular pattern (Fig. 4 claim B)": np.array([lab == "circular pattern" for lab in res["label"]])}
    claims, conditions = {}, {}
    for key, s in rows.items():
        for name, ok in tests.items():
            f = dict(holds=int(ok[s].sum()), of=seeds, fraction=round(float(ok[s].mean()), 3))
            claims[f"{name}: {key}"] = dict(f, verdict=tw.verdict(f), paper_condition=key in PAPER)
        c = tw.condition_summary(res, s, seeds)
        c["median"]["h_periodicity"] = float(np.nanmedian(h_per[s]))
        conditions[key] = c
    per_env = {key: [dict(row, off_diagonal_symmetric=round(float(sym[e]), 4), off_diagonal_antisymmetric=round(float(anti[e]), 4),
                          C_mean=np.round(res["C_mean"][e], 4).tolist(), h_mean=np.round(res["h_mean"][e], 4).tolist(),
                          h_periodicity=round(float(h_per[e]), 3), sensor_periodicity=round(float(res["sensor_periodicity"][e]), 3))
                     for e, row in zip(range(s.start, s.stop), tw.per_env(res, range(s.start, s.stop)))]
               for key, s in rows.items()}
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, so2_index_max=tw.SO2_INDEX_MAX,
                  alpha_min_rad=tw.ALPHA_MIN, rho_min=tw.RHO_MIN, claims=claims, conditions=conditions,
                  per_env=per_env, diverged={**sim.diverged})
    tw.write(args.out, NAME, result, plot(out, start, detail, rows))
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
