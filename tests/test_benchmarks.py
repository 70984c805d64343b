"""Smoke test of the benchmark scripts: they run and write sensible JSON."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np


ROOT = Path(__file__).resolve().parents[1]


def test_step_rate_quick_writes_positive_rate(tmp_path):
    out = tmp_path / "x.json"
    cmd = [sys.executable, "benchmarks/step_rate.py", "--quick", "--envs", "1", "--threads", "1",
           "--bodies", "twowheeled", "--out", str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(out.read_text())
    (row,) = result["rows"]
    assert (row["body"], row["envs"], row["threads"]) == ("twowheeled", 1, 1)
    assert 1e2 < row["env_steps_per_s"] < 1e8       # one TWOWHEELED env on one thread
    assert "env-steps/s" in proc.stdout


def _quick_step_study(out, *more):
    """(JSON, stdout) of hexapod_step_study.py --quick with more arguments."""
    proc = subprocess.run([sys.executable, "benchmarks/hexapod_step_study.py", "--quick", "--out", str(out), *more],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(out.read_text()), proc.stdout


def test_hexapod_step_study_quick_writes_its_table(tmp_path):
    result, stdout = _quick_step_study(tmp_path / "h.json")
    assert [r["step"] for r in result["rows"]] == [5e-5, 1e-4, 1e-3, 2e-3]
    for r in result["rows"]:
        assert r["diverged"] == 0 and all(0.05 < z < 1.0 for z in r["heights"])   # a standing trunk
    assert [r["step"] for r in result["table"]] == [1e-3, 2e-3]
    heights = {r["step"]: np.array(r["heights"]) for r in result["rows"]}
    keep = np.array(result["reproducible_gaits"])
    for r in result["table"]:             # the median of the reproducible gaits' absolute errors
        e = np.abs(heights[r["step"]] - heights[5e-5])[keep]
        assert r["median"] == (float(np.median(e)) if e.size else None)
    assert len(result["reproducible_gaits"]) == 4
    assert "reproducible gaits" in stdout and "| 2 ms |" in stdout
    # --settled: every step continues from the 0.05 ms run's state at 0.5 s; the reference
    # continued that way is the run from the drop bit for bit, the other steps are not
    settled, stdout = _quick_step_study(tmp_path / "s.json", "--settled", "0.5")
    assert settled["settled"] == 0.5 and result["settled"] == 0.0
    continued = {r["step"]: r["heights"] for r in settled["rows"]}
    assert continued[5e-5] == heights[5e-5].tolist()
    assert continued[1e-3] != heights[1e-3].tolist()
    assert "state at 0.5 s" in stdout


def _mujoco_rollout():
    import pytest
    pytest.importorskip("mujoco")
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import mujoco_rollout
    return mujoco_rollout


def test_mujoco_closed_loop_senses_as_we_do_and_a_constant_output_is_the_open_loop_rollout(taichi):
    """vs_mujoco chooses MuJoCo's step with our controllers run on the export (closed_loop): its
    first reading must be our sensors at the start state, and with C = 0 it must step exactly as
    the open-loop rollout of the same command."""
    import numpy as np
    import taichi_so as ts
    from taichi_so import mjcf
    mj = _mujoco_rollout()
    _, p, spec = mjcf.describe("humanoid")
    m = mj.model("humanoid", 2e-3)
    n = len(spec.sensors)
    x, base, ok = mj.closed_loop(m, spec, np.zeros((n, n)), np.arctanh(0.3), 1.0, 0.0, 0.2, p["dt"])
    sim = ts.Simulation("humanoid", controller="fixed", params={"c": 0.0})
    ours, _ = sim.observe()
    assert ok and np.allclose(x[0], ours[0], rtol=0, atol=1e-12)
    ctrl = np.tile(mjcf.command_to_ctrl(spec, np.full(len(spec.motors), 0.3)), (int(round(0.2 / 2e-3)), 1))
    states, stable, _ = mj._rollout(m, ctrl[None])
    per = int(round(p["dt"] / 2e-3))
    assert stable and np.allclose(states[0, per - 1::per, 1:4], base, rtol=0, atol=1e-12)


def test_vs_mujoco_models_quick_times_both_engines_on_the_gymnasium_files(tmp_path):
    """vs_mujoco --models --quick (issue 31 §4): Ant, Hopper and Humanoid run in both engines,
    each with its step search against its own 0.05 ms run, and write finite, positive rates; no
    env diverges and every MuJoCo rollout stays stable. (Its ratios are not judged: a smoke test.)"""
    import pytest
    pytest.importorskip("mujoco")
    pytest.importorskip("gymnasium")
    out = tmp_path / "m.json"
    proc = subprocess.run([sys.executable, "benchmarks/vs_mujoco.py", "--models", "--quick", "--threads", "2",
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(out.read_text())
    assert sorted(result["models"]) == ["ant", "hopper", "humanoid"]
    assert sorted({r["model"] for r in result["rows"]}) == ["ant", "hopper", "humanoid"]
    for r in result["rows"]:
        assert r["diverged"] == 0 and r["mujoco_stable"], r["model"]
        assert r["ours"]["env_steps_per_s"] > 0 and all(v["env_steps_per_s"] > 0 for v in r["mujoco"].values())
        assert all(np.isfinite(x) and x > 0 for x in r["ratio"].values()), r["model"]
        assert r["steps"]["own"] == pytest.approx({"ant": 0.01, "hopper": 0.002, "humanoid": 0.003}[r["model"]])
    assert {(s["engine"], s["model"]) for s in result["search"]} == {(e, m) for e in ("ours", "mujoco")
                                                                   for m in ("ant", "hopper", "humanoid")}
    assert "ratio eq" in proc.stdout
