"""Fig. 1 (Sect. 3): the Braitenberg man, the HUMANOID on its bungee with every joint wired to its
own motor, y_i = tanh(c x_i) (fixed C = c I, h = 0), powerfactor 0.6, sensors averaged over
s4avg = 15 control steps: the running motion pattern (RMP) for c below a critical value, none
for c > 0, decay when the robot stands on the ground and resumption when it is hung up again.

One batch: the couplings C_SWEEP x SEEDS envs (env s of every c with noise seed s). The protocol
of the paper ("self-amplification of initial, very small perturbations"): sensor noise NOISE for
the first NOISE_S seconds, then a deterministic run. Three phases, all envs:
  hang     --seconds (default 120 s) on the bungee (bungee_k 16 N/m: soles ~0.16 m above ground)
  stand    PHASE_S with the bungee weakened to STAND_K = 12.5 N/m (LPZRobots' humanoid value, at
           which the rope carries 77 % of the weight: the robot stands on the ground in a crouch)
  rehang   PHASE_S on the bungee again
Body parameters are fixed per Simulation, so the state moves between two simulations of the
same batch that differ only in bungee_k (snapshot/restore; the compiled engine is shared).
Each phase is judged on its last WINDOW_S, every control step recorded (figures/_modes.py: the
RMP thresholds, fixed in tests/test_humanoid.py before any figure run). Claims, per seed:
  rmp        c = -1.2 shows the RMP at the end of the hang phase
  positive   no c > 0 shows the RMP (c = +0.3, +0.6)
  decay      c = -1.2, standing: no RMP and its amplitude below DECAY x that of its hang phase
  resume     c = -1.2, hung up again: the RMP
  c_crit     measured, no verdict: from c = 0 down, c_run is the first swept c at which the RMP
             reproduces and c_next the swept c above it, so c_run < c_crit <= c_next
A claim reproduces when it holds in more than half the seeds. The figure shows the joint angles
of one seed at c = -1.2 (hips, knees, shoulders), the RMP fraction and amplitude over c, and the
amplitude of c = -1.2 through the three phases.
The controller is the fixed Braitenberg wiring (no learning rule); --controller accepts only it.

    taichi-so figure fig1_braitenberg_man [--smoke] [--seeds K] [--seconds S] [--out DIR]
    taichi-so animate humanoid --controller fixed --param c=-1.2 --param s4avg=15 ...  (docs/humanoid.md)
"""
from __future__ import annotations

import time

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli
from taichi_so.figures import _humanoid as hu
from taichi_so.figures import _modes

NAME = "fig1_braitenberg_man"
C_SWEEP = (-2.0, -1.6, -1.4, -1.2, -1.0, -0.8, -0.6, -0.4, -0.2, 0.3, 0.6)
C_RUN = -1.2
SETTING = dict(power_factor=0.6, s4avg=15.0, noise=0.01, noise_seconds=5.0)
HANG_K, STAND_K = 16.0, 12.5
SEEDS, SECONDS, PHASE_S, WINDOW_S = 16, 120.0, 60.0, 20.0
SMOKE = dict(seeds=2, seconds=30.0, phase=15.0, window=10.0)
DECAY = 0.5


def batch(seeds, seed, bungee_k):
    c = np.repeat(np.asarray(C_SWEEP, dtype=float), seeds)
    env_seed = np.tile(ts.env_seeds(seed, seeds), len(C_SWEEP))
    return ts.Simulation("humanoid", envs=len(c), seed=env_seed, controller="fixed",
                         params=dict(SETTING, c=c, bungee_k=bungee_k))


def phase(sim, seconds, window):
    """Run `seconds`, the last `window` recorded at every control step; the RMP numbers of it."""
    lead = int(round((seconds - window) / sim.dt))
    sim.run(steps=lead, record=())
    out = sim.run(steps=int(round(seconds / sim.dt)) - lead, record=("sensors",))
    res = _modes.running_pattern(out["x"], sim.dt, sim.sensor_names)
    return res, out["x"]


def main(argv=None):
    ap = _cli.parser(__doc__, smoke="short runs and 2 seeds, for the tests")
    _cli.add_sizes(ap, SEEDS, SECONDS, seeds_help="seeds per coupling", seconds_help="hang phase [s]")
    ap.add_argument("--controller", choices=("fixed",), default="fixed",
                    help="the fixed Braitenberg wiring C = c I (the figure has no learning rule)")
    args = ap.parse_args(argv)
    phase_s, window = (SMOKE["phase"], SMOKE["window"]) if args.smoke else (PHASE_S, WINDOW_S)
    seeds, seconds = _cli.sizes(args, (SEEDS, SECONDS), (SMOKE["seeds"], SMOKE["seconds"]), window)

    t0 = time.time()
    hang, stand = batch(seeds, args.seed, HANG_K), batch(seeds, args.seed, STAND_K)
    phases, traces = {}, {}
    phases["hang"], traces["hang"] = phase(hang, seconds, window)
    stand.restore(hang.snapshot())
    phases["stand"], traces["stand"] = phase(stand, phase_s, window)
    hang.restore(stand.snapshot())
    phases["rehang"], traces["rehang"] = phase(hang, phase_s, window)
    wall = time.time() - t0
    diverged = {**hang.diverged}

    rows = {c: slice(i * seeds, (i + 1) * seeds) for i, c in enumerate(C_SWEEP)}
    by_c = {f"{c:g}": {p: dict(rmp=int(r["running"][s].sum()), rest=int(r["rest"][s].sum()), of=seeds,
                               amplitude=float(np.median(r["amplitude"][s])),
                               period=float(np.median(r["period"][s])), acf=float(np.median(r["acf"][s])))
                       for p, r in phases.items()} for c, s in rows.items()}
    run_c = rows[C_RUN]
    H, S, R = phases["hang"], phases["stand"], phases["rehang"]
    decayed = ~S["running"][run_c] & (S["amplitude"][run_c] < DECAY * H["amplitude"][run_c])
    positive = np.ones(seeds, dtype=bool)
    for c, s in rows.items():
        if c > 0:
            positive &= ~H["running"][s]
    claims = {}
    for key, ok, text in (("rmp", H["running"][run_c], f"c = {C_RUN:g} develops the running motion pattern"),
                          ("positive", positive, "no c > 0 develops it"),
                          ("decay", decayed, f"c = {C_RUN:g} standing on the ground: the pattern decays"),
                          ("resume", R["running"][run_c], f"c = {C_RUN:g} hung up again: the pattern resumes")):
        claims[key] = hu.claim(ok, text)
    claims["c_crit"] = dict(claim="the critical coupling", **critical(H, rows, seeds))

    result = dict(figure=NAME, seeds=seeds, seconds=seconds, phase_seconds=phase_s, window_seconds=window,
                  setting=dict(SETTING, hang_bungee_k=HANG_K, stand_bungee_k=STAND_K, dt=hang.dt,
                               substeps=hang.substeps),
                  thresholds=dict(_modes.RUNNING, rest=_modes.REST, decay=DECAY), c_sweep=list(C_SWEEP),
                  by_c=by_c, claims=claims, wall_seconds=wall, diverged=diverged,
                  per_env={p: {k: (v.tolist() if isinstance(v, np.ndarray) else {a: b.tolist() for a, b in v.items()})
                               for k, v in r.items()} for p, r in phases.items()},
                  taichi_so=ts.__version__)
    print(f"# {hang.envs} envs, {seconds + 2 * phase_s:g} s simulated in {wall:.0f} s wall")
    return _cli.finish(args.out, NAME, result, plot(traces, phases, rows, hang))


def critical(H, rows, seeds):
    """Scanning the sweep from c = 0 toward more negative c: c_run is the first c at which the
    RMP reproduces and c_next the swept c above it, so c_run < c_crit <= c_next (the paper: the
    RMP appears for c < c_crit). rmp_at lists every swept c at which it reproduces."""
    runs = {c: _modes.verdict(int(H["running"][rows[c]].sum()), seeds) == "reproduces" for c in rows}
    rmp_at = [c for c in sorted(rows) if runs[c]]
    above = min((c for c in rows if c >= 0), default=None)
    for c in sorted((c for c in rows if c < 0), reverse=True):
        if runs[c]:
            bound = f" <= {above:g}" if above is not None else ""
            return dict(c_run=c, c_next=above, rmp_at=rmp_at, text=f"{c:g} < c_crit{bound}")
        above = c
    return dict(c_run=None, c_next=None, rmp_at=rmp_at, text="the pattern does not reproduce at any swept c < 0")


def plot(traces, phases, rows, sim):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sim.sensor_names
    e = rows[C_RUN].start
    fig, ax = plt.subplots(2, 2, figsize=(13, 8))
    x = traces["hang"][:, e]
    t = np.arange(len(x)) * sim.dt
    show = min(len(x), int(round(5.0 / sim.dt)))
    for n in ("hip_l_a1", "hip_r_a1", "knee_l", "knee_r", "shoulder_l_a2", "shoulder_r_a2"):
        ax[0, 0].plot(t[:show], x[:show, names.index(n)], label=n)
    ax[0, 0].set(title=f"c = {C_RUN:g}, env {e}: end of the hang phase", xlabel="t [s]", ylabel="sensor")
    ax[0, 0].legend(fontsize=7, ncol=3)
    cs = list(rows)
    H = phases["hang"]
    ax[0, 1].plot(cs, [H["running"][rows[c]].mean() for c in cs], "o-", label="RMP fraction")
    ax[0, 1].plot(cs, [np.median(H["amplitude"][rows[c]]) for c in cs], "s--", label="median amplitude")
    ax[0, 1].axhline(0.5, color="grey", lw=0.5)
    ax[0, 1].set(title="hang phase over the coupling c", xlabel="c")
    ax[0, 1].legend()
    s = rows[C_RUN]
    for i, p in enumerate(("hang", "stand", "rehang")):
        ax[1, 0].scatter(np.full(s.stop - s.start, i), phases[p]["amplitude"][s], alpha=0.6)
    ax[1, 0].set(xticks=[0, 1, 2], xticklabels=["hung", "standing", "hung again"],
                 title=f"c = {C_RUN:g}: largest sensor std per seed", ylabel="amplitude")
    xs = traces["stand"][:, e]
    ax[1, 1].plot(np.arange(len(xs)) * sim.dt, xs[:, [names.index(n) for n in ("hip_l_a1", "knee_l")]])
    ax[1, 1].set(title=f"c = {C_RUN:g}, env {e}: standing (hip_l_a1, knee_l)", xlabel="t [s]")
    fig.suptitle(f"{NAME}: fixed C = c I, powerfactor 0.6, s4avg 15 (HUMANOID on the bungee)")
    return fig


if __name__ == "__main__":
    main()
