"""Fig. 6: the learning on-off scenario for the TWOWHEELED under the learning rule (default the
ULR) at eps = 0.001; the paper: with learning off (C, h frozen) a new regular pattern spins off
the circular pattern, and with learning on again the robot returns to the circular pattern.

One batch, SEEDS seeds per condition: the rule's two readings (_twowheeled.RULES; for the ULR
'measured' and 'propagated' delta x_{t+1}) at eps = 0.001 and the second reading at eps = 0.01
(where the ULR's C grows a rotation part); eps is the rule's rate parameter (urate for DEP).
The noise follows the protocol (paper: only the first 5 s of the first run).
Learning on for SECONDS (Fig. 4's run), then twice: learning off (set_params learning = 0)
for OFF_S, on again for ON_S. Each phase is described by its last
half: the mean and the std of the (1 s averaged) planar speed and yaw rate, D = (mean v,
mean w, std v, std w), plus its label (metrics.classify). Two phases differ when
  d(P, Q) = |D_P - D_Q| / (|D_P| + |D_Q| + 0.1)  >  DIFFER  (0: equal, 1: opposite)
Counted per seed and off-phase:
  spin-off   the off phase differs from the on phase before it, and the off phase is regular
             (label 'circle', 'circular pattern' or 'aligned pattern')
  return     the off phase differed from the on phase before (d > DIFFER) and the on phase
             after is back: d(on after, on before) < DIFFER
  in CP      the on phase before the switch was a 'circular pattern' (the paper's premise)
  alive      learning alive in the last third of the first run (_twowheeled.liveness); each
             phase also reports its median C_motion and sensor_std (an off phase has C_motion 0)
The figure shows env 0 of each condition (always the first seed): its path coloured by phase,
the off-phase paths, and C over time.

    taichi-so figure fig6_learning_on_off [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                          [--controller ulr|pimax|dep] [--protocol paper|noisy]
"""

import numpy as np

from taichi_so import metrics
from taichi_so.figures import _twowheeled as tw

NAME = "fig6_learning_on_off"
OFF_S, ON_S, CYCLES = 600.0, 600.0, 2
DIFFER = 0.2
FLOOR = 0.1     # m/s and rad/s: differences between two near-rests do not count
REGULAR = ("circle", "circular pattern", "aligned pattern")


def conditions(cfg):
    """[(key, params)]: both readings at eps = 0.001 (the paper's), the second at eps = 0.01."""
    first, second = cfg.reading_names[:2]
    return [(f"{first} {cfg.rate_key(0.001)}", dict(eps=0.001, **cfg.readings[first])),
            (f"{second} {cfg.rate_key(0.001)}", dict(eps=0.001, **cfg.readings[second])),
            (f"{second} {cfg.rate_key(0.01)}", dict(eps=0.01, **cfg.readings[second]))]


def describe(out, w):
    """(labels, D (env, 4)) of the window w of out."""
    t = out["time"][w]
    dt = float(np.median(np.diff(t)))
    sig = metrics.motion(out["base_vel"][w], out["base_angvel"][w])
    labels, _ = metrics.classify(out["base_pos"][w, :, :2], sig, dt)
    s = metrics.smooth(sig, round(metrics.THRESHOLDS["smooth_s"] / dt))
    return labels, np.concatenate([s.mean(axis=0), s.std(axis=0)], axis=-1)


def distance(a, b):
    return np.linalg.norm(a - b, axis=-1) / (np.linalg.norm(a, axis=-1) + np.linalg.norm(b, axis=-1) + FLOOR)


def main(argv=None):
    args, seeds, seconds, cfg = tw.setup(__doc__, argv)
    scale = seconds / tw.SECONDS
    off_s, on_s = OFF_S * max(scale, 1 / 6), ON_S * max(scale, 1 / 6)

    conds = conditions(cfg)
    sim = tw.batch([dict(p, key=k) for k, p in conds], seeds, cfg, seed=args.seed)
    first, start = tw.run(sim, seconds)
    res = tw.measure(first, start)
    every = max(1, int(round(tw.RECORD_DT / sim.dt)))
    phases = [("on", first, slice(start + (len(first["time"]) - start) // 2, None))]
    for _ in range(CYCLES):
        for state, dur in (("off", off_s), ("on", on_s)):
            sim.set_params({"learning": 0.0 if state == "off" else 1.0})
            o = sim.run(steps=int(round(dur / sim.dt)) // every * every, record=("base", "sensors", "controller"),
                        record_every=every)
            phases.append((state, o, slice(len(o["time"]) // 2, None)))
    desc = [describe(o, w) for _, o, w in phases]
    live = [tw.liveness(o, w.start) for _, o, w in phases]
    rows = {k: range(i * seeds, (i + 1) * seeds) for i, (k, _) in enumerate(conds)}
    conditions_ = {k: tw.condition_summary(res, list(envs), seeds) for k, envs in rows.items()}

    per_seed, claims = [], {}
    for key, envs in rows.items():
        spin = back = in_cp = 0
        for c in range(CYCLES):
            i_on, i_off, i_after = 2 * c, 2 * c + 1, 2 * c + 2
            d_off = distance(desc[i_off][1], desc[i_on][1])
            d_back = distance(desc[i_after][1], desc[i_on][1])
            for e in envs:
                s_ok = bool(d_off[e] > DIFFER and desc[i_off][0][e] in REGULAR)
                b_ok = bool(d_off[e] > DIFFER and d_back[e] < DIFFER)
                cp = desc[i_on][0][e] == "circular pattern"
                spin, back, in_cp = spin + s_ok, back + b_ok, in_cp + cp
                per_seed.append(dict(condition=key, cycle=c, env=e, on_before=desc[i_on][0][e], off=desc[i_off][0][e],
                                     on_after=desc[i_after][0][e], d_off_vs_on=round(float(d_off[e]), 3),
                                     d_on_after_vs_on_before=round(float(d_back[e]), 3), spin_off=s_ok, returns=b_ok))
        n = CYCLES * len(envs)
        for name, k in (("spin-off: off phase is a new regular pattern", spin), ("return: learning on goes back to the pattern before", back),
                        ("premise: on phase before the switch is a circular pattern", in_cp)):
            f = dict(holds=int(k), of=n, fraction=round(k / n, 3))
            claims[f"{name}: {key}"] = dict(f, verdict=tw.verdict(f))
    claims.update(tw.alive_claims(res, {k: list(envs) for k, envs in rows.items()}))
    result = dict(figure=NAME, seeds=seeds, first_on_s=seconds, off_s=off_s, on_s=on_s, cycles=CYCLES, differ=DIFFER,
                  claims=claims, conditions=conditions_,
                  descriptor="D = (mean speed, mean yaw rate, std speed, std yaw rate), last half of each phase",
                  phases=[dict(state=s, labels={key: {lab: [d[0][e] for e in envs].count(lab) for lab in set(d[0][e] for e in envs)}
                                                for key, envs in rows.items()},
                               D_env0={key: np.round(d[1][envs[0]], 4).tolist() for key, envs in rows.items()},
                               median={key: {k: float(np.nanmedian(lv[k][list(envs)])) for k in ("C_motion", "sensor_std")
                                             if k in lv} for key, envs in rows.items()},
                               alive={key: tw.count(lv["alive"], list(envs)) for key, envs in rows.items()})
                          for (s, _, _), d, lv in zip(phases, desc, live)],
                  per_seed=per_seed, diverged={**sim.diverged})
    tw.write(args.out, NAME, result, cfg, plot(phases, rows))
    tw.print_liveness(conditions_)
    print("phase  condition: median C_motion, sensor_std (last half of each phase)")
    for ph in result["phases"]:
        for key, m in ph["median"].items():
            print(f"{ph['state']:>5s}  {key}: {m.get('C_motion', float('nan')):.2e}, {m.get('sensor_std', float('nan')):.2e}")
    for k, c in claims.items():
        print(f"claim: {k}: {c['verdict']}")
    return result


def plot(phases, rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(len(rows), 3, figsize=(17, 5.0 * len(rows)), squeeze=False)
    colours = {"on": "tab:blue", "off": "tab:red"}
    for r, (key, envs) in enumerate(rows.items()):
        e, a, seen = envs[0], ax[r], set()
        for k, (state, o, w) in enumerate(phases):
            xy = o["base_pos"][:, e, :2]
            if k == 0:
                xy = xy[w.start:]                   # the analysed end of the first run
            lab = None if state in seen else f"learning {state}"
            seen.add(state)
            a[0].plot(xy[:, 0], xy[:, 1], lw=0.5, color=colours[state], label=lab)
            if state == "off":
                a[1].plot(xy[:, 0] - xy[0, 0], xy[:, 1] - xy[0, 1], lw=0.5, label=f"off phase {k // 2 + 1}")
            t = o["time"]
            for i, j, ls in ((0, 0, "-"), (1, 1, "--"), (0, 1, "-"), (1, 0, "--")):
                a[2].plot(t, o["C"][:, e, i, j], ls, color=f"C{2 * i + j}", lw=0.8,
                          label=f"C{i + 1}{j + 1}" if k == 0 else None)
            a[2].axvspan(t[0], t[-1], color=colours[state], alpha=0.06)
        a[0].set_aspect("equal", adjustable="datalim")
        a[0].set(title=f"{key}, env {e}: learning on (blue) / off (red)", xlabel="x [m]", ylabel="y [m]")
        a[0].legend(fontsize=8)
        a[1].set_aspect("equal", adjustable="datalim")
        a[1].set(title="the off phases (spin-off patterns), shifted to start at 0", xlabel="x [m]", ylabel="y [m]")
        a[1].legend(fontsize=8)
        a[2].set(title="C over the phases (shaded red: learning off)", xlabel="t [s]")
        a[2].legend(fontsize=8)
    return fig


if __name__ == "__main__":
    main()
