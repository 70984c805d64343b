"""The engine's determinism and symmetry guarantees with each learning rule on, in closed loop
with TWOWHEELED: same seed, batch sizes, launch splits, snapshot/restore, mirror images."""
import numpy as np
import pytest

import taichi_so as ts
from conftest import env_slice, mirror_defect, state_hash

RULES = ["ulr", "homeokinesis", "pimax", "dep"]
COMMON = {"noise": 0.05, "wheel_size": 1.1, "s4avg": 2}
RULE_PARAMS = {
    "ulr": {"eps": 0.05, "eps_A": 0.1, "clip_C": 0.05, "clip_h": 0.05, "clip_model": 0.1},
    "homeokinesis": {"eps": 0.05, "eps_A": 0.1, "clip_C": 0.05, "clip_h": 0.05, "clip_model": 0.1, "zeta_max": 1.0},
    "pimax": {"eps": 0.01, "beta": 1.5, "learn_S": 1, "warmup": 5},    # Σ whitening, metric, act first: LPZRobots
    "dep": {"eps_A": 0.05, "chi_norm": 1, "c_init": 0.5},
}


def params(rule):
    return {**COMMON, **RULE_PARAMS[rule]}


@pytest.mark.parametrize("rule", RULES)
def test_learning_runs_are_bit_exact(rule):
    E, k = 64, 21
    a = ts.Simulation("twowheeled", envs=E, seed=5, controller=rule, params=params(rule))
    b = ts.Simulation("twowheeled", envs=E, seed=5, controller=rule, params=params(rule))
    ra = a.run(steps=240, record_every=6)
    rb = [b.run(steps=40, record_every=6) for _ in range(6)]                  # launch split
    assert state_hash(a.snapshot()) == state_hash(b.snapshot())
    assert np.array_equal(ra["C"], np.concatenate([r["C"] for r in rb]))
    assert np.abs(ra["C"][-1] - ra["C"][0]).max() > 1e-4                   # it really learned (ULR: 4e-4)
    snap = a.snapshot()                                                       # snapshot / restore
    cont = a.run(steps=100, record=("controller",))
    a.restore(snap)
    again = a.run(steps=100, record=("controller",))
    assert np.array_equal(cont["C"], again["C"]) and np.array_equal(cont["A"], again["A"])
    two = ts.Simulation("twowheeled", envs=2, seed=ts.env_seeds(5, E)[k:k + 2], controller=rule, params=params(rule))
    two.run(steps=240, record=())                 # batch of 2 (the mirror test's compiled shape) vs 64
    assert state_hash(env_slice(two.snapshot(), 0)) == state_hash(env_slice(b.snapshot(), k))


@pytest.mark.parametrize("rule", RULES)
def test_learning_mirror_image_starts_stay_mirrored(rule):
    p = {k: v for k, v in params(rule).items() if k != "noise"}
    sim = ts.Simulation("twowheeled", envs=2, controller=rule, params=p)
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
    sim.run(steps=600, record=())
    s = sim.snapshot()
    m = sim.mirror(s)
    assert mirror_defect({k: v[:1] for k, v in m.items() if np.ndim(v)},
                         {k: v[1:] for k, v in s.items() if np.ndim(v)}) == 0.0
    assert np.abs(s["ctrl_C"][0] - s["ctrl_C"][1]).max() > 1e-4           # not a symmetric state (DEP: 2e-4)
