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
