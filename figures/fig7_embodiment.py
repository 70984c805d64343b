"""Fig. 7: the role of embodiment for the TWOWHEELED under the learning rule (default the ULR;
eps = 0.001, c_init = 1.2): wheel size 1.1 (the paper: an aligned wiggly pattern), 1.15
(circular again, other fine structure) and the 1.5:1.75 fore-aft asymmetry with wheel size 1.2
(mostly circular, less regular).

One batch of the three bodies x the rule's two readings (_twowheeled.RULES; for the ULR
'measured' and 'propagated' delta x_{t+1}) x SEEDS seeds from the same starts; eps is the
rule's rate parameter (urate for DEP), and the caption's cInit = 1.2 is passed to every rule
(DEP too). The asymmetry is the body parameter fore_aft_ratio = 1.5 / 1.75
(bodies/twowheeled.py says how it is read). Each env's last third is labelled by
metrics.classify; claims are counted as
  size 1.1         label 'aligned pattern'
  size 1.15        label 'circular pattern'
  1.2, 1.5:1.75    label 'circular pattern'
  alive            learning alive in the last third (_twowheeled.liveness), per condition
The figure shows env 0 of each body and reading (always the first seed) and the label counts.

    taichi-so figure fig7_embodiment [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                     [--controller ulr|pimax|dep] [--protocol paper|noisy]
"""


from taichi_so.figures import _twowheeled as tw

NAME = "fig7_embodiment"
C_INIT = 1.2
BODIES = [
    dict(key="wheel 1.1", wheel_size=1.1, fore_aft_ratio=1.0, claim="aligned pattern"),
    dict(key="wheel 1.15", wheel_size=1.15, fore_aft_ratio=1.0, claim="circular pattern"),
    dict(key="wheel 1.2, 1.5:1.75", wheel_size=1.2, fore_aft_ratio=1.5 / 1.75, claim="circular pattern"),
]


def conditions(cfg):
    """[(key, claim, params)]: the rule's readings x BODIES, key f"{reading}: {body}"."""
    return [(f"{r}: {b['key']}", b["claim"], dict(eps=0.001, c_init=C_INIT, wheel_size=b["wheel_size"],
                                                   fore_aft_ratio=b["fore_aft_ratio"], **d))
            for r, d in cfg.readings.items() for b in BODIES]


def main(argv=None):
    args, seeds, seconds, cfg = tw.setup(__doc__, argv)

    conds = conditions(cfg)
    sim = tw.batch([dict(p, key=k) for k, _, p in conds], seeds, cfg, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    rows = {k: slice(i * seeds, (i + 1) * seeds) for i, (k, _, _) in enumerate(conds)}
    conditions_ = {k: tw.condition_summary(res, s, seeds) for k, s in rows.items()}
    claims = {}
    for key, claim, _ in conds:
        f = tw.fraction(res, rows[key], (claim,))
        claims[key] = dict(f, claim=claim, verdict=tw.verdict(f))
    claims.update(tw.alive_claims(res, rows))
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, c_init=C_INIT, conditions=conditions_, claims=claims,
                  per_env={k: tw.per_env(res, range(s.start, s.stop)) for k, s in rows.items()},
                  diverged={**sim.diverged})
    tw.write(args.out, NAME, result, cfg, plot(out, start, rows, conditions_))
    tw.print_liveness(conditions_)
    for k, c in claims.items():
        print(f"claim {k}: {c['verdict']}" if k.startswith(tw.ALIVE_CLAIM) else f"claim {k}: {c['claim']}: {c['verdict']}")
    return result


def plot(out, start, rows, conditions):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 4, figsize=(20, 10))
    xy = out["base_pos"][..., :2]
    for a, (key, s) in zip(ax[:, :3].reshape(-1), rows.items()):
        tw.plot_path(a, xy[:, s.start], f"{key}: env {s.start}", start)
    tw.label_bars(ax[0, 3], conditions)
    ax[1, 3].axis("off")
    return fig


if __name__ == "__main__":
    main()
