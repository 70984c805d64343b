"""Body validation: masses and joint counts, mirror maps, rest, the ground formula, stability
under random commands — for TWOWHEELED, the wheel on a rail and the vehicle chain."""
import numpy as np
import pytest

import taichi_so as ts
from conftest import mirror_defect

G = 9.81


def test_twowheeled_rest_and_wheel_sinking_match_the_ground_formula():
    # wheel_size 1.2: the trunk clears the ground; each wheel carries half of 4.4 kg
    sim = ts.Simulation("twowheeled", controller="constant", params={"wheel_size": 1.2})
    assert sim.model.total_mass()[0] == pytest.approx(4.4)
    out = sim.run(seconds=5, record=("base", "joints"))
    k = 100 * 40 * 40 / (40 + 40)                       # rubber(40) on plastic(40): 2000 N/m
    sink = 0.3 - out["base_pos"][-1, 0, 2]
    assert sink == pytest.approx(4.4 * G / 2 / k + 0.001, rel=1e-6)
    assert np.abs(out["base_pos"][-1, 0, :2]).max() < 1e-9          # it stays where it is
    assert np.abs(out["qd"][-1]).max() < 1e-9


def test_rail_wheel_is_fore_aft_symmetric_bitwise():
    sim = ts.Simulation("rail_wheel", envs=2, controller="fixed", params={"c": 1.4})
    s = sim.snapshot()
    s["qd"][0, 3] = 2.0
    m = sim.mirror(s, "x")
    s["qd"][1], s["q"][1] = m["qd"][0], m["q"][0]
    sim.restore(s)
    sim.run(steps=500, record=())
    s = sim.snapshot()
    m = sim.mirror(s, "x")
    assert mirror_defect({k: v[:1] for k, v in m.items() if np.ndim(v)},
                         {k: v[1:] for k, v in s.items() if np.ndim(v)}) == 0.0
    assert abs(s["q"][0, 1]) > 0.5           # it rolled along the rail


def test_chain_symmetric_state_stays_symmetric_and_random_commands_stay_finite():
    sim = ts.Simulation("chain", envs=1, controller="fixed", params={"c": 1.2, "h0": 0.3})
    assert sim.model.nm == 6 and sim.model.total_mass()[0] == pytest.approx(3 * 4.4)
    sim.run(steps=300, record=())
    s = sim.snapshot()
    assert mirror_defect(sim.mirror(s, "y"), s) == 0.0
    assert s["base_pos"][0, 0] > 1.0                 # the chain drove forward together
    noisy = ts.Simulation("chain", envs=2, seed=3, controller="fixed", params={"c": [1.3, -1.0], "noise": 0.5})
    out = noisy.run(seconds=60, record=("joints",), record_every=10)
    assert not noisy.diverged and np.all(np.isfinite(out["q"]))
    yaw = out["q"][:, :, [2, 6]]                    # the couplings stay inside their stops (+ penetration)
    assert np.abs(yaw).max() < 1.2 + 0.1


@pytest.mark.parametrize("body", ["twowheeled", "rail_wheel", "chain"])
def test_ten_minutes_of_random_commands_stay_finite(body):
    """600 simulated seconds under noise-driven commands: finite, bounded speeds (no contact
    explodes), couplings inside their stops."""
    sim = ts.Simulation(body, envs=2, seed=9, controller="fixed", params={"c": [1.5, -1.5], "noise": 1.0})
    out = sim.run(seconds=600, record=("base", "joints"), record_every=50)
    assert not sim.diverged
    assert np.all(np.isfinite(out["q"])) and np.all(np.isfinite(out["base_pos"]))
    wheel_speed = 12 * 0.25 * 1.2 * 1.5      # top wheel speed with margin
    if body != "rail_wheel":
        assert np.linalg.norm(out["base_vel"], axis=-1).max() < wheel_speed
        assert out["base_pos"][:, :, 2].max() < 1.0          # nothing was thrown into the air
    lim = sim.model.has_limit[1:].astype(bool)
    if lim.any():
        hi = sim.model.arrays["limit_hi"][0, 1:][lim]
        assert np.all(np.abs(out["q"][:, :, lim]) < hi + 0.1)


def test_base_orientation_quaternion_of_any_rotation_including_half_turns():
    """model._rot_to_quat once returned a wrong quaternion for half-turns about mixed-sign axes."""
    from taichi_so.model import _rot_to_quat

    def q2m(q):
        w, x, y, z = q
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    rng = np.random.default_rng(0)
    mats = [q2m(q / np.linalg.norm(q)) for q in rng.normal(size=(200, 4))]
    mats += [np.array([[0.0, -1, 0], [-1, 0, 0], [0, 0, -1]]), np.diag([-1.0, -1, 1]), np.diag([1.0, -1, -1]), np.eye(3)]
    for R in mats:
        assert np.abs(q2m(_rot_to_quat(R)) - R).max() < 1e-12
