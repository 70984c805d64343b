"""Crash consistency of `taichi-so run`: a run killed with SIGKILL at chosen moments (inside each
kind of file write, through TAICHI_SO_KILL_AFTER_FILE_OPS) and at random ones is resumed, and its
log and final state are bitwise the uninterrupted run's. Also the one-writer lock and the
one-line errors of damaged files. The sweep's crash test is in test_crash_sweep.py."""
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from taichi_so import cli, files
from taichi_so.logs import read_log, read_npz

ARGS = ["run", "twowheeled", "--controller", "ulr", "--envs", "2", "--seconds", "4", "--checkpoint-every", "1",
        "--set", "noise=0.01"]
SHORT = ARGS[:6] + ["--seconds", "0.05"]                    # the same batch shape, compiled once


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("TAICHI_SO_KILL") and k != files.OPS_LOG_ENV}
    env.update(TAICHI_SO_THREADS="1", **{k: str(v) for k, v in extra.items()})
    return env


def _spawn(argv, **extra):
    return subprocess.Popen([sys.executable, "-m", "taichi_so.cli", *argv], env=_env(**extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run (in this process) and the list of its file operations."""
    out = tmp_path_factory.mktemp("ref")
    log = out / "ops.log"
    os.environ[files.OPS_LOG_ENV] = str(log)
    files._ops = 0
    try:
        assert cli.main(ARGS + ["--out", str(out / "run")]) == 0
    finally:
        del os.environ[files.OPS_LOG_ENV]
    ops = [line.split(maxsplit=2) for line in log.read_text().splitlines()]
    return out / "run", [(int(k), op, os.path.relpath(path, out / "run")) for k, op, path in ops]


def _outputs(folder):
    series, params, cfg = read_log(folder / "run.npz")
    state, _ = read_npz(folder / "final_state.npz", "saved state")
    return series, params, cfg, state


def assert_same_run(a, b):
    sa, pa, ca, xa = _outputs(a)
    sb, pb, cb, xb = _outputs(b)
    assert sorted(sa) == sorted(sb) and sorted(xa) == sorted(xb) and sorted(pa) == sorted(pb)
    for k in sa:
        assert sa[k].dtype == sb[k].dtype and np.array_equal(sa[k], sb[k]), f"series {k}"
    for k in xa:
        if k != "config":
            assert np.array_equal(xa[k], xb[k]), f"final state {k}"
    for k in pa:
        assert np.array_equal(pa[k], pb[k]), f"param {k}"
    # the config is the original process's, user_params included (command: another --out; runtime: the
    # killed processes ran on one thread)
    drop = ("command", "runtime")
    assert {k: v for k, v in ca.items() if k not in drop} == {k: v for k, v in cb.items() if k not in drop}
    assert cb["user_params"] == ["noise", "noise_seconds"]          # what the command set, not every parameter
    assert sorted(os.listdir(b)) == ["final_state.npz", "run.npz", "trajectory.png"], os.listdir(b)


def _kill_at(k, out):
    proc = _spawn(ARGS + ["--out", str(out)], **{files.KILL_AFTER_ENV: k})
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == -signal.SIGKILL, err
    return err


def _history(out):
    """The processes that made a run's log: [(start step, threads)]."""
    d, _ = read_npz(out / "run.npz", "log")
    return [(h["start_step"], h["runtime"]["threads"]) for h in json.loads(str(d["history"]))]


def _resume(out, capsys):
    capsys.readouterr()
    try:
        code = cli.main(["run", "--resume", str(out)])
    except SystemExit as e:                         # a one-line refusal
        return None, str(e.code)
    return code, capsys.readouterr().err


def _pick(ops, op, path_start, nth=1):
    """The number of the nth operation `op` on a path starting with path_start."""
    hits = [k for k, o, p in ops if o == op and p.startswith(path_start)]
    return hits[nth - 1]


def test_kill_points_inside_writes_resume_bitwise(reference, tmp_path, capsys):
    ref, ops = reference
    assert sum(o == "rename" and p == "manifest.json" for _, o, p in ops) == 5       # start + 4 commits
    points = {                                         # what the folder holds when the process dies
        "inside the first manifest": _pick(ops, "write", "manifest.json.tmp"),
        "2nd commit: chunk renamed, no state": _pick(ops, "rename", "log/000001.npz"),
        "2nd commit: state written, not renamed": _pick(ops, "fsync", "state/000000000200"),
        "2nd commit: manifest written, not renamed": _pick(ops, "write", "manifest.json.tmp", 3),
        "3rd commit: manifest renamed, old state kept": _pick(ops, "rename", "manifest.json", 4),
        "the end: inside run.npz": _pick(ops, "write", "run.npz.tmp"),
        "the end: manifest removed, pieces left": _pick(ops, "remove", "manifest.json"),
    }
    seen = {}
    for name, k in points.items():
        out = tmp_path / f"k{k}"
        _kill_at(k, out)
        left = sorted(os.path.relpath(os.path.join(r, f), out) for r, _, fs in os.walk(out) for f in fs)
        code, msg = _resume(out, capsys)
        if name == "inside the first manifest":
            # nothing committed: --resume says so in one line, with the command that starts it again
            assert code is None and "killed before its first checkpoint" in msg, msg
            assert "taichi-so run twowheeled --controller ulr" in msg and "\n" not in msg.strip()
            assert cli.main(ARGS + ["--out", str(out)]) == 0
        else:
            assert code == 0, msg
            assert read_log(out / "run.npz")[2]["runtime"]["threads"] == 1      # the original process's
            hist = _history(out)         # killed after the manifest's removal: the log was complete
            assert hist[0] == (0, 1) and len(hist) == (1 if "manifest removed" in name else 2), hist
            assert len(hist) == 1 or hist[1][0] in (100, 200, 300, 400), hist
        assert_same_run(ref, out)
        seen[name] = (k, left)
    assert any("manifest.json.tmp" in f for f in seen["2nd commit: manifest written, not renamed"][1])
    assert "state/000000000200.npz.tmp" in seen["2nd commit: state written, not renamed"][1]


def test_external_kill_resumes_bitwise(reference, tmp_path, capsys):
    """SIGKILL from outside while it runs (after at least one commit), twice in a row."""
    ref, _ = reference
    out = tmp_path / "ext"
    for _ in range(2):
        proc = _spawn(ARGS + ["--out", str(out)] if not (out / "manifest.json").exists() else
                      ["run", "--resume", str(out)])
        deadline = time.time() + 600
        while time.time() < deadline and proc.poll() is None:
            m = out / "manifest.json"
            try:
                if m.exists() and json.loads(m.read_text())["checkpoints"]:
                    break
            except ValueError:
                pass
            time.sleep(0.01)
        proc.kill()
        proc.communicate()
    code, msg = _resume(out, capsys)
    assert code == 0, msg
    assert_same_run(ref, out)


@pytest.mark.slow
def test_fifty_random_kills(reference, tmp_path, capsys):
    """50 kills: at a random file operation, or from outside after a random delay."""
    ref, ops = reference
    rng = random.Random(28)
    for i in range(50):
        out = tmp_path / f"r{i}"
        if i % 2:
            _kill_at(rng.randint(1, len(ops)), out)
        else:
            proc = _spawn(ARGS + ["--out", str(out)])
            time.sleep(rng.uniform(0.5, 25.0))
            proc.kill()
            proc.communicate()
        if not (out / "manifest.json").exists() and (out / "run.npz").exists() and \
                not (out / "log").exists():
            pass                                      # it finished before the kill
        code, msg = _resume(out, capsys)
        if code is None:
            assert "killed before its first checkpoint" in msg or "no run there" in msg, msg
            assert cli.main(ARGS + ["--out", str(out)]) == 0
        assert_same_run(ref, out)
        shutil.rmtree(out)


def test_second_writer_is_refused_and_stale_lock_taken_over(tmp_path, capsys):
    out = tmp_path / "locked"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        os.makedirs(out)
        (out / ".lock").write_text(json.dumps(dict(pid=sleeper.pid, start=files._start_time(sleeper.pid),
                                                   host=os.uname().nodename, command="taichi-so run x")))
        with _one_line_error(capsys) as err:
            cli.main(SHORT + ["--out", str(out)])
        assert f"is being written by process {sleeper.pid}" in err.text
        with _one_line_error(capsys) as err:
            cli.main(["sweep", "twowheeled", "--controller", "ulr", "--grid", "wheel_size=1:1.1:2", "--seconds", "0.05",
                      "--out", str(out)])
        assert f"process {sleeper.pid}" in err.text
    finally:
        sleeper.kill()
        sleeper.wait()
    assert cli.main(SHORT + ["--out", str(out)]) == 0   # stale: taken over
    assert not (out / ".lock").exists()


class _one_line_error:
    """Context: the call returns 2 or exits with a message; .text is that one line."""

    def __init__(self, capsys):
        self.capsys, self.text = capsys, ""

    def __enter__(self):
        self.capsys.readouterr()
        return self

    def __exit__(self, kind, value, tb):
        err = self.capsys.readouterr().err
        if kind is SystemExit:
            err += str(value.code)
        elif kind is not None:
            return False
        self.text = err.strip()
        assert self.text and "\n" not in self.text and "Traceback" not in self.text, self.text
        return True


@pytest.fixture(scope="module")
def unfinished(reference, tmp_path_factory):
    """The reference command interrupted after its third commit (checkpoints at 200 and 300 of 400 steps)."""
    from taichi_so.simulation import Simulation

    out = tmp_path_factory.mktemp("unfinished") / "run"
    real, calls = Simulation.run, {"n": 0}

    def flaky(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 5:                 # the 0-step size probe, then three intervals
            raise KeyboardInterrupt
        return real(self, *a, **k)

    Simulation.run = flaky
    try:
        assert cli.main(ARGS + ["--out", str(out)]) == 130
    finally:
        Simulation.run = real
    m = json.loads((out / "manifest.json").read_text())
    assert m["done_steps"] == 300 and [c["step"] for c in m["checkpoints"]] == [200, 300]
    return out


def _tree(folder):
    return {os.path.relpath(os.path.join(r, f), folder): open(os.path.join(r, f), "rb").read()
            for r, _, fs in os.walk(folder) for f in fs}


def _copy(src, dst, damage=None):
    shutil.copytree(src, dst)
    for rel, how in (damage or {}).items():
        p = dst / rel
        p.write_bytes(p.read_bytes()[:p.stat().st_size // 2] if how == "half" else bytes(p.stat().st_size))
    return dst


def test_damaged_newest_checkpoint_falls_back_bitwise(reference, unfinished, tmp_path, capsys):
    ref, _ = reference
    for how in ("half", "zero"):
        out = _copy(unfinished, tmp_path / how, {"state/000000000300.npz": how})
        code, msg = _resume(out, capsys)
        assert code == 0 and "newest checkpoint is damaged" in msg and "step 200" in msg, msg
        assert (out / "damaged" / "state" / "000000000300.npz").exists()        # kept, not deleted
        shutil.rmtree(out / "damaged")
        assert_same_run(ref, out)
    out = _copy(unfinished, tmp_path / "chunk", {"log/000002.npz": "zero"})   # the last interval's records
    code, msg = _resume(out, capsys)
    assert code == 0 and "log/000002.npz does not match its checksum" in msg, msg
    shutil.rmtree(out / "damaged")
    assert_same_run(ref, out)


def test_damaged_and_foreign_files_give_one_line_errors(reference, unfinished, tmp_path, capsys):
    ref, _ = reference
    cases = {   # name: (folder, damage, argv, what the line says)
        "both checkpoints cut in half": (unfinished, {"state/000000000200.npz": "half", "state/000000000300.npz": "half"},
                                         ["run", "--resume"], "no consistent checkpoint"),
        "the first log chunk zeroed": (unfinished, {"log/000000.npz": "zero"}, ["run", "--resume"],
                                       "log/000000.npz does not match its checksum"),
        "the manifest cut in half": (unfinished, {"manifest.json": "half"}, ["run", "--resume"],
                                     "manifest.json: damaged"),
        "a fresh run into an unfinished one": (unfinished, {}, ARGS + ["--out"], "holds an unfinished run"),
        "run.npz cut in half, to animate": (ref, {"run.npz": "half"}, ["animate", "{}/run.npz", "--frames", "1"],
                                            "run.npz: not a taichi-so log, or damaged"),
        "run.npz zeroed, to view": (ref, {"run.npz": "zero"}, ["view", "{}/run.npz"], "run.npz: not a taichi-so log"),
        "a run log given to --from": (ref, {}, ["run", "--from", "{}/run.npz", "--seconds", "1", "--out", "{}/x"],
                                      "a run log (run.npz), not a saved state"),
        "another body's state to --from": (ref, {}, ["run", "hexapod", "--from", "{}/final_state.npz", "--out",
                                                     "{}/x"], "the saved state's body is 'twowheeled', not 'hexapod'"),
    }
    for name, (src, damage, argv, needle) in cases.items():
        out = _copy(src, tmp_path / name.replace(" ", "_").replace(",", "").replace("'", ""), damage)
        argv = [a.replace("{}", str(out)) for a in argv] + ([] if any("{}" in a for a in argv) else [str(out)])
        before = _tree(out)
        with _one_line_error(capsys) as err:
            assert cli.main(argv) != 0
        assert needle in err.text, (name, err.text)
        assert _tree(out) == before, f"{name}: files were changed"


def test_old_version_folder_and_log(reference, tmp_path, capsys):
    """A folder checkpointed by the version before manifests cannot be resumed (one line, with the
    way out); a log of that version (no 'format') still reads, the same arrays."""
    from taichi_so.logs import atomic_savez

    ref, _ = reference
    old = tmp_path / "old"
    os.makedirs(old)
    shutil.copy(ref / "final_state.npz", old / "checkpoint.npz")
    d, cfg = read_npz(ref / "run.npz", "log")
    cfg.pop("format")
    atomic_savez(old / "run.partial.npz", dict({k: v for k, v in d.items() if k not in ("config", "history")},
                                                 config=np.array(json.dumps(cfg))))
    before = _tree(old)
    with _one_line_error(capsys) as err:
        cli.main(["run", "--resume", str(old)])
    assert "older taichi-so" in err.text and f"--from {old}/checkpoint.npz" in err.text, err.text
    assert _tree(old) == before
    a, b = read_log(old / "run.partial.npz"), read_log(ref / "run.npz")
    assert all(np.array_equal(a[0][k], b[0][k]) for k in b[0]) and a[2].get("format") is None


def test_script_runs_resume_by_content(tmp_path, monkeypatch):
    """The figure scripts' memo (taichi_so/store.py): a run cut into pieces, some lost as in a kill,
    run again from scratch reads the pieces that are there and gives the plain run's records and
    state bitwise; another parameter value finds none of them."""
    import taichi_so as ts
    from taichi_so import store

    monkeypatch.setattr(store, "MEMO_PIECE_SECONDS", 0.5)            # pieces of 48 steps (record_every 3)
    rec = ("base", "sensors", "controller")

    def go(noise=0.01):
        sim = ts.Simulation("twowheeled", envs=2, seed=3, controller="ulr", params={"noise": noise})
        return sim.run(steps=400, record=rec, record_every=3), sim.snapshot()

    plain, plain_state = go()
    memo = tmp_path / "memo"
    store.set_memo_dir(memo)
    try:
        first, _ = go()
        pieces = sorted(memo.iterdir(), key=lambda p: p.stat().st_mtime_ns)
        assert len(pieces) == 9 and store._memo["hits"] == 0
        for p in pieces[4:]:                                         # as if killed in the fifth piece
            p.unlink()
        store.set_memo_dir(memo)
        again, state = go()
        assert store._memo["hits"] == 4 and store._memo["runs"] == 9
        store.set_memo_dir(memo)
        go(noise=0.02)
        assert store._memo["hits"] == 0
    finally:
        store.set_memo_dir(None)
    for out in (first, again):
        assert sorted(out) == sorted(plain) and all(np.array_equal(out[k], plain[k]) for k in plain)
    assert all(np.array_equal(state[k], plain_state[k]) for k in plain_state)


def test_figure_killed_resumes(tmp_path, capsys):
    """A figure script killed after its first run piece, started again: it reads the piece and
    writes the same JSON as an uninterrupted run; the pieces are gone afterwards."""
    argv = ["figure", "fig3_elastic_ground", "--smoke"]
    ops = tmp_path / "ops.log"
    os.environ[files.OPS_LOG_ENV] = str(ops)
    files._ops = 0
    try:
        assert cli.main(argv + ["--out", str(tmp_path / "ref")]) == 0
    finally:
        del os.environ[files.OPS_LOG_ENV]
    first_piece = next(int(line.split()[0]) for line in ops.read_text().splitlines()
                       if line.split()[1] == "rename" and "/.resume/" in line)
    out = tmp_path / "cut"
    proc = subprocess.run([sys.executable, "-m", "taichi_so.cli", *argv, "--out", str(out)],
                          env=_env(**{files.KILL_AFTER_ENV: first_piece}), capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL and len(list((out / ".resume").iterdir())) == 1, proc.stderr
    capsys.readouterr()
    assert cli.main(argv + ["--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "# resumed: 1 of 1 run pieces" in said, said
    names = [p.name for p in (tmp_path / "ref").iterdir() if p.suffix == ".json"]
    assert names and all((tmp_path / "ref" / n).read_bytes() == (out / n).read_bytes() for n in names)
    assert not (out / ".resume").exists() and not (tmp_path / "ref" / ".resume").exists()
