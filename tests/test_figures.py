"""Figure scripts in smoke mode, so they cannot rot (the full runs are documented commands)."""
import json
import os

import pytest

from taichi_so.figures import fig3_elastic_ground


def test_fig3_elastic_ground_smoke(tmp_path):
    res = fig3_elastic_ground.main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / "fig3_elastic_ground.png").exists() and (tmp_path / "fig3_elastic_ground.json").exists()
    big = res["rest"]["1.2"]
    assert big["sink_mm"] == pytest.approx(big["formula_mm"], rel=1e-4)     # both wheels carry the robot
    assert res["rest"]["1.0"]["trunk_clearance_mm"] < 0                      # size 1: the trunk rests on the ground
    drive = res["driving"]["1.2"]
    assert abs(drive["pitch_deg_mean"] - drive["touchdown_pitch_deg"]) < 2.0   # tilts until the trunk touches


TWOWHEELED_FIGURES = ["fig4_learning_rates", "fig5_controller_matrix", "fig6_learning_on_off", "fig7_embodiment",
                      "wheel_size_sweep", "so2_sensitivity"]


def _counted(claim, of):
    """A claim's count over `of` seeds, its seed list and its verdict agree (more than half: reproduces)."""
    assert claim["of"] == of and isinstance(claim["holds"], int)
    if "envs" in claim:
        assert claim["envs"] == sorted(set(claim["envs"])) and len(claim["envs"]) == claim["holds"]
        assert all(0 <= e < of for e in claim["envs"])
    if "fraction" in claim:            # the TWOWHEELED figures' wording (figures/_twowheeled.py)
        from taichi_so.figures import _twowheeled as tw

        assert claim["fraction"] == round(claim["holds"] / of, 3)
        assert claim["verdict"] in (tw.verdict(claim), tw.alive_verdict(claim))
    else:
        assert claim["verdict"] == ("reproduces" if claim["holds"] > of / 2 else "does not reproduce")


def _check_twowheeled(name, res, tmp_path, controller="ulr", protocol="paper"):
    """The PNG and JSON are written under the controller's and protocol's name and say both;
    every claim is counted over all seeds of its condition; every condition reports liveness."""
    import json
    import math

    from taichi_so.figures import _twowheeled as tw

    stem = f"{name}_{controller}" + tw.protocol_suffix(protocol)
    assert (tmp_path / f"{stem}.png").exists()
    saved = json.loads((tmp_path / f"{stem}.json").read_text())
    assert saved["figure"] == name and saved["thresholds"] and saved["alive_thresholds"] == tw.ALIVE
    assert saved["controller"] == controller and saved["protocol"]["name"] == protocol
    noise_s, after = saved["setting"]["noise_seconds"], saved["setting"].get("noise_after", 0.0)
    if protocol in ("paper", "noisy"):
        assert noise_s == tw.NOISE_SECONDS if protocol == "paper" else math.isinf(noise_s)
        assert after == 0.0
    else:                                   # an atlas protocol: its kick, then its permanent noise
        from taichi_so.atlas import PERTURBATIONS
        assert (noise_s, after) == (PERTURBATIONS[protocol]["noise_seconds"], PERTURBATIONS[protocol]["noise_after"])
        assert saved["protocol"]["noise_after"] == after
    assert saved["setting"]["noise"] == 0.1 and list(saved["readings"]) == list(tw.RULES[controller]["readings"])
    rate = tw.RULES[controller]["rate"]
    if controller != "dep":
        assert saved["setting"]["eps"] == 0.001
    else:
        assert "eps" not in saved["setting"] and rate == "urate"
    claims = res.get("claims", {})
    for claim in claims.values():
        _counted(claim, claim["of"])
        assert claim["of"] >= 2
    assert any(k.startswith(tw.ALIVE_CLAIM) for k in claims)
    conditions = res.get("conditions") or res.get("by_condition")
    for c in conditions.values():
        a = c["alive"]          # a count (its verdict is the alive claim's, counted above)
        assert a["of"] == c["seeds"] and a["fraction"] == round(a["holds"] / a["of"], 3)
        assert {"C_motion", "h_motion", "C_drift", "so2_index", "rotation_angle"} <= set(c["median"])
        if c["labels"]:     # a body (the ideal plant of so2_sensitivity has none)
            assert {"sensor_std", "h_periodicity"} <= set(c["median"])
    return saved


@pytest.mark.parametrize("name", TWOWHEELED_FIGURES)
def test_twowheeled_figure_smoke(name, tmp_path):
    """Each script writes its PNG and JSON (default: ULR, paper protocol)."""
    from taichi_so import figures

    res = figures.load(name).main(["--smoke", "--out", str(tmp_path)])
    _check_twowheeled(name, res, tmp_path)
    if name == "wheel_size_sweep":      # every reading x smoked wheel size measured, numbers finite
        import math
        assert set(res["by_condition"]) == {f"{r} {s}" for r in res["readings"] for s in res["wheel_sizes"]}
        assert all(math.isfinite(c["median"]["C_motion"]) and c["median"]["sensor_std"] >= 0
                   for c in res["by_condition"].values())
    if name == "so2_sensitivity":       # the setting, a physics step and the ideal plant were all run
        import math
        assert any("dt=" in k for k in res["conditions"]) and len(res["conditions"]) >= 4
        assert all(math.isfinite(c["median"]["so2_index"]) for c in res["conditions"].values())
    if name == "fig6_learning_on_off":
        assert [p["state"] for p in res["phases"]] == ["on", "off", "on", "off", "on"]
        for p in res["phases"]:
            if p["state"] == "off":     # learning off: C is frozen
                assert all(m["C_motion"] == 0.0 for m in p["median"].values())


def test_paper_protocol_stops_the_noise():
    """The paper protocol: noise for the first NOISE_SECONDS, then none; noisy: the whole run."""
    from taichi_so.figures import _twowheeled as tw

    paper, noisy = tw.Config("ulr", "paper"), tw.Config("ulr", "noisy")
    assert paper.setting["noise_seconds"] == tw.NOISE_SECONDS == 5.0 and paper.suffix == "_ulr"
    assert noisy.setting["noise_seconds"] == float("inf") and noisy.suffix == "_ulr_noisy"
    after = tw.Config("ulr", "noise0.01")      # the atlas's: the paper's kick, then noise 0.01 for good
    assert (after.setting["noise"], after.setting["noise_seconds"], after.setting["noise_after"]) == (0.1, 5.0, 0.01)
    assert after.suffix == "_ulr_noise0.01" and "0.01 for the rest of the run" in after.noise_interval
    with pytest.raises(SystemExit, match="unknown protocol 'noise7'; allowed: paper, noisy, kick60"):
        tw.protocol_setting("noise7")
    assert tw.SETTING == paper.setting and tw.READINGS == {"measured": {"delta_x": 0}, "propagated": {"delta_x": 2}}
    dep = tw.Config("dep", "paper")
    assert dep.rate == "urate" and dep.rate_key(0.01) == "urate=0.01"


def test_liveness_of_a_frozen_and_a_moving_C():
    """liveness: C_motion over 10 s lags, C_drift, sensor_std, alive by ALIVE's thresholds."""
    import numpy as np

    from taichi_so.figures import _twowheeled as tw

    t = np.concatenate([np.arange(1.0, 21.0), np.arange(20.2, 30.01, 0.2)])
    T = len(t)
    C = np.zeros((T, 2, 2, 2))
    C[:, 1, 0, 1] = 0.01 * t            # env 1: C12 grows by 0.01 per s
    x = np.zeros((T, 2, 2))
    x[:, 0, 0] = np.sin(t)              # env 0: a varying sensor
    out = dict(time=t, C=C, h=np.zeros((T, 2, 2)), x=x)
    start = 20
    live = tw.liveness(out, start)
    assert live["C_motion"][0] == 0.0 and live["C_motion"][1] == pytest.approx(0.1, rel=1e-6)
    assert live["C_drift"][1] == pytest.approx(0.01 * (t[-1] - t[start]))
    assert live["sensor_std"][1] == 0.0 and live["sensor_std"][0] > 0.1
    assert live["alive"].tolist() == [True, True]
    out["x"][:] = 0.0
    out["C"][:] = 0.0
    assert tw.liveness(out, start)["alive"].tolist() == [False, False]


def _has(controller):
    import taichi_so as ts
    return controller in ts.controller_names()


# The extra runs use fig4's smoke shapes (16 + 2 envs) of the default test above: the noisy
# protocol compiles nothing new; pimax and dep compile their own learning kernel once.
@pytest.mark.parametrize("controller, protocol", [
    ("ulr", "noisy"),
    ("ulr", "noise0.01"),              # an atlas protocol: the kick, then a permanent noise
    pytest.param("pimax", "paper", marks=pytest.mark.skipif(not _has("pimax"),
                 reason="taichi_so.controllers has no 'pimax' controller yet")),
    pytest.param("dep", "paper", marks=pytest.mark.skipif(not _has("dep"),
                 reason="taichi_so.controllers has no 'dep' controller yet")),
])
def test_fig4_other_controller_or_protocol_smoke(controller, protocol, tmp_path):
    from taichi_so import figures
    from taichi_so.figures import _twowheeled as tw

    res = figures.load("fig4_learning_rates").main(["--smoke", "--out", str(tmp_path), "--controller", controller,
                                                    "--protocol", protocol])
    _check_twowheeled("fig4_learning_rates", res, tmp_path, controller, protocol)
    rate = tw.RULES[controller]["rate"]
    readings = list(tw.RULES[controller]["readings"])
    assert set(res["conditions"]) == {f"{r} {rate}={e:g}" for r in readings for e in (0.1, 0.03, 0.01, 0.001)} | {"so2 fixed"}


def test_every_figure_has_a_smoke_test():
    from taichi_so import figures

    tested = set(TWOWHEELED_FIGURES) | {"fig3_elastic_ground", "autistic_vehicle", "bodies", "claims_table",
                                        "fig1_braitenberg_man", "sect7_3_start_in_mode", "fig14_reward_forward", "videos",
                                        "chirality_growth", "atlas_maps", "atlas_video"} | set(HUMANOID_LEARNING) \
        | set(HEXAPOD)        # chirality_growth: test_chirality; atlas_maps, atlas_video: test_atlas
    assert set(figures.names()) == tested


def test_bodies_gallery_smoke(tmp_path):
    from taichi_so.figures import bodies

    written = bodies.main(["--smoke", "--out", str(tmp_path)])
    assert len(written) == 2 and all(os.path.exists(p) for p in written)


def test_claims_table_aligns_the_rules(tmp_path):
    from taichi_so.figures import claims_table

    def write(rule, readings, rate, claims, conds):
        d = dict(seeds=16, seconds=3600.0, readings={r: {} for r in readings}, rate_parameter=rate,
                 claims={k: dict(holds=h, of=16) for k, h in claims.items()},
                 conditions={k: dict(alive=dict(holds=a, of=16), median=dict(C_motion=1e-4, sensor_std=2e-3))
                             for k, a in conds.items()})
        (tmp_path / f"fig4_learning_rates_{rule}.json").write_text(json.dumps(d))

    write("ulr", ["measured", "propagated"], "eps", {"A measured eps=0.1": 3, "A propagated eps=0.1": 9},
          {"measured eps=0.1": 1})
    write("dep", ["plain", "normalised"], "urate", {"A plain urate=0.1": 5}, {"plain urate=0.1": 16})
    text = claims_table.main(["--dir", str(tmp_path)])
    assert "| A R1 eps=0.1 | 3/16 | 5/16 |" in text
    assert "| A R2 eps=0.1 | 9/16 |  |" in text
    assert "| R1 eps=0.1 | 1/16 · C 1.0e-04 · x 2.0e-03 | 16/16 · C 1.0e-04 · x 2.0e-03 |" in text, text
    assert "dep: R1 = plain" in text and (tmp_path / "claims_table.md").exists()
    with pytest.raises(SystemExit, match="no figure JSON"):
        claims_table.main(["--dir", str(tmp_path), "--protocol", "noisy"])


def test_fig1_braitenberg_man_smoke(tmp_path):
    """The Braitenberg man's three phases in short: the numbers behind every claim are there, and
    the smoke run already separates the couplings: c = -1.2 moves with a period near 1 s, c > 0
    rests (largest sensor std below the fixed-point bound)."""
    from taichi_so.figures import _modes, fig1_braitenberg_man as fig1

    res = fig1.main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / "fig1_braitenberg_man.png").exists() and (tmp_path / "fig1_braitenberg_man.json").exists()
    assert set(res["claims"]) == {"rmp", "positive", "decay", "resume", "c_crit"}
    for k in ("rmp", "positive", "decay", "resume"):
        _counted(res["claims"][k], 2)
    run, rest = res["by_c"]["-1.2"]["hang"], res["by_c"]["0.6"]["hang"]
    assert run["amplitude"] > _modes.RUNNING["amplitude"] and 0.5 < run["period"] < 2.0
    assert rest["rest"] == 2 and rest["amplitude"] < _modes.REST
    from taichi_so.bodies.humanoid import RUN_DEFAULTS     # it runs at the body's default step
    step = RUN_DEFAULTS["dt"] / RUN_DEFAULTS["substeps"]
    assert not res["diverged"] and res["setting"]["dt"] / res["setting"]["substeps"] == pytest.approx(step)


def test_running_pattern_reads_phases_and_periods_of_synthetic_signals():
    """_modes on sines of period 1 s: the period, anti-phase (+-180 deg) and in-phase (0) pairs,
    the RMP test passes only with every pair in anti-phase, and flat signals are rest."""
    import numpy as np

    from taichi_so.figures import _modes

    dt, T = 0.02, 1000
    t = np.arange(T) * dt
    names = ["hip_l_a1", "hip_r_a1", "knee_l", "knee_r", "shoulder_l_a2", "shoulder_r_a2"]
    sign = {"hip_l_a1": 1, "hip_r_a1": -1, "knee_l": 1, "knee_r": -1, "shoulder_l_a2": -1, "shoulder_r_a2": 1}
    x = np.zeros((T, 3, len(names)))
    for i, n in enumerate(names):
        x[:, 0, i] = 0.5 * sign[n] * np.sin(2 * np.pi * t)          # env 0: the running relations
        x[:, 1, i] = 0.5 * np.sin(2 * np.pi * t)                    # env 1: everything in phase
    x[:, 2] = 0.01 * np.sin(2 * np.pi * t)[:, None]                 # env 2: a tiny motion
    r = _modes.running_pattern(x, dt, names)
    assert r["period"][:2] == pytest.approx([1.0, 1.0], abs=dt) and r["acf"][0] > 0.95
    assert abs(r["phases"]["hip_l_a1/hip_r_a1"][0]) == pytest.approx(180.0, abs=1e-6)
    assert r["phases"]["hip_l_a1/hip_r_a1"][1] == pytest.approx(0.0, abs=1e-6)
    assert r["running"].tolist() == [True, False, False] and r["rest"].tolist() == [False, False, True]


HUMANOID_LEARNING = {"fig8_bungee_least_biased": ("emerges", "together", "symmetric"),
                     "fig9_fixed_trunk_back_joint": ("emerges", "collective"),
                     "fig10_yaw_sensor": ("loops", "symmetric")}


@pytest.mark.parametrize("name", sorted(HUMANOID_LEARNING))
def test_humanoid_learning_figure_smoke(name, tmp_path):
    """ULR, 2 seeds, 60 s: every claim of both rate conditions is counted, the window's numbers
    are finite, and the mirror defect of these still nearly symmetric starts is small."""
    import math

    from taichi_so import figures

    res = figures.load(name).main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / f"{name}_ulr.png").exists() and (tmp_path / f"{name}_ulr.json").exists()
    conds = res["by_rule"]["ulr"]
    assert set(conds) == {"eps=0.001", "eps=0.01 (default)"}
    for key, c in conds.items():
        assert c["of"] == 2 and 0 < c["median_amplitude"] < 2.0 and 0 < c["median_period"] <= 30.0
        assert math.isfinite(c["median_acf"]) and 0 <= c["median_mirror_defect"] < 2.0
        for claim in HUMANOID_LEARNING[name]:
            got = res["claims"][f"ulr {key}: {claim}"]
            _counted(got, 2)
    if name == "fig10_yaw_sensor":      # hung and not looping: both turn counts small, and they agree
        env = res["per_env"]["ulr"]
        assert all(0 <= t < 0.25 for t in env["turns"]) and all(0 <= t < 0.25 for t in env["pose_turns"])
        assert max(abs(a - b) for a, b in zip(env["turns"], env["pose_turns"])) < 0.05


def test_pose_turns_count_rotations_about_the_lateral_axis_only():
    """Two full turns about the trunk's y axis count 2, also under a yaw; a pure yaw counts 0."""
    import numpy as np

    from taichi_so.figures import fig10_yaw_sensor as f10

    t = np.linspace(0.0, 4 * np.pi, 401)
    pitch = np.stack([np.cos(t / 2), 0 * t, np.sin(t / 2), 0 * t], -1)          # about body y by t
    yaw = np.stack([np.cos(t / 4), 0 * t, 0 * t, np.sin(t / 4)], -1)            # about world z by t / 2

    def mul(a, b):       # Hamilton product of (w, x, y, z) quaternions
        w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
        w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
        return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)

    q = np.stack([pitch, mul(yaw, pitch), yaw], axis=1)                          # (time, env, 4)
    half = len(t) // 2
    n = f10.pose_turns({"base_quat": q[:half]}, {"base_quat": q[half:]}, slice(0, 3))
    assert n == pytest.approx([2.0, 2.0, 0.0], abs=1e-9)


HEXAPOD = {"fig11_hexapod_sway": ("sways",), "fig12_hexapod_jump": ("jumps", "after sway"),
           "fig13_hexapod_controller": ("structured", "jumping")}


@pytest.mark.parametrize("name", sorted(HEXAPOD))
def test_hexapod_figure_smoke(name, tmp_path):
    """ULR, 2 seeds, 60 s of the drop (one compiled shape for the three): every claim counted,
    the feet were sampled (the robot stands: airborne fraction 0 after landing), the trunk height
    moved, and fig13's spreads lie between 0 and about 1."""
    from taichi_so import figures

    res = figures.load(name).main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / f"{name}_ulr.png").exists() and (tmp_path / f"{name}_ulr.json").exists()
    for key, c in res["by_rule"]["ulr"].items():
        assert c["of"] == 2 and c["median_airborne"] < 0.05 and 0 < c["median_height_std"] < 0.2
        for claim in HEXAPOD[name]:
            got = res["claims"][f"ulr {key}: {claim}"]
            _counted(got, 2)
        if name == "fig13_hexapod_controller":
            assert 0 <= c["median_hip_spread"] < 1.5 and 0.5 < c["median_hip_null"] < 1.5
    if name == "fig13_hexapod_controller":
        assert (tmp_path / f"{name}_ulr_matrices.png").exists()


def test_row_profile_spread_tells_a_circulant_from_a_random_block():
    import numpy as np

    from taichi_so.figures import fig13_hexapod_controller as f13

    rng = np.random.default_rng(0)
    circulant = np.array([np.roll(np.arange(12.0), i) for i in range(12)])
    assert f13.spread(circulant) == pytest.approx(0.0, abs=1e-12) and f13.null_spread(circulant, rng) > 0.8
    noise = rng.normal(size=(12, 12))
    assert f13.spread(noise) > 0.8 and f13.spread(np.eye(12) * 5 + 0.01 * noise) > 0.8   # c I alone is no structure


def test_sect7_3_start_in_mode_smoke(tmp_path):
    """ULR from C = -1.2 I, 2 seeds, 80 s hung + 25 s standing + 25 s hung: every claim counted;
    started in the running pattern it runs early on (the fixed wiring's RMP, learning barely
    moved C yet), and standing lowers the motion."""
    from taichi_so.figures import sect7_3_start_in_mode as s73

    res = s73.main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / "sect7_3_start_in_mode_ulr.png").exists()
    for key, d in res["by_rule"]["ulr"].items():
        assert d["of"] == 2 and d["rmp_early"] == 2 and d["median_step_early"] > 0.2
        assert d["median_amplitude_standing"] < d["median_amplitude_end"]
        for claim in s73.CLAIMS:
            got = res["claims"][f"ulr {key}: {claim}"]
            _counted(got, 2)


def test_fig14_reward_forward_smoke(tmp_path):
    """ULR, 2 seeds, 60 s, unguided/guided (fig12's shape) and the vz-sensor batch: both claims
    counted; the ULR's updates are tiny once the noise is off, so guidance barely moves the
    robot (the heading distances of guided and unguided runs agree to a centimetre) and the
    extra sensor leaves the standing height range about as it is."""
    from taichi_so.figures import fig14_reward_forward as f14

    res = f14.main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / "fig14_reward_forward_ulr.png").exists()
    d, env = res["by_rule"]["ulr"], res["per_env"]["ulr"]
    assert d["eps=0.001 vz sensor"]["of"] == 2 and d["eps=0.001 guided"]["of"] == 2
    assert 0 < abs(d["eps=0.001 unguided"]["median_forward"]) < 0.5
    assert max(abs(g) for g in env["forward_gain"]) < 0.01 and all(0.5 < r < 2 for r in env["height_ratio"])
    for c in f14.CLAIMS:
        got = res["claims"][f"ulr: {c}"]
        _counted(got, 2)


def test_heading_distance_follows_the_trunk_heading():
    """A trunk yawed by 90 degrees moving along world y moves forward; sideways steps count 0."""
    import numpy as np

    from taichi_so.figures import fig14_reward_forward as f14

    t = np.arange(5.0)
    q = np.tile([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)], (5, 2, 1))      # yaw +90 deg: x axis -> +y
    pos = np.zeros((5, 2, 3))
    pos[:, 0, 1] = 0.5 * t          # env 0 moves along its heading
    pos[:, 1, 0] = 0.5 * t          # env 1 moves sideways
    d = f14.heading_distance([{"base_pos": pos, "base_quat": q}])
    assert d[0] == pytest.approx(2.0) and d[1] == pytest.approx(0.0, abs=1e-12)


def test_videos_smoke(tmp_path):
    """S1 in three 3 s phases, the last second of each drawn at 10 fps: 30 frames of the hung,
    standing and re-hung Braitenberg man; without a figure JSON the first seed is shown and
    the index says so."""
    import imageio_ffmpeg

    from taichi_so.figures import videos
    from taichi_so.logs import read_log

    index = videos.main(["--smoke", "--out", str(tmp_path), "--figures", str(tmp_path)])
    v = index["S1"]
    assert v["seed_index"] == 0 and v["holds"] is None and "first seed" in v["note"]
    assert v["video"].endswith(".mp4") and sum(1 for _ in imageio_ffmpeg.read_frames(v["video"])) - 1 == 30
    series, _, cfg = read_log(v["log"])
    z = series["base_pos"][:, 0, 2]
    assert cfg["claim"] == "rmp" and series["time"].shape == (30,) and 0.5 < z.min() <= z.max() < 2.0


def test_videos_pick_the_first_seed_where_the_claim_holds(tmp_path):
    import json

    from taichi_so.figures import videos

    v = videos.VIDEOS["S8"]
    claims = {v.claim: {"holds": 2, "of": 16, "envs": [3, 5]}}
    (tmp_path / f"{v.figure}_dep.json").write_text(json.dumps({"claims": claims}))
    assert videos.choose(str(tmp_path), v)[:2] == (3, True)
    claims[v.claim]["envs"] = []
    (tmp_path / f"{v.figure}.json").write_text(json.dumps({"claims": claims}))
    assert videos.choose(str(tmp_path), v)[:2] == (0, False)
    # a JSON written before claims listed their seeds: the per-env measure the claim rests on
    jump = [False] * 16 + [True] * 16            # the default-rate condition's rows are not the claim's
    jump[6] = jump[9] = True
    claims = {v.claim: {"holds": 2, "of": 16}}
    (tmp_path / f"{v.figure}.json").write_text(json.dumps({"claims": claims, "per_env": {"dep": {"jump": jump}}}))
    assert videos.choose(str(tmp_path), v)[:2] == (6, True)
    claims[v.claim]["holds"] = 3                 # numbers that do not give the count: not trusted
    (tmp_path / f"{v.figure}.json").write_text(json.dumps({"claims": claims, "per_env": {"dep": {"jump": jump}}}))
    assert videos.choose(str(tmp_path), v)[:2] == (0, None)
