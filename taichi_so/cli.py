"""Command line.

    taichi-so run twowheeled                       # SO(2) controller: the robot drives a circle
    taichi-so run twowheeled --seconds 300 --envs 16 --set wheel_size=1.0:1.2:16 --out runs/sweep
    taichi-so run --resume runs/long               # continue an interrupted run, bitwise identical
    taichi-so run twowheeled --from runs/long/final_state.npz --seconds 60 --out runs/replay
    taichi-so sweep twowheeled --grid wheel_size=1.0:1.2:21 --seeds 16 --out runs/wheels
    taichi-so sweep twowheeled --grid wheel_size=1.0:1.2:21 --grid mass_factor=0.5:2:8 --seeds 16 --batch 64 --ray
    taichi-so atlas twowheeled --smoke             # the behaviour atlas (docs/atlas.md); --list for its grids
    taichi-so figure --list | taichi-so figure NAME [--smoke]
    taichi-so animate runs/long/run.npz --out x.mp4 [--camera follow|fixed|top] [--panel] [--grid 4x4]
    taichi-so view runs/long/run.npz               # one self-contained HTML file: orbit, play, scrub
    taichi-so bodies | controllers | params BODY [--controller NAME]

Every bad argument is reported in one line naming it.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from .errors import TaichiSOError

DEFAULT_CONTROLLER = {"twowheeled": "so2"}
RUN_DEFAULTS = {"noise": 0.05, "noise_seconds": 1.0}   # a short kick of sensor noise starts the motion


def parse_value(name, text, envs):
    """'1.2' -> scalar; 'a:b:n' -> n values from a to b (n must equal --envs); 'a,b,c' -> list."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            n = int(n)
            if n != envs:
                raise SystemExit(f"taichi-so: --set {name}={text}: a:b:n needs n = --envs ({envs})")
            return np.linspace(float(a), float(b), n)
        if "," in text:
            return np.array([float(v) for v in text.split(",")])
        return float(text)
    except ValueError:
        raise SystemExit(f"taichi-so: --set {name}={text}: value must be a number, a,b,c or a:b:n") from None


def parse_sets(items, envs):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"taichi-so: --set {item}: expected name=value")
        name, text = item.split("=", 1)
        out[name.strip()] = parse_value(name.strip(), text.strip(), envs)
    return out


class Progress:
    def __init__(self, sim, stream=sys.stderr):
        self.sim, self.stream, self.t0 = sim, stream, time.perf_counter()
        self.tty = stream.isatty()

    def __call__(self, done, total):
        wall = time.perf_counter() - self.t0
        rate = done / wall if wall > 0 else 0.0
        rtf = rate * self.sim.dt
        bar = "#" * int(30 * done / max(total, 1))
        end = "\r" if self.tty and done < total else "\n"
        if self.tty or done == total:
            self.stream.write(f"  [{bar:<30}] {done}/{total} steps  {rate:,.0f} steps/s  real-time x{rtf:,.0f} per env{end}")
            self.stream.flush()


class FrameProgress:
    """Frames written so far and the render rate, on one line (updated in place on a terminal)."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.t0, self.tty = stream, time.perf_counter(), stream.isatty()

    def __call__(self, done, total):
        rate = done / max(time.perf_counter() - self.t0, 1e-9)
        end = "\r" if self.tty and done < total else "\n"
        if self.tty or done == total:
            self.stream.write(f"  {done}/{total} frames  {rate:,.1f} frames/s{end}")
            self.stream.flush()


RECORD = ("base", "joints", "sensors", "motors", "controller")
LOG_LIMIT_BYTES = 256 * 2 ** 20     # a run's log above this is thinned unless --record-every is given


def _mb(n):
    return f"{n / 2 ** 20:,.1f} MiB" if n < 2 ** 30 else f"{n / 2 ** 30:,.2f} GiB"


def _record_groups(text):
    if text is None:
        return RECORD
    from .simulation import GROUPS
    groups = tuple(g.strip() for g in text.split(",") if g.strip())
    bad = [g for g in groups if g not in GROUPS]
    if bad or not groups:
        raise SystemExit(f"taichi-so: --record {text}: unknown group '{bad[0] if bad else ''}'; allowed: "
                         f"{', '.join(GROUPS)} (comma-separated)")
    return groups


def _record_every(args, sim, steps, record):
    """--record-every, or (not given) 1 unless the log would exceed LOG_LIMIT_BYTES: then the
    smallest k that keeps it under. The estimate is printed up front either way."""
    empty = sim.run(steps=0, record=record)
    per_record = 8 * sum(int(np.prod(a.shape[1:])) for a in empty.values()) + 8
    size = lambda k: (steps // k) * per_record                   # noqa: E731
    k = args.record_every
    if k is None:
        k = max(1, -(-size(1) // LOG_LIMIT_BYTES))
        while size(k) > LOG_LIMIT_BYTES:
            k += 1
        if k > 1:
            print(f"taichi-so: a log of every control step would be {_mb(size(1))}; recording every {k}th step "
                  f"({_mb(size(k))}, under the {_mb(LOG_LIMIT_BYTES)} limit); --record-every 1 keeps every step, "
                  f"--record {','.join(record[:2])} fewer channels", file=sys.stderr)
            return k
    if size(k) > LOG_LIMIT_BYTES:
        print(f"taichi-so: the log will be {_mb(size(k))}; thin it with --record-every K or --record GROUPS "
              f"(of {', '.join(RECORD)})", file=sys.stderr)
    return k


def _check_from(args, sim):
    """BODY, --controller and --envs, where given with --from, must be the saved state's."""
    for given, saved, what in ((args.body, sim.model.name, "body"), (args.controller, sim.controller.name, "controller"),
                               (args.envs, sim.envs, "envs")):
        if given is not None and str(given) != str(saved):
            raise SystemExit(f"taichi-so: --from {args.from_}: the saved state's {what} is '{saved}', not "
                             f"'{given}'; leave {what} out or pass a state of {what} '{given}'")


def cmd_run(args):
    from . import Simulation, init
    from .files import Lock, command_line
    from .store import RunFolder

    init(threads=args.threads)
    if args.resume:
        return _resume(args.resume)
    if not args.body and not args.from_:
        raise SystemExit("taichi-so: run needs BODY (or --resume DIR / --from SNAPSHOT)")
    record = _record_groups(args.record)
    if args.from_:
        sim = Simulation.load(args.from_)
        _check_from(args, sim)
        if args.set:
            sim.set_params(parse_sets(args.set, sim.envs))
    else:
        if args.ignore_unsupported and args.body.partition("?")[0].lower().endswith(".xml"):  # mjcf.load option
            args.body += ("&" if "?" in args.body else "?") + "ignore_unsupported=1"
        envs = args.envs or 1
        sets = {**RUN_DEFAULTS, **parse_sets(args.set, envs)}
        controller = args.controller or DEFAULT_CONTROLLER.get(args.body, "fixed")
        sim = Simulation(args.body, envs=envs, seed=args.seed, controller=controller, params=sets)
    steps = args.steps if args.steps is not None else int(round(args.seconds / sim.dt))
    folder = RunFolder(args.out)
    with Lock(args.out):
        if folder.state() == "unfinished":
            try:
                old = folder.read_manifest()
            except TaichiSOError:
                old = None
            if old is None or old["checkpoints"]:
                at = f"at t = {old['done_steps'] * sim.dt:g} of {old['target_steps'] * sim.dt:g} s" if old else \
                    "with a damaged manifest"
                raise SystemExit(f"taichi-so: out: {args.out} holds an unfinished run ({at}); continue it with "
                                 f"taichi-so run --resume {args.out}, or delete it or pass another --out")
        record_every = _record_every(args, sim, steps, record)
        every = args.checkpoint_every if args.checkpoint_every is not None else max(10.0, steps * sim.dt / 10)
        checkpoint_steps = max(record_every, int(round(every / sim.dt)) // record_every * record_every)
        meta = dict(target_steps=steps, record_every=record_every, checkpoint_steps=checkpoint_steps,
                    record=list(record), command=command_line(), history=[])
        m = folder.start(sim.config(), meta)
        return _advance(folder, m, sim)


def _resume(out_dir):
    from . import Simulation
    from .errors import SnapshotError
    from .files import Lock
    from .store import RunFolder

    folder = RunFolder(out_dir)
    if not os.path.isdir(out_dir):
        raise SystemExit(f"taichi-so: --resume {out_dir}: no such folder")
    with Lock(out_dir) as lock:
        state = folder.state()
        if state == "empty" and lock.previous and lock.previous.get("command"):
            raise SystemExit(f"taichi-so: --resume {out_dir}: the run was killed before its first checkpoint, so "
                             f"there is nothing to resume; start it again with: {lock.previous['command']}")
        if state == "empty":
            raise SystemExit(f"taichi-so: --resume {out_dir}: no run there (no manifest.json)")
        if state == "old":
            raise SystemExit(f"taichi-so: --resume {out_dir}: a run checkpointed by an older taichi-so "
                             f"(checkpoint.npz without manifest.json) cannot be resumed consistently; continue from "
                             f"its state with taichi-so run --from {os.path.join(out_dir, 'checkpoint.npz')} --out DIR")
        if state == "complete":
            folder.clean()
            print(f"taichi-so: --resume {out_dir}: the run there is complete (run.npz); nothing to resume",
                  file=sys.stderr)
            return 0
        m = folder.read_manifest()
        try:
            cut, note = folder.consistent(m)
        except SnapshotError as err:
            if str(err) != "no checkpoint":
                raise
            raise SystemExit(f"taichi-so: --resume {out_dir}: the run was killed before its first checkpoint, so "
                             f"there is nothing to resume; start it again with: {m['command']}") from None
        if note:
            print(f"taichi-so: --resume {out_dir}: {note}", file=sys.stderr)
        folder.adopt(cut, m)
        sim = Simulation.load(os.path.join(out_dir, cut["checkpoints"][-1]["file"]))
        return _advance(folder, cut, sim)


def _advance(folder, m, sim):
    """Run from m's done_steps to its target, committing a chunk and a checkpoint every
    checkpoint_steps; then join the log and write the outputs (taichi_so/store.py)."""
    from . import runtime
    from .plots import plot_run

    steps, done, every = m["target_steps"], m["done_steps"], m["checkpoint_steps"]
    record = tuple(m["record"])
    print(f"taichi-so: {sim.model.name}, controller {sim.controller.name}, {sim.envs} env(s), {steps - done} control "
          f"steps to go ({(steps - done) * sim.dt:g} s simulated) -> {folder.dir}", file=sys.stderr)
    m = dict(m, history=m.get("history", []) + [dict(start_step=done, runtime=runtime.info(), wall_seconds=0.0)])
    progress = Progress(sim)
    t0 = time.perf_counter()
    try:
        while done < steps or not m["checkpoints"]:
            n = min(every, steps - done)
            series = sim.run(steps=n, record=record, record_every=m["record_every"],
                             progress=lambda d, t, base=done: progress(base + d, steps))
            done += n
            m["history"][-1]["wall_seconds"] = time.perf_counter() - t0
            m = folder.commit(m, sim, series, done)
    except KeyboardInterrupt:
        print(f"\ntaichi-so: interrupted; resume with: taichi-so run --resume {folder.dir}", file=sys.stderr)
        return 130
    names = folder.series_names(m)
    png = os.path.join(folder.dir, "trajectory.png")
    draw = (lambda: plot_run({k: folder.read_series(m, k) for k in ("time", "base_pos", "x", "y") if k in names},
                             sim, png)) if "base_pos" in names else (lambda: None)
    log, png = folder.finish(m, sim, draw)
    wall = sum(h["wall_seconds"] for h in m["history"])
    print(f"taichi-so: wrote {log}, {png or 'no plot (base not recorded)'} and final_state.npz "
          f"({time.perf_counter() - t0:.1f} s wall{f', {wall:.1f} s in all' if len(m['history']) > 1 else ''})",
          file=sys.stderr)
    if sim.diverged:
        print(f"taichi-so: diverged envs (env: step): {sim.diverged}", file=sys.stderr)
    return 0


def grid_values(items, seeds):
    """--grid name=a:b:n ... -> per-env parameter arrays over the cartesian product, times seeds."""
    axes = []
    for item in items:
        if "=" not in item or item.count(":") != 2:
            raise SystemExit(f"taichi-so: --grid {item}: expected name=a:b:n")
        name, spec = item.split("=", 1)
        try:
            a, b, n = spec.split(":")
            axes.append((name.strip(), np.linspace(float(a), float(b), int(n))))
        except ValueError:
            raise SystemExit(f"taichi-so: --grid {item}: a and b must be numbers and n an integer") from None
    mesh = np.meshgrid(*[v for _, v in axes], indexing="ij")
    values = {name: np.repeat(m.ravel(), seeds) for (name, _), m in zip(axes, mesh)}
    return values, [n for n, _ in axes], int(np.prod([len(v) for _, v in axes]))


def cmd_sweep(args):
    from . import init, sweep
    from .files import Lock

    grid, names, cells = grid_values(args.grid, args.seeds)
    envs = cells * args.seeds
    sets = {**RUN_DEFAULTS, **parse_sets(args.set, envs)}
    controller = args.controller or DEFAULT_CONTROLLER.get(args.body, "fixed")
    plan = sweep.make_plan(args.body, grid, names, args.seeds, sets, controller, args.seed, args.seconds,
                           args.record_every, batch=args.batch, threads=args.threads or 1)
    _check_sweep(plan)
    if args.ray is None:
        init(threads=args.threads)
    else:
        sweep.require_ray()
    with Lock(args.out):
        return _sweep(args, plan, names, grid, cells, envs, controller)


def _sweep(args, plan, names, grid, cells, envs, controller):
    from . import sweep
    from .files import write_atomic, write_json
    from .plots import plot_label_map, plot_sweep

    todo = sweep.prepare(plan, args.out)          # another sweep in --out stops here, before any work
    n_batches = len(sweep.batches(plan))
    where = "here" if args.ray is None else f"on Ray ({args.ray or 'a local cluster'})"
    print(f"taichi-so: sweep {args.body} over {' x '.join(names)}: {cells} cells x {args.seeds} seeds = {envs} envs "
          f"in {n_batches} batch{'es' if n_batches > 1 else ''} of <= {plan['batch']} ({n_batches - len(todo)} done "
          f"before), {where}", file=sys.stderr)
    rows, diverged, info = sweep.run(plan, args.out, ray_address=args.ray, progress=BatchProgress())
    summary = dict(body=args.body, controller=controller, grid={n: sorted(set(map(float, grid[n]))) for n in names},
                   seeds=args.seeds, seconds=args.seconds, batches=n_batches, envs=rows, diverged=diverged)
    path = os.path.join(args.out, "summary.json")
    write_json(path, summary)
    tables = sweep.write_table(rows, names, args.out)
    png = plot_sweep(summary, names, os.path.join(args.out, "summary.png"))
    if n_batches == 1:                 # one batch: its final state is the sweep's
        with open(os.path.join(args.out, "batches", "0000_state.npz"), "rb") as fh:
            write_atomic(os.path.join(args.out, "final_state.npz"), fh.read())
    extra = [plot_label_map(rows, names, os.path.join(args.out, "label_map.png"))] if args.plot else []
    print(f"taichi-so: wrote {', '.join([path, png] + tables + extra)} "
          f"({info['ran']} of {n_batches} batches run now, {info['wall']:.1f} s)", file=sys.stderr)
    if diverged:
        print(f"taichi-so: diverged envs (env: step): {diverged}", file=sys.stderr)
    return 0


def _check_sweep(plan):
    """Bad parameters fail here, in one line, before any batch runs (Simulation's own checks)."""
    from . import bodies, controllers
    from .params import resolve, tables_of

    resolve(plan["params"], tables_of(bodies.get(plan["body"]), controllers.make(plan["controller"])), plan["envs"])


class BatchProgress:
    """Batches done across tasks, the elapsed time and an estimate of the rest."""

    def __init__(self, stream=sys.stderr):
        self.stream, self.first = stream, None

    def __call__(self, done, total, wall):
        if self.first is None:
            self.first = done
        ran = done - self.first
        eta = wall / ran * (total - done) if ran else float("nan")
        self.stream.write(f"  batches {done}/{total} done  {wall:.1f} s" + (f", ~{eta:.0f} s to go" if ran and
                          done < total else "") + "\n")
        self.stream.flush()


def cmd_figure(args):
    from . import figures

    if args.list or not args.name:
        for name in figures.names():
            print(f"{name:<24} {figures.summary(name)}")
        return 0
    try:
        mod = figures.load(args.name)
    except ValueError as err:
        raise SystemExit(f"taichi-so: {err}") from None
    from . import init

    from . import store

    init(threads=args.threads)
    try:
        mod.main((["--smoke"] if args.smoke else []) + (["--out", args.out] if args.out else []) + args.script_args)
    finally:
        store.set_memo_dir(None)       # a script that failed keeps its pieces on disk for the next try
    return 0


def _check_ffmpeg():
    """MP4 needs the ffmpeg binary that imageio-ffmpeg (a dependency of taichi-so) ships."""
    from .errors import ParamError

    try:
        import imageio_ffmpeg
    except ImportError:
        raise ParamError("out: MP4 needs ffmpeg, which the imageio-ffmpeg package ships: pip install imageio-ffmpeg "
                         "(or write a GIF: --out x.gif)") from None
    try:
        imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        raise ParamError("out: MP4 needs ffmpeg and imageio-ffmpeg found none for this platform: install ffmpeg or "
                         "set IMAGEIO_FFMPEG_EXE to one (or write a GIF: --out x.gif)") from None


def cmd_animate(args):
    from . import init
    from .video import parse_grid, parse_size, write_video

    size, grid = parse_size(args.size), parse_grid(args.grid) if args.grid else None
    out = args.out or os.path.splitext(args.log)[0] + ".mp4"      # default: an MP4 next to the log
    if os.path.splitext(out)[1].lower() == ".mp4":
        _check_ffmpeg()
    init(threads=args.threads)
    path = write_video(args.log, out, camera=args.camera, env=args.env, grid=grid, fps=args.fps, size=size,
                       seconds=args.seconds, start=args.start, panel=args.panel, trail=not args.no_trail,
                       frames=args.frames, progress=FrameProgress())
    print(f"taichi-so: wrote {path}", file=sys.stderr)
    return 0


def cmd_view(args):
    from .viewer import write_html

    path = write_html(args.log, args.out, env=args.env, fps=args.fps, seconds=args.seconds)
    print(f"taichi-so: wrote {path}", file=sys.stderr)
    return 0


def cmd_list(args):
    from . import body_names, controller_names
    print("\n".join(body_names() if args.cmd == "bodies" else controller_names()))
    return 0


def cmd_params(args):
    from . import bodies, controllers
    from .params import RUN_PARAMS, describe

    body = bodies.get(args.body)
    ctrl = controllers.make(args.controller or DEFAULT_CONTROLLER.get(args.body, "fixed"))
    print(f"body '{body.NAME}':\n{describe(body.PARAMS)}\nrun:\n{describe(RUN_PARAMS)}\n"
          f"controller '{ctrl.name}':\n{describe(ctrl.PARAMS)}")
    return 0


class Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"taichi-so: {message} (see {self.prog} --help)\n")


def _number(convert, ok, what):
    """An argparse type: `convert` the text, accept it where ok(value), else name what is allowed."""
    def parse(text):
        try:
            v = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got '{text}'") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"expected {what}, got '{text}'")
        return v
    return parse


positive_int = _number(int, lambda v: v >= 1, "a positive integer")
non_negative_float = _number(float, lambda v: v >= 0, "a number >= 0")
positive_float = _number(float, lambda v: 0 < v < float("inf"), "a number > 0")


def build_parser():
    p = Parser(prog="taichi-so", description="Self-organizing robots: physics and learning fused in Taichi kernels.")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=Parser)
    r = sub.add_parser("run", help="run a batch of robots and write a log and plots",
                       description="Run BODY for --seconds (or --steps) and write run.npz (time series and full "
                                   "configuration), final_state.npz (a snapshot to restart from) and trajectory.png "
                                   "into --out. Checkpoints are written on the way; an interrupted run continues "
                                   "with --resume DIR, bitwise as if never interrupted.")
    r.add_argument("body", nargs="?", help="body name (see 'taichi-so bodies') or an MJCF file (.xml, docs/mjcf.md)")
    r.add_argument("--ignore-unsupported", action="store_true",
                   help="MJCF files: drop (and list) what taichi-so does not support instead of stopping")
    r.add_argument("--controller", help="controller name (see 'taichi-so controllers'); twowheeled: so2")
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="body, run or controller parameter; VALUE is a number, a list a,b,c or a:b:n (one per env). "
                        f"Defaults of the command: {', '.join(f'{k}={v}' for k, v in RUN_DEFAULTS.items())}")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--seconds", type=non_negative_float, default=120.0, help="simulated seconds (default 120)")
    g.add_argument("--steps", type=positive_int, help="control steps instead of --seconds")
    r.add_argument("--envs", type=positive_int, default=None, help="robots in the batch (default 1)")
    r.add_argument("--seed", type=int, default=0, help="RNG seed (default 0)")
    r.add_argument("--threads", type=positive_int, default=None, help="CPU threads (default: all cores)")
    r.add_argument("--record-every", type=positive_int, default=None,
                   help="record every k-th control step (default 1, thinned so that the log stays under "
                        f"{LOG_LIMIT_BYTES // 2 ** 20} MiB; the estimate is printed up front)")
    r.add_argument("--record", metavar="GROUPS", help=f"recorded groups, comma-separated (default {','.join(RECORD)})")
    r.add_argument("--checkpoint-every", type=non_negative_float, default=None,
                   help="simulated seconds between checkpoints (default: a tenth of the run, at least 10 s)")
    r.add_argument("--out", default="out", help="output directory (default ./out)")
    r.add_argument("--from", dest="from_", metavar="SNAPSHOT",
                   help="start from a saved state (final_state.npz or Simulation.save); --set then changes "
                        "run and controller parameters")
    r.add_argument("--resume", metavar="DIR", help="continue the interrupted run in DIR")
    r.set_defaults(func=cmd_run)
    sw = sub.add_parser("sweep", help="run a parameter grid x seeds (here or on Ray) and tabulate the behaviour",
                        description="Runs every cell of the grid with --seeds noise seeds, in batches of --batch envs "
                                    "(here, or as Ray tasks with --ray), bitwise the same however it is split; writes "
                                    "results.csv (one row per env: grid values, seeds, pattern label, metrics), "
                                    "summary.json and summary.png into --out. Run the same sweep into the same --out "
                                    "again to resume it: finished batches are kept.")
    sw.add_argument("body")
    sw.add_argument("--grid", action="append", required=True, metavar="NAME=A:B:N", help="a grid axis (repeatable)")
    sw.add_argument("--seeds", type=positive_int, default=4, help="noise seeds per grid cell (default 4)")
    sw.add_argument("--controller")
    sw.add_argument("--set", action="append", metavar="NAME=VALUE", help="other parameters, as for run")
    sw.add_argument("--seconds", type=non_negative_float, default=120.0)
    sw.add_argument("--record-every", type=positive_int, default=10)
    sw.add_argument("--batch", type=positive_int, default=None,
                    help="envs per batch (one Simulation each; default: all envs in one batch)")
    sw.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run the batches as Ray tasks: alone, a local cluster; 'auto' or HOST:PORT joins one "
                         "(pip install 'taichi-so[ray]')")
    sw.add_argument("--plot", action="store_true", help="also draw label_map.png: the majority label per grid cell")
    sw.add_argument("--seed", type=int, default=0)
    sw.add_argument("--threads", type=positive_int, default=None)
    sw.add_argument("--out", default="out/sweep")
    sw.set_defaults(func=cmd_sweep)
    from . import atlas

    atlas.add_parser(sub)
    fg = sub.add_parser("figure", help="run a figure script (see --list)",
                        description="Run a figure script. Options this command does not know go to the "
                                    "script (e.g. --seeds K --seconds S --seed N; `taichi-so figure NAME --help`).",
                        add_help=False)
    fg.add_argument("-h", "--help", action="store_true", help="this help, or the script's with NAME")
    fg.add_argument("name", nargs="?")
    fg.add_argument("--list", action="store_true", help="list the figure scripts")
    fg.add_argument("--smoke", action="store_true", help="a few seconds, small batches")
    fg.add_argument("--out", help="output directory (default figures/out)")
    fg.add_argument("--threads", type=positive_int, default=None, help="CPU threads (default: all cores)")

    fg.set_defaults(func=cmd_figure)
    p.figure_parser = fg
    an = sub.add_parser("animate", help="write an MP4 or GIF of a run log: the shaded bodies, their path, the brain",
                        description="Ray-cast video of a run log (headless, CPU or GPU): MP4 (H.264, through the ffmpeg "
                                    "that the imageio-ffmpeg dependency ships) by default, GIF with --out x.gif.")
    an.add_argument("log", help="a run.npz written by taichi-so run (records 'base' and 'joints')")
    an.add_argument("--out", help="output .mp4 or .gif (default: next to the log, .mp4)")
    an.add_argument("--camera", default="follow", help="follow (default), fixed or top")
    an.add_argument("--env", type=int, default=0, help="the env to draw (with --grid: the first tile)")
    an.add_argument("--grid", metavar="CxR", help="tile C x R envs (env, env+1, ...) labelled by their parameters")
    an.add_argument("--panel", action="store_true", help="draw C, h and the sensor/motor traces under the view")
    an.add_argument("--fps", type=positive_float, default=30.0, help="frames per second of simulated time (30)")
    an.add_argument("--size", default="640x480", help="WxH in pixels, even numbers (640x480)")
    an.add_argument("--seconds", type=positive_float, help="simulated seconds to draw (default: all)")
    an.add_argument("--start", type=non_negative_float, help="simulated time to start at (default: the start)")
    an.add_argument("--frames", type=positive_int, help="stop after this many frames (a quick preview)")
    an.add_argument("--no-trail", action="store_true", help="do not draw the base path on the ground")
    an.add_argument("--threads", type=positive_int, default=None)
    an.set_defaults(func=cmd_animate)
    vw = sub.add_parser("view", help="write an interactive HTML viewer of a run log (no server, no network)")
    vw.add_argument("log", help="a run.npz written by taichi-so run (records 'base' and 'joints')")
    vw.add_argument("--out", help="output .html (default: next to the log)")
    vw.add_argument("--env", type=int, default=0)
    vw.add_argument("--fps", type=positive_float, default=30.0, help="frames per second of simulated time (30)")
    vw.add_argument("--seconds", type=positive_float, help="simulated seconds to include (default: all)")
    vw.set_defaults(func=cmd_view)
    for name in ("bodies", "controllers"):
        sub.add_parser(name, help=f"list the {name}").set_defaults(func=cmd_list)
    pp = sub.add_parser("params", help="list a body's, the run's and a controller's parameters")
    pp.add_argument("body")
    pp.add_argument("--controller")
    pp.set_defaults(func=cmd_params)
    return p


def main(argv=None):
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.cmd == "figure":
        args.script_args = extra + (["--help"] if args.help and args.name else [])
        if args.help and not args.name:
            print(parser.figure_parser.format_help())
            return 0
    elif extra:
        print(f"taichi-so: unrecognized arguments: {' '.join(extra)} (see taichi-so {args.cmd} --help)", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except TaichiSOError as err:
        print(f"taichi-so: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
