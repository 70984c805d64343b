"""The HEXAPOD's default physics step, chosen by the settled gait check (issue 30 §1).

The criterion, fixed in the issue before any of these runs and written here before they ran:
  1. the convergence test's three gaits (tests/test_convergence.py: sine, amplitude 0.3, 0.5 Hz,
     phase steps 0.5, 1, 2 rad), continued from the 0.05 ms run's state 2 s after the drop,
     each within GAIT_TOL = 1 cm of the 0.05 ms reference (mean trunk height over 8 s);
  2. on the 128-gait settled study (benchmarks/hexapod_step_study.py --gaits 128 --settled 2,
     its JSON given by --study), over the reproducible gaits (references within 3 mm), the
     median absolute error at most MEDIAN_MAX = 3 mm and at least WITHIN_MIN = 75 % of them
     within 1 cm;
  3. the drop (gravity -6, zero command, 6 s) still stands within STAND_TOL = 2 mm of the
     reference with all six feet loaded and nothing else touching.
The largest of STEPS (2, 2.5, 3.33, 5 ms) that passes all three becomes RUN_DEFAULTS. The check
from the drop (the same three gaits from t = 0) is reported, not judged: its references part by
2 cm (docs/physics.md, "The hexapod's step").

The metrics are the convergence test's own (tests/test_convergence.py's hexapod_metrics, imported).

    python benchmarks/hexapod_step_study.py --gaits 128 --settled 2 --steps 2e-3 2.5e-3 0.003333333333333333 5e-3 --out S.json
    python benchmarks/hexapod_step_choice.py --study S.json        # -> benchmarks/out/hexapod_step_choice.json
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

STEPS = (2e-3, 2.5e-3, 1 / 300, 5e-3)
REFERENCE = 5e-5
GAIT_TOL, STAND_TOL, MEDIAN_MAX, WITHIN_MIN = 0.01, 2e-3, 3e-3, 0.75


def study_rows(path):
    """{step: (median, within, reproducible count)} from a hexapod_step_study JSON (settled)."""
    d = json.loads(Path(path).read_text())
    if not d.get("settled"):
        raise SystemExit(f"hexapod_step_choice: --study {path} is not a settled study (run it with --settled 2)")
    n = int(np.sum(d["reproducible_gaits"]))
    return {round(r["step"], 9): (r["median"], r["within"], n) for r in d["table"]}, len(d["phases"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", required=True, help="the 128-gait settled study's JSON (hexapod_step_study.py --settled 2)")
    ap.add_argument("--out", type=Path, default=HERE / "out" / "hexapod_step_choice.json")
    a = ap.parse_args(argv)
    study, gaits = study_rows(a.study)
    missing = [h for h in STEPS if round(h, 9) not in study]
    if missing:
        raise SystemExit(f"hexapod_step_choice: --study lacks the steps {', '.join(f'{h * 1e3:.3g} ms' for h in missing)}")
    from test_convergence import hexapod_metrics

    ref = hexapod_metrics(REFERENCE)
    rows = []
    for h in STEPS:
        m = hexapod_metrics(h)
        settled = np.abs(m["settled_gait_height"] - ref["settled_gait_height"])
        drop_gaits = np.abs(m["gait_height"] - ref["gait_height"])
        stand = abs(m["stand"] - ref["stand"])
        median, within, n = study[round(h, 9)]
        ok = dict(settled=bool(settled.max() <= GAIT_TOL), study=bool(median <= MEDIAN_MAX and within >= WITHIN_MIN * n),
                  drop=bool(stand <= STAND_TOL and m["feet_loaded"] == 6 and m["others_clear"] > 0.05))
        rows.append(dict(step=h, settled_mm=(settled * 1e3).tolist(), drop_gaits_mm=(drop_gaits * 1e3).tolist(),
                         stand_mm=stand * 1e3, feet_loaded=m["feet_loaded"], study_median_mm=median * 1e3,
                         study_within=within, reproducible=n, passes=ok, chosen_ok=all(ok.values())))
    passing = [r["step"] for r in rows if r["chosen_ok"]]
    chosen = max(passing) if passing else None
    print(f"HEXAPOD step by the settled check (reference {REFERENCE * 1e3:g} ms; study: {gaits} gaits)")
    print("| step | 3 gaits settled [mm] (≤ 10) | study median [mm] (≤ 3) | study within 1 cm (≥ 75 %) | drop stand [mm] (≤ 2), feet | "
          "passes | 3 gaits from the drop [mm] (reported) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['step'] * 1e3:.3g} ms | {', '.join(f'{x:.1f}' for x in r['settled_mm'])} | {r['study_median_mm']:.1f} | "
              f"{r['study_within']} of {r['reproducible']} | {r['stand_mm']:.2f}, {r['feet_loaded']} | "
              f"{'yes' if r['chosen_ok'] else 'no (' + ', '.join(k for k, v in r['passes'].items() if not v) + ')'} | "
              f"{', '.join(f'{x:.1f}' for x in r['drop_gaits_mm'])} |")
    print(f"chosen: {chosen * 1e3:.3g} ms" if chosen else "chosen: none of the steps passes; the default stays")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(date=datetime.date.today().isoformat(), reference=REFERENCE, study=str(a.study),
                                   criterion=dict(gait_tol=GAIT_TOL, stand_tol=STAND_TOL, median_max=MEDIAN_MAX,
                                                  within_min=WITHIN_MIN),
                                   reference_metrics={k: np.asarray(v).tolist() for k, v in ref.items()},
                                   rows=rows, chosen=chosen), indent=1))
    tmp.replace(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
