"""The behaviour atlas (issue 29): per body, named presets of stages; a stage is one sweep per
learning rule (a batch has one controller) over the rule's readings, its rate, a perturbation
protocol and further axes, all fixed here in code before any run. Built on taichi_so.sweep:
batches, --ray, resume and the per-env results come from it; the atlas adds its own metrics
(env_metrics, called by sweep.run_batch through plan['metrics']) and one table.

    taichi-so atlas twowheeled --smoke --out runs/atlas_smoke
    taichi-so atlas twowheeled [--stage main|basin] [--batch 64] [--ray [ADDRESS]] --out runs/atlas
    taichi-so atlas hexapod --list

Files in OUT: atlas.json (the atlas's definition; the same atlas into the same OUT resumes it,
another one is an error), STAGE/RULE/ (one sweep each, sweep.py's files), results.csv (+
results.parquet with pyarrow; one row per env of every sweep) and summary.json (label shares,
alive counts, wall times and env-steps/s). Columns and their definitions: docs/atlas.md.
"""
from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from . import files
from .errors import ParamError, TaichiSOError

# -- what is measured, fixed before any atlas run ------------------------------------------------
# The judged window is the last LATE of the run (as the figures judge it). C_motion needs C
# LAG_S before each window time, so recording starts LAG_S before the window (sweep's
# plan['record_from']); records are RECORD_DT apart.
LATE = 1.0 / 3.0
LAG_S = 10.0
RECORD_DT = 0.2
# alive: C still moves in the window, c_motion > ALIVE_C_MOTION (the value and lag of the
# figures' ALIVE['C_motion'], figures/_twowheeled.py). The figures also count varying sensors as
# alive; the atlas does not, since under a permanent noise the sensors always vary (uniform noise
# 0.003 alone has std 1.7e-3, above the figures' 1e-3): sensor_std is a column of its own.
ALIVE_C_MOTION = 1e-3
THRESHOLDS = dict(late=LATE, lag_s=LAG_S, record_dt=RECORD_DT, alive_c_motion=ALIVE_C_MOTION)

# -- the rules and their readings -----------------------------------------------------------------
RULE_ORDER = ("ulr", "pimax", "homeokinesis", "dep")
RATE = {"ulr": "eps", "pimax": "eps", "homeokinesis": "eps", "dep": "urate"}   # the 'eps' axis of each rule
READINGS = {       # rule -> reading name -> its parameters (figures/_twowheeled.RULES, plus homeokinesis)
    "ulr": {"measured": dict(delta_x=0), "propagated": dict(delta_x=2)},
    "pimax": {"xi-based": dict(delta_x=3), "footnote2": dict(delta_x=2)},
    "homeokinesis": {"time-loop": {}},
    "dep": {"plain": dict(chi_norm=0), "normalised": dict(chi_norm=1)},
}
ALL_READINGS = tuple((r, n) for r in RULE_ORDER for n in READINGS[r])       # the 7 readings
# TWOWHEELED's setting per rule (figures/_twowheeled.RULES' setting, less the grid's eps, c_init)
TWOWHEELED_SETTING = {"ulr": dict(beta=1.5, eps_A=0.1), "pimax": dict(beta=1.5), "homeokinesis": dict(eps_A=0.1),
                      "dep": {}}

# -- perturbation protocols: a kick of white sensor noise, then a permanent noise (or none) ---------
KICK = 0.1          # the paper protocol's noise level (LPZRobots' default), white uniform
PERTURBATIONS = {
    "kick5": dict(noise=KICK, noise_seconds=5.0, noise_after=0.0),        # the paper's protocol
    "kick60": dict(noise=KICK, noise_seconds=60.0, noise_after=0.0),
    "kick600": dict(noise=KICK, noise_seconds=600.0, noise_after=0.0),
    "noise0.003": dict(noise=KICK, noise_seconds=5.0, noise_after=0.003),  # kick, then permanent white noise
    "noise0.01": dict(noise=KICK, noise_seconds=5.0, noise_after=0.01),
    "noise0.05": dict(noise=KICK, noise_seconds=5.0, noise_after=0.05),
}


@dataclass(frozen=True)
class Stage:
    """One stage of an atlas: readings x eps x perturbations x axes (in this order, the last
    fastest) x seeds (fastest of all), each env `seconds` long; `sets` are fixed parameters."""
    name: str
    readings: tuple                 # ((rule, reading), ...)
    eps: tuple                      # the rule's rate (RATE: DEP's urate)
    perturbations: tuple            # names in PERTURBATIONS
    axes: tuple = ()                # ((simulation parameter, (values, ...)), ...)
    seeds: int = 8
    seconds: float = 3600.0
    sets: tuple = ()                # ((parameter, value), ...) for every env
    setting: str = "twowheeled"     # the rules' setting: 'twowheeled' (TWOWHEELED_SETTING) or 'defaults'

    def rules(self):
        return [r for r in RULE_ORDER if any(rr == r for rr, _ in self.readings)]

    def cells(self, rule):
        """[(labels, params)] of the rule's cells: labels = (reading, eps, perturbation, *axis values)."""
        axes = [v for _, v in self.axes]
        out = []
        for (rr, reading), eps, pert, *vals in itertools.product(self.readings, self.eps, self.perturbations, *axes):
            if rr != rule:
                continue
            p = dict(READINGS[rule][reading], **{RATE[rule]: eps}, **PERTURBATIONS[pert])
            p.update({name: v for (name, _), v in zip(self.axes, vals)})
            out.append(((reading, eps, pert, *vals), p))
        return out

    def envs(self):
        return sum(len(self.cells(r)) for r in self.rules()) * self.seeds


EPS_TW = (0.1, 0.03, 0.01, 0.003, 0.001)
EPS_LEGGED = (0.01, 0.003, 0.001)
LEGGED = dict(perturbations=("kick5", "noise0.003", "noise0.01", "noise0.05"), seeds=8, seconds=900.0,
              sets=(("c_init", 0.0), ("h_init", 0.0)), setting="defaults")   # Figs. 8, 11, 12: C = 0
LEGGED_SMOKE = dict(LEGGED, perturbations=("kick5", "noise0.01"), seeds=1, seconds=30.0)
PRESETS = {
    "twowheeled": {
        "full": (
            Stage("main", ALL_READINGS, EPS_TW, tuple(PERTURBATIONS),
                  axes=(("c_init", (1.0, 1.2)), ("wheel_size", (1.0, 1.15)))),
            Stage("basin", ALL_READINGS, (0.003, 0.001), ("kick5",),
                  axes=(("c_init", (1.0, 1.1, 1.2, 1.5)), ("c_angle", (0.03, 0.1, 0.2, 0.3, 0.45, 0.6)))),
        ),
        "smoke": (
            Stage("main", (("ulr", "measured"), ("ulr", "propagated")), (0.01, 0.001), ("kick5", "noise0.01"),
                  axes=(("c_init", (1.0,)),), seeds=2, seconds=30.0),
            Stage("basin", (("ulr", "measured"),), (0.001,), ("kick5",),
                  axes=(("c_init", (1.2,)), ("c_angle", (0.1, 0.3))), seeds=2, seconds=30.0),
        ),
    },
    "humanoid": {
        "full": (Stage("main", ALL_READINGS, EPS_LEGGED, **LEGGED),),
        "smoke": (Stage("main", (("ulr", "measured"), ("ulr", "propagated")), (0.001,), **LEGGED_SMOKE),),
    },
    "hexapod": {
        "full": (Stage("main", ALL_READINGS, EPS_LEGGED, **LEGGED),),
        "smoke": (Stage("main", (("ulr", "measured"), ("ulr", "propagated")), (0.001,), **LEGGED_SMOKE),),
    },
}
SEED = 1            # every sweep's seed: env k of a sweep gets env_seeds(SEED, envs)[k]
BATCH = 64          # envs per batch by default (one compiled capacity, taichi_so/simulation.py)

# the table: labels, the grid in the atlas's terms, the sweep's columns, the metrics
LABELS = ("stage", "rule", "reading", "perturbation", "eps")
PROTOCOL_PARAMS = ("delta_x", "chi_norm", "noise", "noise_seconds", "noise_after")
ATLAS_METRICS = ("alive", "c_motion", "chirality", "sensor_periodicity", "sensor_std")


# -- the per-env metrics (sweep.run_batch calls this through plan['metrics']) ---------------------

def env_metrics(out, i, dt, plan):
    """Env i's row from its own record (records dt apart, starting LAG_S before the window):
    sweep.env_metrics over the window (pattern, speed, ..., so2_index, rotation_angle) and
      c_motion            mean over the window's records t of ||C(t) - C(t - LAG_S)||_F (Frobenius,
                          C of any shape; NaN if no window record has one LAG_S before it)
      alive               c_motion > ALIVE_C_MOTION (learning still moves C)
      chirality           mean over the window of C_J / ||C||_F, C_J = (C21 - C12) / 2 (2 x 2 C only)
      sensor_periodicity  the autocorrelation peak (metrics.periodicity, lags 1 s to 60 s) of the
                          sensors smoothed over 1 s, over the window (as the figures' measure)
      sensor_std          the std over the window of each sensor (noise included), mean over sensors
    The window: the records at t >= plan['judge_from'] (the last LATE of the run)."""
    from . import metrics
    from .sweep import env_metrics as sweep_metrics

    t = np.asarray(out["time"], dtype=float)
    w0 = int(np.searchsorted(t, plan["judge_from"] - 1e-9 * max(1.0, plan["judge_from"])))
    row = sweep_metrics(out, i, dt, start=w0)
    C = np.asarray(out["C"][:, i], dtype=float) if "C" in out else None
    lag = int(round(LAG_S / dt))
    if C is not None:
        flat = C.reshape(len(t), -1)
        idx = np.arange(max(w0, lag), len(t))
        row["c_motion"] = float(np.linalg.norm(flat[idx] - flat[idx - lag], axis=-1).mean()) if len(idx) else np.nan
        row["alive"] = bool(row["c_motion"] > ALIVE_C_MOTION)
        if C.shape[-2:] == (2, 2):
            row["chirality"] = float(metrics.chirality(C[w0:]).mean())
    x = np.asarray(out["x"][w0:, i:i + 1], dtype=float)
    row["sensor_std"] = float(x.std(axis=0).mean())
    n = x.shape[0]
    xs = metrics.smooth(x, round(1.0 / dt))
    row["sensor_periodicity"] = float(metrics.periodicity(xs, int(1.0 / dt), min(int(60 / dt), n // 2 - 2))[0][0])
    return row


# -- plans ----------------------------------------------------------------------------------------

def get_stages(body, preset="full", stages=None):
    """The stages of a body's preset (all, or those named in `stages`); one-line errors."""
    if body not in PRESETS:
        raise ParamError(f"atlas: body '{body}' has no atlas; allowed: {', '.join(PRESETS)}")
    if preset not in PRESETS[body]:
        raise ParamError(f"atlas: --preset '{preset}' is not a preset of {body}; allowed: {', '.join(PRESETS[body])}")
    found = PRESETS[body][preset]
    names = [s.name for s in found]
    for s in stages or ():
        if s not in names:
            raise ParamError(f"atlas: --stage '{s}' is not a stage of {body} {preset}; allowed: {', '.join(names)}")
    return [s for s in found if not stages or s.name in stages]


def sweep_plan(body, stage, rule, batch=BATCH, threads=1):
    """The sweep of one rule of a stage: sweep.make_plan plus the atlas's window and metrics."""
    from . import sweep

    cells = stage.cells(rule)
    names = []
    for _, p in cells:
        names += [k for k in p if k not in names]
    default = _defaults(body, rule)
    grid = {k: np.repeat([p.get(k, default[k]) for _, p in cells], stage.seeds) for k in names}
    setting = TWOWHEELED_SETTING[rule] if stage.setting == "twowheeled" else {}
    sets = {k: v for k, v in dict(setting, **dict(stage.sets)).items() if k in default}
    plan = sweep.make_plan(body, grid, names, stage.seeds, sets, rule, SEED, stage.seconds,
                           max(1, int(round(RECORD_DT / _dt(body)))), batch=batch, threads=threads)
    judge_from = stage.seconds - stage.seconds * LATE
    record_dt = plan["record_every"] * _dt(body)       # the record at judge_from - LAG_S is the first one
    plan.update(record_from=round(max(0.0, judge_from - LAG_S - record_dt), 9), judge_from=judge_from,
                metrics="taichi_so.atlas:env_metrics")
    return plan


def _defaults(body, rule):
    from . import bodies, controllers
    from .params import RUN_PARAMS

    out = {}
    for table in (bodies.get(body).PARAMS, RUN_PARAMS, controllers.make(rule).PARAMS):
        out.update({k: p.default for k, p in table.items()})
    return out


def _dt(body):
    from . import bodies
    from .params import RUN_PARAMS

    return float(getattr(bodies.get(body), "RUN_DEFAULTS", {}).get("dt", RUN_PARAMS["dt"].default))


def plans(body, preset="full", stages=None, batch=BATCH, threads=1):
    """[(stage, rule, plan)] of the atlas, in run order."""
    return [(s, r, sweep_plan(body, s, r, batch, threads)) for s in get_stages(body, preset, stages)
            for r in s.rules()]


def check(body, todo):
    """Every parameter of every plan against the body's and rule's tables, before any run."""
    from . import bodies, controllers
    from .params import resolve, tables_of

    for _, rule, plan in todo:
        resolve(plan["params"], tables_of(bodies.get(body), controllers.make(rule)), plan["envs"], where="atlas")


def atlas_key(todo):
    return hashlib.sha256(json.dumps([(s.name, r, {k: v for k, v in p.items() if k not in ("threads", "batch")})
                                      for s, r, p in todo], sort_keys=True).encode()).hexdigest()[:16]


# -- running and the table --------------------------------------------------------------------------

def _write(path, data: bytes):
    from .files import write_atomic

    write_atomic(path, data)


def _claim(out_dir, body, preset, stages, key):
    """Write atlas.json, or check that OUT holds this very atlas."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "atlas.json")
    if os.path.exists(path):
        from .sweep import _read_json

        old = _read_json(path, "atlas definition")
        if old.get("key") != key:
            raise ParamError(f"out: {out_dir} holds another atlas ({old.get('body')} {old.get('preset')}, "
                             f"stages {', '.join(old.get('stages', []))}); pass a new --out or the same body, preset "
                             f"and stages to resume it")
        return
    _write(path, json.dumps(dict(body=body, preset=preset, stages=stages, key=key, thresholds=THRESHOLDS,
                                 perturbations=PERTURBATIONS, readings=READINGS, rate=RATE), indent=1).encode())


def run(body, out_dir, preset="full", stages=None, batch=BATCH, threads=1, ray_address=None, say=None,
        write=False):
    """Run (or resume) the atlas into out_dir; -> (rows, info). ray_address as sweep.run's. With
    write, results.csv/.parquet and summary.json are written too, under the folder's lock."""
    t0 = time.perf_counter()
    say = say or (lambda msg: None)
    todo = plans(body, preset, stages, batch, threads)
    check(body, todo)
    stage_names = list(dict.fromkeys(s.name for s, _, _ in todo))
    os.makedirs(out_dir, exist_ok=True)
    with files.Lock(out_dir):            # one atlas writer per folder; each sweep below locks its own
        _claim(out_dir, body, preset, stage_names, atlas_key(todo))
        rows, info = _run(body, out_dir, preset, stages, todo, ray_address, say)
        if write:
            paths = write_table(rows, out_dir)
            summ = summary(rows, info, body, preset)
            summ["wall"] = time.perf_counter() - t0
            path = os.path.join(out_dir, "summary.json")
            _write(path, json.dumps(summ, indent=1).encode())
            say(f"wrote {', '.join(paths + [path])} ({len(rows)} envs, {summ['wall']:.1f} s)")
        return rows, info


def _run(body, out_dir, preset, stages, todo, ray_address, say):
    from . import sweep

    say(describe(body, preset, stages).replace("\n", "; ") + f"; into {out_dir}")
    ray_started = False
    if ray_address is not None:
        ray = sweep.require_ray()
        if not ray.is_initialized():      # one connection for all the sweeps
            ray.init(address=ray_address or None, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {k: v for k, v in os.environ.items() if k.startswith("TAICHI_SO_")}})
            ray_started = True
    rows, info = [], []
    try:
        for stage, rule, plan in todo:
            d = os.path.join(out_dir, stage.name, rule)
            n = len(sweep.batches(plan))
            say(f"{body} {stage.name} {rule}: {plan['envs']} envs x {stage.seconds:g} s in {n} batches of <= "
                f"{plan['batch']}")
            got, diverged, meta = sweep.run(plan, d, ray_address=ray_address,
                                            progress=lambda done, total, wall: say(f"  batches {done}/{total}  "
                                                                                   f"{wall:.1f} s"))
            rows += table_rows(stage, rule, plan, got)
            steps = int(round(stage.seconds / _dt(body)))
            ran_envs = meta["ran"] * plan["envs"] / max(n, 1)
            info.append(dict(stage=stage.name, rule=rule, envs=plan["envs"], batches=n, ran=meta["ran"],
                             wall=meta["wall"], env_steps_per_s=ran_envs * steps / meta["wall"] if meta["ran"] else None,
                             diverged=len(diverged)))
    finally:
        if ray_started:
            ray.shutdown()
    return rows, info


def table_rows(stage, rule, plan, rows):
    """The sweep's rows as atlas rows: labels of their cell, the grid in the atlas's terms."""
    cells = stage.cells(rule)
    out = []
    for r in rows:
        labels, _ = cells[r["env"] // plan["seeds"]]
        reading, eps, pert, *vals = labels
        row = dict(stage=stage.name, rule=rule, reading=reading, perturbation=pert, eps=float(eps))
        row.update({name: float(v) for (name, _), v in zip(stage.axes, vals)})
        row.update({k: r[k] for k in PROTOCOL_PARAMS if k in r})
        row.update({k: v for k, v in r.items() if k not in row and k != RATE[rule]})
        out.append(row)
    return out


def columns(rows):
    from . import sweep

    present = set().union(*(r.keys() for r in rows)) if rows else set()
    axes = [k for r in rows for k in r if k not in LABELS and k not in PROTOCOL_PARAMS
            and k not in sweep.COLUMNS and k not in sweep.METRICS]
    fixed = list(LABELS) + list(dict.fromkeys(axes)) + [k for k in PROTOCOL_PARAMS if k in present]
    return fixed + list(sweep.COLUMNS) + [m for m in sweep.METRICS if m in present]


def write_table(rows, out_dir):
    """results.csv (floats as repr) and results.parquet where pyarrow is present; -> the paths."""
    cols = columns(rows)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: (repr(r[c]) if isinstance(r.get(c), float) else r.get(c, "")) for c in cols})
    path = os.path.join(out_dir, "results.csv")
    _write(path, buf.getvalue().encode())
    written = [path]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    pq_path = os.path.join(out_dir, "results.parquet")
    buf = pa.BufferOutputStream()
    pq.write_table(pa.table({c: [r.get(c) for r in rows] for c in cols}), buf)
    _write(pq_path, buf.getvalue().to_pybytes())
    return written + [pq_path]


def summary(rows, info, body, preset):
    """Per stage, rule and reading: env count, label shares, alive count; and the sweeps' timings."""
    from . import metrics

    groups = {}
    for r in rows:
        groups.setdefault((r["stage"], r["rule"], r["reading"]), []).append(r)
    shares = []
    for (stage, rule, reading), rs in groups.items():
        labels = [r["pattern"] for r in rs]
        shares.append(dict(stage=stage, rule=rule, reading=reading, envs=len(rs),
                           labels={lab: round(labels.count(lab) / len(rs), 4) for lab in metrics.LABELS
                                   if lab in labels},
                           alive=sum(bool(r.get("alive")) for r in rs)))
    return dict(body=body, preset=preset, thresholds=THRESHOLDS, shares=shares, sweeps=info)


# -- command line ---------------------------------------------------------------------------------

def add_parser(subparsers):
    """`taichi-so atlas BODY ...` on an argparse subparsers object; its func is main."""
    from .cli import positive_int

    ap = subparsers.add_parser(
        "atlas", help="the behaviour atlas: every learning rule reading over a body's preset grids",
        description="Runs a body's atlas preset (docs/atlas.md): per stage one sweep per learning rule over its "
                    "readings, rate, perturbation protocol and the stage's axes, in batches (here, or as Ray tasks "
                    "with --ray), bitwise the same however it is split; writes results.csv (one row per env) and "
                    "summary.json into --out. The same command into the same --out resumes it.")
    ap.add_argument("body", help=f"one of {', '.join(PRESETS)}")
    ap.add_argument("--preset", default=None, help="full (default) or smoke")
    ap.add_argument("--smoke", action="store_true", help="the smoke preset: a small grid, well under a minute")
    ap.add_argument("--stage", action="append", metavar="NAME", help="run only this stage (repeatable)")
    ap.add_argument("--list", action="store_true", help="print the preset's stages and sizes, run nothing")
    ap.add_argument("--batch", type=positive_int, default=BATCH, help=f"envs per batch (default {BATCH})")
    ap.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                    help="run the batches as Ray tasks: alone, a local cluster; 'auto' or HOST:PORT joins one")
    ap.add_argument("--threads", type=positive_int, default=None, help="CPU threads (per Ray task: default 1)")
    ap.add_argument("--out", default=None, help="output directory (default out/atlas_BODY[_smoke])")
    ap.set_defaults(func=main)
    return ap


def describe(body, preset, stages=None):
    lines = []
    for s in get_stages(body, preset, stages):
        axes = "; ".join(f"{n} {', '.join(f'{v:g}' for v in vals)}" for n, vals in s.axes)
        lines.append(f"{body} {preset} {s.name}: {len(s.readings)} readings x eps {', '.join(f'{e:g}' for e in s.eps)} "
                     f"x perturbation {', '.join(s.perturbations)}" + (f" x {axes}" if axes else "")
                     + f" x {s.seeds} seeds = {s.envs()} envs x {s.seconds:g} s")
    return "\n".join(lines)


def main(args) -> int:
    """The atlas command; one-line errors (exit 2) for a bad body, preset, stage or --out."""
    from . import init, runtime, sweep

    def say(msg):
        print(f"taichi-so atlas: {msg}", file=sys.stderr, flush=True)

    try:
        if args.smoke and args.preset not in (None, "smoke"):
            raise ParamError(f"atlas: --smoke and --preset '{args.preset}' contradict each other; give one")
        preset = "smoke" if args.smoke else (args.preset or "full")
        listing = describe(args.body, preset, args.stage)
        if args.list:
            print(listing)
            return 0
        out = args.out or os.path.join("out", f"atlas_{args.body}" + ("_smoke" if preset == "smoke" else ""))
        if args.ray is None:
            if args.threads or not runtime.is_initialised():    # a caller's Taichi is kept as it is
                init(threads=args.threads)
        else:
            sweep.require_ray()
        run(args.body, out, preset, args.stage, batch=args.batch, threads=args.threads or 1,
            ray_address=args.ray, say=say, write=True)
        return 0
    except TaichiSOError as err:
        print(f"taichi-so: {err}", file=sys.stderr)
        return 2
