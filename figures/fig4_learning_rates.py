"""Fig. 4: TWOWHEELED trajectories under the learning rule (default the ULR) for learning rates
eps > 0.01 (irregular) and eps = 0.001 (the paper: converges to a large circular pattern), and
the fixed SO(2) controller.

One batch: the rule's two readings (_twowheeled.RULES: for the ULR 'measured' and 'propagated'
delta x_{t+1}) x rates 0.1, 0.03, 0.01, 0.001 (the rule's rate parameter: eps, or urate for
DEP), SEEDS seeds each, from the same starts; a second batch runs the fixed SO(2) controller
C = 1.5 R(0.15), h = 0.2 under the same noise protocol. Each env's last third is labelled by
metrics.classify. Claims and how they are counted:
  A  eps > 0.01 gives irregular trajectories        label 'irregular' (eps = 0.1, 0.03)
  B  eps = 0.001 converges to a circular pattern    label 'circular pattern' (periodic motion
                                                    on a recurrent, bounded path)
  C  the fixed SO(2) controller draws a circle/CP    label 'circle' or 'circular pattern'
  alive  learning alive in the last third (C still moves or the sensors still vary;
         _twowheeled.liveness), per condition
eps = 0.01 is shown for the transition. The figure shows env 0 of each condition (not chosen:
always the first seed).

    taichi-so figure fig4_learning_rates [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                         [--controller ulr|pimax|dep] [--protocol paper|noisy]
"""


from taichi_so.figures import _twowheeled as tw

NAME = "fig4_learning_rates"
EPS = (0.1, 0.03, 0.01, 0.001)
SO2 = dict(rho=1.5, alpha=0.15, h0=0.2)


def conditions(cfg):
    """[(key, params)] of the rule's readings x EPS; key f"{reading} {rate}={eps:g}"."""
    return [(f"{r} {cfg.rate_key(e)}", dict(eps=e, **d)) for r, d in cfg.readings.items() for e in EPS]


def claims_of(cfg):
    return {"A": ([f"{r} {cfg.rate_key(e)}" for r in cfg.readings for e in (0.1, 0.03)], ("irregular",)),
            "B": ([f"{r} {cfg.rate_key(0.001)}" for r in cfg.readings], ("circular pattern",))}


def main(argv=None):
    args, seeds, seconds, cfg = tw.setup(__doc__, argv)

    conds = conditions(cfg)
    sim = tw.batch([dict(p, key=k) for k, p in conds], seeds, cfg, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    # the fixed SO(2) controller under the same protocol (noise, noise_tau, noise_seconds of the setting)
    so2_sim = tw.batch([dict(SO2, key="so2 fixed")], seeds, cfg, seed=args.seed, controller="so2")
    so2_out, so2_start = tw.run(so2_sim, seconds)
    so2_res = tw.measure(so2_out, so2_start)

    rows = {k: slice(i * seeds, (i + 1) * seeds) for i, (k, _) in enumerate(conds)}
    conditions_ = {k: tw.condition_summary(res, s, seeds) for k, s in rows.items()}
    conditions_["so2 fixed"] = tw.condition_summary(so2_res, slice(0, seeds), seeds)
    claims = {}
    for name, (keys, labels) in claims_of(cfg).items():
        for k in keys:
            f = tw.fraction(res, rows[k], labels)
            claims[f"{name} {k}"] = dict(f, claim=labels[0], verdict=tw.verdict(f))
    f = tw.fraction(so2_res, slice(0, seeds), ("circle", "circular pattern"))
    claims["C so2 fixed"] = dict(f, claim="circle or circular pattern", verdict=tw.verdict(f))
    claims.update(tw.alive_claims(res, rows))
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, window=f"last {tw.LATE:.3g} of the run",
                  conditions=conditions_, claims=claims,
                  per_env={k: tw.per_env(res, range(s.start, s.stop)) for k, s in rows.items()},
                  per_env_so2=tw.per_env(so2_res, range(seeds)), diverged={**sim.diverged})
    fig = plot(out, start, so2_out, so2_start, rows, conditions_, cfg)
    tw.write(args.out, NAME, result, cfg, fig)
    tw.print_liveness(conditions_)
    for k, c in claims.items():
        print(f"claim {k}: {c['verdict']}" if k.startswith(tw.ALIVE_CLAIM) else f"claim {k}: {c['claim']}: {c['verdict']}")
    return result


def plot(out, start, so2_out, so2_start, rows, conditions, cfg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 4, figsize=(19, 14))
    xy = out["base_pos"][..., :2]
    rule = cfg.controller.upper()
    for r, reading in enumerate(cfg.readings):
        for a, eps in zip(ax[r], EPS):
            key = f"{reading} {cfg.rate_key(eps)}"
            e = rows[key].start
            tw.plot_path(a, xy[:, e], f"{rule} {key}, env {e}", start)
    for a, reading in zip(ax[2, :2], cfg.readings):
        key = f"{reading} {cfg.rate_key(0.001)}"
        e = rows[key].start
        tw.plot_path(a, xy[start:, e], f"{rule} {key}, env {e}: last third only")
    tw.plot_path(ax[2, 2], so2_out["base_pos"][:, 0, :2], "fixed SO(2): C = 1.5 R(0.15), h = 0.2, env 0", so2_start)
    tw.label_bars(ax[2, 3], conditions)
    return fig


if __name__ == "__main__":
    main()
