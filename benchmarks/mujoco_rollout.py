"""The MuJoCo side of benchmarks/vs_mujoco.py (imported by it; runs alone too): our bodies exported by taichi_so.mjcf and run with
MuJoCo's batched rollout (mujoco.rollout), on CPU threads.

What it measures, per body (`mujoco_rows(threads, quick)`):
  1. The time step: the largest at which MuJoCo shows the same behaviour as at 0.05 ms (its
     reference, as ours), by the behaviour runs and tolerances that chose our own RUN_DEFAULTS
     (tests/test_convergence.py), each run on MuJoCo against MuJoCo. One env per run, from the
     start keyframe; closed-loop controllers run once per control period as in taichi-so
     (closed_loop: sensors, noise, x_bar, ctrl). Candidates 0.1, 0.25, 0.5, 1, 2, 5, 10 ms:
       twowheeled  fixed SO(2) controller (`so2` at its defaults), 40 s: the radius of the
                   circle fitted to the trunk's xy path over the last 20 s, within 0.5 %
       hexapod     the drop (gravity -6, command u = 0: hold the q = 0 pose), 6 s: trunk height
                   within 2 mm, six feet loaded (sphere bottom below z = 0) and every other
                   sphere more than 5 cm clear; and the gentle gaits (`sine`, amplitude 0.3,
                   0.5 Hz, held over each control period), 10 s, the mean trunk height from 2 s
                   on. The test's three gaits are too few for a multistable robot (docs/physics.md,
                   "The hexapod's step"), so this is benchmarks/hexapod_step_study.py's ensemble:
                   16 phase steps 0.25..2.5 rad; the gaits whose heights at 0.025, 0.05 and
                   0.1 ms lie within 3 mm are reproducible, and their RMS error against 0.05 ms
                   must be within the test's 1 cm (ours: 8 mm at 1 ms, 33 mm at 2 ms)
       humanoid    hanging on its bungee under u = 0, 40 s: the thorax height over the last 5 s
                   within 1 mm; the Braitenberg man (`fixed`, C = -1.2 I, s4avg 15, white sensor
                   noise 0.01; numpy's generator, not our hash RNG), 40 s, over the last 20 s
                   (the periodicity of taichi_so.figures._modes): the amplitude within 15 %, and where the
                   reference runs (autocorrelation peak above 0.8) the candidate runs too, with
                   the period within 5 %
     Not compared: the test's wheel sinking and slow-command tracking (the exported contact is
     MuJoCo's soft constraint, whose sinking is not ours; a MuJoCo velocity actuator tracks
     its command by construction). A behaviour that MuJoCo's reference run does not show
     itself (six loaded feet, a running Braitenberg man, a reproducible gait) cannot choose
     the step; those checks are left out and the row says so (agreement).
     Each candidate is also run for the rollout's length under the benchmark command (below)
     and must stay stable there (no NaN, no automatic reset, seen as the time not advancing);
     its final base height ("driven") is listed too. The chosen step is the largest candidate
     that, like every smaller candidate, agrees with the reference and is stable in both runs.
     If no candidate passes, the rollout uses the reference step and the row says so
     (step_fallback). --quick shortens every behaviour run tenfold and uses 4 gaits (a smoke
     test: its verdicts mean nothing).
  2. Throughput. mujoco.rollout over N envs (twowheeled 1024, humanoid 64, hexapod 64; quick:
     64/16/16) from the start keyframe, all envs alike, `threads` MjData (one per thread), at
     the chosen step, with a precomputed open-loop control array: twowheeled the circle
     command above; hexapod and humanoid our `sine` controller's command u_i = 0.5 sin(2 pi t)
     (amplitude 0.5 of each servo's half range about its centre, 1 Hz, phase 0), held over
     each 10 ms control period as in taichi-so. The rollout is cut into chunks of steps (the
     state output of a chunk is env x step x state) that continue from the previous chunk's
     last state (the solver's warm start restarts at each chunk); wall seconds cover the
     rollout calls only (not the export, compile or control precomputation).
       env-steps/s  envs * steps / wall seconds
       RTF          envs * simulated seconds / wall seconds (aggregate real-time factor)
       RTF per env  simulated seconds / wall seconds / envs
       cpu/wall     CPU seconds of this process per wall second during the rollout
       others       cores busy with other processes meanwhile (/proc/stat); if more than
                    cores - threads + 0.25, the row is marked `contended` (a lower bound)
     The rollout length is the body's `seconds` (10 s; quick 1 s), cut so that the estimated
     wall time (from the single-env cost per step of the metric run) stays under WALL_CAP.
The MuJoCo models are taichi_so.mjcf.export(body, {"dt": h, "substeps": 1}, contact_impedance=d)
(implicitfast, elliptic cones, Newton solver; the approximations of the export are in the
taichi_so.mjcf docstring), with a contact impedance d per body:
  hexapod 0.9 (MuJoCo's usual regime). At 0.01 (our penalty friction law) its 4 g feet need
    steps <= 0.1 ms, as in our engine: at 0.25 ms MuJoCo's refsafe softens their friction, the
    feet slide out and the trunk ends at 0.28 m instead of 0.49 m, so the reference itself is off.
  twowheeled 0.01 (our regularised friction law, F_t = -v_t/slip). At wheel_size 1 the trunk's
    end spheres touch the ground and drag; with d = 0.9 (mostly rigid friction) the dragging
    trunk sticks and slips, the right wheel stalls against its torque cap, and the radius is
    not converged even between 62.5 and 250 us (0.53-0.56 m); with d = 0.01 it is 0.201 m at
    every step up to 1 ms.
  humanoid 0.9 (it hangs in the air: no contact acts).

    python benchmarks/mujoco_rollout.py [--threads 2] [--quick] [--out rows.json]
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import hexapod_step_study as study   # the gait ensemble's definition (its MuJoCo side is gait_heights here)

REF_STEP = study.REFERENCE       # 0.05 ms, as our slow convergence suite
STEPS = (0.0001, 0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01)
CONTROL_PERIOD = 0.01             # taichi-so's default dt: the sine command is held over it
SINE_AMPLITUDE, SINE_FREQUENCY = 0.5, 1.0
CIRCLE_COMMAND = (0.6, 0.3)
MAX_CHUNK_DOUBLES = 20_000_000    # state output of one rollout call (160 MB)
BUSY = 0.25

BODIES = {
    # envs (full, quick); rollout seconds (full, quick), cut to fit WALL_CAP; contact impedance
    # of the export (see the module docstring)
    "twowheeled": dict(envs=(1024, 64), seconds=(10.0, 1.0), impedance=0.01),
    "humanoid": dict(envs=(64, 16), seconds=(10.0, 1.0), impedance=0.9),
    "hexapod": dict(envs=(64, 16), seconds=(10.0, 1.0), impedance=0.9),
}
# the behaviour runs of tests/test_convergence.py (module docstring)
GAIT_PHASES = 16                  # hexapod gaits: phase steps 0.25..2.5 rad (hexapod_step_study's ensemble)
BRAITENBERG = dict(c=-1.2, s4avg=15.0, noise=0.01)
QUICK_SPAN = 0.1                  # --quick: every behaviour run this much shorter
WALL_CAP = (40.0, 3.0)            # estimated rollout wall seconds per body (full, quick) at most


def _mujoco():
    import mujoco
    from mujoco import rollout
    return mujoco, rollout


def _describe(body):
    from taichi_so import mjcf
    return mjcf.describe(body)


def model(body, h, **params):
    mujoco, _ = _mujoco()
    from taichi_so import mjcf
    xml = mjcf.export(body, {"dt": h, "substeps": 1, **params}, contact_impedance=BODIES[body]["impedance"])
    return mujoco.MjModel.from_xml_string(xml)


def start_state(m):
    """Full physics state of the start keyframe."""
    mujoco, _ = _mujoco()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s, spec)
    return s


def bench_controls(body, m, nstep, h):
    """(nstep, nu) open-loop ctrl of the benchmark command."""
    from taichi_so import mjcf
    spec = _describe(body)[2]
    if body == "twowheeled":
        return np.tile(mjcf.command_to_ctrl(spec, np.array(CIRCLE_COMMAND)), (nstep, 1))
    return _sine_ctrl(spec, m, nstep, h, SINE_AMPLITUDE, SINE_FREQUENCY, 0.0)


def _qpos_of(m, spec, segment):
    """(qpos address, dof address) of segment's joint (joints carry our segment names)."""
    mujoco, _ = _mujoco()
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, spec.segments[segment].name)
    return int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])


def closed_loop(m, spec, C, bias, s4avg, noise, seconds, period, seed=0):
    """One env from the start keyframe under our linear controller y = tanh(C x_bar + bias)
    ('fixed', 'so2'), as taichi-so runs it: once per control period the sensors (joint angles /
    rates, our scale and centre) plus white noise noise*U(-1, 1), x_bar <- x_bar + (x - x_bar)/s4avg
    (x_bar = x for s4avg <= 1; x_bar starts at 0), ctrl = command_to_ctrl(y), then the period's
    physics steps. Returns (sensors (T, ns), base position (T, 3) after each period, stable)."""
    mujoco, _ = _mujoco()
    from taichi_so import enums, mjcf
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    reads = []
    for sen in spec.sensors:
        if sen["kind"] not in (enums.SENSOR_JOINT_ANGLE, enums.SENSOR_JOINT_RATE):
            raise ValueError(f"closed_loop: sensor kind {sen['kind']} is not a joint angle or rate")
        qa, da = _qpos_of(m, spec, sen["segment"])
        reads.append((sen["kind"] == enums.SENSOR_JOINT_ANGLE, qa, da, sen["scale"], sen["center"]))
    n_sub = max(1, int(round(period / m.opt.timestep)))
    periods = int(round(seconds / period))
    rng = np.random.default_rng(seed)
    xbar = np.zeros(len(reads))
    xs, base = np.empty((periods, len(reads))), np.empty((periods, 3))
    t0 = d.time
    for k in range(periods):
        x = np.array([sc * ((d.qpos[qa] - c) if angle else d.qvel[da]) for angle, qa, da, sc, c in reads])
        if noise > 0.0:
            x = x + noise * rng.uniform(-1.0, 1.0, len(x))
        xbar = xbar + (x - xbar) / s4avg if s4avg > 1.0 else x
        d.ctrl[:] = mjcf.command_to_ctrl(spec, np.tanh(C @ xbar + bias))
        mujoco.mj_step(m, d, nstep=n_sub)
        xs[k], base[k] = x, d.qpos[:3]
    stable = bool(np.all(np.isfinite(xs)) and np.all(np.isfinite(base))
                  and abs(d.time - t0 - periods * n_sub * m.opt.timestep) < 1e-6)
    return xs, base, stable


def gait_phases(span=1.0):
    return np.linspace(0.25, 2.5, GAIT_PHASES if span >= 1.0 else 4)      # as hexapod_step_study.main


def _sine_ctrl(spec, m, nstep, h, amplitude, frequency, phase):
    """(nstep, nu) ctrl of our `sine` controller, u_i = amplitude sin(2 pi f t + i phase), t held
    over each CONTROL_PERIOD."""
    from taichi_so import mjcf
    held = np.floor(h * np.arange(nstep) / CONTROL_PERIOD + 1e-9) * CONTROL_PERIOD
    u = amplitude * np.sin(2 * np.pi * frequency * held[:, None] + phase * np.arange(m.nu)[None, :])
    return mjcf.command_to_ctrl(spec, u)


def _rollout(m, ctrl):
    """envs = ctrl.shape[0] runs from the start keyframe: (states (envs, nstep, nstate), stable, s per env-step)."""
    mujoco, rollout = _mujoco()
    d = mujoco.MjData(m)
    t0 = time.perf_counter()
    states, _ = rollout.rollout(m, d, np.tile(start_state(m), (len(ctrl), 1)), ctrl, nstep=ctrl.shape[1])
    per_step = (time.perf_counter() - t0) / (ctrl.shape[0] * ctrl.shape[1])
    stable = bool(np.all(np.isfinite(states)) and np.all(np.diff(states[:, :, 0], axis=1) > 0))
    return states, stable, per_step


def _run_one(m, ctrl):
    """One env from the start keyframe: (states (nstep, nstate), stable, wall seconds per step)."""
    s, stable, per_step = _rollout(m, ctrl[None])
    return s[0], stable and s[0, 0, 0] > 0, per_step


def gait_heights(h, phases, seconds, start=2.0, threads=2, sample=0.1, params=None):
    """Mean trunk height of each hexapod gait (one env per phase step: our `sine` command,
    amplitude 0.3, 0.5 Hz, held over each control period), sampled every `sample` s after
    `start` s as benchmarks/hexapod_step_study.py samples ours; MuJoCo at step h, from the start
    keyframe (params: more body / run parameters of the export). The rollout runs one sample
    interval per call (its solver warm start restarts there, at every step alike). Returns
    (heights, wall seconds, envs that went unstable)."""
    mujoco, rollout = _mujoco()
    _, _, spec = _describe("hexapod")
    m = model("hexapod", h, **(params or {}))
    per = int(round(sample / h))
    n_samples = int(round(seconds / sample))
    ctrl = np.stack([_sine_ctrl(spec, m, per * n_samples, h, 0.3, 0.5, ph) for ph in phases])
    datas = [mujoco.MjData(m) for _ in range(max(1, threads))]
    state = np.tile(start_state(m), (len(phases), 1))
    z, ok = [], np.ones(len(phases), bool)
    t0 = time.perf_counter()
    with rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        for k in range(n_samples):
            c = np.ascontiguousarray(ctrl[:, k * per:(k + 1) * per])
            out, _ = pool.rollout(m, datas, state, c, nstep=per)
            ok &= np.all(np.isfinite(out), axis=(1, 2)) & np.all(np.diff(out[:, :, 0], axis=1) > 0, axis=1)
            state = np.ascontiguousarray(out[:, -1, :])
            if (k + 1) * sample > start + 1e-9:
                z.append(state[:, 1 + 2].copy())
    return np.mean(z, axis=0), time.perf_counter() - t0, int((~ok).sum())


def circle_radius(xy):
    """Least-squares (Kasa) circle through the points xy (n, 2)."""
    A = np.column_stack([xy[:, 0], xy[:, 1], np.ones(len(xy))])
    a, b, c = np.linalg.lstsq(A, (xy ** 2).sum(axis=1), rcond=None)[0]
    return float(np.sqrt(max(0.0, c + a * a / 4 + b * b / 4)))


def _twowheeled(h, span):
    from taichi_so.controllers import SO2
    so2 = {k: v.default for k, v in SO2.PARAMS.items()}    # the test's controller at its defaults
    _, p, spec = _describe("twowheeled")
    m = model("twowheeled", h)
    a, rho = so2["alpha"], so2["rho"]
    C = rho * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    t0 = time.perf_counter()
    _, base, stable = closed_loop(m, spec, C, so2["h0"], so2["s4avg"], 0.0, 40.0 * span, p["dt"])
    cost = (time.perf_counter() - t0) / (40.0 * span / h)
    return dict(radius=circle_radius(base[len(base) // 2:, :2])), stable, cost


def _hexapod(h, span):
    _, _, spec = _describe("hexapod")
    m = model("hexapod", h, gravity=-6.0)
    nstep = int(round(6.0 * span / h))
    from taichi_so import mjcf
    s, stable, cost = _rollout(m, np.tile(mjcf.start_ctrl(spec), (1, nstep, 1)))
    mujoco, _ = _mujoco()
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, s[0, -1], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    feet, bottoms = [], []
    for i, (seg, _, r, _) in enumerate(spec.contacts):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"contact{i}")
        bottoms.append(d.geom_xpos[g][2] - r)
        feet.append(spec.segments[seg].name.startswith("tarsus"))
    feet, bottoms = np.array(feet), np.array(bottoms)
    out = dict(stand=float(s[0, -1, 1 + 2]), feet_loaded=int((bottoms[feet] < 0).sum()),
               others_clear=float(bottoms[~feet].min()))
    heights, _, unstable = gait_heights(h, gait_phases(span), 10.0 * span, 2.0 * span)
    out["gaits"] = heights.tolist()
    return out, stable and unstable == 0, cost


def _humanoid(h, span):
    _, p, spec = _describe("humanoid")
    m = model("humanoid", h)
    n, dt = len(spec.sensors), p["dt"]
    t0 = time.perf_counter()
    _, hang, ok0 = closed_loop(m, spec, np.zeros((n, n)), 0.0, 1.0, 0.0, 40.0 * span, dt)
    cost = (time.perf_counter() - t0) / (40.0 * span / h)
    x, _, ok1 = closed_loop(m, spec, BRAITENBERG["c"] * np.eye(n), 0.0, BRAITENBERG["s4avg"],
                            BRAITENBERG["noise"], 40.0 * span, dt, seed=3)
    from taichi_so.figures import _modes
    amp, acf, period = (float(v[0]) for v in _modes.periodicity(x[len(x) // 2:, None, :], dt))   # the last 20 of 40 s
    return dict(hang=float(hang[-len(hang) // 8:, 2].mean()), amp=amp, acf=acf, period=period), ok0 and ok1, cost


def metric(body, h, span=1.0):
    """({metric: value}, stable, wall seconds per physics step of one env) at step h (module
    docstring); span < 1 shortens every run by that factor (--quick: a smoke test of the code)."""
    return {"twowheeled": _twowheeled, "hexapod": _hexapod, "humanoid": _humanoid}[body](h, span)


def agreement(body, got, ref):
    """(agrees, {metric: error}) of a candidate's metrics against the reference's, with the
    tolerances of tests/test_convergence.py (module docstring). A behaviour that the reference
    run itself does not show (the hexapod not on six feet, the Braitenberg man not running) cannot
    choose a step: its checks are left out and the errors say "not shown by the reference"."""
    err = {}
    if body == "twowheeled":
        err["radius"] = abs(got["radius"] - ref["radius"]) / abs(ref["radius"])
        return err["radius"] <= 0.005, err
    if body == "hexapod":
        ok = True
        if ref["feet_loaded"] == 6 and ref["others_clear"] > 0.05:
            ok = got["feet_loaded"] == 6 and got["others_clear"] > 0.05
        else:
            err["feet"] = "not shown by the reference"
        err["stand"] = abs(got["stand"] - ref["stand"])
        ok = ok and err["stand"] <= 2e-3
        keep = np.asarray(ref["reproducible"], bool)
        if keep.any():
            e = (np.asarray(got["gaits"]) - np.asarray(ref["gaits"]))[keep]
            err["gaits_rms"] = float(np.sqrt((e ** 2).mean()))
            ok = ok and err["gaits_rms"] <= study.TOLERANCE
        else:
            err["gaits"] = "no reproducible gait"
        return ok, err
    err["hang"] = abs(got["hang"] - ref["hang"])
    err["amp"] = abs(got["amp"] - ref["amp"]) / ref["amp"]
    ok = err["hang"] <= 1e-3 and err["amp"] <= 0.15
    if ref["acf"] > 0.8:
        err["period"] = abs(got["period"] - ref["period"]) / ref["period"]
        ok = ok and got["acf"] > 0.8 and err["period"] <= 0.05
    else:
        err["running"] = "not shown by the reference"
    return ok, err


def driven(body, h, seconds):
    """(final base height, stable) of one env under the benchmark command for `seconds`."""
    m = model(body, h)
    s, stable, _ = _run_one(m, bench_controls(body, m, max(1, int(round(seconds / h))), h))
    return float(s[-1, 3]), stable


def choose_step(body, seconds, span=1.0):
    ref, ref_ok, cost = metric(body, REF_STEP, span)
    if body == "hexapod":       # which gaits are reproducible: their heights at three references
        refs = [ref["gaits"]] + [gait_heights(hr, gait_phases(span), 10.0 * span, 2.0 * span)[0].tolist()
                                 for hr in study.REFERENCES if hr != REF_STEP]
        ref["gait_spread"] = (np.max(refs, 0) - np.min(refs, 0)).tolist()
        ref["reproducible"] = [bool(x <= study.REPRODUCIBLE) for x in ref["gait_spread"]]
    per_step, chosen, ok_so_far = {}, None, ref_ok
    costs = {REF_STEP: cost}
    for h in STEPS:
        values, stable, costs[h] = metric(body, h, span)
        agrees, err = agreement(body, values, ref) if stable else (False, {})
        agrees = bool(agrees)
        z_driven, driven_ok = driven(body, h, seconds)
        ok_so_far = ok_so_far and agrees and driven_ok
        per_step[f"{h * 1e3:g} ms"] = dict(step=h, values=values, errors=err, stable=stable, agrees=agrees,
                                           driven_height=z_driven, driven_stable=driven_ok)
        if ok_so_far:
            chosen = h
    return dict(reference_step=REF_STEP, reference_values=ref, reference_stable=ref_ok, per_step=per_step,
                chosen_step=chosen, step_cost_s=costs[chosen or REF_STEP])


def _cpu():
    """(CPU seconds of this process, busy CPU seconds of the machine or None): step_rate's."""
    from step_rate import cpu_seconds
    return cpu_seconds()


def throughput(body, h, envs, seconds, threads, max_steps=None):
    mujoco, rollout = _mujoco()
    m = model(body, h)
    nstep = int(round(seconds / h))
    if max_steps is not None:
        nstep = max(1, min(nstep, int(max_steps)))
    datas = [mujoco.MjData(m) for _ in range(max(1, threads))]
    state = np.tile(start_state(m), (envs, 1))
    chunk = max(1, min(nstep, MAX_CHUNK_DOUBLES // (envs * max(state.shape[1], m.nu))))
    ctrl = bench_controls(body, m, nstep, h)
    wall, done, stable = 0.0, 0, True
    cpu, busy = 0.0, 0.0
    with rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        while done < nstep:
            n = min(chunk, nstep - done)
            c = np.ascontiguousarray(np.broadcast_to(ctrl[done:done + n], (envs, n, m.nu)))
            own0, mach0 = _cpu()
            t0 = time.perf_counter()
            out, _ = pool.rollout(m, datas, state, c, nstep=n)
            wall += time.perf_counter() - t0
            own1, mach1 = _cpu()
            cpu += own1 - own0
            busy = None if mach0 is None or busy is None else busy + mach1 - mach0
            stable = stable and bool(np.all(np.isfinite(out)) and np.all(np.diff(out[:, :, 0], axis=1) > 0))
            state = np.ascontiguousarray(out[:, -1, :])
            done += n
    sim_seconds = nstep * h
    others = None if busy is None else max(0.0, (busy - cpu) / wall)
    cores = os.cpu_count() or 1
    return dict(envs=envs, step=h, steps=nstep, sim_seconds=sim_seconds, wall_seconds=wall,
                env_steps_per_s=envs * nstep / wall, rtf=envs * sim_seconds / wall,
                rtf_per_env=sim_seconds / wall, stable=stable, cpu_per_wall=cpu / wall, others=others,
                contended=others is not None and others > cores - max(1, threads) + BUSY)


def mujoco_rows(threads=2, quick=False) -> list[dict]:
    """One row per body: the chosen MuJoCo step (with the metric at every step) and the rollout
    throughput at it (see the module docstring). MuJoCo's warnings (the unstable candidate
    steps) are counted per row instead of printed and logged to MUJOCO_LOG.TXT."""
    mujoco, _ = _mujoco()
    warnings = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    try:
        return _rows(threads, quick, warnings)
    finally:
        mujoco.set_mju_user_warning(previous)


def _rows(threads, quick, warnings):
    mujoco, _ = _mujoco()
    rows = []
    q = 1 if quick else 0
    for body, cfg in BODIES.items():
        n_warn = len(warnings)
        t0 = time.perf_counter()
        envs, seconds = cfg["envs"][q], cfg["seconds"][q]
        search = choose_step(body, seconds, QUICK_SPAN if quick else 1.0)
        search["mujoco_warnings"] = len(warnings) - n_warn
        h = search["chosen_step"] or REF_STEP
        n_warn = len(warnings)
        cap = WALL_CAP[q] * max(1, threads) / (envs * search["step_cost_s"])
        tp = throughput(body, h, envs, seconds, threads, max_steps=cap)
        rows.append(dict(engine="mujoco", mujoco_version=mujoco.__version__, body=body, threads=threads,
                         quick=bool(quick), contact_impedance=cfg["impedance"], step_search=search,
                         step_fallback=search["chosen_step"] is None, **tp,
                         rollout_warnings=len(warnings) - n_warn, total_seconds=time.perf_counter() - t0))
    return rows


def plain(o):
    """json.dumps default: numpy scalars and arrays as Python numbers and lists."""
    if isinstance(o, (np.generic, np.ndarray)):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _fmt_values(values):
    def f(v):
        if isinstance(v, list):
            return "[" + " ".join(f"{x:.3f}" if isinstance(x, float) else str(int(x)) for x in v) + "]"
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    return ", ".join(f"{k} {f(v)}" for k, v in values.items())


def print_table(rows):
    print(f"{'body':<11} {'step':>7} {'envs':>5} {'sim s':>6} {'env-steps/s':>12} {'RTF':>9} {'RTF/env':>8} "
          f"{'wall s':>7} {'others':>6}")
    for r in rows:
        step = f"{r['step'] * 1e3:g} ms" + ("!" if r["step_fallback"] else "")
        others = "-" if r["others"] is None else f"{r['others']:.2f}" + ("!" if r["contended"] else "")
        print(f"{r['body']:<11} {step:>7} {r['envs']:>5} {r['sim_seconds']:>6.3g} {r['env_steps_per_s']:>12.4g} "
              f"{r['rtf']:>9.4g} {r['rtf_per_env']:>8.3g} {r['wall_seconds']:>7.2f} {others:>6}"
              + ("" if r["stable"] else "  UNSTABLE"))
    print("! after the step: no candidate passed, the reference step used; ! after others: other processes used the cores "
          "(rate is a lower bound)")


def print_search(rows):
    print("MuJoCo's step search: the behaviour metrics of tests/test_convergence.py against MuJoCo at 0.05 ms")
    for r in rows:
        s = r["step_search"]
        print(f"{r['body']}  0.05 ms: {_fmt_values(s['reference_values'])}")
        for name, v in s["per_step"].items():
            verdict = ("agrees" if v["agrees"] else "DIFFERS") if v["stable"] else "UNSTABLE"
            drive = "" if v["driven_stable"] else ", unstable under the benchmark command"
            print(f"  {name:>7}: {verdict}{drive}; {_fmt_values(v['values'])}")
            if v["errors"]:
                print(f"           errors: {_fmt_values(v['errors'])}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=None, help="write the rows as JSON here")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = mujoco_rows(args.threads, args.quick)
    print_table(rows)
    print()
    print_search(rows)
    print(f"total {time.perf_counter() - t0:.1f} s")
    if args.out:
        tmp = args.out + ".tmp"
        with open(tmp, "w") as fh:
            json.dump(rows, fh, indent=1, default=plain)
        os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
