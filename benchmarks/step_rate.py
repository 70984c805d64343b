"""Step-rate benchmark: env-steps per second and real-time factor of the fused CPU kernel.

What it measures
  An *env-step* is one physics substep of one env. Every run uses dt = 0.01 s and
  5 substeps, so the physics step is h = 2 ms (the design target is a 21-body tree
  with 10 contacts at about 160-200 k env-steps/s on one core, f64, h = 2 ms).
  For each body, batch size (envs) and CPU thread count the table gives
    env-steps/s      envs * control steps * substeps / wall seconds
    control-steps/s  env-steps/s / substeps (env control steps, whole batch)
    RTF batch        envs * simulated seconds / wall seconds  (= env-steps/s * h)
    RTF per env      simulated seconds / wall seconds          (= RTF batch / envs)
    CPU/wall         CPU seconds of the benchmark process (all threads) per wall second
    others           cores used by other processes meanwhile (from /proc/stat); a row whose
                     threads had to share cores with them (others > cores - threads + BUSY)
                     is marked, its rate is a lower bound
  and, per (body, envs), the speed-up of each thread count over one thread.

How
  Taichi fixes the thread count once per process, so the parent re-invokes this file
  once per thread count (`--worker --threads N`); the worker prints one result line
  (prefixed RESULT_TAG) on stdout and the parent assembles the table and the JSON file.
  In a worker every (body, envs) gets its own Simulation, a 20-step warm-up run (it
  compiles the kernel) and then `repeats` timed repetitions with record=(). One
  repetition is at least MIN_LAUNCHES calls of run(steps=k), k sized so that they cover
  `env_steps` env-steps, continued until the repetition lasted `min_seconds`; the best
  repetition counts.

  Workers compile afresh (offline cache off) unless --offline-cache is given: Taichi 1.7.4's
  cache key leaves out the settings that split a CPU loop into tasks (cpu_block_dim_adaptive,
  make_cpu_multithreading_loop), so a kernel cached under other settings is loaded as is and
  can keep a batch on one thread.

    python benchmarks/step_rate.py                    # full table -> benchmarks/out/step_rate.json
    python benchmarks/step_rate.py --quick            # envs {1, 64}, short runs (smoke test)
    python benchmarks/step_rate.py --bodies tree21 --envs 1 64 --threads 1 --out /tmp/x.json
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

DT, SUBSTEPS = 0.01, 5
H = DT / SUBSTEPS
BODIES = {  # body -> (controller, params)
    "twowheeled": ("so2", {"dt": DT, "substeps": SUBSTEPS}),
    "tree21": ("sine", {"dt": DT, "substeps": SUBSTEPS, "amplitude": 0.5, "frequency": 1.0}),
}
TARGET = ("tree21", 1, 160e3, 200e3)  # body, threads, design target range [env-steps/s]
WARMUP_STEPS = 20
MIN_LAUNCHES = 5
CLOSE_TO_LINEAR = 0.9  # a speed-up >= 0.9 * threads counts as "close to linear"
BUSY = 0.25  # other processes using this many cores beyond the spare ones make a repetition unreliable
RESULT_TAG = "STEP_RATE_RESULT "
DEFAULT_OUT = Path(__file__).resolve().parent / "out" / "step_rate.json"
FULL = dict(envs=[1, 64, 1024], env_steps=3_000_000, min_seconds=1.5, repeats=3)
QUICK = dict(envs=[1, 64], env_steps=20_000, min_seconds=0.05, repeats=2)


# -- worker: one process, one thread count ---------------------------------------------------
def cpu_seconds() -> tuple[float, float | None]:
    """(CPU seconds used so far by this process, all threads; by the whole machine, or None
    where /proc/stat is missing). Their difference over a repetition is the other processes' load."""
    own = time.process_time()
    try:
        with open("/proc/stat") as fh:
            user, nice, system, _idle, _iowait, irq, softirq = map(int, fh.readline().split()[1:8])
        machine = (user + nice + system + irq + softirq) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError):
        machine = None
    return own, machine


def time_repetition(sim, chunk_steps: int, min_seconds: float) -> dict:
    """Run chunks of `chunk_steps` control steps (at least MIN_LAUNCHES, and for at least
    `min_seconds`); return the control steps run, the wall seconds, this process's CPU seconds
    per wall second and the other processes' load in cores (None off Linux)."""
    steps, (own0, machine0), t0 = 0, cpu_seconds(), time.perf_counter()
    while True:
        sim.run(steps=chunk_steps, record=())
        steps += chunk_steps
        wall = time.perf_counter() - t0
        if steps >= MIN_LAUNCHES * chunk_steps and wall >= min_seconds:
            break
    own1, machine1 = cpu_seconds()
    others = None if machine0 is None else max(0.0, (machine1 - machine0) - (own1 - own0)) / wall
    return dict(control_steps=steps, wall_s=wall, cpu_per_wall=(own1 - own0) / wall, other_load=others)


def measure(ts, body: str, envs: int, env_steps: int, min_seconds: float, repeats: int) -> dict:
    """Build one Simulation, warm it up, and time `repeats` repetitions; keep the best."""
    controller, params = BODIES[body]
    t0 = time.perf_counter()
    sim = ts.Simulation(body, envs=envs, controller=controller, params=params)
    t1 = time.perf_counter()
    sim.run(steps=WARMUP_STEPS, record=())
    t2 = time.perf_counter()
    chunk = max(1, math.ceil(env_steps / (MIN_LAUNCHES * SUBSTEPS * envs)))
    reps = []
    for _ in range(repeats):
        rep = time_repetition(sim, chunk, min_seconds)
        rep["env_steps_per_s"] = envs * rep["control_steps"] * SUBSTEPS / rep["wall_s"]
        reps.append(rep)
    diverged = len(sim.diverged)
    sim.close()
    best = max(reps, key=lambda r: r["env_steps_per_s"])
    return dict(body=body, controller=controller, envs=envs, build_s=t1 - t0, warmup_s=t2 - t1,
                chunk_steps=chunk, diverged_envs=diverged, repetitions=reps, cpu_per_wall=best["cpu_per_wall"],
                other_load=best["other_load"], **rates(best["env_steps_per_s"], envs))


def rates(env_steps_per_s: float, envs: int) -> dict:
    """The derived columns of one table row."""
    return dict(env_steps_per_s=env_steps_per_s, control_steps_per_s=env_steps_per_s / SUBSTEPS,
                rtf_batch=env_steps_per_s * H, rtf_per_env=env_steps_per_s * H / envs)


def worker(args) -> None:
    import taichi_so as ts

    info = ts.init(arch="cpu", threads=args.threads, offline_cache=args.offline_cache)
    rows = []
    for body in args.bodies:
        for envs in args.envs:
            row = measure(ts, body, envs, args.env_steps, args.min_seconds, args.repeats)
            row["threads"] = info["threads"]
            rows.append(row)
            print(f"  [threads {info['threads']}] {body:<10} envs {envs:>5}: "
                  f"{row['env_steps_per_s']:>12,.0f} env-steps/s", file=sys.stderr, flush=True)
    print(RESULT_TAG + json.dumps(dict(info=info, rows=rows)), flush=True)


# -- parent: one worker per thread count, then the table -------------------------------------
def run_worker(args, threads: int) -> dict:
    """Run this file as a worker with `threads` threads and return its result."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--threads", str(threads),
           "--bodies", *args.bodies, "--envs", *map(str, args.envs), "--env-steps", str(args.env_steps),
           "--min-seconds", str(args.min_seconds), "--repeats", str(args.repeats)]
    if args.offline_cache:
        cmd.append("--offline-cache")
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(RESULT_TAG)]
    if proc.returncode != 0 or not lines:
        sys.exit(f"step_rate: worker with {threads} threads failed (exit {proc.returncode})\n{proc.stdout}")
    return json.loads(lines[-1][len(RESULT_TAG):])


def git_revision() -> str | None:
    """`git describe --always --dirty` of the checkout holding this file, or None."""
    try:
        proc = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(__file__).resolve().parent,
                              capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform
    return platform.processor() or "unknown"


def scaling(rows: list[dict]) -> list[dict]:
    """Speed-up of every thread count over one thread, per (body, envs)."""
    one = {(r["body"], r["envs"]): r for r in rows if r["threads"] == 1}
    out = []
    for r in rows:
        base = one.get((r["body"], r["envs"]))
        if r["threads"] > 1 and base:
            ratio = r["env_steps_per_s"] / base["env_steps_per_s"]
            out.append(dict(body=r["body"], envs=r["envs"], threads=r["threads"], ratio=ratio,
                            close_to_linear=ratio >= CLOSE_TO_LINEAR * r["threads"],
                            cpu_per_wall=r["cpu_per_wall"], busy=is_busy(r) or is_busy(base)))
    return out


def is_busy(row: dict) -> bool:
    """Whether other processes took cores the row's threads needed during its best repetition
    (more than BUSY cores beyond the cpu_count - threads left spare)."""
    spare = max(0, (os.cpu_count() or 1) - min(row["threads"], row["envs"]))  # a thread needs an env
    return row["other_load"] is not None and row["other_load"] > spare + BUSY


def format_load(row: dict) -> str:
    return "n/a" if row["other_load"] is None else f"{row['other_load']:.2f}" + ("*" if is_busy(row) else "")


def format_table(rows: list[dict]) -> str:
    head = (f"{'body':<10} {'envs':>5} {'threads':>7} {'env-steps/s':>13} {'control-steps/s':>15} "
            f"{'RTF batch':>11} {'RTF per env':>11} {'CPU/wall':>8} {'others':>7}")
    lines = [head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: (r["body"] != "twowheeled", r["body"], r["envs"], r["threads"])):
        lines.append(f"{r['body']:<10} {r['envs']:>5} {r['threads']:>7} {r['env_steps_per_s']:>13,.0f} "
                     f"{r['control_steps_per_s']:>15,.0f} {r['rtf_batch']:>11,.1f} {r['rtf_per_env']:>11,.2f} "
                     f"{r['cpu_per_wall']:>8.2f} {format_load(r):>7}")
    lines.append("CPU/wall: this process's CPU seconds per wall second (threads busy); others: cores used by "
                 "other processes meanwhile")
    if any(is_busy(r) for r in rows):
        lines.append(f"* other processes took cores this row's threads needed (more than {BUSY} beyond the spare "
                     f"ones): its rate is a lower bound")
    return "\n".join(lines)


def format_scaling(scale: list[dict]) -> str:
    lines = [f"{'body':<10} {'envs':>5} {'threads':>7} {'speed-up vs 1 thread':>21}  verdict"]
    for s in scale:
        if s["envs"] < s["threads"]:
            verdict = "no gain possible: the only parallel loop is over envs"
        elif s["busy"]:
            verdict = "not conclusive: other processes held cores these threads needed"
        elif s["close_to_linear"]:
            verdict = f"close to {s['threads']}x"
        else:
            verdict = f"well short of {s['threads']}x"
            if s["cpu_per_wall"] < 1.25:
                verdict += f" (CPU/wall {s['cpu_per_wall']:.2f}: about one thread busy)"
        lines.append(f"{s['body']:<10} {s['envs']:>5} {s['threads']:>7} {s['ratio']:>20.2f}x  {verdict}")
    return "\n".join(lines)


def format_target(rows: list[dict]) -> str | None:
    body, threads, lo, hi = TARGET
    best = [r["env_steps_per_s"] for r in rows if r["body"] == body and r["threads"] == threads]
    if not best:
        return None
    got = max(best)
    where = "above" if got > hi else "within" if got >= lo else "below"
    return (f"design target: {body} on {threads} thread {lo / 1e3:.0f}-{hi / 1e3:.0f} k env-steps/s; "
            f"measured best {got / 1e3:.0f} k ({where} the target)")


def parent(args) -> None:
    header = dict(benchmark="step_rate", date=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
                  git=git_revision(), cpu=cpu_model(), cpu_count=os.cpu_count(), loadavg_start=os.getloadavg(),
                  settings=dict(dt=DT, substeps=SUBSTEPS, h=H, warmup_steps=WARMUP_STEPS, env_steps=args.env_steps,
                                min_seconds=args.min_seconds, min_launches=MIN_LAUNCHES, repeats=args.repeats,
                                quick=args.quick, offline_cache=args.offline_cache, bodies={b: BODIES[b][0] for b in args.bodies}))
    print(f"step_rate  {header['date']}  git {header['git']}  CPU: {header['cpu']} ({header['cpu_count']} logical cores, "
          f"load average at start {header['loadavg_start'][0]:.2f})")
    print(f"dt = {DT} s, {SUBSTEPS} substeps (h = {H * 1e3:g} ms), best of {args.repeats}, "
          f">= {args.env_steps:,} env-steps and >= {args.min_seconds} s per repetition", flush=True)
    results = {t: run_worker(args, t) for t in args.threads}
    info = {str(t): res["info"] for t, res in results.items()}
    rows = [row for res in results.values() for row in res["rows"]]
    scale = scaling(rows)
    first = next(iter(info.values()))
    print(f"taichi {first['taichi']}, taichi-so {first['taichi_so']}, python {first['python']}, "
          f"numpy {first['numpy']}, arch {first['arch']}, {first['default_fp']}, fast_math {first['fast_math']}, "
          f"optimize {first.get('optimize')}, offline cache {'on' if args.offline_cache else 'off'}\n")
    print(format_table(rows))
    if scale:
        print("\n" + format_scaling(scale))
    target = format_target(rows)
    if target:
        print("\n" + target)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(header, taichi=first["taichi"], info=info, rows=rows, scaling=scale), indent=1))
    print(f"\nwrote {out}")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="envs {1, 64} and short runs (smoke test)")
    p.add_argument("--bodies", nargs="+", choices=sorted(BODIES), default=list(BODIES))
    p.add_argument("--envs", nargs="+", type=int, help="batch sizes (default 1 64 1024; --quick: 1 64)")
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2], help="CPU thread counts (default 1 2)")
    p.add_argument("--env-steps", type=int, help="env-steps per repetition, at least (default 3e6)")
    p.add_argument("--min-seconds", type=float, help="wall seconds per repetition, at least (default 1.5)")
    p.add_argument("--repeats", type=int, help="timed repetitions, the best counts (default 3)")
    p.add_argument("--offline-cache", action="store_true",
                   help="load kernels from Taichi's offline cache instead of compiling afresh (see above)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"JSON file (default {DEFAULT_OUT})")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    for key, value in (QUICK if args.quick else FULL).items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    if args.worker and len(args.threads) != 1:
        p.error("--worker takes exactly one --threads value")
    if min(args.envs) < 1 or min(args.threads) < 1 or args.repeats < 1 or args.env_steps < 1:
        p.error("--envs, --threads, --repeats and --env-steps must be positive")
    return args


def main(argv=None):
    args = parse_args(argv)
    if args.worker:
        args.threads = args.threads[0]
        worker(args)
    else:
        parent(args)


if __name__ == "__main__":
    main()
