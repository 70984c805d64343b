"""The autistic vehicle's loop x' = a tanh(c x + h) + xi runs through the engine's loop."""
import numpy as np

import taichi_so as ts
from conftest import mirror_defect

C = np.array([-1.5, -0.5, 0.5, 0.9, 1.1, 1.5, 2.0, 3.0])


def _run(c, x0, steps, **params):
    sim = ts.Simulation("autistic", envs=len(c), controller="fixed", params={"c": c, "x0": x0, **params})
    return sim, sim.run(steps=steps, record=("sensors", "motors"))["x"][:, :, 0]


def test_fixed_points_match_root_finding_and_keep_their_sign():
    from taichi_so.figures import autistic_vehicle as autistic
    sim, x = _run(C, np.where(np.arange(len(C)) % 2 == 0, 0.01, -0.01), 2000)
    for i, c in enumerate(C):
        if c > 1:
            xs = autistic.fixed_points(c)[1][0]
            assert abs(abs(x[-1, i]) - xs) < 1e-9, c
            assert np.all(np.sign(x[:, i]) == np.sign(x[0, i]))     # keeps its sign without noise
        elif 0 <= c < 1:
            assert abs(x[-1, i]) < 1e-12                              # decays to 0
        elif c < -1:
            assert abs(abs(x[-1, i]) - autistic.period_two(c)) < 1e-9   # 2-cycle +-x*
            assert np.sign(x[-1, i]) == -np.sign(x[-2, i])


def test_forward_backward_symmetry_is_bitwise():
    sim = ts.Simulation("autistic", envs=8, controller="fixed", params={"c": np.repeat(C[::2], 2),
                                                                          "x0": [0.3, -0.3] * 4})
    x = sim.run(steps=500, record=("sensors",))["x"][:, :, 0]
    assert np.array_equal(x[:, 0::2], -x[:, 1::2])
    s = sim.snapshot()
    m = sim.mirror(s, "x")
    pairs = {k: v for k, v in m.items() if np.ndim(v)}
    swapped = {k: v.reshape(4, 2, *v.shape[1:])[:, ::-1].reshape(v.shape) for k, v in pairs.items()}
    assert mirror_defect(swapped, {k: v for k, v in s.items() if np.ndim(v)}, keys=["world_x", "io_x", "io_y"]) == 0.0


def test_noise_switches_the_direction_slightly_above_the_bifurcation():
    sim, x = _run(np.array([1.1, 1.1]), 0.5, 5000, xi=np.array([0.0, 0.6]))
    assert np.all(x[:, 0] > 0)
    assert (np.diff(np.sign(x[:, 1])) != 0).sum() > 10


def test_figure_script_smoke(tmp_path):
    from taichi_so.figures import autistic_vehicle as autistic
    numbers = autistic.main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / "autistic_vehicle.png").exists()
    assert numbers["fixed_points"]["max_abs_error_vs_root_finding"] < 1e-6
    rates = numbers["switching"]["switches_per_1000_steps"]
    assert rates[1] > rates[0] > 0
