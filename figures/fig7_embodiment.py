"""Fig. 7: the role of embodiment for the TWOWHEELED under the ULR (eps = 0.001, c_init = 1.2):
wheel size 1.1 (the paper: an aligned wiggly pattern), 1.15 (circular again, other fine
structure) and the 1.5:1.75 fore-aft asymmetry with wheel size 1.2 (mostly circular, less
regular).

One batch of the three bodies x both readings of delta x_{t+1} (_twowheeled.READINGS) x
SEEDS seeds from the same starts; the asymmetry is the body parameter fore_aft_ratio =
1.5 / 1.75 (bodies/twowheeled.py says how it is read). Each env's
last third is labelled by metrics.classify; claims are counted as
  size 1.1         label 'aligned pattern'
  size 1.15        label 'circular pattern'
  1.2, 1.5:1.75    label 'circular pattern'
The figure shows env 0 of each body and reading (always the first seed) and the label counts.

    taichi-so figure fig7_embodiment [--smoke] [--seeds K] [--seconds S] [--out DIR]
"""
import argparse


from taichi_so.figures import _twowheeled as tw

NAME = "fig7_embodiment"
C_INIT = 1.2
BODIES = [
    dict(key="wheel 1.1", wheel_size=1.1, fore_aft_ratio=1.0, claim="aligned pattern"),
    dict(key="wheel 1.15", wheel_size=1.15, fore_aft_ratio=1.0, claim="circular pattern"),
    dict(key="wheel 1.2, 1.5:1.75", wheel_size=1.2, fore_aft_ratio=1.5 / 1.75, claim="circular pattern"),
]
CONDITIONS = [dict(b, key=f"{r}: {b['key']}", delta_x=d["delta_x"]) for r, d in tw.READINGS.items() for b in BODIES]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    tw.add_args(ap)
    args = ap.parse_args(argv)
    seeds, seconds = tw.sizes(args)

    conds = [dict(eps=0.001, c_init=C_INIT, wheel_size=c["wheel_size"], fore_aft_ratio=c["fore_aft_ratio"],
                  delta_x=c["delta_x"]) for c in CONDITIONS]
    sim = tw.batch(conds, seeds, seed=args.seed)
    out, start = tw.run(sim, seconds)
    res = tw.measure(out, start)
    rows = {c["key"]: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(CONDITIONS)}
    conditions = {k: tw.condition_summary(res, s, seeds) for k, s in rows.items()}
    claims = {}
    for c in CONDITIONS:
        f = tw.fraction(res, rows[c["key"]], (c["claim"],))
        claims[c["key"]] = dict(f, claim=c["claim"], verdict=tw.verdict(f))
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, c_init=C_INIT, conditions=conditions, claims=claims,
                  per_env={k: tw.per_env(res, range(s.start, s.stop)) for k, s in rows.items()},
                  diverged={**sim.diverged})
    tw.write(args.out, NAME, result, plot(out, start, rows, conditions))
    for k, c in claims.items():
        print(f"claim {k}: {c['claim']}: {c['verdict']}")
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
