"""Free-floating momentum drift: the HUMANOID with no gravity, no ground contact (it floats 10 m
up) and no rope, every servo driven by a fixed sine (amplitude 0.8, 1 Hz, phase step 0.7 rad
between motors) for 120 s. No external force acts, so the centre of mass must stay where it
is; its displacement is the integrator's momentum error. Run for taichi-so at several physics
steps and for MuJoCo (implicitfast) on the exported body with the same commands.

    python benchmarks/momentum_drift.py [--seconds 120] [--steps 0.0005 0.002 0.005]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

PARAMS = {"gravity": 0.0, "bungee_k": 0.0, "bungee_c": 0.0, "start_height": 10.0}
AMP, FREQ, PHASE, DT = 0.8, 1.0, 0.7, 0.02
OUT = Path(__file__).resolve().parent / "out" / "momentum_drift.json"


def taichi_drift(h, seconds):
    import taichi_so as ts
    sim = ts.Simulation("humanoid", controller="sine",
                        params={**PARAMS, "dt": DT, "substeps": int(round(DT / h)), "amplitude": AMP,
                                "frequency": FREQ, "phase": PHASE})
    m = sim.model.arrays

    def com():
        R, p = sim.body_poses()
        c = p[0] + np.einsum("bij,bj->bi", R[0], m["com"][0])
        return (m["mass"][0][:, None] * c).sum(0) / m["mass"][0].sum()

    c0 = com()
    path = []
    for _ in range(int(round(seconds))):
        sim.run(seconds=1.0, record=())
        path.append(np.linalg.norm(com() - c0))
    return dict(engine="taichi-so", step=h, drift_m=path[-1], max_m=max(path), diverged=len(sim.diverged))


def mujoco_drift(h, seconds):
    import mujoco

    from taichi_so import mjcf
    _, _, spec = mjcf.describe("humanoid", PARAMS)
    model = mujoco.MjModel.from_xml_string(mjcf.export("humanoid", {**PARAMS, "dt": h, "substeps": 1}))
    data = mujoco.MjData(model)
    warnings = []
    mujoco.set_mju_user_warning(warnings.append)      # counted in the row, not written to MUJOCO_LOG.TXT
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    c0 = data.subtree_com[0].copy()
    nm = len(spec.motors)
    per_ctrl = int(round(DT / h))
    n = int(round(seconds / DT))
    for k in range(n):
        t = k * DT
        u = AMP * np.sin(2 * np.pi * FREQ * t + PHASE * np.arange(nm))
        data.ctrl[:] = mjcf.command_to_ctrl(spec, u)
        mujoco.mj_step(model, data, per_ctrl)
    mujoco.mj_forward(model, data)
    mujoco.set_mju_user_warning(None)
    return dict(engine="mujoco", step=h, drift_m=float(np.linalg.norm(data.subtree_com[0] - c0)),
                diverged=int(not np.all(np.isfinite(data.qpos))), warnings=[str(w) for w in warnings])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--steps", type=float, nargs="+", default=[0.0005, 0.002, 0.005])
    ap.add_argument("--engines", nargs="+", default=["taichi-so", "mujoco"])
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    rows = []
    for h in a.steps:
        for eng in a.engines:
            r = (taichi_drift if eng == "taichi-so" else mujoco_drift)(h, a.seconds)
            rows.append(r)
            note = " (diverged)" if r["diverged"] else (" (MuJoCo warned: unstable)" if r.get("warnings") else "")
            print(f"{eng:<10} h = {h * 1e3:5.2f} ms  centre-of-mass drift in {a.seconds:g} s: {r['drift_m']:.4g} m{note}",
                  flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(seconds=a.seconds, rows=rows), indent=1))
    tmp.replace(a.out)


if __name__ == "__main__":
    main()
