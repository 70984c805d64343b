"""Controller cost: microseconds per control step per env of the learning rules.

What it measures
  One *controller call* of one env: smoothing, one learning step (ULR or homeokinesis, with
  the forward-model update) and y = tanh(C x̄ + h), as the fused physics kernel runs it, but
  measured alone by `taichi_so.replay` (no physics) on a random sensor stream. For n = m
  in SIZES and `--envs` envs (default 256) the table gives
    us/call/env   wall seconds / (calls * envs) * 1e6   (with --threads threads)
    calls/s       envs * calls / wall seconds          (whole batch)
  and, as a baseline, the fixed controller y = tanh(C x + h) (no learning).

How
  Every (rule, n) gets a warm-up replay of one chunk (it compiles the replay kernel, or loads
  it from Taichi's offline cache), then `repeats` timed replays of `calls` calls each, best
  one counts. Learning is on in every call (warmup 2), homeokinesis with LPZRobots' update
  clipping and zeta_max = 1 so that the random stream does not drive it to NaN, PiMax with all
  its features (Σ whitening: an n×n Cholesky solve per call), DEP with a learned inverse model.
  The last column is the cost relative to the ULR at the same n (the target: PiMax and DEP
  within 2x). Only y is
  copied back (outputs=("y",)), so the time is the controller's, not the output transfer's.

    python benchmarks/controller_cost.py               # -> benchmarks/out/controller_cost.json
    python benchmarks/controller_cost.py --quick       # short runs (smoke test)
    python benchmarks/controller_cost.py --threads 2 --envs 1024 --out /tmp/x.json
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "benchmarks" / "out" / "controller_cost.json"
SIZES = (2, 18, 19)
RULES = ("fixed", "ulr", "homeokinesis", "pimax", "dep")
CHUNK = 256
PARAMS = {
    "fixed": {"c": 1.0},
    "ulr": {"eps": 0.05},
    "homeokinesis": {"eps": 0.01, "clip_C": 0.05, "clip_h": 0.05, "clip_model": 0.1, "zeta_max": 1.0},
    "pimax": {"warmup": 2},                  # LPZRobots' PiMax: Σ whitening, metric, clips, damping all on
    "dep": {"eps_A": 0.01},                  # DEP with its inverse model learned (the costlier variant)
}
BASE = "ulr"                                 # the ratio column: cost relative to the ULR at the same n


def measure(ts, rule, n, envs, calls, repeats):
    rng = np.random.default_rng(n)
    x = 0.5 * rng.standard_normal((calls, envs, n))
    p = PARAMS[rule]
    ts.replay(rule, x[:CHUNK], p, outputs=("y",), chunk=CHUNK)          # compile / cache load
    best, finite = np.inf, True
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = ts.replay(rule, x, p, outputs=("y",), chunk=CHUNK)
        best = min(best, time.perf_counter() - t0)
        finite = finite and bool(np.all(np.isfinite(out["y"])))
    return dict(rule=rule, n=n, m=n, envs=envs, calls=calls, wall_s=best,
                us_per_call_per_env=best / (calls * envs) * 1e6, calls_per_s=calls * envs / best,
                finite=finite)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--envs", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--calls", type=int, default=2048, help="timed calls per env and repetition")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--quick", action="store_true", help="256 calls, one repetition")
    ap.add_argument("--out", default=str(DEFAULT_OUT))
    args = ap.parse_args(argv)
    if args.quick:
        args.calls, args.repeats = CHUNK, 1

    sys.path.insert(0, str(ROOT))
    import taichi_so as ts

    info = ts.init(threads=args.threads)
    rows = []
    print(f"controller cost, {args.envs} envs, {info['threads']} thread(s), {args.calls} calls, "
          f"best of {args.repeats} (taichi {info['taichi']}, {info['arch']})")
    print(f"{'rule':<14}{'n = m':>6}{'us/call/env':>14}{'calls/s':>14}{'x ' + BASE:>10}")
    base = {}
    for rule in (BASE,) + tuple(r for r in RULES if r != BASE):
        for n in args.sizes:
            r = measure(ts, rule, n, args.envs, args.calls, args.repeats)
            base.setdefault(n, r["us_per_call_per_env"]) if rule == BASE else None
            r["ratio_to_" + BASE] = r["us_per_call_per_env"] / base[n]
            rows.append(r)
            flag = "" if r["finite"] else "   (non-finite output)"
            print(f"{rule:<14}{n:>6}{r['us_per_call_per_env']:>14.3f}{r['calls_per_s']:>14.3g}"
                  f"{r['ratio_to_' + BASE]:>10.2f}{flag}", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(date=datetime.datetime.now().isoformat(timespec="seconds"), envs=args.envs,
                                   threads=info["threads"], calls=args.calls, repeats=args.repeats,
                                   info=info, rows=rows), indent=1))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
