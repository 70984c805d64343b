"""Sweeps split into batches, run here or on a local Ray cluster: every env's result is bitwise the
one of the same grid point in one batch; an interrupted sweep resumes without rerunning finished
batches; a failed task is retried; results.csv holds one row per env; one-line errors."""
import csv
import os
import sys

import numpy as np
import pytest

from taichi_so import cli

SWEEP = ["sweep", "twowheeled", "--grid", "wheel_size=1.0:1.2:3", "--seeds", "2", "--seconds", "4"]


def _state(path):
    with np.load(path) as z:
        return {k[6:]: z[k] for k in z.files if k.startswith("state/")}


def _rows(out):
    with open(out / "results.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def one_batch(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "one"
    assert cli.main(SWEEP + ["--out", str(out)]) == 0
    return out


def _same_as_one_batch(one, out, batch):
    """Every row but its batch number, to the last digit written (repr), and the final states bitwise."""
    strip = [{k: v for k, v in r.items() if k != "batch"} for r in _rows(out)]
    assert strip == [{k: v for k, v in r.items() if k != "batch"} for r in _rows(one)]
    assert [int(r["batch"]) for r in _rows(out)] == [e // batch for e in range(6)]
    whole = _state(one / "final_state.npz")
    for k, a in enumerate(range(0, 6, batch)):
        part = _state(out / "batches" / f"{k:04d}_state.npz")
        for name, v in part.items():
            if np.ndim(v) and name not in ("time_step",):
                assert np.array_equal(v, whole[name][a:a + len(v)]), name


def test_results_table_has_a_row_per_env(one_batch):
    rows = _rows(one_batch)
    assert len(rows) == 6 and [int(r["env"]) for r in rows] == list(range(6))
    assert sorted({float(r["wheel_size"]) for r in rows}) == [1.0, 1.1, 1.2]
    assert [int(r["seed_index"]) for r in rows] == [0, 1] * 3 and len({r["env_seed"] for r in rows}) == 6
    assert all(r["pattern"] for r in rows) and all(float(r["speed"]) >= 0 for r in rows)
    assert float(rows[0]["so2_index"]) < 0.5        # the fixed SO(2) controller's C is a rotation


def test_batches_are_bitwise_one_batch_and_a_sweep_resumes(one_batch, tmp_path, capsys):
    out = tmp_path / "split"
    assert cli.main(SWEEP + ["--batch", "3", "--out", str(out)]) == 0
    _same_as_one_batch(one_batch, out, 3)
    os.remove(out / "batches" / "0001.json")            # as if interrupted after the first batch
    os.remove(out / "results.csv")
    capsys.readouterr()
    assert cli.main(SWEEP + ["--batch", "3", "--out", str(out)]) == 0
    assert "1 of 2 batches run now" in capsys.readouterr().err
    _same_as_one_batch(one_batch, out, 3)
    assert cli.main(SWEEP[:-1] + ["5", "--batch", "3", "--out", str(out)]) == 2    # another sweep, same --out
    err = capsys.readouterr().err
    assert "holds another sweep" in err and len(err.strip().splitlines()) == 1


def test_label_map_and_its_errors(one_batch, tmp_path, capsys):
    from taichi_so.plots import plot_label_map

    rows = [dict(a=a, b=b, pattern="circle" if a > b else "rest") for a in (0.0, 1.0, 2.0) for b in (0.0, 1.0)
            for _ in range(2)]
    assert os.path.exists(plot_label_map(rows, ["a", "b"], str(tmp_path / "map.png")))
    with pytest.raises(Exception, match="needs a 1-D or 2-D grid"):
        plot_label_map(rows, ["a", "b", "c"], str(tmp_path / "x.png"))


def test_ray_missing_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    assert cli.main(SWEEP + ["--ray", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "pip install 'taichi-so[ray]'" in err and len(err.strip().splitlines()) == 1


def test_ray_sweep_is_bitwise_the_local_one_and_retries_a_failed_task(one_batch, tmp_path, monkeypatch):
    ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'taichi-so[ray]'")
    marker = tmp_path / "failed_once"
    monkeypatch.setenv("TAICHI_SO_SWEEP_FAIL_ONCE", str(marker))     # the workers inherit it
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        out = tmp_path / "ray"
        assert cli.main(SWEEP + ["--batch", "3", "--ray", "--out", str(out)]) == 0
    finally:
        ray.shutdown()
    assert marker.exists()                  # one task failed and was run again
    _same_as_one_batch(one_batch, out, 3)
