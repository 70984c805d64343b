"""tests/test_convergence.py's hexapod metrics at several steps."""
import sys
sys.path.insert(0, "tests")
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
import test_convergence as tc
for h in [float(a) for a in sys.argv[1].split(",")]:
    r = tc.hexapod_metrics(h)
    print(f"h={h*1e3:.3f} ms stand={r['stand']:.5f} feet={r['feet_loaded']} gait={np.round(r['gait_height'], 4)} "
          f"settled={np.round(r['settled_gait_height'], 4)}", flush=True)
