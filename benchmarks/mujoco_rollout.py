"""The MuJoCo side of benchmarks/vs_mujoco.py (imported by it; runs alone too): our bodies exported by taichi_so.mjcf and run with
MuJoCo's batched rollout (mujoco.rollout), on CPU threads.

What it measures, per body (`mujoco_rows(threads, quick)`):
  1. The time step. MuJoCo is run alone (one env) at 0.25 ms (the reference) and at each
     candidate step 0.5, 1, 2, 5, 10 ms, and a behaviour metric is compared with the reference:
       twowheeled  circle radius of the trunk's xy path during the last 5 of 10 s, command
                   u = (0.6, 0.3) (left, right wheel: rates 0.6 and 0.3 x motor_speed); within 2 %
       hexapod     trunk height 3 s after the drop (start keyframe, command u = 0: hold the
                   q = 0 pose); within 5 mm
       humanoid    thorax height after 5 s hanging on its bungee (start keyframe, command u = 0:
                   every servo at the middle of its range); within 5 mm
     Each candidate is also run for the rollout's length under the benchmark command (below)
     and must stay stable there (no NaN, no automatic reset, seen as the time not advancing);
     its final base height ("driven") is listed too. The chosen step is the largest candidate
     that, like every smaller candidate, agrees with the reference within the tolerance and is
     stable in both runs. Each row lists the metric at every step. If no candidate passes, the
     rollout uses the reference step and the row says so (step_fallback).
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

REF_STEP = 0.00025
STEPS = (0.0005, 0.001, 0.002, 0.005, 0.01)
CONTROL_PERIOD = 0.01             # taichi-so's default dt: the sine command is held over it
SINE_AMPLITUDE, SINE_FREQUENCY = 0.5, 1.0
CIRCLE_COMMAND = (0.6, 0.3)
MAX_CHUNK_DOUBLES = 20_000_000    # state output of one rollout call (160 MB)
BUSY = 0.25

BODIES = {
    # envs (full, quick); rollout seconds (full, quick), cut to fit WALL_CAP; metric run length;
    # tolerance; contact impedance of the export (see the module docstring)
    "twowheeled": dict(envs=(1024, 64), seconds=(10.0, 1.0), metric_seconds=10.0, tol=0.02, kind="relative",
                       impedance=0.01),
    "humanoid": dict(envs=(64, 16), seconds=(10.0, 1.0), metric_seconds=5.0, tol=0.005, kind="absolute",
                     impedance=0.9),
    "hexapod": dict(envs=(64, 16), seconds=(10.0, 1.0), metric_seconds=3.0, tol=0.005, kind="absolute",
                    impedance=0.9),
}
WALL_CAP = (40.0, 3.0)            # estimated rollout wall seconds per body (full, quick) at most


def _mujoco():
    import mujoco
    from mujoco import rollout
    return mujoco, rollout


def _spec(body):
    from taichi_so import mjcf
    return mjcf.describe(body)[2]


def model(body, h):
    mujoco, _ = _mujoco()
    from taichi_so import mjcf
    xml = mjcf.export(body, {"dt": h, "substeps": 1}, contact_impedance=BODIES[body]["impedance"])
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
    spec = _spec(body)
    if body == "twowheeled":
        return np.tile(mjcf.command_to_ctrl(spec, np.array(CIRCLE_COMMAND)), (nstep, 1))
    held = np.floor(h * np.arange(nstep) / CONTROL_PERIOD + 1e-9) * CONTROL_PERIOD
    u = SINE_AMPLITUDE * np.sin(2 * np.pi * SINE_FREQUENCY * held)
    return mjcf.command_to_ctrl(spec, np.repeat(u[:, None], m.nu, axis=1))


def metric_controls(body, m, nstep):
    """(nstep, nu) ctrl of the metric runs: the circle command, or u = 0 (the keyframe's ctrl)."""
    from taichi_so import mjcf
    spec = _spec(body)
    if body == "twowheeled":
        return np.tile(mjcf.command_to_ctrl(spec, np.array(CIRCLE_COMMAND)), (nstep, 1))
    return np.tile(mjcf.start_ctrl(spec), (nstep, 1))


def circle_radius(xy):
    """Least-squares (Kasa) circle through the points xy (n, 2)."""
    A = np.column_stack([xy[:, 0], xy[:, 1], np.ones(len(xy))])
    a, b, c = np.linalg.lstsq(A, (xy ** 2).sum(axis=1), rcond=None)[0]
    return float(np.sqrt(max(0.0, c + a * a / 4 + b * b / 4)))


def _run_one(m, ctrl):
    """One env from the start keyframe: (states (nstep, nstate), stable, wall seconds per step)."""
    mujoco, rollout = _mujoco()
    d = mujoco.MjData(m)
    t0 = time.perf_counter()
    states, _ = rollout.rollout(m, d, start_state(m)[None], ctrl[None], nstep=len(ctrl))
    per_step = (time.perf_counter() - t0) / len(ctrl)
    s = states[0]
    stable = bool(np.all(np.isfinite(s)) and np.all(np.diff(s[:, 0]) > 0) and s[0, 0] > 0)
    return s, stable, per_step


def metric(body, h):
    """(metric value, stable, wall seconds per step) of one env at step h (module docstring)."""
    m = model(body, h)
    cfg = BODIES[body]
    s, stable, per_step = _run_one(m, metric_controls(body, m, int(round(cfg["metric_seconds"] / h))))
    qpos = s[:, 1:1 + m.nq]
    if body == "twowheeled":
        last = s[:, 0] >= cfg["metric_seconds"] - 5.0 - 1e-9
        return circle_radius(qpos[last, :2]), stable, per_step
    return float(qpos[-1, 2]), stable, per_step        # the base (trunk / thorax) origin height


def driven(body, h, seconds):
    """(final base height, stable) of one env under the benchmark command for `seconds`."""
    m = model(body, h)
    s, stable, _ = _run_one(m, bench_controls(body, m, max(1, int(round(seconds / h))), h))
    return float(s[-1, 3]), stable


def choose_step(body, seconds):
    cfg = BODIES[body]
    ref, ref_ok, cost = metric(body, REF_STEP)
    per_step, chosen, ok_so_far = {}, None, ref_ok
    costs = {REF_STEP: cost}
    for h in STEPS:
        value, stable, costs[h] = metric(body, h)
        err = abs(value - ref) / abs(ref) if cfg["kind"] == "relative" else abs(value - ref)
        z_driven, driven_ok = driven(body, h, seconds)
        agrees = stable and err <= cfg["tol"]
        ok_so_far = ok_so_far and agrees and driven_ok
        per_step[f"{h * 1e3:g} ms"] = dict(step=h, value=value, error=err, stable=stable, agrees=agrees,
                                           driven_height=z_driven, driven_stable=driven_ok)
        if ok_so_far:
            chosen = h
    return dict(reference_step=REF_STEP, reference_value=ref, reference_stable=ref_ok, tolerance=cfg["tol"],
                tolerance_kind=cfg["kind"], per_step=per_step, chosen_step=chosen,
                step_cost_s=costs[chosen or REF_STEP])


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
        search = choose_step(body, seconds)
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


def print_table(rows):
    print(f"{'body':<11} {'step':>7} {'at 0.25 ms':>10}  {'metric at 0.5, 1, 2, 5, 10 ms':<46} {'envs':>5} "
          f"{'sim s':>6} {'env-steps/s':>12} {'RTF':>9} {'RTF/env':>8} {'wall s':>7} {'others':>6}")
    for r in rows:
        s = r["step_search"]
        per = " ".join(f"{v['value']:.4f}{'' if v['agrees'] and v['driven_stable'] else '*'}"
                       if v["stable"] else "unstable" for v in s["per_step"].values())
        step = f"{r['step'] * 1e3:g} ms" + ("!" if r["step_fallback"] else "")
        others = "-" if r["others"] is None else f"{r['others']:.2f}" + ("!" if r["contended"] else "")
        print(f"{r['body']:<11} {step:>7} {s['reference_value']:>10.4f}  {per:<46} {r['envs']:>5} "
              f"{r['sim_seconds']:>6.3g} {r['env_steps_per_s']:>12.4g} {r['rtf']:>9.4g} {r['rtf_per_env']:>8.3g} "
              f"{r['wall_seconds']:>7.2f} {others:>6}" + ("" if r["stable"] else "  UNSTABLE"))
    print("metric: twowheeled circle radius [m] (tolerance 2 %), hexapod trunk / humanoid thorax height [m] "
          "(5 mm); * = disagrees with 0.25 ms or unstable under the benchmark command; ! after the step: no "
          "candidate passed, 0.25 ms used; ! after others: other processes used the cores (rate is a lower bound)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=None, help="write the rows as JSON here")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = mujoco_rows(args.threads, args.quick)
    print_table(rows)
    print(f"total {time.perf_counter() - t0:.1f} s")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
