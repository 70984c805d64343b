"""Figure scripts in smoke mode, so they cannot rot (the full runs are documented commands)."""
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
