"""The perturbation protocol's run parameters and the rotated initial C (issue 29): noise_after
(a permanent noise after the kick) leaves every run without it bitwise unchanged, is the same
RNG stream as a noise left on, is deterministic across batch sizes and launch splits and keeps
the mirror exact until it starts; c_angle starts C at c_init·R(α), mirrored to R(−α)."""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so.errors import ParamError
from taichi_so.reference import reference_replay
from conftest import env_slice, mirror_defect, state_hash

KICK = {"noise": 0.1, "noise_seconds": 1.0, "wheel_size": 1.1}     # 100 control steps of kick


def _run(controller, params, steps=300, envs=2, seed=7, record_every=5):
    sim = ts.Simulation("twowheeled", envs=envs, seed=seed, controller=controller, params=params)
    return sim, sim.run(steps=steps, record_every=record_every)


@pytest.mark.parametrize("controller", ["so2", "ulr"])
def test_noise_after_zero_is_the_run_without_it(controller):
    a, ra = _run(controller, KICK)
    b, rb = _run(controller, {**KICK, "noise_after": 0.0, "noise_after_tau": 0.4})
    assert state_hash(a.snapshot()) == state_hash(b.snapshot())
    assert np.array_equal(ra["x"], rb["x"]) and np.array_equal(ra["base_pos"], rb["base_pos"])
    c, rc = _run(controller, {**KICK, "noise_after": 0.02})
    kick = ra["time"] <= 1.0 + 1e-9                      # the records of the kick's 100 steps
    assert np.array_equal(ra["x"][kick], rc["x"][kick])
    d = np.abs(rc["x"][~kick] - ra["x"][~kick])
    assert d.max() > 0.0                                  # the noise after the kick is there


@pytest.mark.parametrize("tau", [1.0, 0.3])
def test_noise_after_is_the_same_stream_as_a_noise_left_on(tau):
    """Kick, then noise_after at the kick's level and colour = the noise never switched off."""
    on = {"noise": 0.1, "noise_tau": tau, "wheel_size": 1.1}
    a, ra = _run("so2", on)
    b, rb = _run("so2", {**on, "noise_seconds": 1.0, "noise_after": 0.1, "noise_after_tau": tau})
    assert state_hash(a.snapshot()) == state_hash(b.snapshot()) and np.array_equal(ra["x"], rb["x"])


def _uniform(seed, step, channel):
    """kernels/rng.uniform in numpy."""
    from taichi_so.kernels.rng import pcg_np

    with np.errstate(over="ignore"):
        inner = pcg_np(np.uint32(channel) + np.uint32(0x9E3779B9))
        h = pcg_np(np.uint32(seed) ^ pcg_np(np.uint32(step) ^ inner))
    return float(h) * (2.0 / 4294967296.0) - 1.0


@pytest.mark.parametrize("tau", [1.0, 0.2])
def test_noise_after_level_and_colour(tau):
    """No noise in the first 100 steps: the sensors are the noise-free run's; at step 100 the
    state is still the same, so the sensors differ by the first noise sample exactly: level*U
    (white), or the coloured state's first value sqrt(tau)*level*U; U is the hash RNG's."""
    level = 0.01
    a, ra = _run("so2", {"wheel_size": 1.1}, record_every=1, steps=120, envs=1)
    b, rb = _run("so2", {"wheel_size": 1.1, "noise": 0.0, "noise_seconds": 1.0, "noise_after": level,
                         "noise_after_tau": tau}, record_every=1, steps=120, envs=1)
    assert np.array_equal(ra["x"][:100], rb["x"][:100])            # record j: the sensors of step j
    seed = int(a.snapshot()["seed"][0])
    for i in range(2):
        want = (np.sqrt(tau) if tau < 1 else 1.0) * level * _uniform(seed, 100, i)
        assert abs(want) > 1e-4 and rb["x"][100, 0, i] - ra["x"][100, 0, i] == pytest.approx(want, abs=1e-15)
    assert np.abs(rb["x"][101:] - ra["x"][101:]).min() > 0.0


def test_noise_after_is_bitwise_the_same_in_any_batch_and_launch_split():
    E, k = 64, 29
    p = {"noise": 0.1, "noise_seconds": 0.5, "noise_after": 0.03, "noise_after_tau": 0.5,
         "wheel_size": np.linspace(1.0, 1.2, E)}
    big = ts.Simulation("twowheeled", envs=E, seed=3, controller="ulr", params=p)
    rb = big.run(steps=300, record_every=3)
    one = ts.Simulation("twowheeled", envs=1, seed=ts.env_seeds(3, E)[k:k + 1], controller="ulr",
                        params={**p, "wheel_size": p["wheel_size"][k]})
    parts = [one.run(steps=n, record_every=3) for n in (37, 13, 250)]      # the switch inside a launch
    assert state_hash(env_slice(big.snapshot(), k)) == state_hash(one.snapshot())
    assert np.array_equal(rb["x"][:, k], np.concatenate([r["x"][:, 0] for r in parts]))


def test_mirror_images_stay_mirrored_until_the_noise_after_starts():
    """Mirror-image starts, no kick, noise_after from 3 s: bitwise mirrored up to 3 s, not after
    (the hash noise is per channel, not mirror-equivariant; the symmetry tests run noise-free)."""
    sim = ts.Simulation("twowheeled", envs=2, controller="ulr",
                        params={"wheel_size": 1.1, "noise": 0.0, "noise_seconds": 3.0, "noise_after": 0.05})
    s = sim.snapshot()
    rng = np.random.default_rng(2)
    s["base_vel"][0] = rng.normal(size=6) * [0.2, 0.2, 1.0, 0.5, 0.5, 0.1]
    s["qd"][0, 1:3] = [4.0, -2.0]
    s["ctrl_C"][0] = [[1.1, 0.3], [-0.2, 0.9]]
    m = sim.mirror(s)
    for key, v in s.items():
        if np.ndim(v):
            v[1] = m[key][0]
    sim.restore(s)

    def defect():
        s = sim.snapshot()
        m = sim.mirror(s)
        return mirror_defect({k: v[:1] for k, v in m.items() if np.ndim(v)},
                             {k: v[1:] for k, v in s.items() if np.ndim(v)})
    sim.run(steps=300, record=())
    assert defect() == 0.0
    sim.run(steps=5, record=())
    assert defect() > 0.0


def test_c_angle_starts_c_at_a_scaled_rotation_mirrored_to_minus_alpha():
    a = 0.3
    for rule in ("ulr", "dep"):
        sim = ts.Simulation("twowheeled", envs=3, controller=rule,
                            params={"c_init": 1.2, "c_angle": [0.0, a, -a], "wheel_size": 1.1})
        s = sim.snapshot()
        C = s["ctrl_C"]
        assert np.array_equal(C[0], 1.2 * np.eye(2))              # alpha 0: c_init I, bit for bit
        R = 1.2 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        assert np.array_equal(C[1], R) and np.array_equal(C[2], R.T)
        assert np.array_equal(sim.mirror(s)["ctrl_C"][1], C[2])   # the mirror maps R(a) to R(-a)
        if rule == "dep":
            assert np.array_equal(s["ctrl_C_upd"], C)
    plain = ts.Simulation("twowheeled", envs=2, seed=4, controller="ulr", params=KICK)
    zero = ts.Simulation("twowheeled", envs=2, seed=4, controller="ulr", params={**KICK, "c_angle": 0.0})
    plain.run(steps=200, record=())
    zero.run(steps=200, record=())
    assert state_hash(plain.snapshot()) == state_hash(zero.snapshot())


def test_c_angle_kernel_agrees_with_the_reference_and_needs_a_2x2_c():
    x = 0.5 * np.random.default_rng(3).standard_normal((300, 2, 2))
    p = {"eps": 0.05, "c_init": 1.1, "c_angle": [0.2, -0.4]}
    out = ts.replay("ulr", x, p, m=2)
    ref = reference_replay("ulr", x, p, m=2)
    assert np.abs(out["C"] - ref["C"]).max() < 1e-12 and np.abs(out["y"] - ref["y"]).max() < 1e-12
    assert abs(np.arctan2(ref["C"][0, 1, 1, 0] - ref["C"][0, 1, 0, 1], np.trace(ref["C"][0, 1])) + 0.4) < 0.05
    from taichi_so.controllers import initial_C
    with pytest.raises(ParamError, match="c_angle.*2 x 2") as err:
        initial_C({"c_init": np.ones(2), "c_angle": np.array([0.0, 0.1])}, 2, 3)
    assert "\n" not in str(err.value)
    assert np.array_equal(initial_C({"c_init": np.ones(1), "c_angle": np.zeros(1)}, 2, 3)[0], np.eye(2, 3))
