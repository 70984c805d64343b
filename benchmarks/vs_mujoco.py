"""taichi-so against MuJoCo on our own bodies, side by side in one process, same machine and
thread count: TWOWHEELED (1024 envs), HUMANOID hanging on its bungee (64) and HEXAPOD (64).

  taichi-so  each body at its defaults (RUN_DEFAULTS: the largest converged physics step,
             docs/physics.md), the `ulr` learning rule in the loop (noise 0.05), no recording;
             a 20-step warm-up compiles, then run(seconds) is timed, continued until it lasted
             MIN_WALL seconds; the batch goes back to its start (reset, untimed) before a call
             would take it past scaling.SPAN (20) simulated seconds, so that every timing covers
             the first 20 s (scaling.time_ours: diverged envs freeze and cost nothing, and every
             hexapod under ulr diverges at 39-161 s; they are counted)
  MuJoCo     the same bodies exported by taichi_so.mjcf, mujoco.rollout over as many envs with a
             fixed open-loop command, at the largest timestep at which MuJoCo passes the
             behaviour tests that chose our defaults (tests/test_convergence.py's metrics and
             tolerances), against MuJoCo at 0.25 ms (benchmarks/mujoco_rollout.py states the
             metrics, tolerances and contact settings); a rollout is timed for at most
             ROUND_WALL seconds
Timing in pairs: the machine's speed drifts by up to 2x over minutes on a shared VM (our runs
before and after MuJoCo's step search once differed by 1.6-2x), so after the search each body is
timed in ROUNDS rounds, each one run of ours and one of MuJoCo's back to back (which one goes
first alternates); the table gives the median rates and the median of the rounds' ratios.
Columns: physics step, env-steps/s (envs x physics steps / wall s), aggregate real-time factor
(RTF = envs x simulated s / wall s) and the ratio taichi-so RTF / MuJoCo RTF. A row whose cores
were shared with other processes is marked (its rate is a lower bound).

    python benchmarks/vs_mujoco.py                 # -> benchmarks/out/vs_mujoco.json
    python benchmarks/vs_mujoco.py --quick         # small batches, short runs (smoke test)
    python benchmarks/vs_mujoco.py --models        # Gymnasium's Ant, Hopper, Humanoid in both engines, DEP in
                                                   # our loop (benchmarks/vs_mujoco_models.py; its docstring)
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import mujoco_rollout as mj  # noqa: E402
import numpy as np  # noqa: E402

DEFAULT_OUT = HERE / "out" / "vs_mujoco.json"
BODIES = {"twowheeled": (1024, 16), "humanoid": (64, 16), "hexapod": (64, 16)}   # envs (full, quick)
MIN_WALL = (5.0, 0.5)
ROUNDS = (5, 2)                   # paired timing rounds per body (full, quick)
ROUND_WALL = (8.0, 1.0)           # estimated wall seconds of one MuJoCo timing run at most


def taichi_row(body, envs, threads, min_wall):
    import taichi_so as ts
    from scaling import time_ours             # timed over the first SPAN s of a run (diverged envs cost nothing)
    ts.runtime.init(arch="cpu", threads=threads, offline_cache=False)   # see step_rate.py on the cache key
    sim = ts.Simulation(body, envs=envs, controller="ulr", params={"noise": 0.05})
    sim.run(steps=20, record=())
    t = time_ours(sim, min_wall, threads)
    sim_seconds = t["control_steps"] * sim.dt
    return dict(engine="taichi-so", body=body, envs=envs, threads=threads, step=sim.dt / sim.substeps, dt=sim.dt,
                substeps=sim.substeps, controller="ulr", sim_seconds=sim_seconds, wall_seconds=t["wall_s"],
                env_steps_per_s=t["env_steps_per_s"], rtf=envs * sim_seconds / t["wall_s"],
                diverged=t["diverged"], others=t["others"], contended=t["contended"])


def paired_rounds(body, envs, threads, min_wall, searched, rounds, round_wall):
    """Ours and MuJoCo's throughput, back to back, `rounds` times (alternating which goes first):
    (our row, MuJoCo's row, the rounds' ratios). Each row has the median rates and keeps its runs."""
    h, seconds = searched["step"], searched["sim_seconds"]
    cap = round_wall * max(1, threads) / (envs * searched["step_search"]["step_cost_s"])
    ours, theirs = [], []
    for r in range(rounds):
        order = ("ours", "theirs") if r % 2 == 0 else ("theirs", "ours")
        for who in order:
            if who == "ours":
                ours.append(taichi_row(body, envs, threads, min_wall))
            else:
                theirs.append(mj.throughput(body, h, envs, seconds, threads, max_steps=cap))
    ratios = [o["rtf"] / t["rtf"] for o, t in zip(ours, theirs)]

    def merged(runs, base):
        row = dict(base)
        for k in ("env_steps_per_s", "rtf"):
            row[k] = float(np.median([x[k] for x in runs]))
        row["contended"] = any(x.get("contended") for x in runs)
        row["runs"] = runs
        return row
    return merged(ours, ours[0]), merged(theirs, searched), ratios


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--models", action="store_true",
                    help="Gymnasium's Ant, Hopper and Humanoid instead (benchmarks/vs_mujoco_models.py)")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"JSON output (default {DEFAULT_OUT.name}; with --models vs_mujoco_models.json)")
    a = ap.parse_args(argv)
    if a.models:
        import vs_mujoco_models
        vs_mujoco_models.run(a.threads, a.quick, a.out)
        return
    a.out = a.out or DEFAULT_OUT
    q = 1 if a.quick else 0
    searched = {r["body"]: r for r in mj.mujoco_rows(a.threads, a.quick)}
    ours, theirs, ratios = {}, {}, {}
    for b, n in BODIES.items():
        ours[b], theirs[b], ratios[b] = paired_rounds(b, n[q], a.threads, MIN_WALL[q], searched[b], ROUNDS[q],
                                                      ROUND_WALL[q])
    print(f"{'body':<11} {'envs':>5} | {'taichi-so step':>14} {'env-steps/s':>12} {'RTF':>9} | "
          f"{'MuJoCo step':>11} {'env-steps/s':>12} {'RTF':>9} | {'RTF ratio':>9}")
    table = []
    for b in BODIES:
        o, t = ours[b], theirs[b]
        ratio = float(np.median(ratios[b]))
        mark = lambda r: "!" if r.get("contended") else ""  # noqa: E731
        print(f"{b:<11} {o['envs']:>5} | {o['step'] * 1e3:>11.3g} ms {o['env_steps_per_s']:>12.4g} "
              f"{o['rtf']:>8.4g}{mark(o):1} | {t['step'] * 1e3:>8.3g} ms {t['env_steps_per_s']:>12.4g} "
              f"{t['rtf']:>8.4g}{mark(t):1} | {ratio:>8.3g}x")
        table.append(dict(body=b, taichi_rtf=o["rtf"], mujoco_rtf=t["rtf"], ratio=ratio, round_ratios=ratios[b]))
    print(f"threads {a.threads}; taichi-so with ulr in the loop, MuJoCo open loop (no controller); median rates and "
          f"the median ratio of {ROUNDS[q]} paired rounds per body; ! = other processes shared the cores (a lower bound)")
    for b in BODIES:
        print(f"  {b:<11} ratio per round " + " ".join(f"{x:.3g}" for x in ratios[b]) + "; RTF ours "
              + " ".join(f"{x['rtf']:.4g}" for x in ours[b]["runs"]) + ", MuJoCo "
              + " ".join(f"{x['rtf']:.4g}" for x in theirs[b]["runs"])
              + "; our envs diverged per round " + " ".join(str(x["diverged"]) for x in ours[b]["runs"]))
    print()
    mj.print_search(list(theirs.values()))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(date=datetime.datetime.now().isoformat(timespec="seconds"), threads=a.threads,
                                   quick=a.quick, table=table, taichi=list(ours.values()),
                                   mujoco=list(theirs.values())), indent=1, default=mj.plain))
    tmp.replace(a.out)


if __name__ == "__main__":
    main()
