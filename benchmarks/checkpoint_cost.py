"""What checkpoints cost: the same `taichi-so run` with a checkpoint every --every simulated
seconds and with one commit at the end only, side by side in one run (alternating which goes
first), each in its own process. Prints wall time, bytes written into the run folder (the
process's write() bytes from /proc/self/io: every chunk, state, manifest and the final log) and the size
of the final log, and the ratio.

    python benchmarks/checkpoint_cost.py                       # the issue's run: pimax, 64 envs, 2000 s
    python benchmarks/checkpoint_cost.py --quick               # 8 envs, 200 s (a smoke test)
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


WRAP = ("import sys; from taichi_so import cli; rc = cli.main(sys.argv[1:]); "
        "print('io:', open('/proc/self/io').read().replace(chr(10), ' '), file=sys.stderr); sys.exit(rc)")


def one(args, every, out, threads):
    """One run in its own process; bytes written from /proc/self/io (wchar: every write() call)."""
    argv = [sys.executable, "-c", WRAP, "run", "twowheeled", "--controller", args.controller,
            "--envs", str(args.envs), "--seconds", str(args.seconds), "--set", f"noise={args.noise}",
            "--checkpoint-every", str(every), "--out", out] + (["--record-every", str(args.record_every)]
                                                               if args.record_every else [])
    env = dict(os.environ, TAICHI_SO_THREADS=str(threads))
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"checkpoint_cost: the run failed:\n{proc.stderr[-2000:]}")
    io = _io(proc.stderr)
    commits = -(-round(args.seconds / 0.01) // round(every / 0.01))      # checkpoint intervals of 10 ms steps
    log = os.path.getsize(os.path.join(out, "run.npz"))
    thin = next((ln for ln in proc.stderr.splitlines() if "recording every" in ln), "")
    return dict(wall=wall, commits=commits, written=io.get("wchar", 0), log=log, thinned=thin.strip())


def _io(stderr):
    """{'rchar': ..., 'wchar': ...} from the wrapper's line."""
    words = stderr.split("io: ", 1)[1].split("\n", 1)[0].split()
    return {words[i].rstrip(":"): int(words[i + 1]) for i in range(0, len(words) - 1, 2)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--controller", default="pimax")
    ap.add_argument("--envs", type=int, default=None)
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--every", type=float, default=50.0, help="simulated seconds between checkpoints (50)")
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--record-every", type=int, default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--out", default=os.path.join("benchmarks", "out"))
    args = ap.parse_args(argv)
    args.envs = args.envs or (8 if args.quick else 64)
    args.seconds = args.seconds or (200.0 if args.quick else 2000.0)
    if args.quick:
        args.every = min(args.every, args.seconds / 4)
    rows = {"checkpoints": [], "end only": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = [("checkpoints", args.every), ("end only", args.seconds)]
            for name, every in (order if r % 2 == 0 else order[::-1]):
                rows[name].append(one(args, every, os.path.join(tmp, f"{r}_{name.replace(' ', '_')}"), args.threads))
    med = {k: sorted(v, key=lambda x: x["wall"])[len(v) // 2] for k, v in rows.items()}
    print(f"twowheeled, {args.controller}, {args.envs} envs, {args.seconds:g} s simulated, noise {args.noise}, "
          f"{args.threads} threads, median of {args.rounds} round(s)")
    if med["checkpoints"]["thinned"]:
        print(f"  ({med['checkpoints']['thinned']})")
    print("| run | commits | wall [s] | bytes written | final log |")
    print("|---|---|---|---|---|")
    for name, m in med.items():
        print(f"| {name} | {m['commits']} | {m['wall']:.1f} | {m['written'] / 2 ** 20:,.1f} MiB | "
              f"{m['log'] / 2 ** 20:,.1f} MiB |")
    a, b = med["checkpoints"], med["end only"]
    print(f"ratio, checkpoints every {args.every:g} s / end only: wall {a['wall'] / b['wall']:.3f}, "
          f"bytes written {a['written'] / max(b['written'], 1):.3f}")
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "checkpoint_cost.json")
    with open(path + ".tmp", "w") as fh:
        json.dump(dict(args=vars(args), rounds=rows), fh, indent=1)
    os.replace(path + ".tmp", path)


if __name__ == "__main__":
    main()
