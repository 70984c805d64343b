"""The behaviour atlas on its smoke preset (TWOWHEELED, the ULR's two readings, 20 envs x 30 s):
the table's columns and their values, the same table however the atlas is split into batches,
the resume of an interrupted atlas, the presets' sizes as issue 29 fixes them, one-line errors."""
import csv
import json
import os

import numpy as np
import pytest

from taichi_so import atlas, cli
from taichi_so.sweep import FAIL_ONCE_ENV

BODY = "twowheeled"


def _rows(out):
    with open(out / "results.csv") as fh:
        return list(csv.DictReader(fh))


def _atlas(out, batch=atlas.BATCH, say=None):
    rows, info = atlas.run(BODY, str(out), "smoke", batch=batch, say=say)
    atlas.write_table(rows, str(out))
    return rows, info


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("atlas") / "one"
    _atlas(out)
    return out


def test_table_has_a_row_per_env_with_the_issues_columns(smoke):
    rows = _rows(smoke)
    assert len(rows) == 20 and [r["stage"] for r in rows] == ["main"] * 16 + ["basin"] * 4
    for col in ("rule", "reading", "perturbation", "eps", "c_init", "c_angle", "delta_x", "noise", "noise_seconds",
                "noise_after", "env_seed", "pattern", "speed", "periodicity", "so2_index", "alive", "c_motion",
                "chirality", "rotation_angle", "sensor_periodicity", "sensor_std", "diverged_step"):
        assert col in rows[0], col
    assert {r["reading"] for r in rows} == {"measured", "propagated"} and {r["rule"] for r in rows} == {"ulr"}
    assert {(r["reading"], r["delta_x"]) for r in rows} == {("measured", "0.0"), ("propagated", "2.0")}
    for r in rows:
        assert float(r["noise_after"]) == (0.01 if r["perturbation"] == "noise0.01" else 0.0)
        assert r["alive"] == str(float(r["c_motion"]) > atlas.ALIVE_C_MOTION)
        assert r["pattern"] in ("rest", "spin", "circle", "straight", "circular pattern", "aligned pattern",
                                "irregular")
    for r in rows[16:]:          # the basin stage starts at C = 1.2 R(alpha); eps = 0.001 keeps it close
        a = float(r["c_angle"])
        assert abs(float(r["rotation_angle"]) - a) < 0.02
        assert abs(float(r["chirality"]) - np.sin(a) / np.sqrt(2)) < 0.02
    summ = atlas.summary([dict(r, alive=r["alive"] == "True") for r in rows], [], BODY, "smoke")
    assert sum(s["envs"] for s in summ["shares"]) == 20


def test_other_batches_give_the_same_table_and_an_interrupted_atlas_resumes(smoke, tmp_path, monkeypatch):
    out = tmp_path / "split"
    marker = tmp_path / "failed_once"

    def say(msg):       # fail the first batch of the second sweep: the first one is done by then
        if "basin ulr" in msg:
            monkeypatch.setenv(FAIL_ONCE_ENV, str(marker))
    with pytest.raises(RuntimeError, match="injected failure"):
        _atlas(out, batch=6, say=say)
    assert marker.exists() and not (out / "results.csv").exists()
    said = []
    _atlas(out, batch=6, say=said.append)
    assert "  batches 3/3  0.0 s" in said            # main: its 3 batches were kept, not run again
    strip = lambda rows: [{k: v for k, v in r.items() if k != "batch"} for r in rows]  # noqa: E731
    assert strip(_rows(out)) == strip(_rows(smoke))
    assert [int(r["batch"]) for r in _rows(out)] == [e // 6 for e in range(16)] + [0] * 4


def test_presets_are_the_issues_grids():
    from taichi_so.figures import _twowheeled as tw

    sizes = {(b, s.name): s.envs() for b in atlas.PRESETS for s in atlas.get_stages(b, "full")}
    assert sizes == {("twowheeled", "main"): 6720, ("twowheeled", "basin"): 2688, ("humanoid", "main"): 672,
                     ("hexapod", "main"): 672}
    assert len(atlas.ALL_READINGS) == 7
    for rule in ("ulr", "pimax", "dep"):       # the figures' readings and setting
        assert atlas.READINGS[rule] == tw.RULES[rule]["readings"]
        assert atlas.RATE[rule] == tw.RULES[rule]["rate"]
        setting = {k: v for k, v in tw.RULES[rule]["setting"].items() if k not in ("eps", "c_init", "delta_x")}
        assert atlas.TWOWHEELED_SETTING[rule] == setting
    for body in atlas.PRESETS:                 # every parameter of every full plan is allowed
        atlas.check(body, atlas.plans(body, "full"))


def _main(argv):
    p = cli.Parser(prog="taichi-so")
    atlas.add_parser(p.add_subparsers(dest="cmd", required=True, parser_class=cli.Parser))
    args = p.parse_args(argv)
    return args.func(args)


@pytest.mark.parametrize("argv, says", [
    (["atlas", "nobody", "--list"], "body 'nobody' has no atlas"),
    (["atlas", BODY, "--preset", "huge", "--list"], "--preset 'huge' is not a preset"),
    (["atlas", BODY, "--stage", "nowhere", "--list"], "--stage 'nowhere' is not a stage"),
    (["atlas", BODY, "--smoke", "--preset", "full"], "--smoke and --preset 'full' contradict"),
])
def test_bad_arguments_are_one_line_errors(argv, says, capsys):
    assert _main(argv) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1


def test_bad_batch_and_another_atlas_in_out_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as ex:
        _main(["atlas", BODY, "--batch", "0"])
    assert ex.value.code == 2
    err = capsys.readouterr().err
    assert "--batch" in err and len(err.strip().splitlines()) == 1
    out = tmp_path / "other"
    os.makedirs(out)
    (out / "atlas.json").write_text(json.dumps(dict(body=BODY, preset="full", stages=["main"], key="0")))
    assert _main(["atlas", BODY, "--smoke", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds another atlas" in err and len(err.strip().splitlines()) == 1
    assert _main(["atlas", BODY, "--smoke", "--list"]) == 0
    assert "16 envs x 30 s" in capsys.readouterr().out
