"""Crash consistency of `taichi-so sweep`: killed with SIGKILL inside a batch's commit, between
batches and while the table is written (TAICHI_SO_KILL_AFTER_FILE_OPS), then run again: the
results table and every batch state are the uninterrupted sweep's. Damaged sweep folders get
one-line errors and are left as they are."""
import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from taichi_so import cli, files
from taichi_so.logs import read_npz

ARGS = ["sweep", "twowheeled", "--grid", "wheel_size=1:1.2:2", "--seeds", "2", "--batch", "2", "--seconds", "3",
        "--controller", "ulr", "--set", "noise=0.01"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_ref")
    log = out / "ops.log"
    os.environ[files.OPS_LOG_ENV] = str(log)
    files._ops = 0
    try:
        assert cli.main(ARGS + ["--out", str(out / "s")]) == 0
    finally:
        del os.environ[files.OPS_LOG_ENV]
    ops = [line.split(maxsplit=2) for line in log.read_text().splitlines()]
    return out / "s", [(int(k), op, os.path.relpath(p, out / "s")) for k, op, p in ops]


def _pick(ops, op, path):
    return next(k for k, o, p in ops if o == op and p == path)


def assert_same_sweep(a, b):
    assert (a / "results.csv").read_bytes() == (b / "results.csv").read_bytes()
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()
    import pyarrow.parquet as pq
    assert pq.read_table(a / "results.parquet").equals(pq.read_table(b / "results.parquet"))
    for k in range(2):
        sa, _ = read_npz(a / "batches" / f"{k:04d}_state.npz", "state")
        sb, _ = read_npz(b / "batches" / f"{k:04d}_state.npz", "state")
        assert sorted(sa) == sorted(sb)
        for name in sa:
            if name != "config":
                assert np.array_equal(sa[name], sb[name]), (k, name)
        ca, cb = (json.loads(str(x["config"])) for x in (sa, sb))
        ca.pop("runtime"), cb.pop("runtime")            # the batch ran on 1 thread (killed process) or 2
        assert ca == cb
        ra = json.loads((a / "batches" / f"{k:04d}.json").read_text())
        rb = json.loads((b / "batches" / f"{k:04d}.json").read_text())
        assert ra["rows"] == rb["rows"]
    assert not files.stale_temporaries(b) and not (b / ".lock").exists()


def test_sweep_killed_anywhere_resumes_to_the_same_table(reference, tmp_path):
    ref, ops = reference
    points = {
        "batch 0: state written, not renamed": _pick(ops, "write", "batches/0000_state.npz.tmp"),
        "batch 0: state renamed, rows not written": _pick(ops, "rename", "batches/0000_state.npz"),
        "after batch 0, before batch 1 is run": _pick(ops, "rename", "batches/0000.json"),
        "the table: results.csv half-written": _pick(ops, "write", "results.csv.tmp"),
        "the table: csv written, parquet not": _pick(ops, "rename", "results.csv"),
    }
    env = {k: v for k, v in os.environ.items() if not k.startswith("TAICHI_SO_KILL")}
    env["TAICHI_SO_THREADS"] = "1"
    for name, k in points.items():
        out = tmp_path / f"k{k}"
        proc = subprocess.run([sys.executable, "-m", "taichi_so.cli", *ARGS, "--out", str(out)],
                              env=dict(env, **{files.KILL_AFTER_ENV: str(k)}), capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == -signal.SIGKILL, (name, proc.stderr)
        assert cli.main(ARGS + ["--out", str(out)]) == 0, name        # the same command resumes it
        assert_same_sweep(ref, out)


def _one_line(capsys, argv):
    capsys.readouterr()
    try:
        code = cli.main(argv)
        msg = capsys.readouterr().err.strip()
    except SystemExit as e:
        code, msg = 2, str(e.code)
    assert code != 0 and msg and "\n" not in msg and "Traceback" not in msg, msg
    return msg


def _snapshot_folder(folder):
    return {os.path.relpath(os.path.join(r, f), folder): open(os.path.join(r, f), "rb").read()
            for r, _, fs in os.walk(folder) for f in fs}


def test_damaged_sweep_folders_give_one_line_errors(reference, tmp_path, capsys):
    import shutil

    ref, _ = reference
    cases = {
        "plan.json edited by hand": ("plan.json", lambda b: b.replace(b'"seconds": 3.0', b'"seconds": 4.0'),
                                     "edited by hand"),
        "plan.json cut in half": ("plan.json", lambda b: b[:len(b) // 2], "damaged sweep plan"),
        "a batch's rows zeroed": ("batches/0001.json", lambda b: bytes(len(b)), "damaged batch result"),
        "a batch's state cut in half": ("batches/0000_state.npz", lambda b: b[:len(b) // 2], "missing or damaged"),
    }
    for name, (rel, damage, needle) in cases.items():
        out = tmp_path / name.replace(" ", "_").replace("'", "")
        shutil.copytree(ref, out, ignore=shutil.ignore_patterns("ops.log"))
        path = out / rel
        path.write_bytes(damage(path.read_bytes()))
        before = _snapshot_folder(out)
        msg = _one_line(capsys, ARGS + ["--out", str(out)])
        assert needle in msg, (name, msg)
        assert _snapshot_folder(out) == before, f"{name}: the folder was changed"
