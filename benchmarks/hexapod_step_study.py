"""How the HEXAPOD's gaits depend on the physics step: an ensemble of gentle periodic gaits, the
mean trunk height of each, at several steps against three fine references (docs/physics.md,
"The hexapod's step").

The gaits are those of tests/test_convergence.py (sine command, amplitude 0.3, 0.5 Hz, gravity
-9.81, dt 0.01, the trunk height averaged from 2 s to 10 s, one sample per 0.1 s), with 16 phase
steps from 0.25 to 2.5 rad instead of three. The robot is multistable under these commands (it
crouches on its ankles or stands on its feet), so one gait's mean height can jump by centimetres
under a change that is tiny on the scale of the physics. The script therefore separates:
  reproducible gaits  those whose mean heights at the three references (0.025, 0.05, 0.1 ms)
                      lie within REPRODUCIBLE (3 mm, a third of the test's 1 cm tolerance);
                      only for them is "agrees with the reference" a meaningful question
  per step            the ensemble mean height minus the 0.05 ms one; over the reproducible
                      gaits the mean signed error (bias), the RMS error, the median absolute
                      error and how many lie within TOLERANCE (1 cm) of the 0.05 ms reference.
                      A few gaits that change basin at some step (by centimetres, at 0.25 ms
                      too) dominate the RMS; the median shows the step error of the others
With --settled T every run, references included, continues from the state that the 0.05 ms
run has T seconds after the drop, instead of starting at the drop. The drop (the trunk lands
on the ground at about 0.3 s and the robot pushes itself up) is where most gaits' references
part, so this protocol asks how the gait itself depends on the step.

    python benchmarks/hexapod_step_study.py               # -> benchmarks/out/hexapod_step_study.json
    python benchmarks/hexapod_step_study.py --quick       # 4 gaits, 2 s, two steps (smoke test)
    python benchmarks/hexapod_step_study.py --gaits 128 --settled 2 --out y.json   # the gait without the drop
    python benchmarks/hexapod_step_study.py --params '{"momentum_projection": 0}' --out x.json
    python benchmarks/hexapod_step_study.py --engine mujoco --out x.json   # the MJCF export in MuJoCo
"""
from __future__ import annotations

import argparse
import datetime
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "out" / "hexapod_step_study.json"
REFERENCES = (2.5e-5, 5e-5, 1e-4)
REFERENCE = 5e-5
STEPS = (2.5e-4, 5e-4, 1e-3, 2e-3, 2.5e-3, 1 / 300, 5e-3, 1e-2)
REPRODUCIBLE = 0.003
TOLERANCE = 0.01
DT, EVERY = 0.01, 10          # control period [s]; one recorded row per EVERY control steps


def _gaits(h, phases, params):
    import taichi_so as ts
    p = dict(amplitude=0.3, frequency=0.5, phase=phases, dt=DT, substeps=int(round(DT / h)), **(params or {}))
    return ts.Simulation("hexapod", envs=len(phases), controller="sine", params=p)


def settled_state(phases, settled, params=None):
    """The gaits' state `settled` seconds after the drop, run at the REFERENCE step: the shared
    start of the settled protocol (--settled)."""
    sim = _gaits(REFERENCE, phases, params)
    sim.run(seconds=settled, record=())
    return sim.snapshot()


def gait_heights(h, phases, seconds, start=2.0, params=None, state=None, t0=0.0):
    """Mean trunk height of each gait (one env per phase step) at physics step h, from the drop,
    or (state, t0) continuing from the state the gaits had at t0 seconds."""
    sim = _gaits(h, phases, params)
    if state is not None:
        sim.restore(state)
    t = time.perf_counter()
    out = sim.run(seconds=seconds - t0, record=("base",), record_every=EVERY)
    wall = time.perf_counter() - t
    z = out["base_pos"][int(round((start - t0) / (EVERY * DT))):, :, 2]
    return z.mean(0), wall, len(sim.diverged)


def mujoco_gait_heights(h, phases, seconds, start=2.0, params=None):
    """The same gaits of the MJCF export in MuJoCo (benchmarks/mujoco_rollout.py gait_heights, 2 threads)."""
    import sys
    sys.path.insert(0, str(HERE))
    import mujoco_rollout
    return mujoco_rollout.gait_heights(h, phases, seconds, start, threads=2, params=params)


ENGINES = {"taichi-so": gait_heights, "mujoco": mujoco_gait_heights}


def study(phases, seconds, steps, references, start, params=None, engine="taichi-so", settled=0.0):
    """({step: row}, the references' spread per gait, the reproducible-gait mask, the table of
    errors per step against REFERENCE). settled > 0: every run continues from the REFERENCE
    run's state at that time (settled_state) instead of starting at the drop."""
    rows = {}
    more = dict(state=settled_state(phases, settled, params), t0=settled) if settled > 0 else {}
    for h in sorted(set(references) | set(steps)):
        z, wall, diverged = ENGINES[engine](h, phases, seconds, start, params, **more)
        rows[h] = dict(step=h, heights=z.tolist(), wall_seconds=wall, diverged=diverged)
        print(f"  {h * 1e3:7.3f} ms  {wall:6.1f} s  " + " ".join(f"{x:.3f}" for x in z), flush=True)
    ref = np.array(rows[REFERENCE]["heights"])
    refs = np.array([rows[h]["heights"] for h in references])
    spread = refs.max(0) - refs.min(0)
    keep = spread <= REPRODUCIBLE
    table = []
    for h in steps:
        err = np.array(rows[h]["heights"]) - ref
        e = err[keep]
        table.append(dict(step=h, ensemble_offset=float(err.mean()), bias=float(e.mean()) if e.size else None,
                          rms=float(np.sqrt((e ** 2).mean())) if e.size else None,
                          median=float(np.median(np.abs(e))) if e.size else None,
                          within=int((np.abs(e) <= TOLERANCE).sum()), worst=float(np.abs(e).max()) if e.size else None))
    return rows, spread, keep, table


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="4 gaits, 2 s, references 0.05/0.1 ms and steps 1/2 ms")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--gaits", type=int, default=16, help="number of phase steps from 0.25 to 2.5 rad [16]")
    ap.add_argument("--steps", type=float, nargs="+", default=None, help="physics steps to compare [s] (default: 0.25 ms .. 10 ms)")
    ap.add_argument("--engine", choices=sorted(ENGINES), default="taichi-so",
                    help="whose physics: ours, or MuJoCo's on the MJCF export (needs the test extra)")
    ap.add_argument("--settled", type=float, default=0.0,
                    help="continue every step from the 0.05 ms run's state at this time [s] instead of from the drop "
                         "(a multiple of 0.1 s, at most the averaging start) [0: from the drop]")
    ap.add_argument("--params", type=json.loads, default={}, help='more run parameters as JSON, e.g. \'{"momentum_projection": 0}\'')
    a = ap.parse_args(argv)
    if a.quick:
        phases, seconds, start = np.linspace(0.25, 2.5, 4), 2.0, 1.0
        references, steps = (5e-5, 1e-4), (1e-3, 2e-3)
    else:
        phases, seconds, start, references, steps = np.linspace(0.25, 2.5, a.gaits), 10.0, 2.0, REFERENCES, STEPS
        if a.steps:
            steps = tuple(a.steps)
    if a.gaits < 1:
        ap.error(f"--gaits must be at least 1, got {a.gaits}")
    for h in steps:
        if not (h > 0 and abs(DT / h - round(DT / h)) < 1e-9 * DT / h):
            ap.error(f"--steps: each step must divide the control period {DT:g} s (0.01 / n), got {h:g}")
    if not isinstance(a.params, dict):
        ap.error(f"--params must be a JSON object of run parameters, got {a.params!r}")
    for k in ("dt", "substeps", "amplitude", "frequency", "phase"):
        if k in a.params:
            ap.error(f"--params: '{k}' is set by the study (the step by --steps, the gait by its definition)")
    settled_rows = a.settled / (EVERY * DT)
    if a.settled and not (0 < a.settled <= start and abs(settled_rows - round(settled_rows)) < 1e-9):
        ap.error(f"--settled must be a multiple of {EVERY * DT:g} s in (0, {start:g}] (the averaging start), got {a.settled:g}")
    if a.settled and a.engine != "taichi-so":
        ap.error("--settled is for --engine taichi-so only")
    if a.engine == "mujoco":
        try:
            import mujoco  # noqa: F401
        except ImportError:
            ap.error("--engine mujoco needs MuJoCo: pip install -e '.[test]'")
    print(f"HEXAPOD ({a.engine}), {len(phases)} gaits (phase steps {phases[0]:g}..{phases[-1]:g} rad), mean trunk height "
          f"[m] from {start:g} s to {seconds:g} s, per physics step"
          + (f", continuing from the {REFERENCE * 1e3:g} ms run's state at {a.settled:g} s:" if a.settled else ", from the drop:"))
    from taichi_so.errors import ParamError
    try:
        rows, spread, keep, table = study(phases, seconds, steps, references, start, a.params, a.engine, a.settled)
    except ParamError as err:
        ap.error(str(err))
    print(f"\nreproducible gaits (references within {REPRODUCIBLE * 1e3:g} mm): {int(keep.sum())} of {len(phases)}: "
          + ", ".join(f"{p:.2f}" for p in phases[keep]) + " rad")
    print(f"references' spread per gait [mm]: " + " ".join(f"{s * 1e3:.1f}" for s in spread))
    print(f"\n| step | ensemble mean - 0.05 ms [mm] | reproducible gaits: bias [mm] | RMS [mm] | median [mm] | worst [mm] | "
          f"within {TOLERANCE * 1e2:g} cm |")
    print("|---|---|---|---|---|---|---|")
    n = int(keep.sum())
    for r in table:
        f = (lambda x, sign="+": "" if x is None else f"{x * 1e3:{sign}.1f}")
        print(f"| {r['step'] * 1e3:.3g} ms | {f(r['ensemble_offset'])} | {f(r['bias'])} | {f(r['rms'], '')} | "
              f"{f(r['median'], '')} | {f(r['worst'], '')} | {r['within']} of {n} |")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(date=datetime.date.today().isoformat(), engine=a.engine, phases=phases.tolist(), seconds=seconds,
                                   references=list(references), reference=REFERENCE, reproducible=REPRODUCIBLE,
                                   tolerance=TOLERANCE, params=a.params, settled=a.settled, spread=spread.tolist(), reproducible_gaits=keep.tolist(),
                                   rows=list(rows.values()), table=table), indent=1))
    tmp.replace(a.out)
    print(f"\nwrote {a.out}")


if __name__ == "__main__":
    main()
