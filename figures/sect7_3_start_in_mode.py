"""Sect. 7.3: the HUMANOID on the bungee started in the running motion pattern, C = c I with
c = -1.2 (the Braitenberg man's wiring, powerfactor 0.6, s4avg 15), with each learning rule on:
the pattern's step length grows with time and it stays stable up to large amplitudes; with the
bungee reduced so that the feet reach the ground it decays, and it resumes when hung up again.

One batch per rule (its conditions as figures/_humanoid.py: the paper's rate 0.001 and the
rule's default), sensor noise 0.01 for the first 5 s (fig1's kick), then none. Phases, as in
fig1_braitenberg_man: hang --seconds (default 600 s), stand PHASE_S with bungee_k = STAND_K, hang
PHASE_S again. Windows of WINDOW_S, every control step recorded: EARLY (starting at EARLY_S) and
the end of each phase, judged with figures/_modes.py's RMP test (thresholds fixed there).
A diverged env (reported with its env and step) is frozen and counts for no claim.
The step length is read as the amplitude of the hip's sagittal angle (std of hip_l_a1 and
hip_r_a1, mean). Claims, per seed and condition:
  grows      the RMP early and at the end of the hang phase, and the step length at the end at
             least GROW x the early one
  decays     standing: no RMP and amplitude below DECAY x that of the end of the hang phase
  resumes    hung again: the RMP

    taichi-so figure sect7_3_start_in_mode [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                           [--controller ulr|homeokinesis|pimax|dep|all]
"""
from __future__ import annotations

import time

import numpy as np

import taichi_so as ts
from taichi_so.figures import _cli
from taichi_so.figures import _humanoid as hu
from taichi_so.figures import _modes
from taichi_so.figures import fig1_braitenberg_man as fig1
from taichi_so.figures.fig1_braitenberg_man import DECAY, HANG_K, STAND_K, phase

NAME = "sect7_3_start_in_mode"
START = dict(fig1.SETTING, c_init=fig1.C_RUN, h_init=0.0)     # the Braitenberg man's wiring, learning on
SEEDS, SECONDS, PHASE_S, WINDOW_S, EARLY_S = 16, 600.0, 60.0, 20.0, 30.0
SMOKE = dict(seeds=2, seconds=80.0, phase=25.0)
GROW = 1.2
STEP = ("hip_l_a1", "hip_r_a1")
CLAIMS = {"grows": "the running pattern's step length grows with time and it stays stable",
          "decays": "with the bungee reduced (feet on the ground) it decays",
          "resumes": "hung up again it resumes"}


def batch(rule, conds, seeds, seed, bungee_k):
    return hu.rule_batch("humanoid", rule, conds, seeds, seed, dict(START, bungee_k=bungee_k))


def step_length(x, names):
    return np.mean([x[:, :, names.index(n)].std(0) for n in STEP], axis=0)


def main(argv=None):
    args = hu.parser(__doc__, SECONDS).parse_args(argv)
    seeds, seconds, rules = hu.sizes(args, (SEEDS, SECONDS), (SMOKE["seeds"], SMOKE["seconds"]), EARLY_S + 2 * WINDOW_S)
    phase_s = SMOKE["phase"] if args.smoke else PHASE_S
    claims, by_rule, diverged = {}, {}, {}
    for rule in rules:
        t0 = time.time()
        conds = hu.conditions(rule)
        hang, stand = batch(rule, conds, seeds, args.seed, HANG_K), batch(rule, conds, seeds, args.seed, STAND_K)
        names = hang.sensor_names
        hang.run(steps=int(round(EARLY_S / hang.dt)), record=())
        early, xe = phase(hang, WINDOW_S, WINDOW_S)
        end, xh = phase(hang, seconds - EARLY_S - WINDOW_S, WINDOW_S)
        stand.restore(hang.snapshot())
        st, _ = phase(stand, phase_s, WINDOW_S)
        hang.restore(stand.snapshot())
        re, _ = phase(hang, phase_s, WINDOW_S)
        l0, l1 = step_length(xe, names), step_length(xh, names)
        rows = {k: slice(i * seeds, (i + 1) * seeds) for i, (k, _) in enumerate(conds)}
        by_rule[rule] = {}
        for k, s in rows.items():
            ok = {"grows": early["running"][s] & end["running"][s] & (l1[s] >= GROW * l0[s]),
                  "decays": ~st["running"][s] & (st["amplitude"][s] < DECAY * end["amplitude"][s]),
                  "resumes": re["running"][s]}
            for c, text in CLAIMS.items():
                claims[f"{rule} {k}: {c}"] = hu.claim(ok[c], text)
            by_rule[rule][k] = dict(
                rmp_early=int(early["running"][s].sum()), rmp_end=int(end["running"][s].sum()),
                rmp_standing=int(st["running"][s].sum()), rmp_rehung=int(re["running"][s].sum()),
                median_step_early=float(np.median(l0[s])), median_step_end=float(np.median(l1[s])),
                median_amplitude_end=float(np.median(end["amplitude"][s])),
                median_amplitude_standing=float(np.median(st["amplitude"][s])), of=seeds,
                diverged=int(sum(s.start <= e < s.stop for e in {**hang.diverged, **stand.diverged})))
        diverged[rule] = {int(e): int(t) for e, t in {**stand.diverged, **hang.diverged}.items()}
        print(f"# humanoid {rule}: {hang.envs} envs x {seconds + 2 * phase_s:g} s in {time.time() - t0:.0f} s wall",
              flush=True)
    result = dict(figure=NAME, seeds=seeds, seconds=seconds, phase_seconds=phase_s, window_seconds=WINDOW_S,
                  early_seconds=EARLY_S, start=START, stand_bungee_k=STAND_K, grow=GROW, decay=DECAY,
                  rmp_thresholds=_modes.RUNNING, by_rule=by_rule, claims=claims, diverged=diverged,
                  taichi_so=ts.__version__)
    stem = NAME + ("" if len(rules) > 1 else f"_{rules[0]}")
    return _cli.finish(args.out, stem, result, plot(by_rule))


def plot(by_rule):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    labels, early, end, stand = [], [], [], []
    for rule, conds in by_rule.items():
        for k, d in conds.items():
            labels.append(f"{rule}\n{k}")
            early.append(d["median_step_early"])
            end.append(d["median_step_end"])
            stand.append(d["median_amplitude_standing"])
    x = np.arange(len(labels))
    ax[0].bar(x - 0.2, early, 0.4, label="early")
    ax[0].bar(x + 0.2, end, 0.4, label="end of hang")
    ax[0].set(xticks=x, xticklabels=labels, title="step length (hip sagittal std), median")
    ax[0].legend()
    ax[1].bar(x, stand)
    ax[1].set(xticks=x, xticklabels=labels, title="largest sensor std standing, median")
    for a in ax:
        a.tick_params(axis="x", labelsize=7)
    fig.suptitle(NAME)
    return fig


if __name__ == "__main__":
    main()
