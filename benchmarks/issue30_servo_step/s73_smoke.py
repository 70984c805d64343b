"""The Sect. 7.3 smoke run (tests/test_figures.py::test_sect7_3_start_in_mode_smoke) at a chosen
humanoid substep count, printing every window's RMP numbers per env and the test's assertions."""
import sys, tempfile, json
import numpy as np
import taichi_so as ts
ts.init(arch="cpu", threads=1)
from taichi_so.bodies import get
sub = int(sys.argv[1])
for n in ("humanoid", "humanoid_fixed", "humanoid_rot"):
    get(n).RUN_DEFAULTS["substeps"] = sub
from taichi_so.figures import _modes, sect7_3_start_in_mode as s73, fig1_braitenberg_man as fig1
orig = _modes.running_pattern
def wrapped(x, dt, names):
    r = orig(x, dt, names)
    print("  window: amp", np.round(r["amplitude"], 3), "acf", np.round(r["acf"], 3), "period", np.round(r["period"], 3),
          "running", r["running"].astype(int))
    print("          phases", {k: np.round(v, 1).tolist() for k, v in r["phases"].items()})
    return r
_modes.running_pattern = wrapped
fig1._modes.running_pattern = wrapped
res = s73.main(["--smoke", "--out", tempfile.mkdtemp()])
for key, d in res["by_rule"]["ulr"].items():
    ok = d["of"] == 2 and d["rmp_early"] == 2 and d["median_step_early"] > 0.2 and \
        d["median_amplitude_standing"] < d["median_amplitude_end"]
    print(key, "PASS" if ok else "FAIL", json.dumps(d))
