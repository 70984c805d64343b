"""`python benchmarks/vs_mujoco.py --models`: Gymnasium's Ant, Hopper and Humanoid, the same MJCF
files in both engines (issue 31 §4), on the same machine and thread count, in one process.

  taichi-so  the file through taichi_so.mjcf.load(path, ignore_unsupported=True) (what it drops:
             Hopper's and Humanoid's self-contacts; docs/mjcf.md), with `dep` in the loop (its
             defaults, learning on, sensor noise 0.05 during the first second: the kick of
             `taichi-so run`), at the model's own control period (body.RUN_DEFAULTS dt: Ant and
             Hopper 10 ms, Humanoid 9 ms) and the physics step h = dt / substeps found below
  MuJoCo     the file as it is (its integrator, RK4 in all three, and its solver settings) except
             the robot's self-contacts, switched off (robot geoms' conaffinity 0, the floor is
             geom 0) so that both engines have the same contact set, the robot against the floor
             only (Ant's file has none to switch off); mujoco.rollout with open-loop controls:
             u_i = 0.5 sin(2 pi t) on every actuator, held over each control period, mapped over
             ctrlrange as our motors map their command (u = 0: its middle), at two steps:
               equal accuracy   the largest step passing the check below, as ours
               own step         the file's opt.timestep (Ant 10 ms, Hopper 2 ms, Humanoid 3 ms):
                                what a MuJoCo user runs

The settled-height check (fixed before any timing run; each engine against itself): one env,
dropped from the file's qpos0 with every limited hinge clipped into its range (tests/
test_mjcf_ground.py's "inside" start) under zero controls (ours: DEP with learning off, C = 0,
h = 0, so y = 0 exactly, checked; MuJoCo: ctrl 0), for T seconds (whole control periods); the
torso's height at T (its body origin, MuJoCo's xpos; ours through body.mujoco_from_state and
MuJoCo's kinematics) against the same engine at 0.05 ms:
  Ant       T = 3 s, within 1 mm. Its one rest with zero controls: the ankles on their 30° stops,
            reached from this start within 3 s in both engines (docs/mjcf.md, "What to expect";
            at 0.05 ms MuJoCo 382.48 mm, ours 382.57 mm, both from 1 s on, unchanged to 0.01 mm).
  Hopper    T = 5 s, within 1 mm. It topples from its foot at about 1.5 s and lies still from
            about 4 s (at 0.05 ms MuJoCo 173.73 mm from 3.5 s to 10 s, to 0.01 mm; ours 175.15,
            175.12 mm at 4 and 5 s, then 175.12 mm to 10 s).
  Humanoid  T = 10 s, within 8 mm. It falls onto its back within 1.5 s; the lying height is set by
            the pose it falls into and creeps slowly (at 0.05 ms MuJoCo 98.2 mm at 3.5 s, 104.3 mm at
            10 s, still rising by 0.6 mm/s; ours 95.4 and 97.2 mm, rising by 0.2 mm/s); 8 mm is the span of MuJoCo's own heights at 10 s
            under its own alternative settings (99.2..107.2 mm: steps, integrators, solref,
            solimp, cones, friction; docs/mjcf.md, the test's tolerance): a step that moves the
            height by less is as accurate as the model's own settings are certain.
A candidate step passes when the height is within the tolerance of the reference, the drop stays
stable (finite, no divergence, MuJoCo's time not reset by its instability reset) and a second
run under the benchmark's own command (ours DEP as timed, MuJoCo the sine command) for T seconds
stays stable too. The step chosen is the largest candidate that passes with every smaller one.
Candidates: 0.25, 0.5, 1, 1.5, 2, 2.25, 2.5, 3, 3.33, 4.5, 5, 9, 10 ms, those that divide the
model's control period (10 ms: 0.25, 0.5, 1, 2, 2.5, 3.33, 5, 10; 9 ms: 0.25, 0.5, 1, 1.5, 2.25, 3,
4.5, 9), for both engines, so that a held command changes at the same instants in both.

Timing (as the default mode): after the search, per model and batch size (64 and 1024 envs),
ROUNDS paired rounds, each one run of ours and one MuJoCo rollout at each of its two steps, back
to back (which engine goes first alternates); medians of the rates and of the rounds' ratios.
Every run starts from the check's start. Ours: a fresh Simulation (compiled kernel reused), a
20-step warm-up, then run() is timed until MIN_WALL s; MuJoCo: a rollout for at most ROUND_WALL
estimated wall seconds (from the search's one-env cost), as the default mode caps it, so MuJoCo's
timed window is the first fraction of a second (standing, falling: its fewest contacts; ours the
first seconds). env-steps/s = envs x physics steps / wall s; aggregate RTF = envs x simulated s /
wall s; ratio = our RTF / MuJoCo's. A run whose cores other processes shared is marked ! (its
rate is a lower bound).

    python benchmarks/vs_mujoco.py --models [--threads 2]   # -> benchmarks/out/vs_mujoco_models.json
    python benchmarks/vs_mujoco.py --models --quick         # 16 envs, T / 10, two candidates: a smoke test
"""
from __future__ import annotations

import datetime
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import mujoco_rollout as mj  # noqa: E402

DEFAULT_OUT = HERE / "out" / "vs_mujoco_models.json"
REF_STEP = 5e-5
STEPS = (0.00025, 0.0005, 0.001, 0.0015, 0.002, 0.00225, 0.0025, 0.003, 0.01 / 3, 0.0045, 0.005, 0.009, 0.01)
MODELS = {   # file, settle time T [s], tolerance on the torso height at T [m] (module docstring)
    "ant": dict(file="ant.xml", seconds=3.0, tolerance=1e-3),
    "hopper": dict(file="hopper.xml", seconds=5.0, tolerance=1e-3),
    "humanoid": dict(file="humanoid.xml", seconds=10.0, tolerance=8e-3),
}
ENVS = ((64, 1024), (16,))        # batch sizes (full, quick)
ROUNDS = (3, 2)                   # paired timing rounds per model and batch size
MIN_WALL = (3.0, 0.5)             # wall seconds of one timed run of ours at least
ROUND_WALL = (3.0, 0.5)           # estimated wall seconds of one MuJoCo timing rollout at most
ROLLOUT_SECONDS = 10.0            # simulated seconds of a MuJoCo timing rollout before the cap
QUICK_SPAN = 0.1                  # --quick: T this much shorter
SINE_AMPLITUDE, SINE_FREQUENCY = 0.5, 1.0
KICK = {"noise": 0.05, "noise_seconds": 1.0}


def assets():
    import gymnasium
    return os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")


def load(name):
    from taichi_so import mjcf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return mjcf.load(os.path.join(assets(), MODELS[name]["file"]), ignore_unsupported=True)


def candidates(period, quick):
    """The candidate steps that divide the control period (two largest with --quick)."""
    hs = [h for h in STEPS if h <= period * (1 + 1e-9) and abs(period / h - round(period / h)) < 1e-6]
    return hs[-2:] if quick else hs


# -- MuJoCo ----------------------------------------------------------------------------------
def mj_model(name, h=None):
    """The file's model, the robot's self-contacts off (its geoms touch the floor only)."""
    import mujoco
    m = mujoco.MjModel.from_xml_path(os.path.join(assets(), MODELS[name]["file"]))
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, 0) == "floor"
    m.geom_conaffinity[1:] = 0
    if h is not None:
        m.opt.timestep = h
    return m


def mj_start(m):
    """MjData at qpos0 with every limited hinge clipped into its range."""
    import mujoco
    d = mujoco.MjData(m)
    for j in range(m.njnt):
        if m.jnt_limited[j] and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            a = m.jnt_qposadr[j]
            d.qpos[a] = np.clip(d.qpos[a], *m.jnt_range[j])
    mujoco.mj_forward(m, d)
    return d


def torso_z(m, d):
    import mujoco
    mujoco.mj_kinematics(m, d)
    return float(d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")][2])


def sine_ctrl(m, nstep, h, period):
    """(nstep, nu) ctrl of u_i = A sin(2 pi f t), t held over each control period, over ctrlrange."""
    held = np.floor(h * np.arange(nstep) / period + 1e-9) * period
    u = np.repeat(SINE_AMPLITUDE * np.sin(2 * np.pi * SINE_FREQUENCY * held)[:, None], m.nu, axis=1)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    return np.where(m.actuator_ctrllimited[None, :] != 0, lo + (u + 1.0) * (hi - lo) / 2.0, u)


def _state(m, d):
    import mujoco
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s, spec)
    return s


def mj_drop(name, h, period, seconds):
    """Zero controls from the start for whole control periods: (torso z, stable, wall s)."""
    import mujoco
    m = mj_model(name, h)
    d = mj_start(m)
    n = int(round(seconds / period)) * int(round(period / h))
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    wall = time.perf_counter() - t0
    stable = bool(np.all(np.isfinite(d.qpos)) and abs(d.time - n * h) < 1e-6)
    return torso_z(m, d), stable, wall


def mj_driven(name, h, period, seconds):
    """One env under the sine command for `seconds`: (stable, wall s per step)."""
    import mujoco
    from mujoco import rollout
    m = mj_model(name, h)
    n = int(round(seconds / period)) * int(round(period / h))
    d = mj_start(m)
    t0 = time.perf_counter()
    states, _ = rollout.rollout(m, mujoco.MjData(m), _state(m, d)[None], sine_ctrl(m, n, h, period)[None], nstep=n)
    per_step = (time.perf_counter() - t0) / n
    return bool(np.all(np.isfinite(states)) and np.all(np.diff(states[0, :, 0]) > 0)), per_step


def mj_throughput(name, h, period, envs, threads, max_steps):
    """mujoco.rollout over `envs` alike envs (one MjData per thread) under the sine command, in
    chunks continuing from the previous chunk's last state; wall seconds of the rollout calls."""
    import mujoco
    from mujoco import rollout
    m = mj_model(name, h)
    nstep = max(1, min(int(round(ROLLOUT_SECONDS / h)), int(max_steps)))
    datas = [mujoco.MjData(m) for _ in range(max(1, threads))]
    state = np.tile(_state(m, mj_start(m)), (envs, 1))
    chunk = max(1, min(nstep, mj.MAX_CHUNK_DOUBLES // (envs * max(state.shape[1], m.nu))))
    ctrl = sine_ctrl(m, nstep, h, period)
    wall, done, stable, cpu, busy = 0.0, 0, True, 0.0, 0.0
    with rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        while done < nstep:
            n = min(chunk, nstep - done)
            c = np.ascontiguousarray(np.broadcast_to(ctrl[done:done + n], (envs, n, m.nu)))
            own0, mach0 = mj._cpu()
            t0 = time.perf_counter()
            out, _ = pool.rollout(m, datas, state, c, nstep=n)
            wall += time.perf_counter() - t0
            own1, mach1 = mj._cpu()
            cpu += own1 - own0
            busy = None if mach0 is None or busy is None else busy + mach1 - mach0
            stable = stable and bool(np.all(np.isfinite(out)) and np.all(np.diff(out[:, :, 0], axis=1) > 0))
            state = np.ascontiguousarray(out[:, -1, :])
            done += n
    others = None if busy is None else max(0.0, (busy - cpu) / wall)
    return dict(engine="mujoco", envs=envs, step=h, steps=nstep, sim_seconds=nstep * h, wall_seconds=wall,
                env_steps_per_s=envs * nstep / wall, rtf=envs * nstep * h / wall, stable=stable, others=others,
                contended=others is not None and others > (os.cpu_count() or 1) - max(1, threads) + mj.BUSY)


# -- taichi-so -------------------------------------------------------------------------------
def _sim(body, envs, h, period, extra):
    import taichi_so as ts
    return ts.Simulation(body, envs=envs, controller="dep",
                         params={"dt": period, "substeps": int(round(period / h)), **extra})


def _inside(sim):
    """Every limited hinge clipped into its range (tests/test_mjcf_ground.py's start)."""
    s = sim.snapshot()
    lo, hi = sim.model.arrays["limit_lo"], sim.model.arrays["limit_hi"]
    for b in range(1, sim.model.nb):
        if sim.model.has_limit[b]:
            s["q"][:, b] = np.clip(s["q"][:, b], lo[:, b], hi[:, b])
    sim.restore(s)


def ours_torso_z(body, m, sim):
    import mujoco
    s = sim.snapshot()
    qpos, _ = body.mujoco_from_state(s["base_pos"][0], s["base_quat"][0], s["base_vel"][0], s["q"][0], s["qd"][0])
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    return torso_z(m, d)


def ours_drop(body, m, h, period, seconds):
    """Zero controls (DEP with learning off from C = 0, h = 0: y = 0): (torso z, stable, wall s)."""
    sim = _sim(body, 1, h, period, {"learning": 0})
    _inside(sim)
    steps = int(round(seconds / period))
    t0 = time.perf_counter()
    out = sim.run(steps=steps, record=("motors",), record_every=steps)
    wall = time.perf_counter() - t0
    assert np.all(out["y"] == 0.0), "the zero-control drop gave a non-zero command"
    z = ours_torso_z(body, m, sim)
    return z, bool(not sim.diverged and np.isfinite(z)), wall


def ours_driven(body, h, period, seconds):
    sim = _sim(body, 1, h, period, KICK)
    _inside(sim)
    sim.run(steps=int(round(seconds / period)), record=())
    s = sim.snapshot()
    return bool(not sim.diverged and np.all(np.isfinite(s["q"])) and np.all(np.isfinite(s["base_pos"])))


def ours_throughput(body, h, period, envs, threads, min_wall):
    sim = _sim(body, envs, h, period, KICK)
    _inside(sim)
    sim.run(steps=20, record=())
    chunk = max(1, int(200_000 / (envs * sim.substeps)))
    steps, wall = 0, 0.0
    own0, mach0 = mj._cpu()
    while wall < min_wall:
        t = time.perf_counter()
        sim.run(steps=chunk, record=())
        wall += time.perf_counter() - t
        steps += chunk
    own1, mach1 = mj._cpu()
    others = None if mach0 is None else max(0.0, ((mach1 - mach0) - (own1 - own0)) / wall)
    return dict(engine="taichi-so", envs=envs, step=h, dt=period, substeps=sim.substeps, controller="dep",
                sim_seconds=steps * period, wall_seconds=wall, env_steps_per_s=envs * steps * sim.substeps / wall,
                rtf=envs * steps * period / wall, diverged=len(sim.diverged), others=others,
                contended=others is not None and others > (os.cpu_count() or 1) - threads + mj.BUSY)


# -- the check -------------------------------------------------------------------------------
def search(name, engine, quick):
    """The settled-height check at the reference and every candidate step, and the step chosen."""
    cfg = MODELS[name]
    seconds = cfg["seconds"] * (QUICK_SPAN if quick else 1.0)
    body = load(name)
    period = float(body.RUN_DEFAULTS["dt"])
    m = mj_model(name)
    if engine == "ours":
        def drop(h):
            return ours_drop(body, m, h, period, seconds)

        def driven(h):
            return ours_driven(body, h, period, seconds), None
    else:
        def drop(h):
            return mj_drop(name, h, period, seconds)

        def driven(h):
            return mj_driven(name, h, period, seconds)
    z_ref, ref_ok, ref_wall = drop(REF_STEP)
    per_step, chosen, ok_so_far = {}, None, ref_ok
    for h in candidates(period, quick):
        z, stable, wall = drop(h)
        driven_ok, cost = driven(h)
        err = abs(z - z_ref)
        passes = bool(stable and driven_ok and err <= cfg["tolerance"])
        ok_so_far = ok_so_far and passes
        per_step[f"{h * 1e3:.3g} ms"] = dict(step=h, torso_z=z, error=err, stable=stable, driven_stable=driven_ok,
                                             passes=passes, wall_seconds=wall, cost_per_step=cost)
        if ok_so_far:
            chosen = h
    return dict(engine=engine, model=name, seconds=seconds, tolerance=cfg["tolerance"], control_period=period,
                reference_step=REF_STEP, reference_z=z_ref, reference_stable=ref_ok, reference_wall=ref_wall,
                per_step=per_step, chosen_step=chosen)


def _cost(s, h):
    """MuJoCo's wall seconds per one-env step at h (from the search's driven run; else measured)."""
    for v in s["per_step"].values():
        if abs(v["step"] - h) < 1e-12 and v["cost_per_step"]:
            return v["cost_per_step"]
    return None


def paired(name, envs, threads, q, steps, costs):
    """ROUNDS rounds of ours at steps['ours'] and MuJoCo at each of its steps, order alternating."""
    body = load(name)
    period = float(body.RUN_DEFAULTS["dt"])
    mj_steps = {k: steps[k] for k in ("equal", "own")}
    caps = {k: ROUND_WALL[q] * max(1, threads) / (envs * costs[k]) for k in mj_steps}
    ours, theirs = [], {k: [] for k in mj_steps}
    for r in range(ROUNDS[q]):
        order = ("ours", "theirs") if r % 2 == 0 else ("theirs", "ours")
        for who in order:
            if who == "ours":
                ours.append(ours_throughput(body, steps["ours"], period, envs, threads, MIN_WALL[q]))
                continue
            done = {}
            for k, h in mj_steps.items():
                if h in done:                       # the same step twice: one run serves both
                    theirs[k].append(done[h])
                    continue
                done[h] = mj_throughput(name, h, period, envs, threads, caps[k])
                theirs[k].append(done[h])
    ratios = {k: [o["rtf"] / t["rtf"] for o, t in zip(ours, theirs[k])] for k in mj_steps}

    def med(runs):
        return dict(env_steps_per_s=float(np.median([x["env_steps_per_s"] for x in runs])),
                    rtf=float(np.median([x["rtf"] for x in runs])),
                    contended=any(x.get("contended") for x in runs), runs=runs)
    return dict(model=name, envs=envs, threads=threads, ours=med(ours), mujoco={k: med(v) for k, v in theirs.items()},
                ratios=ratios, ratio={k: float(np.median(v)) for k, v in ratios.items()},
                steps=steps, diverged=max(x["diverged"] for x in ours),
                mujoco_stable=all(x["stable"] for v in theirs.values() for x in v))


def _fmt_step(h):
    return "-" if h is None else f"{h * 1e3:.3g} ms"


def print_search(searches):
    print("The settled-height check (zero controls from inside the ranges, torso z at T against the same engine "
          "at 0.05 ms):")
    for s in searches:
        head = (f"  {s['model']:<8} {s['engine']:<6} T {s['seconds']:g} s, tol {s['tolerance'] * 1e3:g} mm, "
                f"ref {s['reference_z'] * 1e3:.2f} mm{'' if s['reference_stable'] else ' UNSTABLE'}: ")
        cells = []
        for k, v in s["per_step"].items():
            verdict = "" if v["passes"] else (" FAIL" if v["stable"] and v["driven_stable"] else " UNSTABLE")
            cells.append(f"{k} {(v['torso_z'] - s['reference_z']) * 1e3:+.2f}{verdict}")
        print(head + ", ".join(cells) + f" -> {_fmt_step(s['chosen_step'])}")


def run(threads=2, quick=False, out=None):
    import mujoco

    import taichi_so as ts
    out = Path(out) if out else DEFAULT_OUT
    q = 1 if quick else 0
    ts.runtime.init(arch="cpu", threads=threads, offline_cache=False)   # see step_rate.py on the cache key
    mj_warnings = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(mj_warnings.append)
    t_start = time.perf_counter()
    try:
        searches, rows = {}, []
        for name in MODELS:                         # every check before any timing run
            for engine in ("ours", "mujoco"):
                searches[(name, engine)] = search(name, engine, quick)
        t_search = time.perf_counter() - t_start
        for name in MODELS:
            so, sm = searches[(name, "ours")], searches[(name, "mujoco")]
            own = float(mj_model(name).opt.timestep)
            steps = dict(ours=so["chosen_step"] or REF_STEP, equal=sm["chosen_step"] or REF_STEP, own=own)
            costs = {}
            for k in ("equal", "own"):
                costs[k] = _cost(sm, steps[k]) or mj_driven(name, steps[k], so["control_period"],
                                                            so["control_period"])[1]
            for envs in ENVS[q]:
                rows.append(paired(name, envs, threads, q, steps, costs))
    finally:
        mujoco.set_mju_user_warning(previous)
    total = time.perf_counter() - t_start

    mark = lambda r: "!" if r["contended"] else " "  # noqa: E731
    print(f"{'model':<9} {'envs':>5} | {'our step':>8} {'MuJoCo eq':>9} {'MuJoCo own':>10} | {'our RTF':>9} "
          f"{'MuJoCo RTF eq':>14} {'MuJoCo RTF own':>15} | {'ratio eq':>8} {'ratio own':>9}")
    table = []
    for r in rows:
        st, o, m_eq, m_own = r["steps"], r["ours"], r["mujoco"]["equal"], r["mujoco"]["own"]
        print(f"{r['model']:<9} {r['envs']:>5} | {_fmt_step(st['ours']):>8} {_fmt_step(st['equal']):>9} "
              f"{_fmt_step(st['own']):>10} | {o['rtf']:>8.4g}{mark(o)} {m_eq['rtf']:>13.4g}{mark(m_eq)} "
              f"{m_own['rtf']:>14.4g}{mark(m_own)} | {r['ratio']['equal']:>7.3g}x {r['ratio']['own']:>8.3g}x"
              + ("" if r["diverged"] == 0 else f"  ours: {r['diverged']} envs diverged")
              + ("" if r["mujoco_stable"] else "  MuJoCo UNSTABLE"))
        table.append(dict(model=r["model"], envs=r["envs"], our_step=st["ours"], mujoco_equal_step=st["equal"],
                          mujoco_own_step=st["own"], our_rtf=o["rtf"], mujoco_rtf_equal=m_eq["rtf"],
                          mujoco_rtf_own=m_own["rtf"], ratio_equal=r["ratio"]["equal"], ratio_own=r["ratio"]["own"],
                          our_env_steps_per_s=o["env_steps_per_s"], mujoco_env_steps_per_s_equal=m_eq["env_steps_per_s"],
                          mujoco_env_steps_per_s_own=m_own["env_steps_per_s"], contended=o["contended"]
                          or m_eq["contended"] or m_own["contended"]))
    print(f"threads {threads}; RTF = envs x simulated s / wall s (aggregate); ours with DEP in the loop, MuJoCo's "
          f"rollout open loop; medians of {ROUNDS[q]} paired rounds; ! = other processes shared the cores (a lower "
          f"bound); eq = MuJoCo at its equal-accuracy step, own = at the file's timestep")
    for r in rows:
        print(f"  {r['model']:<9} {r['envs']:>5}: ratios eq " + " ".join(f"{x:.3g}" for x in r["ratios"]["equal"])
              + ", own " + " ".join(f"{x:.3g}" for x in r["ratios"]["own"]))
    print()
    print_search(list(searches.values()))
    print(f"search {t_search:.0f} s, total {total:.0f} s wall; MuJoCo warnings {len(mj_warnings)}"
          + ("; --quick: a smoke test, its verdicts and rates mean nothing" if quick else ""))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(date=datetime.datetime.now().isoformat(timespec="seconds"), threads=threads,
                                   quick=quick, mujoco_version=mujoco.__version__, cpus=os.cpu_count(),
                                   models={k: {kk: v for kk, v in c.items()} for k, c in MODELS.items()},
                                   table=table, search=list(searches.values()), rows=rows,
                                   mujoco_warnings=len(mj_warnings), search_seconds=t_search, total_seconds=total),
                              indent=1, default=mj.plain))
    tmp.replace(out)
    return table
