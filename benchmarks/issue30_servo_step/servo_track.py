"""The servo test's env 0, q-based: at each control step k (time k*DT after the command), the joint
error e(t), rate qd(t), the desired rate V/2 e(t), the test's ratio qd[k]/(V/2 e at (k-2)DT), and
the other arm joints; compared across substep counts."""
import sys
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
extra = eval(sys.argv[2]) if len(sys.argv) > 2 else {}
res = {}
for sub in [int(a) for a in sys.argv[1].split(",")]:
    sim = ts.Simulation("humanoid_fixed", envs=1, controller="fixed",
                        params={"dt": 0.02, "substeps": sub, "c": 0.0, "power_factor": 0.6, "gravity": 0.0, **extra})
    sim.run(seconds=2.0, record=())
    i = sim.sensor_names.index("shoulder_l_a1")
    b = sim.model.motor_joint[i]
    A = sim.model.arrays
    s = sim.snapshot()
    u = 0.8
    s["ctrl_h"][:, i] = np.arctanh(u)
    sim.restore(s)
    out = sim.run(seconds=0.5, record=("joints", "sensors"))
    q = np.concatenate([s["q"][None, 0, 1:], out["q"][:, 0]])
    qd = np.concatenate([s["qd"][None, 0, 1:], out["qd"][:, 0]])
    lo, hi = A["act_lo"][0, b], A["act_hi"][0, b]
    target = (lo + hi) / 2 + u * (hi - lo) / 2
    res[sub] = (q, qd, target, b, A, sim)
ref = max(res)
for sub, (q, qd, target, b, A, sim) in res.items():
    j = b - 1
    e = target - q[:, j]
    V = A["act_vmax"][0, b]
    half = (A["act_hi"][0, b] - A["act_lo"][0, b]) / 2
    cap = A["act_cap"][0, b] * np.tanh(np.abs(e) / half)
    print(f"--- substeps {sub} (h {20/sub:.3f} ms); joint {b}; other arm joints {[sim.model.joint_names[k] if hasattr(sim.model,'joint_names') else k for k in range(b+1, b+3)]}")
    for k in range(12, 19):
        r = qd[k, j] / (V / 2 * e[k - 2]) if k >= 2 else np.nan
        print(f" t={k:2d}DT e={e[k]:.5f} qd={qd[k,j]:.5f} V/2e={V/2*e[k]:.5f} qd/(V/2 e)={qd[k,j]/(V/2*e[k]):.4f} "
              f"test ratio={r:.4f} cap={cap[k]:.4f}  next joints q={q[k, j+1]:+.5f},{q[k, j+2]:+.5f}")
print("--- difference to the finest run, per control step")
qr, qdr, tg, b, A, _ = res[ref]
for sub in res:
    if sub == ref:
        continue
    q, qd = res[sub][0], res[sub][1]
    j = b - 1
    print(f"substeps {sub}: de = e - e_ref (rad), dqd (rad/s)")
    print("  ", " ".join(f"{k}:{-(q[k,j]-qr[k,j]):+.4f}/{qd[k,j]-qdr[k,j]:+.3f}" for k in range(0, 17)))
