"""Exact mirror symmetry: symmetric states stay symmetric bit for bit, mirror-image starts give
mirror-image trajectories, and a 1e-12 perturbation is detected."""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so.controllers import Linear
from conftest import mirror_defect

SYM_C = np.array([[0.9, 0.4], [0.4, 0.9]])   # commutes with the wheel swap


def _symmetric_start(sim, e=slice(None)):
    s = sim.snapshot()
    s["base_vel"][e] = [0.0, 0.7, 0.0, 1.2, 0.0, -0.1]      # pitch rate, forward and vertical velocity
    s["qd"][e, 1:3] = 3.0
    s["base_pos"][e] = [0.2, 0.0, s["base_pos"][0, 2] + 0.02]
    sim.restore(s)


def test_symmetric_state_stays_bitwise_symmetric():
    sim = ts.Simulation("twowheeled", envs=1, controller=Linear(C=SYM_C, h=[0.3, 0.3]), params={"wheel_size": 1.05})
    _symmetric_start(sim)
    assert mirror_defect(sim.mirror(sim.snapshot()), sim.snapshot()) == 0.0
    moved = 0.0
    for _ in range(10):                       # 10 x 100 control steps x 10 substeps = 1e4 substeps
        sim.run(steps=100, record=())
        s = sim.snapshot()
        assert mirror_defect(sim.mirror(s), s) == 0.0
        moved = max(moved, abs(s["base_pos"][0, 0]))
    assert moved > 1.0


def test_perturbation_breaks_the_symmetry():
    sim = ts.Simulation("twowheeled", envs=1, controller=Linear(C=SYM_C, h=[0.3, 0.3]), params={"wheel_size": 1.05})
    _symmetric_start(sim)
    s = sim.snapshot()
    s["qd"][0, 1] += 1e-12
    sim.restore(s)
    sim.run(steps=300, record=())
    s = sim.snapshot()
    assert mirror_defect(sim.mirror(s), s) > 0.0


def _random_state(sim, rng):
    s = sim.snapshot()
    s["base_vel"][0] = rng.normal(size=6) * [0.3, 0.3, 1.0, 0.5, 0.5, 0.1]
    s["qd"][0, 1:] = rng.normal(size=sim.model.nb - 1) * 3
    s["q"][0, 1:] = rng.normal(size=sim.model.nb - 1)
    yaw = rng.uniform(-1, 1)
    s["base_quat"][0] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    s["base_pos"][0, :2] = rng.normal(size=2)
    return s


@pytest.mark.parametrize("plane", ["y", "x"])
def test_mirror_image_starts_give_mirror_image_trajectories(plane):
    sim = ts.Simulation("twowheeled", envs=2, controller="so2", params={"wheel_size": 1.1})
    s = _random_state(sim, np.random.default_rng(11))
    env0 = {k: v[:1] for k, v in s.items() if np.ndim(v)}
    m = sim.mirror({k: np.concatenate([v, v]) for k, v in env0.items()}, plane)
    both = {k: np.concatenate([env0[k], m[k][1:]]) for k in env0}
    both["time_step"] = s["time_step"]
    sim.restore(both)
    for _ in range(5):
        sim.run(steps=200, record=())
        s = sim.snapshot()
        mirrored0 = sim.mirror(s, plane)
        assert mirror_defect({k: v[:1] for k, v in mirrored0.items() if np.ndim(v)},
                             {k: v[1:] for k, v in s.items() if np.ndim(v)}) == 0.0
    assert np.abs(s["base_pos"][0] - s["base_pos"][1]).max() > 0.1   # the two really differ


def test_tree21_legs_and_contacts_stay_symmetric():
    """21 segments, 10 contacts, servos and springs: the sums over partners in ABA and contacts."""
    sim = ts.Simulation("tree21", envs=1, controller="sine", params={"amplitude": 0.8, "frequency": 1.0})
    assert mirror_defect(sim.mirror(sim.snapshot()), sim.snapshot()) == 0.0
    sim.run(steps=400, record=())
    s = sim.snapshot()
    assert mirror_defect(sim.mirror(s), s) == 0.0
    assert s["base_pos"][0, 2] < 0.5   # it fell onto the ground and stands or lies there


def test_fore_aft_mirror_unavailable_with_wheel_offset():
    sim = ts.Simulation("twowheeled", envs=1, params={"wheel_offset": 0.1})
    with pytest.raises(ts.ParamError, match="not a symmetry"):
        sim.mirror(sim.snapshot(), "x")
    sim.mirror(sim.snapshot(), "y")
