"""The command line: run, resume after an interrupt (bitwise), --from, sweep, figure, animate,
and one-line errors naming the bad argument."""
import json

import numpy as np
import pytest

from taichi_so import cli
from taichi_so.logs import read_log
from taichi_so.simulation import Simulation


def _series(path):
    return read_log(path)[0]


def test_run_writes_log_plot_and_snapshot(tmp_path):
    assert cli.main(["run", "twowheeled", "--seconds", "3", "--out", str(tmp_path)]) == 0
    series, params, cfg = read_log(tmp_path / "run.npz")
    assert (tmp_path / "trajectory.png").exists() and (tmp_path / "final_state.npz").exists()
    assert series["base_pos"].shape == (300, 1, 3) and series["C"].shape == (300, 1, 2, 2)
    for key in ("arch", "threads", "taichi", "taichi_so", "numpy"):
        assert key in cfg["runtime"]
    assert cfg["controller"]["name"] == "so2" and params["noise"][0] == 0.05


def test_interrupted_run_resumes_bitwise(tmp_path, monkeypatch):
    args = ["run", "twowheeled", "--seconds", "6", "--checkpoint-every", "2", "--set", "noise=0.1"]
    assert cli.main(args + ["--out", str(tmp_path / "full")]) == 0
    calls = {"n": 0}
    real_run = Simulation.run

    def flaky(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real_run(self, *a, **k)

    monkeypatch.setattr(Simulation, "run", flaky)
    assert cli.main(args + ["--out", str(tmp_path / "cut")]) == 130
    assert (tmp_path / "cut" / "manifest.json").exists()
    monkeypatch.setattr(Simulation, "run", real_run)
    assert cli.main(["run", "--resume", str(tmp_path / "cut")]) == 0
    a, b = _series(tmp_path / "full" / "run.npz"), _series(tmp_path / "cut" / "run.npz")
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert sorted(p.name for p in (tmp_path / "cut").iterdir()) == ["final_state.npz", "run.npz", "trajectory.png"]


def test_restart_from_snapshot_twice_is_identical(tmp_path):
    assert cli.main(["run", "twowheeled", "--seconds", "2", "--out", str(tmp_path / "a")]) == 0
    snap = str(tmp_path / "a" / "final_state.npz")
    for name in ("r1", "r2"):
        assert cli.main(["run", "--from", snap, "--seconds", "3", "--out", str(tmp_path / name)]) == 0
    r1, r2 = _series(tmp_path / "r1" / "run.npz"), _series(tmp_path / "r2" / "run.npz")
    assert np.array_equal(r1["base_pos"], r2["base_pos"])
    assert r1["time"][0] == pytest.approx(2.01)


@pytest.mark.parametrize("argv,needle", [
    (["run", "twowheeled", "--envs", "0"], "argument --envs: expected a positive integer, got '0'"),
    (["run", "twowheeled", "--set", "wheel_size"], "--set wheel_size: expected name=value"),
    (["run", "twowheeled", "--set", "wheel_size=big"], "--set wheel_size=big: value must be a number"),
    (["run", "twowheeled", "--seconds", "1", "--set", "wheelsize=1"], "unknown parameter 'wheelsize'"),
    (["run", "walker"], "unknown body 'walker'"),
    (["sweep", "twowheeled", "--grid", "wheel_size=1:2"], "--grid wheel_size=1:2: expected name=a:b:n"),
    (["run", "twowheeled", "--bogus"], "unrecognized arguments: --bogus (see taichi-so run --help)"),
    (["figure", "fig4_learning_rates", "--seeds", "0"], "--seeds must be >= 1"),
])
def test_bad_arguments_give_one_line_errors(argv, needle, capsys, tmp_path):
    try:
        code = cli.main(argv + ["--out", str(tmp_path)])
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 2
        msg = str(e.code) if not isinstance(e.code, int) else ""
    else:
        msg = ""
    err = capsys.readouterr().err + msg
    assert code != 0
    assert needle in err
    assert len(err.strip().splitlines()) == 1


def test_sweep_figure_list_and_animate(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert cli.main(["sweep", "twowheeled", "--grid", "wheel_size=1.0:1.2:3", "--seeds", "2", "--seconds", "4",
                     "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["envs"]) == 6 and (out / "summary.png").exists()
    assert {r["wheel_size"] for r in summary["envs"]} == {1.0, 1.1, 1.2}
    assert cli.main(["figure", "--list"]) == 0
    assert "autistic_vehicle" in capsys.readouterr().out
    assert cli.main(["run", "twowheeled", "--seconds", "1", "--out", str(tmp_path / "r")]) == 0
    assert cli.main(["animate", str(tmp_path / "r" / "run.npz"), "--frames", "3"]) == 0
    assert (tmp_path / "r" / "run.mp4").exists()                # the default: an MP4 next to the log
