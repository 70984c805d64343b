"""How the cost grows (issue 30, section 3), side by side in one run: env-steps/s against the
number of envs, cost per env-step against body size (taichi-so and MuJoCo on the same chains),
compile time against body size, and memory per env.

  1. Envs. TWOWHEELED and HEXAPOD at their defaults (RUN_DEFAULTS: the physics step of
     docs/physics.md) with the `ulr` rule in the loop (noise 0.05), no recording, at ENVS envs
     (1 to 32 768; --quick: 1, 16, 64). All batches live in one process (one thread count;
     the full run holds a few GiB of fields at once), each built once: Simulation(...) timed as
     "build", its first run(steps=1) as "first run", the compile of a new batch shape. Shapes
     are compiled per capacity (envs rounded up to a multiple of 64: batches of 1 to 64 envs
     share one), and every shape after the process's first finds Taichi and LLVM warm. Then
     ROUNDS rounds, each timing every (body, envs) once, ascending and descending in turn, so
     that a drift of the shared VM's speed hits every point alike; the table gives the median
     rate and the rounds' range. A timing is run(steps=k) continued until it lasted MIN_WALL
     seconds, k = CHUNK_ENV_STEPS / (envs x substeps) control steps (scaled down with
     --min-wall below the default), at least 1 and at most SPAN seconds. A batch goes back to
     its start (reset, untimed) before a call would take it past SPAN simulated seconds, so every
     timing covers the first SPAN seconds of a run whatever the batch size (a single hexapod
     under ulr diverged at 66 s in a first version, and a frozen env costs nothing); envs that
     diverge all the same are counted and shown. Before each timing an untimed run(steps=0)
     makes the batch the owner of its engine (batches of one capacity share one, and taking it
     over moves the previous owner's state to numpy).
     Memory per env: (a) the bytes of the batch's fields from their sizes (taichi_so/arrays.py's
     table and the controller's: every per-env field's elements times its dtype's size, summed
     and divided by the capacity; the record buffer, whose slots per env shrink as the batch
     grows, is in it and given alone too); (b) for the largest batch of each body, the growth of
     the process's peak RSS (resource.getrusage ru_maxrss) and of its current RSS
     (/proc/self/status VmRSS) over that batch's build and first run, divided by its envs.
  2. Body size. A chain of n = LINKS capsule links (2 to 64; --quick: 2 and 8) built with the
     BodyBuilder (Chain below): a floating base link and n - 1 hinges whose axes alternate
     vertical (yaw) and lateral (pitch), each with a centred PD position servo and a joint-angle
     sensor; the chain lies straight along x on the ground and every link is a capsule touching
     it (two contact spheres per link, 2 n in all). Both engines at the same physics step
     H = 1 ms (dt 10 ms, 10 substeps), CHAIN_ENVS envs, the same open-loop command: our `sine`
     controller u_i = 0.5 sin(2 pi t), t held over each 10 ms control period (MuJoCo: the ctrl
     array of that command, as benchmarks/mujoco_rollout.py makes it). MuJoCo runs
     mujoco.rollout of taichi_so.mjcf.export(Chain, {"links": n, "dt": H, "substeps": 1}) with
     the contact impedance 0.9 (MuJoCo's usual regime, as for the hexapod in mujoco_rollout.py;
     implicitfast, elliptic cones, Newton), `threads` MjData, all envs from the start keyframe,
     in chunks that continue from the previous chunk's last state (back to the start keyframe
     after SPAN simulated seconds, as ours), timed until MIN_WALL after an untimed first call.
     The behaviours of the two engines are not compared (a cost comparison at one step, no step
     search): each side reports only whether it stayed finite. Each chain length runs in its own
     fresh process, so its compile is what a newcomer waits for: Taichi's offline cache off
     (taichi_so.runtime.init(offline_cache=False)), "build" = Simulation(...) (the body built per
     env, fields allocated, the model uploaded by the transfer kernels, which compile there),
     "compile" = the first run(steps=1) (the fused engine kernel of this shape). Then ROUNDS
     paired rounds, one timing of ours and one of MuJoCo's back to back, which one first
     alternating; the table gives the median rates and the median of the rounds' ratios. After
     the rounds the same chain with the `ulr` rule (noise 0.05) is built, compiled (a second
     shape in the same, now warm, process) and timed once (not with --quick): its learning
     costs O(n^2) per control step (the n x n matrices), the physics O(n) per substep.
  Columns: env-steps/s = envs x physics steps / wall s; us/env-step = 1e6 / env-steps/s (wall
  time per env-step, all threads together); ns/link = us/env-step / links (flat where the cost
  is linear in n); speed ratio = our env-steps/s over MuJoCo's at the same step (= the
  real-time-factor ratio). A row whose cores were shared with other processes meanwhile
  (/proc/stat: more than cores - threads + 0.25 busy beyond ours) is marked ! (its rate is a
  lower bound).

    python benchmarks/scaling.py                  # -> benchmarks/out/scaling.json, scaling.png
    python benchmarks/scaling.py --quick          # envs 1-64, chains of 2 and 8 links, short runs
    python benchmarks/scaling.py --threads 1 --envs 1 64 --links 2 16 --no-ulr
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

DEFAULT_OUT = HERE / "out" / "scaling.json"
RESULT_TAG = "SCALING_RESULT "
ENV_BODIES = ("twowheeled", "hexapod")
ENVS = ([1, 4, 16, 64, 256, 1024, 4096, 16384, 32768], [1, 16, 64])     # (full, quick)
LINKS = ([2, 4, 8, 16, 32, 64], [2, 8])
CHAIN_ENVS = (64, 64)
MIN_WALL = (2.0, 0.25)            # wall seconds of one timing, at least (full, quick)
ROUNDS = (3, 2)                   # rounds per point (full, quick)
CHUNK_ENV_STEPS = 200_000         # env-steps per run() call of ours (vs_mujoco.py's; scaled down with MIN_WALL), at most SPAN
SPAN = 20.0                       # simulated seconds from the start that a timing covers (then back to the start)
MJ_CHUNK_WALL = 0.25              # estimated wall seconds of one rollout call
MJ_CALIBRATE = 50                 # physics steps of the untimed first rollout call (warm-up, cost estimate)
CONTACT_IMPEDANCE = 0.9
DT, SUBSTEPS = 0.01, 10
H = DT / SUBSTEPS
SINE = dict(amplitude=0.5, frequency=1.0, phase=0.0)
ULR = dict(noise=0.05)
BUSY = 0.25
BYTES = {"f64": 8, "f32": 4, "i32": 4, "u32": 4, "i64": 8, "u64": 8, "i8": 1, "u8": 1, "i16": 2, "u16": 2}


# -- the chain --------------------------------------------------------------------------------
class Chain:
    """A straight chain of capsule links on the ground: link 0 is the floating base, link k
    (k >= 1) hangs on link k - 1 by a hinge at its tip, about z (yaw) for odd k and y (pitch)
    for even k, driven by a centred PD position servo over +-SERVO_RANGE and sensed by its angle.
    Every link is a capsule of radius RADIUS from its joint to its tip (LENGTH), touching the
    ground by its two end spheres."""

    NAME = "scaling_chain"
    DOC = __doc__
    LENGTH, RADIUS, MASS = 0.2, 0.03, 0.1
    SERVO_RANGE, KP, KD, CAP = 0.6, 1.0, 0.05, 1.0

    def __init__(self):
        from taichi_so.params import Param
        self.PARAMS = {"links": Param(8, 2, 256, "number of capsule links n", integer=True, shared=True)}

    def build(self, p, b):
        from taichi_so.builder import Material, capsule_inertia
        n, L, r, m = int(p["links"]), self.LENGTH, self.RADIUS, self.MASS
        inertia = capsule_inertia(m, r, L, axis=0)
        plastic = Material.plastic()
        b.base("link0", mass=m, inertia=inertia, com=(L / 2, 0.0, 0.0), pos=(0.0, 0.0, r))
        for k in range(1, n):
            b.link(f"link{k}", f"link{k - 1}", axis=(0.0, 0.0, 1.0) if k % 2 else (0.0, 1.0, 0.0),
                   anchor=(L, 0.0, 0.0), mass=m, com=(L / 2, 0.0, 0.0), inertia=inertia, armature=1e-3)
        for k in range(n):
            b.capsule_contact(f"link{k}", (0.0, 0.0, 0.0), (L, 0.0, 0.0), r, plastic)
        for k in range(1, n):
            b.position_servo(f"link{k}", -self.SERVO_RANGE, self.SERVO_RANGE, kp=self.KP, kd=self.KD, cap=self.CAP,
                             centered=True)
        for k in range(1, n):
            b.sensor(f"link{k}", "joint_angle", f"link{k}", scale=1.0 / self.SERVO_RANGE)


_CHAIN = None


def chain():
    global _CHAIN
    if _CHAIN is None:
        _CHAIN = Chain()
    return _CHAIN


# -- measuring helpers ------------------------------------------------------------------------
def cpu_seconds():
    from step_rate import cpu_seconds as f
    return f()


def others_load(c0, c1, wall):
    (own0, mach0), (own1, mach1) = c0, c1
    return None if mach0 is None else max(0.0, ((mach1 - mach0) - (own1 - own0)) / wall)


def contended(others, threads):
    return others is not None and others > (os.cpu_count() or 1) - threads + BUSY


def peak_rss():
    """Peak resident set of this process so far [bytes] (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def rss_now():
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def field_memory(sim):
    """Bytes of a batch's Taichi fields from their sizes: per env (the per-env fields over the
    capacity), of which the record buffer, and the shared (topology) fields."""
    import taichi as ti
    from taichi_so import arrays
    from taichi_so.simulation import capacity

    cap = capacity(sim.envs)

    def size(f):
        comps = f.n * f.m if isinstance(f, ti.MatrixField) else 1
        return int(np.prod(f.shape)) * comps * BYTES[str(f.dtype)]

    topology = set(arrays.names(source="topology"))
    per_env = shared = rec = 0
    for group in ("model", "state", "io", "scratch"):
        g = getattr(sim.fields, group)
        for name in g.names():
            b = size(getattr(g, name))
            if name in topology and group == "model":
                shared += b
            else:
                per_env += b
                if group == "io" and name == "rec":
                    rec = b
    kernel = sim._kernel
    shared_k = {r[0] for r in getattr(kernel, "arrays", ()) if r[3] == "shared"}
    controller = 0
    for name, f in vars(kernel).items():
        if isinstance(f, (ti.ScalarField, ti.MatrixField)):
            if name in shared_k:
                shared += size(f)
            else:
                controller += size(f)
    per_env += controller
    return dict(capacity=cap, bytes_per_env=per_env / cap, record_bytes_per_env=rec / cap,
                controller_bytes_per_env=controller / cap, shared_bytes=shared, total_bytes=per_env + shared)


def time_ours(sim, min_wall, threads):
    """Run chunks of ours until min_wall: env-steps/s, the other processes' load and the envs
    that diverged (frozen envs cost nothing, so a row with any is not a rate). The batch goes
    back to its start (untimed) before a chunk would take it past SPAN simulated seconds, so that
    every timing covers the same span of the run whatever the batch size."""
    import warnings
    env_steps = CHUNK_ENV_STEPS * min(1.0, min_wall / MIN_WALL[0])
    chunk = max(1, min(int(SPAN / sim.dt), int(env_steps / (sim.envs * sim.substeps))))
    sim.run(steps=0, record=())           # untimed: makes this batch the owner of its (shared) engine
    steps, wall, diverged, resets = 0, 0.0, 0, 0
    c0, t0 = cpu_seconds(), time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)      # divergence: counted below
        while wall < min_wall:
            if (sim.step_count + chunk) * sim.dt > SPAN + 1e-9:
                diverged = max(diverged, len(sim.diverged))
                sim.reset()
                resets += 1
            t = time.perf_counter()
            sim.run(steps=chunk, record=())
            wall += time.perf_counter() - t
            steps += chunk
    diverged = max(diverged, len(sim.diverged))
    others = others_load(c0, cpu_seconds(), time.perf_counter() - t0)
    rate = sim.envs * steps * sim.substeps / wall
    return dict(env_steps_per_s=rate, control_steps=steps, chunk=chunk, wall_s=wall, resets=resets,
                diverged=diverged, others=others, contended=contended(others, min(threads, sim.envs)))


def new_sim(body, envs, controller, params):
    """(Simulation, build seconds, first-run seconds): the first run(steps=1) compiles the shape."""
    import taichi_so as ts
    t0 = time.perf_counter()
    sim = ts.Simulation(body, envs=envs, controller=controller, params=params)
    t1 = time.perf_counter()
    sim.run(steps=1, record=())
    return sim, t1 - t0, time.perf_counter() - t1


# -- worker 1: env-steps/s against the number of envs -----------------------------------------
def env_worker(a):
    import taichi_so as ts
    info = ts.runtime.init(arch="cpu", threads=a.threads, offline_cache=False)
    from taichi_so.simulation import capacity
    points, shapes = [], set()
    for body in a.bodies:
        for envs in a.envs:
            cap = capacity(envs)
            peak0, rss0 = peak_rss(), rss_now()
            sim, build_s, first_s = new_sim(body, envs, "ulr", ULR)
            peak1, rss1 = peak_rss(), rss_now()
            mem = field_memory(sim)
            points.append(dict(body=body, envs=envs, capacity=cap, new_shape=(body, cap) not in shapes,
                               build_s=build_s, first_run_s=first_s, step=sim.dt / sim.substeps, dt=sim.dt,
                               substeps=sim.substeps, nb=sim.model.nb, nc=sim.model.nc, ns=sim.model.ns,
                               nm=sim.model.nm, peak_rss_before=peak0, peak_rss_after=peak1, rss_before=rss0,
                               rss_after=rss1, memory=mem, runs=[], sim=sim))
            shapes.add((body, cap))
            print(f"  built {body} x {envs}: build {build_s:.2f} s, first run {first_s:.2f} s, "
                  f"fields {mem['bytes_per_env'] / 1024:.1f} KiB/env", file=sys.stderr, flush=True)
    for r in range(a.rounds):
        for p in (points if r % 2 == 0 else points[::-1]):
            p["runs"].append(time_ours(p["sim"], a.min_wall, a.threads))
    for p in points:
        sim = p.pop("sim")
        p["diverged"] = len(sim.diverged)
        rates = [x["env_steps_per_s"] for x in p["runs"]]
        p.update(env_steps_per_s=float(np.median(rates)), rate_min=min(rates), rate_max=max(rates),
                 contended=any(x["contended"] for x in p["runs"]),
                 diverged=max([x["diverged"] for x in p["runs"]] + [p["diverged"]]))
    print(RESULT_TAG + json.dumps(dict(info=info, points=points, max_rss=peak_rss())), flush=True)


# -- worker 2: one chain length, both engines -------------------------------------------------
def mujoco_rate(m, spec, envs, threads, min_wall):
    """mujoco.rollout of `envs` chains from the start keyframe under the sine command until
    min_wall (after an untimed first call of MJ_CALIBRATE steps that sizes the chunks)."""
    import mujoco
    from mujoco import rollout
    import mujoco_rollout as mj
    from taichi_so import mjcf

    h = m.opt.timestep
    datas = [mujoco.MjData(m) for _ in range(max(1, threads))]
    state = np.tile(mj.start_state(m), (envs, 1))
    done = 0

    def ctrl(n):
        held = np.floor(h * (done + np.arange(n)) / DT + 1e-9) * DT
        u = SINE["amplitude"] * np.sin(2 * np.pi * SINE["frequency"] * held)
        c = mjcf.command_to_ctrl(spec, np.repeat(u[:, None], m.nu, axis=1))
        return np.ascontiguousarray(np.broadcast_to(c, (envs, n, m.nu)))

    stable, wall, steps = True, 0.0, 0
    with rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        t = time.perf_counter()
        out, _ = pool.rollout(m, datas, state, ctrl(MJ_CALIBRATE), nstep=MJ_CALIBRATE)
        per = (time.perf_counter() - t) / MJ_CALIBRATE
        state = np.ascontiguousarray(out[:, -1, :])
        done += MJ_CALIBRATE
        cap = max(1, mj.MAX_CHUNK_DOUBLES // (envs * max(state.shape[1], m.nu)))
        chunk = int(max(1, min(cap, MJ_CHUNK_WALL / max(per, 1e-9))))
        chunk = min(chunk, int(SPAN / h))
        start = np.tile(mj.start_state(m), (envs, 1))
        c0, t0 = cpu_seconds(), time.perf_counter()
        while wall < min_wall:
            if (done + chunk) * h > SPAN + 1e-9:
                state, done = start.copy(), 0
            c = ctrl(chunk)
            t = time.perf_counter()
            out, _ = pool.rollout(m, datas, state, c, nstep=chunk)
            wall += time.perf_counter() - t
            stable = stable and bool(np.all(np.isfinite(out)) and np.all(np.diff(out[:, :, 0], axis=1) > 0))
            state = np.ascontiguousarray(out[:, -1, :])
            done += chunk
            steps += chunk
        others = others_load(c0, cpu_seconds(), time.perf_counter() - t0)
    return dict(env_steps_per_s=envs * steps / wall, steps=steps, wall_s=wall, stable=stable, others=others,
                contended=contended(others, min(threads, envs)))


def chain_worker(a):
    import taichi_so as ts
    t_init = time.perf_counter()
    info = ts.runtime.init(arch="cpu", threads=a.threads, offline_cache=False)
    init_s = time.perf_counter() - t_init
    import mujoco
    from taichi_so import mjcf
    n, envs = a.links, a.chain_envs
    body = chain()
    sim, build_s, compile_s = new_sim(body, envs, "sine", dict(links=n, dt=DT, substeps=SUBSTEPS, **SINE))
    mem = field_memory(sim)
    warnings = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    try:
        t0 = time.perf_counter()
        xml = mjcf.export(body, {"links": n, "dt": H, "substeps": 1}, contact_impedance=CONTACT_IMPEDANCE)
        m = mujoco.MjModel.from_xml_string(xml)
        mj_compile_s = time.perf_counter() - t0
        spec = mjcf.describe(body, {"links": n})[2]
        ours, theirs = [], []
        for r in range(a.rounds):
            for who in (("ours", "theirs") if r % 2 == 0 else ("theirs", "ours")):
                if who == "ours":
                    ours.append(time_ours(sim, a.min_wall, a.threads))
                else:
                    theirs.append(mujoco_rate(m, spec, envs, a.threads, a.min_wall))
    finally:
        mujoco.set_mju_user_warning(previous)
    diverged = len(sim.diverged)
    sim.close()
    ulr = None
    if a.ulr:
        usim, ubuild_s, ucompile_s = new_sim(body, envs, "ulr", dict(links=n, dt=DT, substeps=SUBSTEPS, **ULR))
        ulr = dict(build_s=ubuild_s, compile_s=ucompile_s, memory=field_memory(usim),
                   **time_ours(usim, a.min_wall, a.threads))
        ulr["diverged"] = max(ulr["diverged"], len(usim.diverged))
    med = lambda runs: float(np.median([x["env_steps_per_s"] for x in runs]))  # noqa: E731
    ratios = [o["env_steps_per_s"] / t["env_steps_per_s"] for o, t in zip(ours, theirs)]
    row = dict(links=n, envs=envs, step=H, nb=sim.model.nb, nc=sim.model.nc, nm=sim.model.nm, nv=int(m.nv),
               init_s=init_s, build_s=build_s, compile_s=compile_s, mujoco_compile_s=mj_compile_s, memory=mem,
               ours=dict(env_steps_per_s=med(ours), runs=ours, diverged=max([diverged] + [x["diverged"] for x in ours]),
                         contended=any(x["contended"] for x in ours)),
               mujoco=dict(env_steps_per_s=med(theirs), runs=theirs, stable=all(x["stable"] for x in theirs),
                           warnings=len(warnings), contended=any(x["contended"] for x in theirs),
                           mujoco_version=mujoco.__version__),
               speed_ratio=float(np.median(ratios)), round_ratios=ratios, ulr=ulr, max_rss=peak_rss())
    print(RESULT_TAG + json.dumps(dict(info=info, row=row)), flush=True)


# -- parent -------------------------------------------------------------------------------------
def run_worker(args):
    cmd = [sys.executable, str(Path(__file__).resolve()), *args]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(RESULT_TAG)]
    if proc.returncode != 0 or not lines:
        sys.exit(f"scaling: worker {' '.join(args)} failed (exit {proc.returncode})\n{proc.stdout}")
    out = json.loads(lines[-1][len(RESULT_TAG):])
    out["process_s"] = time.perf_counter() - t0
    return out


def mark(x):
    return "!" if x.get("contended") else " "


def format_envs(points, threads):
    lines = ["1. env-steps/s against envs (ulr in the loop; median of the rounds [min-max])",
             f"{'body':<10} {'envs':>6} {'cap':>6} {'step':>6} | {'env-steps/s':>11}  {'[min-max]':>17} "
             f"{'us/env-step':>11} {'RTF':>9} | {'KiB/env':>8} {'rec':>6} {'w/o rec':>7} | {'build s':>7} {'1st run s':>9}"]
    for p in points:
        us = 1e6 / p["env_steps_per_s"]
        lines.append(f"{p['body']:<10} {p['envs']:>6} {p['capacity']:>6} {p['step'] * 1e3:>4.3g}ms | "
                     f"{p['env_steps_per_s']:>11.4g}{mark(p)} [{p['rate_min']:>7.3g}-{p['rate_max']:<7.3g}] "
                     f"{us:>11.3g} {p['env_steps_per_s'] * p['step']:>9.4g} | "
                     f"{p['memory']['bytes_per_env'] / 1024:>8.1f} {p['memory']['record_bytes_per_env'] / 1024:>6.1f} "
                     f"{(p['memory']['bytes_per_env'] - p['memory']['record_bytes_per_env']) / 1024:>7.1f} | "
                     f"{p['build_s']:>7.2f} {p['first_run_s']:>8.2f}{' ' if p['new_shape'] else '='}"
                     + (f"  {p['diverged']} env(s) DIVERGED" if p["diverged"] else ""))
    lines.append(f"threads {threads}; us/env-step = 1e6 / env-steps/s (wall us per env-step, all threads together); "
                 f"RTF: aggregate real-time factor; KiB/env: fields from their sizes (rec: of which the record buffer, "
                 f"whose slots shrink as the batch grows); build: Simulation(...); 1st run: its first run(steps=1), the "
                 f"compile of a new shape (= a shape compiled before; every shape after the process's first finds Taichi "
                 f"warm); ! = other processes shared the cores (lower bound)")
    for body in dict.fromkeys(p["body"] for p in points):
        big = max((p for p in points if p["body"] == body), key=lambda p: p["envs"])
        dpeak = (big["peak_rss_after"] - big["peak_rss_before"]) / big["envs"]
        drss = (None if big["rss_before"] is None else (big["rss_after"] - big["rss_before"]) / big["envs"])
        first = big is next(p for p in points if p["body"] == body and p["new_shape"])
        caveat = ("; its shape is the body's first, so this holds its compile too" if first else
                  "" if big["new_shape"] else "; it shares its shape with a smaller batch (its fields were there before)")
        lines.append(f"  memory, {body} x {big['envs']}: fields {big['memory']['bytes_per_env'] / 1024:.1f} KiB/env "
                     f"(+ {big['memory']['shared_bytes'] / 1024:.1f} KiB shared); peak RSS grew "
                     f"{dpeak / 1024:.1f} KiB/env" + ("" if drss is None else f", current RSS {drss / 1024:.1f} KiB/env")
                     + f" over its build and first run (peak RSS then {big['peak_rss_after'] / 2 ** 20:.0f} MiB)"
                     + caveat)
    return "\n".join(lines)


def format_chains(rows, threads):
    lines = ["2. cost per env-step against body size (chains, both engines at the same step, median of the paired rounds)",
             f"{'links':>5} {'nb':>3} {'nc':>4} {'nv':>4} | {'ours us/step':>12} {'ns/link':>8} | "
             f"{'MuJoCo us/step':>14} {'ns/link':>8} | {'speed ratio':>11} {'[rounds]':>15} | "
             f"{'ulr us/step':>11} | {'KiB/env':>8}"]
    for r in rows:
        us_o, us_m = 1e6 / r["ours"]["env_steps_per_s"], 1e6 / r["mujoco"]["env_steps_per_s"]
        ulr = "-" if r["ulr"] is None else f"{1e6 / r['ulr']['env_steps_per_s']:.3g}" + mark(r["ulr"])
        rr = "-".join(f"{x:.3g}" for x in (min(r["round_ratios"]), max(r["round_ratios"])))
        flags = ("" if r["mujoco"]["stable"] else " MuJoCo UNSTABLE") + (
            f" ours diverged {r['ours']['diverged']}" if r["ours"]["diverged"] else "")
        lines.append(f"{r['links']:>5} {r['nb']:>3} {r['nc']:>4} {r['nv']:>4} | {us_o:>11.3g}{mark(r['ours'])} "
                     f"{1e3 * us_o / r['links']:>8.3g} | {us_m:>13.3g}{mark(r['mujoco'])} {1e3 * us_m / r['links']:>8.3g} | "
                     f"{r['speed_ratio']:>10.3g}x [{rr:>13}] | {ulr:>11} | {r['memory']['bytes_per_env'] / 1024:>8.1f}"
                     + flags)
    lines.append(f"threads {threads}, {rows[0]['envs'] if rows else '-'} envs, step {H * 1e3:g} ms; us/step: 1e6 / "
                 f"env-steps/s (wall us per env-step, all threads together); ns/link: per link (flat = linear in n); speed ratio: our env-steps/s over "
                 f"MuJoCo's; ours with `sine`, MuJoCo its ctrl array (the same command), ulr: ours with the ulr rule "
                 f"(one run); nv: MuJoCo's degrees of freedom; ! = other processes shared the cores (lower bound)")
    lines.append("")
    lines.append("3. compile time against body size (each chain in a fresh process, offline cache off)")
    lines.append(f"{'links':>5} | {'taichi init s':>13} {'build s':>8} {'compile s':>9} {'to 1st step s':>13} | "
                 f"{'ulr build s':>11} {'ulr compile s':>13} | {'MuJoCo export+compile s':>23} | {'process s':>9}")
    for r in rows:
        u = r["ulr"]
        lines.append(f"{r['links']:>5} | {r['init_s']:>13.2f} {r['build_s']:>8.2f} {r['compile_s']:>9.2f} "
                     f"{r['init_s'] + r['build_s'] + r['compile_s']:>13.2f} | "
                     f"{'-' if u is None else format(u['build_s'], '.2f'):>11} "
                     f"{'-' if u is None else format(u['compile_s'], '.2f'):>13} | {r['mujoco_compile_s']:>23.3f} | "
                     f"{r['process_s']:>9.1f}")
    lines.append("build: Simulation(...) (body built per env, fields, model upload: the transfer kernels compile here); "
                 "compile: its first run(steps=1); ulr: a second shape in the same, warm process")
    return "\n".join(lines)


def plot(points, rows, path, threads):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8))
    for body in dict.fromkeys(p["body"] for p in points):
        ps = [p for p in points if p["body"] == body]
        x = [p["envs"] for p in ps]
        ax[0].errorbar(x, [p["env_steps_per_s"] for p in ps],
                       yerr=[[p["env_steps_per_s"] - p["rate_min"] for p in ps],
                             [p["rate_max"] - p["env_steps_per_s"] for p in ps]], marker="o", capsize=3,
                       label=f"{body} (ulr, {ps[0]['step'] * 1e3:g} ms)")
    ax[0].set(xscale="log", yscale="log", xlabel="envs", ylabel="env-steps/s", title=f"taichi-so, threads {threads}")
    ax[0].legend()
    if rows:
        n = [r["links"] for r in rows]
        ax[1].plot(n, [1e6 / r["ours"]["env_steps_per_s"] for r in rows], "o-", label="taichi-so (sine)")
        if all(r["ulr"] for r in rows):
            ax[1].plot(n, [1e6 / r["ulr"]["env_steps_per_s"] for r in rows], "s--", label="taichi-so (ulr)")
        ax[1].plot(n, [1e6 / r["mujoco"]["env_steps_per_s"] for r in rows], "^-", label="MuJoCo rollout")
        ax[1].set(xscale="log", yscale="log", xlabel="links", ylabel="us per env-step",
                  title=f"chains, {rows[0]['envs']} envs, step {H * 1e3:g} ms")
        ax[1].legend()
        ax[2].plot(n, [r["compile_s"] for r in rows], "o-", label="compile (first run)")
        ax[2].plot(n, [r["init_s"] + r["build_s"] + r["compile_s"] for r in rows], "v-", label="init + build + compile")
        if all(r["ulr"] for r in rows):
            ax[2].plot(n, [r["ulr"]["compile_s"] for r in rows], "s--", label="ulr shape (warm process)")
        ax[2].set(xscale="log", xlabel="links", ylabel="seconds", title="compile time per batch shape (fresh process)")
        ax[2].set_ylim(bottom=0)
        ax[2].legend()
        for a in ax[1:]:                     # the chain lengths as plain numbers (log ticks mislabel them)
            a.set_xticks(n, [str(k) for k in n])
            a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def git_revision():
    try:
        p = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=HERE, capture_output=True, text=True,
                           timeout=10)
        return p.stdout.strip() if p.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def parent(a):
    t0 = time.perf_counter()
    common = ["--threads", str(a.threads), "--min-wall", str(a.min_wall), "--rounds", str(a.rounds)]
    print(f"scaling  {datetime.datetime.now().isoformat(timespec='seconds')}  git {git_revision()}  "
          f"{os.cpu_count()} cores, load average at start {os.getloadavg()[0]:.2f}; threads {a.threads}, "
          f"{a.rounds} rounds of >= {a.min_wall} s per point", flush=True)
    env = run_worker(["--worker", "envs", *common, "--bodies", *a.bodies, "--envs", *map(str, a.envs)]) \
        if a.envs else dict(points=[], info=None)
    rows = []
    for n in a.links:
        res = run_worker(["--worker", "chain", *common, "--links", str(n), "--chain-envs", str(a.chain_envs)]
                         + ([] if a.ulr else ["--no-ulr"]))
        res["row"]["process_s"] = res["process_s"]
        res["row"]["info"] = res["info"]
        rows.append(res["row"])
        print(f"  chain {n} links done ({res['process_s']:.0f} s)", file=sys.stderr, flush=True)
    info = env.get("info") or next((r.pop("info") for r in rows if "info" in r), None)
    print()
    if env["points"]:
        print(format_envs(env["points"], a.threads))
        print()
    if rows:
        print(format_chains(rows, a.threads))
    total = time.perf_counter() - t0
    print(f"\ntotal {total:.0f} s")
    out = Path(a.out)
    png = out.with_suffix(".png")
    plot(env["points"], rows, png, a.threads)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(benchmark="scaling", date=datetime.datetime.now().astimezone().isoformat(
        timespec="seconds"), git=git_revision(), cpu_count=os.cpu_count(), threads=a.threads, quick=a.quick,
        settings=dict(envs=a.envs, links=a.links, chain_envs=a.chain_envs, min_wall=a.min_wall, rounds=a.rounds,
                      step=H, dt=DT, substeps=SUBSTEPS, sine=SINE, ulr=ULR, contact_impedance=CONTACT_IMPEDANCE),
        info=info, env_info=env.get("info"), envs=env["points"], env_process_s=env.get("process_s"),
        chains=rows, total_s=total), indent=1))
    tmp.replace(out)
    print(f"wrote {out} and {png}")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="envs 1-64, chains of 2 and 8 links, short runs (a smoke test)")
    p.add_argument("--threads", type=int, default=2, help="CPU threads of both engines (default 2)")
    p.add_argument("--bodies", nargs="+", default=list(ENV_BODIES))
    p.add_argument("--envs", nargs="*", type=int, help="batch sizes of part 1 (none: skip it)")
    p.add_argument("--links", nargs="*", type=int, help="chain lengths of parts 2 and 3 (none: skip them)")
    p.add_argument("--chain-envs", type=int, help="envs of the chain runs")
    p.add_argument("--min-wall", type=float, help="wall seconds of one timing, at least")
    p.add_argument("--rounds", type=int, help="rounds per point")
    p.add_argument("--ulr", action=argparse.BooleanOptionalAction, default=None,
                   help="chains: also the ulr run (default: on; --quick: off)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"JSON file (default {DEFAULT_OUT}; the PNG beside it)")
    p.add_argument("--worker", choices=("envs", "chain"), help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    q = 1 if a.quick else 0
    for key, value in (("envs", ENVS[q]), ("links", LINKS[q]), ("chain_envs", CHAIN_ENVS[q]),
                       ("min_wall", MIN_WALL[q]), ("rounds", ROUNDS[q]), ("ulr", not a.quick)):
        if getattr(a, key) is None:
            setattr(a, key, value)
    if a.threads < 1 or a.rounds < 1 or a.chain_envs < 1 or any(x < 1 for x in a.envs):
        p.error("--threads, --rounds, --chain-envs and --envs must be positive")
    if any(n < 2 for n in a.links):
        p.error("--links: a chain has at least 2 links")
    return a


def main(argv=None):
    a = parse_args(argv)
    if a.worker == "envs":
        env_worker(a)
    elif a.worker == "chain":
        a.links = a.links[0]
        chain_worker(a)
    else:
        parent(a)


if __name__ == "__main__":
    main()
