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
    # the embodiment stage: one body parameter at a time, its default among its values
    emb = atlas.get_stages("twowheeled", "embodiment")
    assert [s.name for s in emb] == [n for n, _ in atlas.EMBODIMENT_AXES] and all(s.envs() == 448 for s in emb)
    defaults = atlas._defaults("twowheeled", "ulr")
    assert all(defaults[n] in vals for n, vals in atlas.EMBODIMENT_AXES)
    atlas.check("twowheeled", atlas.plans("twowheeled", "embodiment"))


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


# -- the legged bodies: their figures' measures -----------------------------------------------------

@pytest.fixture(scope="module")
def hexapod(tmp_path_factory):
    out = tmp_path_factory.mktemp("atlas") / "hexapod"
    rows, _ = atlas.run("hexapod", str(out), "smoke")
    atlas.write_table(rows, str(out))
    return out


def test_hexapod_columns_are_figs_11_and_12_measures_of_the_same_run(hexapod):
    """The atlas's fig11_/fig12_ columns equal _hexapod.hexapod_measures and the figures' judges
    on the figure's own run (_hexapod.run_rule) of the same envs: the atlas's parameters and seeds."""
    import taichi_so as ts
    from taichi_so.figures import _hexapod as hx
    from taichi_so.figures import _humanoid as hu
    from taichi_so.figures import fig11_hexapod_sway as f11
    from taichi_so.figures import fig12_hexapod_jump as f12

    rows = _rows(hexapod)
    (stage, rule, plan), = atlas.plans("hexapod", "smoke")
    assert len(rows) == plan["envs"] == 4 and stage.seconds >= hu.WINDOW_S + hu.ROLL_S
    for col in atlas.FIGURE_METRICS["hexapod"] + ("pattern", "alive", "c_motion", "sensor_std", "env_seed"):
        assert col in rows[0], col
    assert not any(c.startswith(("fig8", "fig9")) for c in rows[0])
    assert plan["record_from"] == 0.0 and plan["record"] == "taichi_so.atlas:record_figures"
    assert all("record" not in p and p["record_from"] > 0 for _, _, p in atlas.plans(BODY, "smoke"))  # unchanged

    seeds = ts.env_seeds(plan["seed"], plan["envs"])
    assert [int(r["env_seed"]) for r in rows] == seeds.tolist()
    fixed = dict(hu.START, **hx.tw.protocol_setting("paper"))    # the figures' start and paper protocol ...
    assert fixed.pop("noise_tau") == 1.0 and "noise_tau" not in plan["params"]   # ... are the atlas's (its default)
    assert all(plan["params"][k] == [v] * plan["envs"] for k, v in fixed.items())
    extra = {k: np.asarray(v) for k, v in plan["params"].items() if k not in fixed}   # rate, reading, noise after
    sim, _, coarse, fine = hx.run_rule("hexapod", rule, plan["envs"], stage.seconds, seeds, "paper", extra=extra,
                                       conds=[("atlas", {})])
    m = hx.hexapod_measures(sim, coarse, fine)
    s = slice(0, plan["envs"])
    ok = dict(f11.judge(m, sim, coarse, fine, s), **f12.judge(m, sim, coarse, fine, s))
    want = dict(fig11_sways=ok["sways"], fig11_onset=m["onset"], fig11_sway_lock=m["sway_lock"],
                fig11_sway_airborne=m["sway_airborne"], fig12_jumps=ok["jumps"], fig12_after_sway=ok["after sway"],
                fig12_airborne=m["airborne"], fig12_height_acf=m["height_acf"], fig12_height_std=m["height_std"],
                fig12_jump_onset=m["jump_onset"])
    assert set(want) == set(atlas.FIGURE_METRICS["hexapod"])
    for col, values in want.items():
        for r, v in zip(rows, values):
            if isinstance(v, (bool, np.bool_)):
                assert r[col] == str(bool(v)), col
            else:
                assert r[col] == repr(float(v)), (col, r[col], v)     # bitwise, NaN included
    assert np.isfinite(m["height_std"]).all() and (m["height_std"] > 0).all()   # a moving run, not all NaN
    summ = atlas.summary([dict(r, **{c: r[c] == "True" for c in atlas.FIGURE_CLAIMS["hexapod"]}) for r in rows],
                         [], "hexapod", "smoke")
    assert all(set(g["claims"]) == set(atlas.FIGURE_CLAIMS["hexapod"]) for g in summ["shares"])


def test_atlas_maps_draws_the_smoke_atlas_and_finds_its_candidate_cells(smoke, tmp_path):
    """figure atlas_maps on the smoke atlas: its PNGs and tables; a candidate cell is one where a
    claim's label holds in more than half the seeds, recounted here from results.csv."""
    from taichi_so.figures import atlas_maps

    res = atlas_maps.main(["--atlas", str(smoke), "--out", str(tmp_path)])
    for name in ("atlas_maps.png", "atlas_chirality.png", "atlas_tables.md", "atlas_maps.json"):
        assert (tmp_path / name).exists(), name
    rows = _rows(smoke)
    groups = {}
    for r in rows:
        key = (r["stage"], r["reading"], r["eps"], r["perturbation"], r["c_init"], r.get("c_angle", ""))
        groups.setdefault(key, []).append(r["pattern"])
    want = sum(sum(p == lab for p in ps) > len(ps) / 2 for ps in groups.values()
               for lab in ("circular pattern", "aligned pattern"))
    want += sum(sum(p == "irregular" for p in ps) > len(ps) / 2 for k, ps in groups.items()
                if k[0] == "main" and float(k[2]) > 0.01)
    assert len(res["candidates"]) == want
    assert sum(s["envs"] for s in res["shares"]) == len(rows) == 20


def test_confirmation_reruns_only_the_candidate_cells_with_fresh_seeds(smoke):
    """--confirm's plan from the smoke atlas: one stage per atlas stage with candidates, holding
    exactly the candidate cells, 16 seeds from another sweep seed, 3600 s; and the judgement."""
    rows = _rows(smoke)
    found = atlas.candidates(rows)
    stages, found2 = atlas.confirm_stages(BODY, str(smoke))
    assert found2 == found
    cells = {(c["cell"]["stage"], c["cell"]["rule"], c["cell"]["reading"], float(c["cell"]["eps"]),
              c["cell"]["perturbation"]) for c in found}
    planned = set()
    for st in stages:
        assert st.name.startswith("confirm_") and st.seeds == atlas.CONFIRM_SEEDS == 16 and st.seconds == 3600.0
        assert st.seed == atlas.CONFIRM_SEED != atlas.SEED
        assert set(st.rules()) == {c["cell"]["rule"] for c in found if "confirm_" + c["cell"]["stage"] == st.name}
        for rule in st.rules():
            for (reading, eps, pert, *_), _p in st.cells(rule):
                planned.add((st.name[len("confirm_"):], rule, reading, float(eps), pert))
            plan = atlas.sweep_plan(BODY, st, rule)
            assert plan["seed"] == atlas.CONFIRM_SEED and plan["envs"] == len(st.cells(rule)) * 16
    assert planned == cells
    # the judgement: more than half of the confirmation's seeds
    c = dict(claim="CP", cell=dict(stage="main", rule="ulr", reading="measured", eps="0.001",
                                   perturbation="kick5", c_init="1.0"), holds=5, of=8)
    row = dict(stage="confirm_main", rule="ulr", reading="measured", eps="0.001", perturbation="kick5", c_init="1.0")
    for holds, confirmed in ((8, False), (9, True)):
        conf_rows = [dict(row, pattern="circular pattern")] * holds + [dict(row, pattern="circle")] * (16 - holds)
        got = atlas.confirmation([c], conf_rows)[0]
        assert (got["holds_confirm"], got["of_confirm"], got["confirmed"]) == (holds, 16, confirmed)
    with pytest.raises(atlas.ParamError, match="not a finished atlas"):
        atlas.confirm_stages(BODY, str(smoke / "nowhere"))


def test_atlas_video_tiles_the_first_env_of_each_label_replayed_bitwise(smoke, tmp_path):
    """figure atlas_video on the smoke atlas: one MP4 with a tile per label found, each the first
    row of results.csv with that label (table order), re-run alone from its sweep's plan and seed
    and ending bitwise in the final C and base position its atlas batch saved."""
    import imageio_ffmpeg

    from taichi_so.figures import atlas_video

    res = atlas_video.main(["--atlas", str(smoke), "--out", str(tmp_path), "--seconds", "2"])
    rows = _rows(smoke)
    first = {}
    for k, r in enumerate(rows):
        first.setdefault(r["pattern"], k)
    assert set(res["labels"]) == set(first) and len(res["labels"]) == len(first)
    for lab, c in res["chosen"].items():
        assert c["row_index"] == first[lab] and c["row"] == rows[first[lab]], lab
        assert c["replay"]["final_C_bitwise"] and c["replay"]["final_base_pos_bitwise"], lab
        assert c["replay"]["env_seed"] == int(rows[first[lab]]["env_seed"])
    mp4 = tmp_path / "atlas_video.mp4"
    assert mp4.exists() and (tmp_path / "atlas_video.json").exists()
    frames = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(frames)
    nx, ny = res["grid"]
    assert nx * ny >= len(first) and tuple(meta["size"]) == (nx * 320, ny * 240)
    assert sum(1 for _ in frames) == res["frames"] >= 2 * atlas_video.FPS - 2


def test_a_stage_restricted_to_some_cells_plans_only_their_rules():
    """With `only`, a rule of the stage's readings that has no kept cell is not run at all (its
    sweep would otherwise be an empty grid of default envs)."""
    st = atlas.Stage("s", (("ulr", "measured"), ("dep", "plain")), (0.01,), ("kick5",), axes=(("c_init", (1.0,)),),
                     only=(("ulr", "measured", 0.01, "kick5", 1.0),))
    assert st.rules() == ["ulr"] and len(st.cells("ulr")) == 1 and st.cells("dep") == [] and st.envs() == 8


def test_embodiment_verdicts_compare_each_value_with_the_default_of_its_stage():
    def rows(stage, value, pattern, alive, n=8):
        return [dict(stage=stage, rule="ulr", reading="measured", perturbation="kick5", eps="0.01",
                     **{stage: str(value)}, pattern=pattern if k < n // 2 + 1 else "circle",
                     alive=str(alive and k < n // 2 + 1)) for k in range(n)]

    table = (rows("motor_force", 5.0, "circle", False) + rows("motor_force", 15.0, "circle", True)
             + rows("wheel_size", 1.0, "circle", False) + rows("wheel_size", 1.15, "circular pattern", False))
    cells, verdicts = atlas.embodiment_effects(table)
    by = {(c["parameter"], c["value"]): c for c in cells}
    assert by["motor_force", 15.0]["share"]["alive"] == 5 / 8 and by["motor_force", 15.0]["moves"] == ["alive"]
    assert by["motor_force", 5.0]["moves"] == [] and by["wheel_size", 1.15]["majority"] == ["CP"]
    assert verdicts["moved"]["motor_force"] == ["ulr measured kick5 at 15: alive +0.62"]
    assert verdicts["ground"] == ["wheel_size 1.15: ulr measured kick5"]
    assert verdicts["moved"]["mass_factor"] == []
