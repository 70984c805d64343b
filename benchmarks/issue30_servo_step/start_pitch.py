"""The humanoid_rot start (fixed controller, c = 0: every servo to the middle of its range): the trunk pitch per control step
at the substep counts given (argv[1], e.g. 4,8,40), as the Fig. 10 smoke test's pose turns see it."""
import sys
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
from taichi_so.figures.fig10_yaw_sensor import rotation_matrices
for sub in [int(a) for a in sys.argv[1].split(",")]:
    extra = eval(sys.argv[2]) if len(sys.argv) > 2 else {}
    sim = ts.Simulation("humanoid_rot", envs=1, controller="fixed", params={"dt": 0.02, "substeps": sub, "c": 0.0, **extra})
    out = sim.run(seconds=0.6, record=("base", "joints"))
    g = rotation_matrices(out["base_quat"][:, 0])[..., 2, :]
    a = np.degrees(np.unwrap(np.arctan2(g[..., 0], g[..., 2])))
    print(f"sub {sub:3d} pitch(deg) t=0.02..0.2:", np.round(a[:10], 1), " t=0.1:", round(a[4], 1), "min", round(a.min(), 1), "at", out["time"][a.argmin()])
