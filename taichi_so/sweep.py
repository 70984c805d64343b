"""Parameter sweeps: a grid of parameter values times seeds, split into batches (one batched
Simulation each), run here one after another or as tasks on a Ray cluster, and gathered into
one results table.

A run is a pure function of (parameters, seed): env k of the sweep always gets the seed
`env_seeds(seed, N)[k]` and the engine's results are bitwise the same whatever batch an env
runs in, so the grid can be split any way; the metrics are computed per env, from that env's
record alone, so they too do not depend on the split. Taichi is initialised inside each task
(with the task's thread count), never in a Ray driver.

Files in OUT:
  plan.json                the sweep's definition; running the same sweep into OUT again resumes
                           it (finished batches are kept), a different one is an error
  batches/NNNN.json        one finished batch: its rows, diverged envs and its state's sha256
                           (written after the state: the batch's commit)
  batches/NNNN_state.npz   its final state (Simulation.load reads it)
  .lock                    the process writing OUT (one writer per folder: taichi_so/files.py)
  results.csv              one row per env: grid parameters, seed index, env seed, metrics
  results.parquet          the same, where pyarrow is installed
  summary.json, summary.png, label_map.png (2-D grids: the majority label per cell)
Every file is written under a temporary name and renamed (taichi_so/files.py), so a sweep killed
at any moment and run again gives the same files as one never interrupted.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import time

import numpy as np

from . import files
from .errors import ParamError, SnapshotError

FAIL_ONCE_ENV = "TAICHI_SO_SWEEP_FAIL_ONCE"   # fault injection for the retry test: a marker path
COLUMNS = ("env", "batch", "seed_index", "env_seed")
METRICS = ("pattern", "speed", "turn_rate", "periodicity", "period_s", "recurrence", "extent", "elongation",
           "so2_index", "rotation_angle", "diverged_step",
           "alive", "c_motion", "chirality", "sensor_periodicity", "sensor_std")   # the last: taichi_so.atlas


def make_plan(body, grid, names, seeds, sets, controller, seed, seconds, record_every, batch=None, threads=1):
    """The sweep as plain data. grid: name -> per-env values (cells x seeds, seeds fastest);
    sets: name -> a number or per-env values; batch: envs per batch (None: all in one)."""
    envs = int(len(next(iter(grid.values())))) if grid else int(seeds)
    batch = envs if batch is None else int(batch)
    if batch < 1:
        raise ParamError(f"batch: must be a positive number of envs, got {batch}")
    per_env = {k: np.broadcast_to(np.asarray(v, float), (envs,)).tolist() for k, v in {**sets, **grid}.items()}
    return dict(body=body, controller=controller, seed=int(seed), seconds=float(seconds), record_every=int(record_every),
                names=list(names), seeds=int(seeds), envs=envs, batch=batch, threads=int(threads), params=per_env)


def batches(plan):
    """[(start, stop)] env ranges of the batches."""
    n, b = plan["envs"], plan["batch"]
    return [(a, min(n, a + b)) for a in range(0, n, b)]


def plan_key(plan):
    return hashlib.sha256(json.dumps({k: v for k, v in plan.items() if k != "threads"}, sort_keys=True)
                          .encode()).hexdigest()[:16]


def run_batch(plan, k):
    """Run batch k of the plan; -> dict(k, rows, diverged {env: step}, state (npz bytes), wall).
    A pure function of (plan, k); what a Ray task runs. After record_from, plan['record'] (optional)
    says what is recorded: record groups (default ("base", "sensors", "controller"), every
    record_every steps), or a recorder 'module:function' that runs the rest of the run itself."""
    from . import runtime
    from .simulation import Simulation, env_seeds

    _maybe_fail(k)
    if not runtime.is_initialised():         # a Ray worker: Taichi starts here, with the task's threads
        runtime.init(threads=plan["threads"])
    a, b = batches(plan)[k]
    seeds = env_seeds(plan["seed"], plan["envs"])[a:b]
    params = {n: np.asarray(v[a:b]) for n, v in plan["params"].items()}
    t0 = time.perf_counter()
    sim = Simulation(plan["body"], envs=b - a, seed=seeds, controller=plan["controller"], params=params)
    steps = int(round(plan["seconds"] / sim.dt))
    lead = min(steps, int(round(plan.get("record_from", 0.0) / sim.dt)))   # run unrecorded up to record_from [s]
    if lead:
        sim.run(steps=lead, record=())
    record = plan.get("record", ("base", "sensors", "controller"))
    if isinstance(record, str):     # a recorder 'module:function', called as function(sim, steps, plan) -> out
        import importlib

        module, _, attr = record.partition(":")
        out = getattr(importlib.import_module(module), attr)(sim, steps - lead, plan)
    else:                           # record groups
        out = sim.run(steps=steps - lead, record=tuple(record), record_every=plan["record_every"])
    dt = sim.dt * plan["record_every"]
    measure = metrics_hook(plan)
    rows = []
    for i in range(b - a):
        e = a + i
        row = {"env": e, "batch": k, "seed_index": e % plan["seeds"], "env_seed": int(seeds[i])}
        row.update({n: float(plan["params"][n][e]) for n in plan["names"]})
        row.update(measure(out, i, dt))
        row["diverged_step"] = int(sim.diverged.get(i, -1))
        rows.append(row)
    buf = io.BytesIO()
    np.savez(buf, **sim.save_dict())
    return dict(k=k, rows=rows, diverged={a + i: s for i, s in sim.diverged.items()}, state=buf.getvalue(),
                wall=time.perf_counter() - t0)


def metrics_hook(plan):
    """The per-env metrics of a plan: env_metrics, or plan['metrics'] = 'module:function', called
    as function(out, i, dt, plan) (the atlas's; a name, so that a plan stays plain data)."""
    name = plan.get("metrics")
    if not name:
        return env_metrics
    import importlib

    module, _, attr = name.partition(":")
    fn = getattr(importlib.import_module(module), attr)
    return lambda out, i, dt: fn(out, i, dt, plan)


def env_metrics(out, i, dt, start=None):
    """The behaviour metrics of env i of a run's record from record `start` on (default: the
    second half), from its own columns only."""
    from . import metrics

    half = out["time"].shape[0] // 2 if start is None else int(start)
    col = {k: np.ascontiguousarray(out[k][half:, i:i + 1]) for k in ("base_pos", "base_vel", "base_angvel")}
    labels, m = metrics.classify(col["base_pos"][..., :2], metrics.motion(col["base_vel"], col["base_angvel"]), dt)
    row = dict(pattern=labels[0], speed=float(m["speed"][0]), turn_rate=float(m["turn_rate"][0]),
               periodicity=float(m["periodicity"][0]), period_s=float(m["period"][0]),
               recurrence=float(m["recurrence"][0]), extent=float(m["extent"][0]),
               elongation=float(m["elongation"][0]))
    if "C" in out and out["C"].shape[-2:] == (2, 2):
        C = np.ascontiguousarray(out["C"][half:, i:i + 1])
        row["so2_index"] = float(metrics.so2_index(C)[0])
        row["rotation_angle"] = float(metrics.rotation_angle(C[:, 0]).mean())
    return row


def _maybe_fail(k):
    """Fault injection for tests: with TAICHI_SO_SWEEP_FAIL_ONCE=PATH the first task to find no
    file at PATH creates it and fails, so that a retry must run the batch again."""
    marker = os.environ.get(FAIL_ONCE_ENV)
    if marker and not os.path.exists(marker):
        with open(marker, "w") as fh:
            fh.write(f"batch {k} failed once\n")
        raise RuntimeError(f"injected failure of batch {k} ({FAIL_ONCE_ENV})")


# -- driving a sweep -----------------------------------------------------------------------

def _write(path, data: bytes):
    return files.write_atomic(path, data)


def _read_json(path, what):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError) as err:
        raise SnapshotError(f"{path}: damaged {what} ({str(err)[:80]})") from None


def prepare(plan, out_dir):
    """Write plan.json, or check that OUT holds this very sweep; -> the batches still to run."""
    os.makedirs(os.path.join(out_dir, "batches"), exist_ok=True)
    path = os.path.join(out_dir, "plan.json")
    key = plan_key(plan)
    for tmp in files.stale_temporaries(out_dir):
        files.remove(tmp)
    if os.path.exists(path):
        old = _read_json(path, "sweep plan")
        if not isinstance(old, dict) or plan_key({k: v for k, v in old.items() if k != "key"}) != old.get("key"):
            raise SnapshotError(f"{path}: edited by hand or damaged (its content does not match its key "
                                f"{old.get('key') if isinstance(old, dict) else '?'}); restore it or pass a new --out")
        if old.get("key") != key:
            raise ParamError(f"out: {out_dir} holds another sweep (plan.json differs); pass a new --out "
                             f"or the same body, grid, seeds, settings and --batch to resume it")
    else:
        _write(path, json.dumps(dict(plan, key=key), indent=1).encode())
    done = [k for k in range(len(batches(plan))) if os.path.exists(_batch_path(out_dir, k))]
    for k in done:                  # damaged results stop here, before any work
        _committed(out_dir, k)
    return [k for k in range(len(batches(plan))) if k not in done]


def _committed(out_dir, k):
    """Batch k's result file, checked: its rows and a state that matches its checksum; a one-line
    error naming the damaged file otherwise."""
    path = _batch_path(out_dir, k)
    b = _read_json(path, "batch result")
    state = os.path.join(out_dir, "batches", f"{k:04d}_state.npz")
    if not isinstance(b, dict) or b.get("k") != k or "rows" not in b:
        raise SnapshotError(f"{path}: damaged batch result; delete it to run batch {k} again")
    if "state_sha256" in b and (not os.path.exists(state) or files.sha256_of(state) != b["state_sha256"]):
        raise SnapshotError(f"{state}: missing or damaged (not the state batch {k} wrote); delete {path} to "
                            f"run batch {k} again")
    return b


def _batch_path(out_dir, k):
    return os.path.join(out_dir, "batches", f"{k:04d}.json")


def save_batch(out_dir, res):
    """The batch's state, then its rows: the rows file is the batch's commit."""
    sha = _write(os.path.join(out_dir, "batches", f"{res['k']:04d}_state.npz"), res["state"])
    _write(_batch_path(out_dir, res["k"]), json.dumps(dict(k=res["k"], rows=res["rows"], wall=res["wall"],
                                                           diverged=res["diverged"], state_sha256=sha)).encode())


def run(plan, out_dir, ray_address=None, progress=None):
    """Run the batches of `plan` not yet in out_dir (locally, or on Ray when ray_address is not
    None: '' starts a local cluster, 'auto' or host:port joins one); -> (rows, diverged, info)."""
    with files.Lock(out_dir):
        return _run(plan, out_dir, ray_address, progress)


def _run(plan, out_dir, ray_address, progress):
    todo = prepare(plan, out_dir)
    n = len(batches(plan))
    t0 = time.perf_counter()
    say = progress or (lambda done, total, wall: None)
    say(n - len(todo), n, 0.0)
    if ray_address is None:
        for k in todo:
            save_batch(out_dir, run_batch(plan, k))
            say(n - len(todo) + todo.index(k) + 1, n, time.perf_counter() - t0)
    else:
        _run_on_ray(plan, out_dir, todo, ray_address, say, n, t0)
    return gather(plan, out_dir) + (dict(batches=n, ran=len(todo), wall=time.perf_counter() - t0),)


def require_ray():
    try:
        import ray
    except ImportError:
        raise ParamError("ray: --ray needs the ray package: pip install 'taichi-so[ray]'") from None
    return ray


def _run_on_ray(plan, out_dir, todo, address, say, n, t0):
    ray = require_ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address or None, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {k: v for k, v in os.environ.items() if k.startswith("TAICHI_SO_")}})
    task = ray.remote(num_cpus=plan["threads"], max_retries=3, retry_exceptions=True)(run_batch)
    pending = [task.remote(plan, k) for k in todo]
    done = n - len(todo)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            save_batch(out_dir, ray.get(ready[0]))
            done += 1
            say(done, n, time.perf_counter() - t0)
    finally:
        if started:
            ray.shutdown()


def gather(plan, out_dir):
    """All batches' rows in env order, and the diverged envs."""
    rows, diverged = [], {}
    for k in range(len(batches(plan))):
        b = _committed(out_dir, k)
        rows += b["rows"]
        diverged.update({int(e): s for e, s in b["diverged"].items()})
    return rows, diverged


def write_table(rows, names, out_dir):
    """results.csv (and results.parquet where pyarrow is present); -> the paths written."""
    return write_rows(rows, list(COLUMNS) + list(names) + [m for m in METRICS if any(m in r for r in rows)], out_dir)


def write_rows(rows, cols, out_dir):
    """out_dir/results.csv of rows in the columns cols (floats as repr, so they read back exactly)
    and results.parquet where pyarrow is present, both atomic; -> the paths written."""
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
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    pq_path = os.path.join(out_dir, "results.parquet")
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    _write(pq_path, sink.getvalue().to_pybytes())
    return written + [pq_path]
