"""Smoke test of the benchmark scripts: they run and write sensible JSON."""
import json
import subprocess
import sys
from pathlib import Path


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


def test_hexapod_step_study_quick_writes_its_table(tmp_path):
    out = tmp_path / "h.json"
    proc = subprocess.run([sys.executable, "benchmarks/hexapod_step_study.py", "--quick", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(out.read_text())
    assert [r["step"] for r in result["rows"]] == [5e-5, 1e-4, 1e-3, 2e-3]
    for r in result["rows"]:
        assert r["diverged"] == 0 and all(0.05 < z < 1.0 for z in r["heights"])   # a standing trunk
    assert [r["step"] for r in result["table"]] == [1e-3, 2e-3]
    assert len(result["reproducible_gaits"]) == 4
    assert "reproducible gaits" in proc.stdout and "| 2 ms |" in proc.stdout
