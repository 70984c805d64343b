"""Issue 29's step check: do TWOWHEELED's default step (10 ms, one physics step per control step)
and the figures' 1/6400 s (64 substeps) give the same label distribution on Fig. 4's
conditions? Fig. 4's conditions in the atlas's terms: every rule reading of ulr, pimax and dep
(figures/_twowheeled.RULES) x rate 0.1, 0.03, 0.01, 0.001 x the paper's kick, C = 1.0 I,
SEEDS seeds, SECONDS long, judged by taichi_so.atlas.env_metrics (the last third). Both steps
run as atlas sweeps (resumable) into OUT/step_1 and OUT/step_64; prints the label counts per
rule reading and rate side by side, and the total variation distance per rule reading.

    python benchmarks/atlas_step_check.py [--seconds 1200] [--seeds 16] [--out runs/step_check]

The criterion, fixed before the run: the distributions agree when, for every rule reading, the
total variation distance of its labels pooled over the four rates is at most 0.25 (4 of 16
seeds per rate on average), and no rate's majority label differs.
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time

from taichi_so import atlas, init, sweep

TV_MAX = 0.25
RATES = (0.1, 0.03, 0.01, 0.001)


def stage(seeds, seconds, substeps):
    readings = tuple((r, n) for r in ("ulr", "pimax", "dep") for n in atlas.READINGS[r])
    return atlas.Stage(f"step_{substeps}", readings, RATES, ("kick5",), axes=(("c_init", (1.0,)),),
                       seeds=seeds, seconds=seconds, sets=(("substeps", substeps),))


def run(out, seeds, seconds, substeps):
    st = stage(seeds, seconds, substeps)
    rows = []
    for rule in st.rules():
        plan = atlas.sweep_plan("twowheeled", st, rule)
        t0 = time.perf_counter()
        got, _, meta = sweep.run(plan, os.path.join(out, st.name, rule))
        print(f"# substeps {substeps} {rule}: {plan['envs']} envs x {seconds:g} s, {meta['ran']} batches run "
              f"in {time.perf_counter() - t0:.1f} s", flush=True)
        rows += atlas.table_rows(st, rule, plan, got)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=1200.0)
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--out", default="runs/step_check")
    args = ap.parse_args(argv)
    init()
    fine, coarse = run(args.out, args.seeds, args.seconds, 64), run(args.out, args.seeds, args.seconds, 1)
    labels = ("rest", "spin", "circle", "straight", "circular pattern", "aligned pattern", "irregular")
    short = dict(zip(labels, ("rest", "spin", "circ", "str", "CP", "AP", "irr")))
    count = lambda rows, *key: collections.Counter(r["pattern"] for r in rows  # noqa: E731
                                                   if (r["rule"], r["reading"], r["eps"])[:len(key)] == key)
    print(f"| rule | reading | rate | 1/6400 s ({', '.join(short.values())}) | 10 ms | majority same |")
    print("|---|---|---|---|---|---|")
    verdict = True
    for rule in ("ulr", "pimax", "dep"):
        for reading in atlas.READINGS[rule]:
            for eps in RATES:
                a, b = count(fine, rule, reading, eps), count(coarse, rule, reading, eps)
                same = a.most_common(1)[0][0] == b.most_common(1)[0][0]
                verdict &= same
                print(f"| {rule} | {reading} | {eps:g} | {' '.join(str(a[lab]) for lab in labels)} | "
                      f"{' '.join(str(b[lab]) for lab in labels)} | {'yes' if same else 'NO'} |")
            a, b = count(fine, rule, reading), count(coarse, rule, reading)
            n = sum(a.values())
            tv = 0.5 * sum(abs(a[lab] - b[lab]) for lab in labels) / n
            verdict &= tv <= TV_MAX
            print(f"| {rule} | {reading} | pooled | total variation distance {tv:.3f} (limit {TV_MAX}) | | |")
    alive = lambda rows: sum(r.get("alive") is True for r in rows)  # noqa: E731
    print(f"alive (C moving): 1/6400 s {alive(fine)} of {len(fine)}, 10 ms {alive(coarse)} of {len(coarse)}")
    print("step check:", "the two steps agree" if verdict else "the two steps DISAGREE")
    return 0


if __name__ == "__main__":
    sys.exit(main())
