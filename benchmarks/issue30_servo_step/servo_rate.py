"""Scratch copy of tests/test_humanoid.py::test_servo_reaches_its_target... at a chosen substep
count, printing where the rate and torque bounds are exceeded."""
import sys
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)

sub = int(sys.argv[1]) if len(sys.argv) > 1 else 8
extra = eval(sys.argv[2]) if len(sys.argv) > 2 else {}
RUN = {"dt": 0.02, "substeps": sub}
DT = 0.02

def _descends(parent, k, b):
    while k > b:
        k = parent[k]
    return k == b

sim = ts.Simulation("humanoid_fixed", envs=2, controller="fixed",
                    params={**RUN, "c": 0.0, "power_factor": [0.6, 0.05], "gravity": 0.0, **extra})
sim.run(seconds=2.0, record=())
i = sim.sensor_names.index("shoulder_l_a1")
b = sim.model.motor_joint[i]
s = sim.snapshot()
u = 0.8
s["ctrl_h"][:, i] = np.arctanh(u)
sim.restore(s)
A, parent = sim.model.arrays, sim.model.parent
R, p = sim.body_poses()
inertia = np.zeros(2)
for e in range(2):
    ax = R[e, parent[b]] @ A["joint_axis"][e, b]
    for k in range(b, sim.model.nb):
        if _descends(parent, k, b):
            d = p[e, k] + R[e, k] @ A["com"][e, k] - p[e, b]
            d = d - ax * (d @ ax)
            inertia[e] += ax @ R[e, k] @ A["inertia"][e, k] @ R[e, k].T @ ax + A["mass"][e, k] * (d @ d)
out = sim.run(seconds=3.0, record=("joints", "sensors"))
x = np.concatenate([s["io_x"][None, :, i], out["x"][:, :, i]])
qd = np.concatenate([s["qd"][None, :, b], out["qd"][:, :, b - 1]])
q = np.concatenate([s["q"][None, :, b], out["q"][:, :, b - 1]])
half = (A["act_hi"][0, b] - A["act_lo"][0, b]) / 2
e = (u - x) * half
arrive = [int(np.argmax(np.abs(x[:, k] - u) < 0.05)) for k in range(2)]
V = A["act_vmax"][0, b]
print(f"h={DT/sub*1e3:.2f} ms inertia={inertia} gain={A['act_gain'][0,b]} V={V} cap={A['act_cap'][:,b]} half={half}")
print("arrive", arrive, "ok1", 0.2 < arrive[0]*DT < 0.6 and arrive[1] > arrive[0],
      "stays", np.all(np.abs(x[-50:, 0] - u) < 0.02), "env1max", np.abs(x[:, 1]).max())
n = arrive[0]
ratio = np.abs(qd[1:n, 0]) / (V / 2 * np.abs(e[:n - 1, 0]))
print("rate ratio max %.4f at step %d (of n=%d)" % (ratio.max(), ratio.argmax() + 1, n))
for k in range(1, n):
    capk = A["act_cap"][0, b] * np.tanh(np.abs(e[k-1, 0]) / half + A["act_damp"][0, b])
    tq = inertia[0] * abs(qd[k, 0] - qd[k-1, 0]) / DT
    flag = " <-- RATE" if ratio[k-1] > 1.02 else ""
    print(f" k={k:3d} e_start={e[k-1,0]:+.5f} qd_end={qd[k,0]:+.5f} desired={V/2*e[k-1,0]:+.5f} "
          f"ratio={ratio[k-1]:.4f} V/2*e_end={V/2*e[k,0]:+.5f} torque/cap={tq/capk:.3f}{flag}")
ok_t = True
for kk in range(2):
    n = arrive[kk]
    cap = A["act_cap"][kk, b] * np.tanh(np.abs(e[:n, kk]) / half + A["act_damp"][kk, b])
    torque = inertia[kk] * np.abs(np.diff(qd[:n + 1, kk])) / DT
    print("env", kk, "torque/cap max %.4f" % (torque / cap).max(), "torque.max/cap0 %.3f" % (torque.max() / cap[0]))
