"""The linear-momentum projection (kernels/momentum.py): a free-floating robot's centre of mass
stays put to rounding, where plain semi-implicit Euler drifts by O(h); the momentum follows the
external force exactly."""
import numpy as np

import taichi_so as ts

FREE = {"gravity": 0.0, "bungee_k": 0.0, "bungee_c": 0.0, "start_height": 10.0,
        "amplitude": 0.8, "frequency": 1.0, "phase": 0.7}


def _com(sim):
    R, p = sim.body_poses()
    m = sim.model.arrays
    c = p + np.einsum("ebij,ebj->ebi", R, m["com"])
    return (m["mass"][:, :, None] * c).sum(1) / m["mass"].sum(1)[:, None]


def test_free_floating_humanoid_keeps_its_centre_of_mass():
    """No gravity, no ground, no rope; every servo driven by a sine for 10 s at 2 ms. Env 0
    projects (the default), env 1 does not."""
    sim = ts.Simulation("humanoid", envs=2, controller="sine",
                        params={**FREE, "momentum_projection": [1, 0], "substeps": 10})
    c0 = _com(sim)
    sim.run(seconds=10.0, record=())
    drift = np.linalg.norm(_com(sim) - c0, axis=1)
    assert not sim.diverged
    assert drift[0] < 1e-10
    assert drift[1] > 1e-2          # plain Euler: about 0.3 m in 10 s here


def test_free_floating_humanoid_at_5ms_keeps_its_angular_momentum_and_stays_finite():
    """The same motion for 120 s at 5 ms: without the projection the angular momentum drifts, the
    robot spins up and the run diverges (at 57 s here); with it the robot stays finite and its
    angular momentum about the centre of mass stays 0 to rounding."""
    sim = ts.Simulation("humanoid", envs=2, controller="sine",
                        params={**FREE, "momentum_projection": [1, 0], "substeps": 4})
    sim.run(seconds=120.0, record=())
    assert list(sim.diverged) == [1]
    s = sim.snapshot()
    R, p = sim.body_poses()
    m = sim.model.arrays
    c = _com(sim)[0] - s["base_pos"][0]
    L = np.zeros(3)
    for b in range(sim.model.nb):
        cb = p[0, b] - s["base_pos"][0] + R[0, b] @ m["com"][0, b]
        I = R[0, b] @ m["inertia"][0, b] @ R[0, b].T
        om = sim.fields.scratch.v.to_numpy()[0, b, :3]
        vo = sim.fields.scratch.v.to_numpy()[0, b, 3:]
        L += I @ om + m["mass"][0, b] * np.cross(cb - c, vo + np.cross(om, cb))
    assert np.abs(L).max() < 1e-9


def test_momentum_follows_gravity_exactly_in_free_fall():
    """The same robot falling freely (gravity on, no ground reached in 1 s): the centre of mass
    falls as the discrete balance c+ = c + h v+, v+ = v + h g, i.e. exactly g h^2 n (n + 1) / 2."""
    sim = ts.Simulation("humanoid", envs=2, controller="sine", params={**FREE, "gravity": -9.81})
    h = sim.dt / sim.substeps
    c0 = _com(sim)
    n = 50 * sim.substeps
    sim.run(steps=50, record=())
    fall = c0[:, 2] - _com(sim)[:, 2]
    assert np.allclose(fall, 9.81 * h * h * n * (n + 1) / 2, rtol=1e-12, atol=0)
    assert np.abs(_com(sim)[:, :2] - c0[:, :2]).max() < 1e-12
