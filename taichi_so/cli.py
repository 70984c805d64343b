"""Command line: `taichi-so run BODY ...` runs a batch and writes a log and plots.

    taichi-so run twowheeled                       # SO(2) controller: the robot drives a circle
    taichi-so run twowheeled --seconds 300 --envs 16 --set wheel_size=1.0:1.2:16 --out runs/sweep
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


def cmd_run(args):
    from . import Simulation, init
    from .logs import write_log
    from .plots import plot_run

    init(threads=args.threads)
    sets = {**RUN_DEFAULTS, **parse_sets(args.set, args.envs)}
    controller = args.controller or DEFAULT_CONTROLLER.get(args.body, "fixed")
    sim = Simulation(args.body, envs=args.envs, seed=args.seed, controller=controller, params=sets)
    steps = args.steps if args.steps is not None else int(round(args.seconds / sim.dt))
    print(f"taichi-so: {args.body}, controller {controller}, {args.envs} env(s), {steps} control steps "
          f"({steps * sim.dt:g} s simulated) -> {args.out}", file=sys.stderr)
    t0 = time.perf_counter()
    out = sim.run(steps=steps, record_every=args.record_every, progress=Progress(sim))
    wall = time.perf_counter() - t0
    os.makedirs(args.out, exist_ok=True)
    log = os.path.join(args.out, "run.npz")
    write_log(log, sim, out, extra={"wall_seconds": wall, "command": sys.argv})
    sim.save(os.path.join(args.out, "final_state.npz"))
    png = plot_run(out, sim, os.path.join(args.out, "trajectory.png"))
    print(f"taichi-so: wrote {log}, {png} and final_state.npz ({wall:.1f} s wall)", file=sys.stderr)
    if sim.diverged:
        print(f"taichi-so: diverged envs (env: step): {sim.diverged}", file=sys.stderr)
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
        self.exit(2, f"taichi-so: {message} (see taichi-so {self.prog.split()[-1]} --help)\n")


def positive_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got '{text}'") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got '{text}'")
    return v


def non_negative_float(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got '{text}'") from None
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got '{text}'")
    return v


def build_parser():
    p = Parser(prog="taichi-so", description="Self-organizing robots: physics and learning fused in Taichi kernels.")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=Parser)
    r = sub.add_parser("run", help="run a batch of robots and write a log and plots",
                       description="Run BODY for --seconds (or --steps) and write run.npz (time series and full "
                                   "configuration), final_state.npz (a snapshot to restart from) and trajectory.png "
                                   "into --out.")
    r.add_argument("body", help="body name (see 'taichi-so bodies')")
    r.add_argument("--controller", help="controller name (see 'taichi-so controllers'); twowheeled: so2")
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="body, run or controller parameter; VALUE is a number, a list a,b,c or a:b:n (one per env). "
                        f"Defaults of the command: {', '.join(f'{k}={v}' for k, v in RUN_DEFAULTS.items())}")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--seconds", type=non_negative_float, default=120.0, help="simulated seconds (default 120)")
    g.add_argument("--steps", type=positive_int, help="control steps instead of --seconds")
    r.add_argument("--envs", type=positive_int, default=1, help="robots in the batch (default 1)")
    r.add_argument("--seed", type=int, default=0, help="RNG seed (default 0)")
    r.add_argument("--threads", type=positive_int, default=None, help="CPU threads (default: all cores)")
    r.add_argument("--record-every", type=positive_int, default=1, help="record every k-th control step")
    r.add_argument("--out", default="out", help="output directory (default ./out)")
    r.set_defaults(func=cmd_run)
    for name in ("bodies", "controllers"):
        sub.add_parser(name, help=f"list the {name}").set_defaults(func=cmd_list)
    pp = sub.add_parser("params", help="list a body's, the run's and a controller's parameters")
    pp.add_argument("body")
    pp.add_argument("--controller")
    pp.set_defaults(func=cmd_params)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except TaichiSOError as err:
        print(f"taichi-so: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
