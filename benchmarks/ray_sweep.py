"""Overhead of a Ray sweep against the same sweep in one local batch, side by side in one run.

One TWOWHEELED sweep (a wheel-size axis x seeds) is run three ways into fresh folders:
  local, one batch      taichi-so sweep (all envs in one Simulation)
  local, --batch B      the same, batch after batch in this process
  Ray, --batch B        the batches as Ray tasks on a local cluster (ray.init(num_cpus=cpus))
and the table gives each wall time (compiles included: every Ray worker compiles its kernel
once), its ratio to the one-batch run, and whether results.csv matches the one-batch run
(every column but the batch number) and the final states are bitwise equal.

    python benchmarks/ray_sweep.py [--cells 8] [--seeds 8] [--seconds 30] [--batch 16] [--cpus 2]
"""
from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time

import numpy as np


def rows(out):
    with open(os.path.join(out, "results.csv")) as fh:
        return [{k: v for k, v in r.items() if k != "batch"} for r in csv.DictReader(fh)]


def states(out):
    path = os.path.join(out, "final_state.npz")
    if os.path.exists(path):
        with np.load(path) as z:
            return {k: z[k] for k in z.files if k.startswith("state/") and z[k].ndim}
    parts = sorted(f for f in os.listdir(os.path.join(out, "batches")) if f.endswith("_state.npz"))
    got = {}
    for f in parts:
        with np.load(os.path.join(out, "batches", f)) as z:
            for k in z.files:
                if k.startswith("state/") and z[k].ndim:
                    got.setdefault(k, []).append(z[k])
    return {k: np.concatenate(v) for k, v in got.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=8)
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--cpus", type=int, default=2)
    args = ap.parse_args(argv)
    import ray

    from taichi_so import cli

    base = ["sweep", "twowheeled", "--grid", f"wheel_size=1.0:1.3:{args.cells}", "--seeds", str(args.seeds),
            "--seconds", str(args.seconds)]
    root = tempfile.mkdtemp(prefix="ray_sweep_")
    runs = [("local, one batch", []), (f"local, --batch {args.batch}", ["--batch", str(args.batch)]),
            (f"Ray ({args.cpus} CPUs), --batch {args.batch}", ["--batch", str(args.batch), "--ray"])]
    table = []
    for k, (name, extra) in enumerate(runs):
        out = os.path.join(root, str(k))
        if "--ray" in extra:
            ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
        t0 = time.perf_counter()
        try:
            assert cli.main(base + extra + ["--out", out]) == 0
        finally:
            if "--ray" in extra:
                ray.shutdown()
        table.append((name, time.perf_counter() - t0, out))
    ref_rows, ref_states = rows(table[0][2]), states(table[0][2])
    envs = args.cells * args.seeds
    print(f"\nTWOWHEELED sweep: {args.cells} cells x {args.seeds} seeds = {envs} envs, {args.seconds:g} s each, "
          f"{os.cpu_count()} cores\n")
    print(f"{'run':<28} | {'wall s':>8} | {'/ one batch':>11} | {'same rows':>9} | {'states bitwise':>14}")
    for name, wall, out in table:
        same = rows(out) == ref_rows
        st = states(out)
        bitwise = st.keys() == ref_states.keys() and all(np.array_equal(st[n], ref_states[n]) for n in st)
        print(f"{name:<28} | {wall:8.1f} | {wall / table[0][1]:10.2f}x | {str(same):>9} | {str(bitwise):>14}")
    return table


if __name__ == "__main__":
    main()
