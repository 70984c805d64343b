"""Figure scripts in smoke mode, so they cannot rot (the full runs are documented commands)."""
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


@pytest.mark.parametrize("name", TWOWHEELED_FIGURES)
def test_twowheeled_figure_smoke(name, tmp_path):
    """Each script writes its PNG and JSON; every claim is counted over all seeds of its condition."""
    import json

    from taichi_so import figures

    res = figures.load(name).main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / f"{name}.png").exists()
    saved = json.loads((tmp_path / f"{name}.json").read_text())
    assert saved["figure"] == name and saved["thresholds"] and saved["setting"]["eps"] == 0.001
    for claim in res.get("claims", {}).values():
        assert claim["of"] >= 2 and 0 <= claim["holds"] <= claim["of"] and claim["verdict"]
    if name == "fig6_learning_on_off":
        assert [p["state"] for p in res["phases"]] == ["on", "off", "on", "off", "on"]


def test_every_figure_has_a_smoke_test():
    from taichi_so import figures

    tested = set(TWOWHEELED_FIGURES) | {"fig3_elastic_ground", "autistic_vehicle", "bodies"}
    assert set(figures.names()) == tested


def test_bodies_gallery_smoke(tmp_path):
    from taichi_so.figures import bodies

    written = bodies.main(["--smoke", "--out", str(tmp_path)])
    assert len(written) == 2 and all(os.path.exists(p) for p in written)
