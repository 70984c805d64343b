"""The humanoid_rot start at 4 and 40 substeps: the joints that differ most in the first 0.12 s, their q and qd per control step."""
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
res = {}
for sub in (4, 40):
    sim = ts.Simulation("humanoid_rot", envs=1, controller="fixed", params={"dt": 0.02, "substeps": sub, "c": 0.0})
    out = sim.run(seconds=0.12, record=("joints",))
    res[sub] = out
A = sim.model.arrays
names = sim.model.segment_names
lo, hi = A["limit_lo"][0, 1:], A["limit_hi"][0, 1:]
q4, q40 = res[4]["q"][:, 0], res[40]["q"][:, 0]
qd4, qd40 = res[4]["qd"][:, 0], res[40]["qd"][:, 0]
d = np.abs(q4 - q40).max(0)
for j in np.argsort(-d)[:6]:
    print(f"{names[j+1]:16s} stops [{lo[j]:+.3f},{hi[j]:+.3f}] q(4 sub) {np.round(q4[:, j], 3)}  q(40 sub) {np.round(q40[:, j], 3)}")
    print(f"{'':16s} qd(4) {np.round(qd4[:, j], 2)}  qd(40) {np.round(qd40[:, j], 2)}")
