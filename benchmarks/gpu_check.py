"""GPU check: the CUDA build runs, env 0's trajectory is bitwise independent of the batch size,
and the hexapod's env-steps/s at 4096 and 65536 envs.

Run it wherever a CUDA GPU is available (one short script, about 2-4 minutes):

    python benchmarks/gpu_check.py                 # -> benchmarks/out/gpu_check.json
    python benchmarks/gpu_check.py --quick         # small batches, for a smoke run

It prints one table and exits non-zero if the CUDA runtime is missing or the state hashes of
env 0 differ between batch sizes 1 and 4096 (the determinism guarantee on the GPU layout,
env-fastest fields). The hexapod runs `ulr` in the loop at its default step, no recording.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_OUT = Path(__file__).resolve().parent / "out" / "gpu_check.json"


def state_hash(snap: dict, e: int) -> str:
    h = hashlib.sha256()
    for k in sorted(snap):
        v = np.asarray(snap[k])
        if v.ndim and v.shape[0] > e and k != "seed":
            h.update(k.encode())
            h.update(np.ascontiguousarray(v[e]).tobytes())
    return h.hexdigest()[:16]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    a = ap.parse_args(argv)
    import taichi_so as ts
    from taichi_so import runtime
    try:
        runtime.init(arch="cuda")
    except Exception as err:  # noqa: BLE001 (any failure to start CUDA is the answer)
        raise SystemExit(f"gpu_check: no CUDA runtime ({type(err).__name__}: {err})") from None
    if runtime.info()["arch"] != "cuda":
        raise SystemExit(f"gpu_check: taichi fell back to {runtime.info()['arch']}; no CUDA GPU here")
    big = 256 if a.quick else 4096
    steps = 200
    hashes = {}
    for envs in (1, big):
        sim = ts.Simulation("hexapod", envs=envs, seed=7, controller="ulr", params={"noise": 0.05})
        sim.run(steps=steps, record=())
        hashes[envs] = state_hash(sim.snapshot(), 0)
        sim.close()
    rows = []
    for envs in ((big, 4 * big) if a.quick else (4096, 65536)):
        sim = ts.Simulation("hexapod", envs=envs, controller="ulr", params={"noise": 0.05})
        sim.run(steps=10, record=())                       # compile
        n = 50 if a.quick else 200
        t = time.perf_counter()
        sim.run(steps=n, record=())
        wall = time.perf_counter() - t
        env_steps = envs * n * sim.substeps
        rows.append(dict(envs=envs, control_steps=n, substeps=sim.substeps, wall_s=wall,
                         env_steps_per_s=env_steps / wall, rtf=envs * n * sim.dt / wall))
        sim.close()
    same = hashes[1] == hashes[big]
    print(f"env-0 state hash  batch 1: {hashes[1]}  batch {big}: {hashes[big]}  {'equal' if same else 'DIFFERENT'}")
    print(f"{'envs':>7} {'env-steps/s':>13} {'RTF':>10}")
    for r in rows:
        print(f"{r['envs']:>7} {r['env_steps_per_s']:>13.3g} {r['rtf']:>10.3g}")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(device=runtime.info(), hashes={str(k): v for k, v in hashes.items()},
                                   hash_equal=same, rows=rows), indent=1))
    tmp.replace(a.out)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
