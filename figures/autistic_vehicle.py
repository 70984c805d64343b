"""The autistic vehicle (paper sections 2.2-2.3): the sensorimotor loop x' = a tanh(c x) + xi.

Three panels, each measured by simulation and compared with the map's own analysis:
  1. fixed points against c, found by root finding of x = a tanh(c x) (not by the paper's
     small-delta approximation +-sqrt(c - 1)), stable and unstable branches, with the end states
     of a batch of simulated envs sweeping c in one launch overlaid;
  2. noise-induced switching between the two states for c slightly above 1: switching rate
     against the noise strength (a batch over noise strengths and seeds);
  3. the regime c < 0: decaying alternation for -1 < c < 0 and the period-2 oscillation
     (the 'self-destruction' regime) for c < -1.
Prints the numbers behind each panel and saves them to figures/out/autistic_vehicle.json.

    python figures/autistic_vehicle.py            # full run (10^4 envs for panel 1)
    python figures/autistic_vehicle.py --smoke    # seconds, for the tests
"""
import os

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli



def root(f, lo, hi, iters=200):
    """Bisection for a sign change of f on [lo, hi]."""
    flo = f(lo)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def fixed_points(c, a=1.0):
    """Fixed points of x -> a tanh(c x) with their stability |d/dx| < 1 (root finding)."""
    pts = [(0.0, abs(a * c) < 1.0)]
    if a * c > 1.0:
        x = root(lambda x: a * np.tanh(c * x) - x, 1e-9, abs(a) + 1e-9)
        stable = abs(a * c * (1 - np.tanh(c * x) ** 2)) < 1.0
        pts += [(x, stable), (-x, stable)]
    return pts


def period_two(c, a=1.0):
    """For a c < -1 the map has the 2-cycle +-x with x = a tanh(|c| x)."""
    return fixed_points(-c, a)[1][0] if a * c < -1.0 else None


def sweep_fixed_points(envs, steps):
    c = np.linspace(-2.0, 2.0, envs)
    x0 = np.where(np.arange(envs) % 2 == 0, 0.3, -0.3)
    sim = ts.Simulation("autistic", envs=envs, controller="fixed", params={"c": c, "x0": x0})
    out = sim.run(steps=steps, record=("sensors",), record_every=max(1, steps // 50))
    x_end = out["x"][-1, :, 0]
    x_prev = sim.run(steps=1, record=("sensors",))["x"][-1, :, 0]
    err = []
    for ci, xe, xp in zip(c, x_end, x_prev):
        if ci > 1.05:
            err.append(abs(abs(xe) - fixed_points(ci)[1][0]))
        elif ci < -1.05:
            err.append(abs(abs(xe) - period_two(ci)))
        elif abs(ci) < 0.95:
            err.append(abs(xe))
    return dict(c=c, x_end=x_end, x_next=x_prev, max_error=float(max(err)))


def count_switches(x, level):
    """Sign switches with hysteresis: a switch needs crossing from above +level to below -level."""
    state = np.sign(x[0])
    n = 0
    for v in x[1:]:
        if state >= 0 and v < -level:
            state, n = -1, n + 1
        elif state <= 0 and v > level:
            state, n = 1, n + 1
    return n


def switching(c, noises, seeds, steps):
    E = len(noises) * seeds
    xi = np.repeat(noises, seeds)
    xstar = fixed_points(c)[1][0]
    sim = ts.Simulation("autistic", envs=E, seed=11, controller="fixed", params={"c": c, "xi": xi, "x0": xstar})
    x = sim.run(steps=steps, record=("sensors",))["x"][:, :, 0]
    rates = np.array([count_switches(x[:, e], 0.5 * xstar) for e in range(E)]) / steps * 1000
    return dict(c=c, x_star=xstar, noise=list(map(float, noises)),
                switches_per_1000_steps=[float(rates[i * seeds:(i + 1) * seeds].mean()) for i in range(len(noises))])


def negative_regime(steps):
    cs = np.array([-0.5, -0.9, -1.5])
    sim = ts.Simulation("autistic", envs=len(cs), controller="fixed", params={"c": cs, "x0": 0.5})
    x = sim.run(steps=steps, record=("sensors",))["x"][:, :, 0]
    return dict(c=cs.tolist(), x=x, amplitude_end=np.abs(x[-1]).tolist(),
                period_two=[period_two(c) for c in cs])


def plot(fp, sw, neg, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    cg = np.linspace(-2, 2, 801)
    for sign in (1, -1):
        up = [sign * fixed_points(c)[1][0] if c > 1 else np.nan for c in cg]
        ax[0].plot(cg, up, "k-", lw=1.5, label="stable FP (root finding)" if sign > 0 else None)
        p2 = [sign * period_two(c) if c < -1 else np.nan for c in cg]
        ax[0].plot(cg, p2, "g-", lw=1.5, label="stable 2-cycle" if sign > 0 else None)
    ax[0].plot(cg, np.where(np.abs(cg) < 1, 0, np.nan), "k-", lw=1.5)
    ax[0].plot(cg, np.where(np.abs(cg) >= 1, 0, np.nan), "k--", lw=1, label="unstable FP")
    approx = np.sqrt(np.clip(cg - 1, 0, None))
    ax[0].plot(cg[cg > 1], approx[cg > 1], ":", color="gray", label="paper's approx. sqrt(c-1)")
    ax[0].plot(fp["c"], fp["x_end"], ".", ms=3, color="tab:red", alpha=0.6, zorder=3, label="simulated end states")
    ax[0].set(xlabel="c", ylabel="x", title=f"fixed points (max error {fp['max_error']:.1e})")
    ax[0].legend(fontsize=7)
    ax[1].semilogx(sw["noise"], sw["switches_per_1000_steps"], "o-")
    ax[1].set(xlabel="noise strength xi", ylabel="switches per 1000 steps", title=f"noise-induced switching, c = {sw['c']}")
    for i, c in enumerate(neg["c"]):
        ax[2].plot(neg["x"][:60, i], ".-", lw=0.8, label=f"c = {c}")
    ax[2].set(xlabel="step", ylabel="x", title="c < 0: alternating commands")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    args = _cli.parser(__doc__, smoke="tiny batches, for the tests").parse_args(argv)
    envs, steps = (64, 300) if args.smoke else (10_000, 3000)
    sw_steps, seeds = (2000, 2) if args.smoke else (100_000, 8)
    noises = np.array([0.3, 0.6]) if args.smoke else np.array([0.15, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0])
    fp = sweep_fixed_points(envs, steps)
    sw = switching(1.1, noises, seeds, sw_steps)
    neg = negative_regime(300)
    os.makedirs(args.out, exist_ok=True)
    plot(fp, sw, neg, os.path.join(args.out, "autistic_vehicle.png"))
    numbers = {"fixed_points": {"envs": envs, "steps": steps, "max_abs_error_vs_root_finding": fp["max_error"]},
               "switching": sw, "negative_c": {k: v for k, v in neg.items() if k != "x"}}
    return _cli.finish(args.out, "autistic_vehicle", numbers, print_json=True)


if __name__ == "__main__":
    main()
