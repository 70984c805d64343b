"""Fig. 4: TWOWHEELED trajectories under the ULR for learning rates eps > 0.01 (irregular) and
eps = 0.001 (the paper: converges to a large circular pattern), and the fixed SO(2) controller.

One batch: the two readings of delta x_{t+1} (_twowheeled.READINGS: 'measured' and
'propagated') x eps = 0.1, 0.03, 0.01, 0.001, SEEDS seeds each, from the same starts; a second
batch runs the fixed SO(2) controller C = 1.5 R(0.15), h = 0.2 with the same noise. Each env's
last third is labelled by metrics.classify. Claims and how they are counted:
  A  eps > 0.01 gives irregular trajectories        label 'irregular' (eps = 0.1, 0.03)
  B  eps = 0.001 converges to a circular pattern    label 'circular pattern' (periodic motion
                                                    on a recurrent, bounded path)
  C  the fixed SO(2) controller draws a circle/CP    label 'circle' or 'circular pattern'
eps = 0.01 is shown for the transition. The figure shows env 0 of each condition (not chosen:
always the first seed).

    taichi-so figure fig4_learning_rates [--smoke] [--seeds K] [--seconds S] [--out DIR]
"""
import argparse


from taichi_so.figures import _twowheeled as tw

NAME = "fig4_learning_rates"
EPS = (0.1, 0.03, 0.01, 0.001)
CONDITIONS = [dict(key=f"{r} eps={e:g}", eps=e, **d) for r, d in tw.READINGS.items() for e in EPS]
SO2 = dict(rho=1.5, alpha=0.15, h0=0.2)
CLAIMS = {"A": ([f"{r} eps={e:g}" for r in tw.READINGS for e in (0.1, 0.03)], ("irregular",)),
          "B": ([f"{r} eps=0.001" for r in tw.READINGS], ("circular pattern",))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    tw.add_args(ap)
    args = ap.parse_args(argv)
    seeds, seconds = tw.sizes(args)

    conds = [{k: v for k, v in c.items() if k != "key"} for c in CONDITIONS]
    sim = tw.batch(conds, seeds, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    so2_sim = tw.batch([dict(SO2, noise=tw.SETTING["noise"], noise_tau=1.0)], seeds, seed=args.seed, controller="so2")
    so2_out, so2_start = tw.run(so2_sim, seconds)
    so2_res = tw.measure(so2_out, so2_start)

    rows = {c["key"]: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(CONDITIONS)}
    conditions = {k: tw.condition_summary(res, s, seeds) for k, s in rows.items()}
    conditions["so2 fixed"] = tw.condition_summary(so2_res, slice(0, seeds), seeds)
    claims = {}
    for name, (keys, labels) in CLAIMS.items():
        for k in keys:
            f = tw.fraction(res, rows[k], labels)
            claims[f"{name} {k}"] = dict(f, claim=labels[0], verdict=tw.verdict(f))
    f = tw.fraction(so2_res, slice(0, seeds), ("circle", "circular pattern"))
    claims["C so2 fixed"] = dict(f, claim="circle or circular pattern", verdict=tw.verdict(f))
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, window=f"last {tw.LATE:.3g} of the run",
                  conditions=conditions, claims=claims,
                  per_env={k: tw.per_env(res, range(s.start, s.stop)) for k, s in rows.items()},
                  per_env_so2=tw.per_env(so2_res, range(seeds)), diverged={**sim.diverged})
    fig = plot(out, start, so2_out, so2_start, rows, conditions)
    tw.write(args.out, NAME, result, fig)
    for k, c in claims.items():
        print(f"claim {k}: {c['claim']}: {c['verdict']}")
    return result


def plot(out, start, so2_out, so2_start, rows, conditions):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 4, figsize=(19, 14))
    xy = out["base_pos"][..., :2]
    for r, reading in enumerate(tw.READINGS):
        for a, eps in zip(ax[r], EPS):
            key = f"{reading} eps={eps:g}"
            e = rows[key].start
            tw.plot_path(a, xy[:, e], f"ULR {key}, env {e}", start)
    e = rows["measured eps=0.001"].start
    tw.plot_path(ax[2, 0], xy[start:, e], f"measured eps=0.001, env {e}: last third only")
    e = rows["propagated eps=0.001"].start
    tw.plot_path(ax[2, 1], xy[start:, e], f"propagated eps=0.001, env {e}: last third only")
    tw.plot_path(ax[2, 2], so2_out["base_pos"][:, 0, :2], "fixed SO(2): C = 1.5 R(0.15), h = 0.2, env 0", so2_start)
    tw.label_bars(ax[2, 3], conditions)
    return fig


if __name__ == "__main__":
    main()
