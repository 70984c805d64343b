"""The implicit ground contact against theory, at steps far beyond the explicit law's stability
limit (docs/physics.md, "Implicit contact"): static sinking m g / k, the Coulomb stopping
distance of a sliding box, and a 4 g foot on a stiff damper at 5 ms."""
import numpy as np
import pytest

import taichi_so as ts

G = 9.81


def _sphere(h, implicit, mass, envs=1, elasticity=0.5, seconds=2.0):
    sim = ts.Simulation("sphere", envs=envs, controller="constant",
                        params={"dt": h, "substeps": 1, "contact_implicit": implicit, "mass": mass, "height": 0.02,
                                "elasticity": elasticity})
    sim.run(seconds=seconds, record=())
    return sim


@pytest.mark.parametrize("h", [5e-4, 5e-3, 1e-2])
def test_resting_sphere_sinks_mg_over_k_at_large_steps(h):
    # plastic(40) on plastic(40): k = 2000 N/m; the 1 mm surface layer adds to the sinking
    sim = _sphere(h, 1.0, 1.0)
    s = sim.snapshot()
    assert 0.1 - s["base_pos"][0, 2] == pytest.approx(G / 2000.0 + 0.001, rel=1e-9)
    assert np.abs(s["base_vel"][0]).max() < 1e-9


def test_light_foot_on_a_stiff_damper_rests_at_5ms_where_the_explicit_law_fails():
    """4 g on k = 2000 N/m and c = 37.5 N s/m (elasticity 0): the explicit damper is stable only
    for h < 2 m / c = 0.21 ms. At 5 ms the implicit law settles at m g / k, the explicit one does not."""
    mass, h = 0.004, 5e-3
    assert h > 2 * mass / 37.5
    imp = _sphere(h, 1.0, mass, elasticity=0.0).snapshot()
    assert 0.1 - imp["base_pos"][0, 2] == pytest.approx(mass * G / 2000.0 + 0.001, rel=1e-6)
    assert np.abs(imp["base_vel"][0]).max() < 1e-9
    exp = _sphere(h, 0.0, mass, elasticity=0.0)
    s = exp.snapshot()
    assert exp.diverged or np.abs(s["base_vel"][0]).max() > 1e-2


@pytest.mark.parametrize("h", [5e-4, 5e-3])
def test_box_slides_the_coulomb_stopping_distance(h):
    """A 1 kg box on its 8 corners pushed to v0 = 2 m/s stops after v0^2 / (2 mu g) with
    mu = 0.8 * 0.8 (box and ground roughness). The regularised tail (|v| < mu m g slip / 4 =
    16 mm/s) adds < 1 mm; the implicit damper's lag is about h v0 / 2 (1.6 % at 5 ms)."""
    sim = ts.Simulation("box", controller="constant", params={"dt": h, "substeps": 1})
    sim.run(seconds=1.0, record=())                      # settle on the corners
    s = sim.snapshot()
    assert np.abs(s["base_vel"][0]).max() < 1e-6
    x0 = s["base_pos"][0, 0]
    s["base_vel"][0, 3] = 2.0
    sim.restore(s)
    sim.run(seconds=2.0, record=())
    s = sim.snapshot()
    assert np.abs(s["base_vel"][0]).max() < 1e-6         # at rest again
    mu = 0.8 * 0.8
    assert s["base_pos"][0, 0] - x0 == pytest.approx(2.0 ** 2 / (2 * mu * G), rel=0.02)
    assert abs(s["base_pos"][0, 1]) < 1e-12              # straight: the sliding is mirror-symmetric
