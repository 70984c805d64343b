"""Fig. 14 (Sect. 8.2): guiding the HEXAPOD's self-organisation. Weighting the parameter updates
by the trunk's forward velocity (reward guidance) turns jumping into forward jumping; the
trunk's vertical velocity as an extra sensor makes the jumps higher.

The experiment is fig12's drop (figures/_hexapod.py: C = 0, h = 0, the paper protocol, the
feet's contact sampled), at the paper's rate 0.001 of each rule only (at the rules' default
rates no rule jumps in fig12). Three conditions per rule, the same seeds in each:
  unguided     reward_gain 0: fig12's run
  guided       reward_gain KAPPA: the rule's updates weighted by w = 2/(1 + exp(-κ (r - r̄))),
               r the trunk's forward velocity along its own x axis [m/s], r̄ its running mean
               over reward_tau = 100 control steps (docs/learning.md, "Reward guidance")
  vz sensor    reward_gain 0, the body's extra_sensor = 1: the trunk's vertical velocity is
               sensor 18 (the joint-pattern measures stay on the 18 joint sensors)
The vz condition has one more sensor, so it is its own batch.

Measures per env (thresholds fixed here before any run was judged):
  forward      the distance the trunk moved along its own heading (the body x axis projected on
               the ground, summed over the recorded steps), over the whole run [m]
  height       the trunk height's range in fig12's last window: 95th minus 5th percentile [m]
  jumps        fig12's measure
Claims, per seed:
  forward jumping  guided, it jumps and it moved at least FORWARD_MIN further forward than the
                   unguided run of the same seed
  higher jumps     with the vz sensor it jumps and its height range is at least HEIGHT_GAIN times
                   that of the unguided run of the same seed

    taichi-so figure fig14_reward_forward [--smoke] [--seeds K] [--seconds S] [--out DIR]
                                          [--controller ulr|homeokinesis|pimax|dep|all]
                                          [--protocol paper|noisy] [--reward-tau T]
"""
from __future__ import annotations

import os

import numpy as np

import taichi_so as ts
from taichi_so.metrics import rotation_matrices
from taichi_so.figures import _cli
from taichi_so.figures import _hexapod as hx
from taichi_so.figures import _humanoid as hu
from taichi_so.figures import _twowheeled as tw

NAME = "fig14_reward_forward"
KAPPA = 10.0          # s/m: w spans about (0.5, 1.5) for forward-speed deviations of +-0.1 m/s
FORWARD_MIN = 1.0     # m: one trunk length
HEIGHT_GAIN = 1.1
VZ_SENSOR = "trunk_vz"
CLAIMS = {"forward jumping": "reward guidance turns jumping into forward jumping",
          "higher jumps": "the trunk's vertical-velocity sensor increases the jumping height"}


def conditions(rule, reward_tau=None):
    rate = {hu.RULES[rule]: hu.PAPER_RATE}
    key = f"{hu.RULES[rule]}={hu.PAPER_RATE:g}"
    tau = {} if reward_tau is None else {"reward_tau": reward_tau}    # no effect on the unguided rows (w = 1)
    return ([(f"{key} unguided", dict(rate, reward_gain=0.0, **tau)), (f"{key} guided", dict(rate, reward_gain=KAPPA, **tau))],
            [(f"{key} vz sensor", dict(rate, reward_gain=0.0))])


def heading_steps(recs):
    """(steps, env): each recorded step's base displacement along the heading (the trunk's x
    axis on the ground, unit length) at the step's start; recs: records in time order."""
    pos = np.concatenate([r["base_pos"] for r in recs])
    head = rotation_matrices(np.concatenate([r["base_quat"] for r in recs]))[..., :2, 0]
    head /= np.maximum(np.linalg.norm(head, axis=-1, keepdims=True), 1e-12)
    step = np.diff(pos[..., :2], axis=0)
    return (step * head[:-1]).sum(-1)


def heading_distance(recs):
    """Per env: the distance moved along the heading over the records (heading_steps summed)."""
    return heading_steps(recs).sum(0)


def height_range(fine):
    h = fine["base_pos"][:, :, 2]
    return np.percentile(h, 95, axis=0) - np.percentile(h, 5, axis=0)


def measures(sim, coarse, fine, sensors=None):
    m = hx.hexapod_measures(sim, coarse, fine, sensors)
    m.update(forward=heading_distance([coarse, fine]), height_range=height_range(fine))
    return m


def run(rule, seeds, seconds, seed, protocol, reward_tau=None):
    """Both batches of the rule: [(sim, keys, coarse, fine, measures)]."""
    plain, vz = conditions(rule, reward_tau)
    out = []
    for conds, extra in ((plain, {}), (vz, {"extra_sensor": 1})):
        sim, keys, coarse, fine = hx.run_rule(hx.BODY, rule, seeds, seconds, seed, protocol, extra, conds=conds)
        joints = [n for n in sim.sensor_names if n != VZ_SENSOR]
        out.append((sim, keys, coarse, fine, measures(sim, coarse, fine, joints)))
    return out


def judge(plain, vz, seeds):
    """Per seed: the two claims, from the unguided and guided rows of `plain` and the vz run."""
    u, g = slice(0, seeds), slice(seeds, 2 * seeds)
    gain = plain["forward"][g] - plain["forward"][u]
    ratio = vz["height_range"] / np.maximum(plain["height_range"][u], 1e-12)
    return ({"forward jumping": plain["jump"][g] & (gain >= FORWARD_MIN), "higher jumps": vz["jump"] & (ratio >= HEIGHT_GAIN)},
            {"forward_gain": gain, "height_ratio": ratio})


def main(argv=None):
    ap = hu.parser(__doc__)
    ap.add_argument("--reward-tau", type=float, default=None,
                    help="reward_tau of the guided runs (default: the rule's, 100 control steps); a large value "
                         "(1e9) keeps r̄ at 0, so the updates are weighted by the reward itself")
    args = ap.parse_args(argv)
    seeds, seconds, rules = hu.sizes(args)
    by_rule, found, envs, diverged, traces = {}, {}, {}, {}, {}
    for rule in rules:
        (sp, kp, cp, fp, mp), (sv, kv, cv, fv, mv) = run(rule, seeds, seconds, args.seed, args.protocol,
                                                         args.reward_tau)
        ok, per_seed = judge(mp, mv, seeds)
        for c, text in CLAIMS.items():
            found[f"{rule}: {c}"] = hu.claim(ok[c], text)
        rows = {k: slice(i * seeds, (i + 1) * seeds) for i, k in enumerate(kp)}
        by_rule[rule] = dict(hu.summarise(mp, rows), **hu.summarise(mv, {kv[0]: slice(0, seeds)}))
        by_rule[rule]["median_forward_gain"] = float(np.median(per_seed["forward_gain"]))
        by_rule[rule]["median_height_ratio"] = float(np.median(per_seed["height_ratio"]))
        envs[rule] = dict(plain=hu.per_env(mp), vz=hu.per_env(mv), **{k: v.tolist() for k, v in per_seed.items()})
        diverged[rule] = dict(plain=dict(sp.diverged), vz=dict(sv.diverged))
        traces[rule] = (kp + kv, [cp, cv], [fp, fv], seeds)
    result = dict(figure=NAME, body=hx.BODY, seeds=seeds, seconds=seconds, protocol=args.protocol,
                  noise=tw.protocol_setting(args.protocol), start=hu.START, paper_rate=hu.PAPER_RATE,
                  thresholds=dict(hx.THRESHOLDS, kappa=KAPPA, forward_min=FORWARD_MIN, height_gain=HEIGHT_GAIN),
                  reward_tau=args.reward_tau,
                  by_rule=by_rule, claims=found, per_env=envs, diverged=diverged, taichi_so=ts.__version__)
    stem = hu.stem(NAME, args, rules) + ("" if args.reward_tau is None else f"_tau{args.reward_tau:g}")
    result["files"] = {ext: os.path.join(args.out, stem + "." + ext) for ext in ("json", "png")}
    return _cli.finish(args.out, stem, result, plot(traces))


def plot(traces):
    """Per rule: the heading distance over time of every env per condition, and env 0's trunk
    height in the last window per condition."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, len(traces), figsize=(6 * len(traces), 8), squeeze=False)
    for j, (rule, (keys, coarse, fine, seeds)) in enumerate(traces.items()):
        rows = [(0, 0), (0, 1), (1, 0)]          # (batch, condition) of each key
        for i, (k, (b, c)) in enumerate(zip(keys, rows)):
            s = slice(c * seeds, (c + 1) * seeds)
            d = np.cumsum(heading_steps([coarse[b]]), axis=0)[:, s]
            ax[0, j].plot(coarse[b]["time"][1:], d, color=f"C{i}", lw=0.6, alpha=0.7)
            ax[0, j].plot([], [], color=f"C{i}", label=k)
            tt = fine[b]["time"] - fine[b]["time"][0]
            ax[1, j].plot(tt, fine[b]["base_pos"][:, c * seeds, 2], color=f"C{i}", lw=0.8, label=k)
        ax[0, j].set(title=f"{rule}: distance along the heading, every env", xlabel="t [s]", ylabel="m")
        ax[0, j].legend(fontsize=8)
        ax[1, j].set(title=f"{rule}, seed 0: trunk height, last window", xlabel="t [s] (window)", ylabel="m")
        ax[1, j].legend(fontsize=8)
    fig.suptitle(NAME)
    return fig


if __name__ == "__main__":
    main()
