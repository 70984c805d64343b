"""Simulation: the public handle on one batch of robots.

    sim = Simulation("twowheeled", envs=64, seed=1, controller="so2",
                     params={"wheel_size": np.linspace(1.0, 1.2, 64)})
    out = sim.run(seconds=60)          # dict of numpy arrays, time x env x channel
    snap = sim.snapshot(); sim.restore(snap); sim.save("run.npz"); Simulation.load("run.npz")

Recorded channels (`record=` takes group names; `record=()` records nothing):
  "base":       base_pos (3), base_quat (w, x, y, z), base_vel (velocity of the base origin),
                base_angvel (world frame)
  "joints":     q, qd (one column per joint, segments 1..NB-1 in model order)
  "sensors":    x, the sensor values the controller saw at the start of the control step
  "motors":     y, the motor commands it gave
  "controller": the controller's parameters (e.g. C (m x n) and h (m) for "fixed"/"so2")
Every record row is the state after a control step whose index is a multiple of
record_every; `time` holds those steps' end times.
"""
from __future__ import annotations

import json
import os
import warnings

import numpy as np

from . import controllers as ctl
from . import runtime, transfer
from . import arrays
from .errors import ParamError, SnapshotError
from .logs import atomic_savez, read_npz
from .model import MIRROR_DIAG, build_model
from .params import RUN_PARAMS, resolve, tables_of

DEFAULT_RECORD = ("base", "sensors", "motors", "controller")
GROUPS = tuple(arrays.record_groups()) + ("controller",)
STATE_FIELDS = arrays.STATE_ARRAYS
IO_FIELDS = arrays.IO_SNAPSHOT
MAX_STEPS_PER_LAUNCH = 5000
MAX_RECORD_DOUBLES = 4_000_000
CAPACITY_STEP = 64


def _mirror_motion(v, M):
    """Spatial motion vectors (..., 6: angular, linear) under the mirror diag(M): the angular part
    is a pseudovector (-M w), the linear part a vector (M v)."""
    return np.concatenate([-v[..., :3] * M, v[..., 3:] * M], axis=-1)


def capacity(envs: int) -> int:
    """The env count a batch is compiled for: envs rounded up to a multiple of CAPACITY_STEP.
    A Taichi kernel bakes its fields' shapes in, so every compiled shape costs seconds; batches
    of 1 to 64 envs share one, and so on. The padding envs are never run (each launch runs the
    first `envs`) and cost only their memory."""
    return CAPACITY_STEP * -(-int(envs) // CAPACITY_STEP)


def env_seeds(seed, envs):
    """Per-env RNG seeds: hash(seed, env) for a scalar seed; an array of envs seeds is used as is."""
    from .kernels.rng import pcg_np

    a = np.asarray(seed)
    if a.ndim == 0:
        if not float(seed).is_integer() or int(seed) < 0 or int(seed) >= 2 ** 32:
            raise ParamError(f"seed must be an integer in [0, 2^32), got {seed}")
        return pcg_np(pcg_np(np.uint32(int(seed))) ^ pcg_np(np.arange(envs, dtype=np.uint32) + np.uint32(0x68E31DA4)))
    if a.shape != (envs,) or not np.all(a == np.round(a)) or a.min() < 0 or a.max() >= 2 ** 32:
        raise ParamError(f"seed must be an integer or an array of {envs} integers in [0, 2^32)")
    return a.astype(np.uint32)


def run_defaults(body) -> dict:
    """The run parameters a body declares it needs (its RUN_DEFAULTS; none: {})."""
    return dict(getattr(body, "RUN_DEFAULTS", {}))


class Simulation:
    def __init__(self, body, envs: int = 1, seed=0, controller="fixed", params: dict | None = None):
        from . import bodies as body_registry

        runtime.ensure_init()
        if not isinstance(envs, (int, np.integer)) or envs < 1:
            raise ParamError(f"envs must be a positive integer, got {envs!r}")
        self.envs = int(envs)
        self.body = body_registry.get(body)
        self.controller = ctl.make(controller)
        self._user_params = {k: np.asarray(v, dtype=np.float64) for k, v in (params or {}).items()}
        params = {**run_defaults(self.body), **(params or {})}
        self.params = resolve(params, tables_of(self.body, self.controller), self.envs)
        self.seed_arg = seed
        seeds = env_seeds(seed, self.envs)

        source = f"body '{self.body.NAME}'"
        self.model = m = build_model(self.body, self.params, self.envs)
        arrays.check_model(m, source)
        self.controller.bind(m)
        self.dt = float(self.params["dt"][0])
        self.substeps = int(self.params["substeps"][0])

        self._layout = self._record_layout()
        self._pool = _engine_for(m, self.controller, self.envs, self._layout)
        self.fields, self._engine, self._kernel = self._pool.fields, self._pool.engine, self._pool.kernel
        self._slots = self._pool.slots
        self._step = 0
        self.diverged: dict[int, int] = {}
        self._seeds = seeds
        self._stash = None
        self._activate()

    # -- set-up ----------------------------------------------------------------------------
    def _activate(self):
        """Make this simulation's data live in its (shared, compiled) engine; the previous
        owner's state is stashed to numpy and comes back on its next call."""
        pool = self._pool
        if pool.owner is self:
            return
        if pool.owner is not None:
            pool.owner._stash = pool.owner._capture()
        pool.owner = self
        with transfer.batch():       # every upload below in one kernel launch
            self._upload_model()
            if self._stash is None:
                self._reset_state(self._seeds)
            else:
                self.controller.init_state(self._kernel, self.params, self.envs)
                self._write_state(self._stash)
                self._stash = None

    def _record_layout(self):
        m = self.model
        base, o = arrays.record_offsets(m.nb, m.ns, m.nm)
        layout = [(name, off, (n,)) for name, off, n in base]
        for name, shape in self.controller.record_layout(m.ns, m.nm):
            layout.append((name, o, shape))
            o += int(np.prod(shape))
        return layout

    def _upload_model(self):
        """Every Model array of taichi_so/arrays.py from its source (topology, model, run, derived)."""
        m, f, p = self.model, self.fields.model, self.params
        steps = np.minimum(np.ceil(p["noise_seconds"] / self.dt - 1e-9), 2 ** 31 - 1)
        massless = (m.arrays["mass"] == 0.0) & (m.arrays["inertia"] == 0.0).all(axis=(2, 3))
        derived = {"total_mass": m.total_mass(), "massless": massless.astype(np.int32),
                   "noise_steps": steps.astype(np.int32)}
        source_of = {"topology": m.__getattribute__, "model": m.arrays.__getitem__, "run": p.__getitem__,
                     "derived": derived.__getitem__}
        for _, name, _, _, source in arrays.rows(arrays.MODEL):
            transfer.put(getattr(f, name), source_of[source](name))

    def _reset_state(self, seeds):
        """State and io arrays of taichi_so/arrays.py with source reset: INITIAL's compiled
        values, else zero; the seeds."""
        m, f = self.model, self.fields
        for group, name, _, _, source in arrays.rows(source="reset"):
            field = getattr(getattr(f, group), name)
            init = m.arrays.get(arrays.INITIAL.get(name, ""))
            transfer.put(field, init if init is not None and init.size else np.zeros(transfer.shape_of(field)))
        transfer.put(f.state.seed, seeds)
        self.controller.init_state(self._kernel, self.params, self.envs)

    def set_params(self, params: dict):
        """Change run and controller parameters between runs, nothing is reset (the state, the
        step counter and the controller's learned parameters go on). Values are checked like the
        constructor's params and merged over the current ones. Body and ground parameters are
        compiled into the model and cannot change; the controller's initial-state parameters
        (e.g. c_init) are stored but only act at a reset."""
        params = dict(params or {})
        for name in params:
            if name in self.body.PARAMS or name.startswith("ground_"):
                raise ParamError(f"set_params: '{name}' is a body parameter; body parameters are fixed "
                                 f"after construction (make a new Simulation)")
        tables = tables_of(controller=self.controller)
        current = {k: v for k, v in self.params.items() if k in RUN_PARAMS or k in self.controller.PARAMS}
        merged = resolve({**current, **params}, tables, self.envs, where="set_params")
        self.params.update(merged)
        self._user_params.update({k: np.asarray(merged[k]) for k in params})
        self.dt = float(self.params["dt"][0])
        self.substeps = int(self.params["substeps"][0])
        self._activate()
        with transfer.batch():
            self._upload_model()
            self.controller.set_params(self._kernel, self.params)

    # -- running ---------------------------------------------------------------------------
    @property
    def time(self):
        return self._step * self.dt

    @property
    def step_count(self):
        return self._step

    @property
    def sensor_names(self):
        return list(self.model.sensor_names)

    @property
    def motor_names(self):
        return list(self.model.motor_names)

    def run(self, steps=None, seconds=None, record=DEFAULT_RECORD, record_every: int = 1, progress=None):
        """Advance all envs by `steps` control steps (or `seconds` of simulated time) and return
        the recorded channels as a dict of arrays shaped (time, env, ...). A second call continues."""
        if (steps is None) == (seconds is None):
            raise ParamError("run: give exactly one of steps= or seconds=")
        if seconds is not None:
            if not np.isfinite(seconds) or seconds < 0:
                raise ParamError(f"run: seconds must be >= 0, got {seconds}")
            steps = int(round(seconds / self.dt))
        if not float(steps).is_integer() or steps < 0:
            raise ParamError(f"run: steps must be a non-negative integer, got {steps}")
        steps = int(steps)
        if isinstance(record, str):
            record = (record,)
        for g in record:
            if g not in GROUPS:
                raise ParamError(f"run: unknown record group '{g}'; allowed: {', '.join(GROUPS)}")
        if not isinstance(record_every, (int, np.integer)) or record_every < 1:
            raise ParamError(f"run: record_every must be a positive integer, got {record_every}")
        from . import store
        if store.memo_dir() is not None and steps:       # a script that resumes (taichi_so/store.py)
            return store.memo_run(self, lambda n: self._run(n, record, record_every, None), steps, record,
                                  record_every, progress)
        return self._run(steps, record, record_every, progress)

    def _run(self, steps, record, record_every, progress):
        k = int(record_every) if record else 0
        self._activate()
        rows, times = [], []
        done = 0
        while done < steps:
            n = min(steps - done, self._slots * k if k else MAX_STEPS_PER_LAUNCH)
            step0 = self._step
            self._engine.advance(n, self.substeps, self.dt, step0, k, self.envs)
            self._step += n
            done += n
            if k:
                nrec = (step0 + n) // k - step0 // k
                if nrec:
                    block = np.empty((self.envs, nrec, self.fields.io.rec.shape[2]))
                    self._engine.read_record(block, self.envs, nrec)
                    rows.append(block)
                    first = (step0 // k + 1) * k
                    times.append((first + k * np.arange(nrec)) * self.dt)
            self._check_divergence()
            if progress is not None:
                progress(done, steps)
        return self._assemble(rows, times, record)

    def _check_divergence(self):
        frozen, at = self._read([self.fields.state.frozen, self.fields.state.diverged_step])
        if not frozen.any():
            return
        for e in np.nonzero(frozen)[0]:
            if int(e) not in self.diverged:
                self.diverged[int(e)] = int(at[e])
                warnings.warn(f"env {e} diverged (non-finite state or motor output) at control step {at[e]} "
                              f"(t = {at[e] * self.dt:.4g} s); it is frozen, the other envs go on",
                              RuntimeWarning, stacklevel=3)

    def _assemble(self, rows, times, record):
        out = {}
        if not record:
            return out
        data = np.concatenate(rows, axis=1) if rows else np.zeros((self.envs, 0, self.fields.io.rec.shape[2]))
        data = np.swapaxes(data, 0, 1)  # time x env x channel
        out["time"] = np.concatenate(times) if times else np.zeros(0)
        groups = dict(arrays.record_groups(),
                      controller=[n for n, _ in self.controller.record_layout(self.model.ns, self.model.nm)])
        want = {n for g in record for n in groups[g]}
        for name, o, shape in self._layout:
            if name in want:
                size = int(np.prod(shape))
                out[name] = data[:, :, o:o + size].reshape(data.shape[:2] + tuple(shape))
        return out

    # -- state -----------------------------------------------------------------------------
    def _state_fields(self):  # noqa: D401 (fields of the engine in use)
        s, io = self.fields.state, self.fields.io
        d = {name: getattr(s, name) for name in STATE_FIELDS}
        d.update({"io_" + name: getattr(io, name) for name in IO_FIELDS})
        d.update({"ctrl_" + k: v for k, v in self.controller.state(self._kernel).items()})
        return d

    def _capture(self) -> dict:
        fields = self._state_fields()
        snap = dict(zip(fields, self._read(fields.values())))
        snap["time_step"] = np.array(self._step, dtype=np.int64)
        return snap

    def _read(self, fields) -> list:
        """Per-env fields as numpy arrays of this batch's envs (the compiled capacity may be larger)."""
        return [a[:self.envs] for a in transfer.read(fields)]

    def _write_state(self, snap):
        with transfer.batch():
            for name, f in self._state_fields().items():
                transfer.put(f, snap[name])

    def snapshot(self) -> dict:
        """The complete state (physics, controller, noise state, RNG seeds, step counter) as numpy arrays."""
        self._activate()
        return self._capture()

    def restore(self, snap: dict, source: str = "snapshot"):
        fields = self._state_fields()
        missing = [k for k in list(fields) + ["time_step"] if k not in snap]
        if missing:
            why = (" (the body accelerations of the last step, part of the state since 2026-12-18: a snapshot of an "
                   "older version cannot continue its run)" if missing[0] == "a" else "")
            raise SnapshotError(f"{source}: missing field '{missing[0]}'{why}")
        for name, f in fields.items():
            a = np.asarray(snap[name])
            want = (self.envs,) + transfer.shape_of(f)[1:]
            if a.shape != want:
                raise SnapshotError(f"{source}: field '{name}' has shape {a.shape}; this simulation needs {want}")
        self._activate()
        self._write_state(snap)
        self._step = int(snap["time_step"])
        frozen = np.asarray(snap["frozen"])
        at = np.asarray(snap["diverged_step"])
        self.diverged = {int(e): int(at[e]) for e in np.nonzero(frozen)[0]}

    def mirror(self, snap: dict, plane: str = "y") -> dict:
        """The mirror image of a snapshot under the body's mirror map of `plane` ('y': left-right,
        'x': fore-aft), controller state included."""
        if plane not in self.model.mirrors:
            why = self.model.mirror_errors.get(plane, f"the body declares no mirror '{plane}'")
            raise ParamError(f"mirror: plane '{plane}' is not a symmetry of this batch: {why}")
        mm = self.model.mirrors[plane]
        M = MIRROR_DIAG[plane]
        out = {k: np.array(v, copy=True) for k, v in snap.items()}
        out["base_pos"] = snap["base_pos"] * M
        q = snap["base_quat"]
        out["base_quat"] = np.concatenate([q[:, :1], -q[:, 1:] * M], axis=1)
        out["base_vel"] = _mirror_motion(snap["base_vel"], M)
        nb = self.model.nb
        r = snap["a"].copy()           # body accelerations, moved to the partner bodies
        r[:, mm.body_partner] = _mirror_motion(snap["a"][:, :nb], M)
        out["a"] = r
        for name in ("q", "qd", "servo_i", "io_target"):
            a = snap[name]
            r = a.copy()
            r[:, mm.body_partner] = mm.joint_sign * a[:, :nb]
            out[name] = r
        ns, nm = self.model.ns, self.model.nm
        if self.model.map_n:   # a map world's channels are its sensors
            r = snap["world_x"].copy()
            r[:, mm.sensor_partner] = mm.sensor_sign * snap["world_x"][:, :ns]
            out["world_x"] = r
        for name, n, part, sign in (("noise_m", ns, mm.sensor_partner, mm.sensor_sign),
                                    ("io_x", ns, mm.sensor_partner, mm.sensor_sign),
                                    ("io_y", nm, mm.motor_partner, mm.motor_sign)):
            if n:
                r = snap[name].copy()
                r[:, part] = sign * snap[name][:, :n]
                out[name] = r
        ctrl = {k[5:]: v for k, v in snap.items() if k.startswith("ctrl_")}
        for k, v in self.controller.mirror_state(ctrl, mm).items():
            out["ctrl_" + k] = v
        return out

    # -- files -----------------------------------------------------------------------------
    def config(self) -> dict:
        body = self.body.NAME
        return dict(body=body, envs=self.envs, controller=self.controller.describe(),
                    seed=np.asarray(self.seed_arg).tolist(), dt=self.dt, substeps=self.substeps,
                    user_params=sorted(self._user_params), runtime=runtime.info())

    def save_dict(self) -> dict:
        """What `save` writes: config, parameters and the complete state, as arrays by name."""
        d = {"config": np.array(json.dumps(self.config()))}
        d.update({"param/" + k: v for k, v in self.params.items()})
        d.update({"state/" + k: v for k, v in self.snapshot().items()})
        return d

    def save(self, path):
        """Write config, parameters and the complete state to an .npz file (atomically)."""
        atomic_savez(path, self.save_dict())

    @classmethod
    def load(cls, path):
        """Rebuild a Simulation from `save`'s file and restore its state."""
        path = os.fspath(path)
        d, cfg = read_npz(path, "snapshot file")
        try:
            controller = ctl.rebuild(cfg.get("controller", {}), where=path)
        except ParamError as err:
            raise SnapshotError(str(err)) from None
        if not any(k.startswith("state/") for k in d):
            what = "a run log (run.npz)" if any(k.startswith("series/") for k in d) else "a file without a state"
            raise SnapshotError(f"{path}: {what}, not a saved state; pass a final_state.npz or a Simulation.save file")
        params = {k[6:]: v for k, v in d.items() if k.startswith("param/")}
        sim = cls(cfg["body"], envs=int(cfg["envs"]), seed=np.asarray(cfg["seed"]), controller=controller,
                  params=params)
        sim.restore({k[6:]: v for k, v in d.items() if k.startswith("state/")}, source=path)
        # the parameters the user set are the saved simulation's, not every parameter the file lists
        sim._user_params = {k: sim.params[k] for k in cfg.get("user_params", params) if k in sim.params}
        return sim

    def accelerations(self, h: float = 0.0):
        """Base spatial acceleration (E x 6: dw/dt and the acceleration of the body point at the
        base origin, as a fixed point) and joint accelerations (E x NB) of the current state,
        without integrating (h sets the implicit servo terms)."""
        self._activate()
        kept = transfer.read([self.fields.state.a])[0]      # the predictor's data stays as it was
        self._engine.accelerations(h, self.envs)
        a, qdd = self._read([self.fields.state.a, self.fields.scratch.qdd])
        transfer.put(self.fields.state.a, kept)
        return a[:, 0], qdd

    def observe(self):
        """(x (E x ns), reward (E,)): the sensors and the reward channel of the current state as
        the next control step will read them (its noise included); the state is not changed."""
        self._activate()
        self._engine.observe(self.envs)
        return self._read([self.fields.io.x, self.fields.io.reward])

    def set_action(self, a):
        """The motor commands (E x nm) an `external` controller applies from the next control step on."""
        if not hasattr(self.controller, "set_action"):
            raise ParamError(f"set_action: the controller '{self.controller.name}' takes no actions; "
                             f"use controller='external' (taichi_so.controllers.External)")
        self._activate()
        self.controller.set_action(self._kernel, np.asarray(a, dtype=np.float64))

    def reset(self, seed=None):
        """Every env back to its initial state (controller included), with the seeds of `seed`
        (as the constructor's; default: the constructor's own)."""
        self._activate()
        if seed is not None:
            self.seed_arg, self._seeds = seed, env_seeds(seed, self.envs)
        with transfer.batch():
            self._reset_state(self._seeds)
        self._step = 0
        self.diverged = {}

    def body_poses(self):
        """World rotation (E x NB x 3 x 3) and origin (E x NB x 3) of every segment now."""
        self.accelerations(0.0)
        base, R, p = self._read([self.fields.state.base_pos, self.fields.scratch.R, self.fields.scratch.p])
        return R, p + base[:, None, :]          # the kernels work relative to the base

    def contact_points(self):
        """World centres (E x NC x 3) and radii (E x NC) of the contact spheres now."""
        R, p = self.body_poses()
        m = self.model
        body = np.repeat(np.arange(m.nb), m.contact_count)
        pos = m.arrays["contact_pos"]
        centres = p[:, body] + np.einsum("ecnd,ecd->ecn", R[:, body], pos) if m.nc else np.zeros((self.envs, 0, 3))
        return centres, m.arrays["contact_radius"]

    def close(self):
        """Release the compiled engine for reuse (its fields stay allocated in the pool)."""
        if self._pool.owner is self:
            self._pool.owner = None
        self._stash = None


class _PooledEngine:
    def __init__(self, fields, engine, kernel, slots):
        self.fields, self.engine, self.kernel, self.slots = fields, engine, kernel, slots
        self.owner = None


_POOL: dict = {}


def _engine_for(m, controller, envs, layout):
    """A compiled engine for this batch shape, shared by every Simulation of the same shape in
    the process: a Taichi kernel bakes its fields' shapes in, so a new engine costs a compile.
    The shape counts capacity(envs) envs, not envs: batches within one band of 64 share it."""
    from .kernels.fields import Fields
    from .kernels.step import Engine

    n_channels = sum(int(np.prod(s)) for _, _, s in layout)
    env_fastest = runtime.info()["arch"] not in ("x64", "arm64")
    cap = capacity(envs)
    key = (cap, m.nb, m.nc, m.ns, m.nm, m.nr, bool(m.floating), n_channels, controller.kernel_key(), env_fastest,
           m.map_n, m.reward_kind, m.reward_seg)
    pool = _POOL.get(key)
    if pool is None:
        slots = int(max(1, min(512, MAX_RECORD_DOUBLES // max(1, cap * n_channels))))
        kernel = controller.make_kernel(m.ns, m.nm)
        fields = Fields(cap, m.nb, m.nc, m.ns, m.nm, m.nr, slots, n_channels, env_fastest=env_fastest,
                        extra=kernel.allocate, map_n=m.map_n)
        engine = Engine(fields, kernel, m.floating, map_n=m.map_n, reward_kind=m.reward_kind,
                        reward_seg=m.reward_seg)
        pool = _POOL[key] = _PooledEngine(fields, engine, kernel, slots)
    return pool


