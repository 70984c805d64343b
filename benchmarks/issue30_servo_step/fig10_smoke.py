"""fig10_yaw_sensor --smoke at a chosen humanoid substep count: the turn counts the smoke test compares."""
import sys, tempfile
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
from taichi_so.bodies import get
for n in ("humanoid", "humanoid_fixed", "humanoid_rot"):
    get(n).RUN_DEFAULTS["substeps"] = int(sys.argv[1])
from taichi_so import figures
res = figures.load("fig10_yaw_sensor").main(["--smoke", "--out", tempfile.mkdtemp()])
env = res["per_env"]["ulr"]
d = [abs(a - b) for a, b in zip(env["turns"], env["pose_turns"])]
print("turns", np.round(env["turns"], 4), "pose_turns", np.round(env["pose_turns"], 4), "max diff %.4f" % max(d))
