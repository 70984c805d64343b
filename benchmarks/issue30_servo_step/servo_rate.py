"""tests/test_humanoid.py's servo test run (servo_step_response) at a chosen substep count and
run settings, printing where the rate and torque bounds are exceeded.

    python benchmarks/issue30_servo_step/servo_rate.py SUBSTEPS ["{'servo_rate_theta': 0.0}"]"""
import os
import sys
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests"))
from test_humanoid import servo_step_response  # noqa: E402

sub = int(sys.argv[1]) if len(sys.argv) > 1 else 8
extra = eval(sys.argv[2]) if len(sys.argv) > 2 else {}
DT = 0.02
r = servo_step_response({"dt": DT, "substeps": sub, **extra})
A, b, u, x, qd, e, half, inertia, arrive = (r[k] for k in ("A", "b", "u", "x", "qd", "e", "half", "inertia", "arrive"))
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
