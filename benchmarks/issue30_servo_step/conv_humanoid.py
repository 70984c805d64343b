"""tests/test_convergence.py's humanoid metrics at several steps (hang height, Braitenberg man)."""
import sys
sys.path.insert(0, "tests")
import taichi_so as ts
ts.init(arch="cpu", threads=1)
import test_convergence as tc
for h in [float(a) for a in sys.argv[1].split(",")]:
    r = tc.humanoid_metrics(h)
    print(f"h={h*1e3:.3f} ms hang={r['hang']:.6f} amp={float(r['amp']):.4f} acf={float(r['acf']):.3f} period={float(r['period']):.3f}", flush=True)
