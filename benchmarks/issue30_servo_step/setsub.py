"""pytest plugin: run the tests with the humanoid at $HUMANOID_SUBSTEPS substeps (its RUN_DEFAULTS), e.g.
  PYTHONPATH=benchmarks/issue30_servo_step HUMANOID_SUBSTEPS=4 pytest -p setsub tests/test_humanoid.py"""
import os
from taichi_so.bodies import get
n = os.environ.get("HUMANOID_SUBSTEPS")
if n:
    for name in ("humanoid", "humanoid_fixed", "humanoid_rot"):
        get(name).RUN_DEFAULTS["substeps"] = int(n)
    print("humanoid substeps", get("humanoid").RUN_DEFAULTS)
