"""The learning controllers in Taichi (kernels/learning.py) against the numpy reference
(taichi_so/reference.py, docs/learning.md), their exact mirror equivariance, and the
Simulation API around them (set_params, recorded C/h/A, mirror symmetry with physics).

Every replay batch uses E = 3 envs and a 1024-call chunk, so the shapes (n, m) = (2, 2) and
(3, 2) compile one replay kernel per rule, shared by the tests below."""
from types import SimpleNamespace

import numpy as np
import pytest

import taichi_so as ts
from taichi_so.controllers import LEARNING_PARAMS, mirror_rows_cols, mirror_vector
from taichi_so.errors import ParamError
from taichi_so.reference import DEFAULTS, reference_replay
from conftest import mirror_defect

E = 3
T_REF = 10_000
CLIPS = {"clip_C": 0.05, "clip_h": 0.05, "clip_model": 0.1}
KEYS = ("y", "C", "h", "A", "S", "b", "xbar", "rbar")


def _stream(T, n, seed):
    rng = np.random.default_rng(seed)
    return 0.5 * rng.standard_normal((T, E, n)), rng.standard_normal((T, E))


def _params(rule, T):
    """env 0: plain; env 1: delta_x = 1 and damping; env 2: smoothing and reward guidance.
    Learning is off for calls [T/3, T/2) in every env."""
    learning = np.ones((T, E))
    learning[T // 3:T // 2] = 0
    p = {"learning": learning, "eps_A": 0.1, "c_init": 1.1, "h_init": 0.05, "s_init": 0.1,
         "delta_x": [0, 1, 0], "damping": [0, 1e-3, 0], "s4avg": [1, 1, 3], "reward_gain": [0, 0, 2.0]}
    if rule == "ulr":
        p["eps"] = 0.05
    else:
        # Homeokinesis on an open-loop random stream is chaotic without these: a 1e-15 change of
        # the input grows to 1e-11 in the reference itself within 1e4 calls at eps = 0.02.
        p.update(CLIPS, eps=0.01, zeta_max=1.0)
    return p


def test_parameter_table_matches_the_reference():
    assert {k: p.default for k, p in LEARNING_PARAMS.items()} == DEFAULTS
    assert {"ulr", "homeokinesis"} <= set(ts.controller_names())


@pytest.mark.parametrize("rule", ["ulr", "homeokinesis"])
@pytest.mark.parametrize("n, m", [(2, 2), (3, 2)])
def test_kernel_agrees_with_reference(rule, n, m):
    x, r = _stream(T_REF, n, seed=10 * n + m)
    p = _params(rule, T_REF)
    out = ts.replay(rule, x, p, rewards=r, m=m)
    ref = reference_replay(rule, x, p, rewards=r, m=m)
    diffs = {}
    for key in KEYS:
        assert out[key].shape == ref[key].shape, key
        assert np.all(np.isfinite(out[key])), key
        diffs[key] = float(np.max(np.abs(out[key] - ref[key])) / max(1.0, np.max(np.abs(ref[key]))))
    print(f"{rule} n={n} m={m}: max relative difference over {T_REF} calls: "
          + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()))
    assert max(diffs.values()) < 1e-12, diffs
    # the run is not trivial: C moved, and it stood still while learning was off
    assert np.abs(out["C"][-1] - out["C"][0]).max() > 0.05
    off = slice(T_REF // 3, T_REF // 2)
    for key in ("C", "h", "A", "S", "b", "rbar"):
        assert np.array_equal(out[key][off], np.broadcast_to(out[key][T_REF // 3 - 1], out[key][off].shape)), key
    assert not np.array_equal(out["C"][T_REF // 2], out["C"][T_REF // 2 - 1])


def test_propagated_delta_x_agrees_with_reference():
    """delta_x 2 (sensor change, δx₊ = L δx + ξ) and 3 (PiMax: model error, propagated),
    with and without the clip of δx₊ and with a learned S, against the reference."""
    T = 4000
    x, r = _stream(T, 2, seed=5)
    p = {"eps": 0.05, "eps_A": 0.1, "c_init": 1.1, "h_init": 0.05, "s_init": 0.1,
         "delta_x": [2, 3, 3], "clip_dx": [0.0, 0.0, 0.1], "s4avg": [1, 2, 1]}
    out = ts.replay("ulr", x, p, rewards=r, m=2)
    ref = reference_replay("ulr", x, p, rewards=r, m=2)
    for key in KEYS:
        d = float(np.max(np.abs(out[key] - ref[key])) / max(1.0, np.max(np.abs(ref[key]))))
        assert d < 1e-12, (key, d)
    assert np.abs(out["C"][-1] - out["C"][0]).max() > 0.05
    plain = reference_replay("ulr", x, dict(p, delta_x=[0, 1, 1]), rewards=r, m=2)
    for e in range(3):     # the propagation changes the run, and so does the clip
        assert not np.allclose(plain["C"][-1, e], ref["C"][-1, e])
    assert not np.allclose(ref["C"][-1, 1], ref["C"][-1, 2])


def test_propagated_delta_x_is_bitwise_mirror_equivariant():
    mm = _mirror_map(2, 2, 1.0)
    x, r = _stream(2000, 2, seed=8)
    x[:, 1] = mirror_vector(x[:, 0], mm.sensor_partner, mm.sensor_sign)
    r[:, 1] = r[:, 0]
    p = {"eps": 0.05, "delta_x": 3, "clip_dx": 0.1, "s_init": 0.1, "h_init": 0.0}
    out = ts.replay("ulr", x, p, rewards=r, m=2, mirror=mm)
    assert np.abs(out["C"][-1, 0] - out["C"][0, 0]).max() > 0.05
    mirrored = _mirror_out(out, 0, mm)
    for key in KEYS:
        assert np.array_equal(mirrored[key], out[key][:, 1]), key


# -- mirror equivariance -----------------------------------------------------------------------

def _mirror_map(n, m, sign):
    """Channels 0 and 1 swap (sign ±1) for sensors and motors; a third sensor maps to itself
    with the same sign. sign = +1, n = m = 2 is TWOWHEELED's 'y' mirror."""
    sp = np.arange(n)
    sp[:2] = [1, 0]
    return SimpleNamespace(sensor_partner=sp, sensor_sign=np.full(n, float(sign)),
                           motor_partner=np.array([1, 0] + list(range(2, m))), motor_sign=np.full(m, float(sign)))


def _mirror_out(out, e, mm):
    """The mirror image of env e's outputs (T, ...)."""
    sp, ss, mp, ms = mm.sensor_partner, mm.sensor_sign, mm.motor_partner, mm.motor_sign
    return {"y": mirror_vector(out["y"][:, e], mp, ms), "h": mirror_vector(out["h"][:, e], mp, ms),
            "C": mirror_rows_cols(out["C"][:, e], mp, ms, sp, ss),
            "A": mirror_rows_cols(out["A"][:, e], sp, ss, mp, ms),
            "S": mirror_rows_cols(out["S"][:, e], sp, ss, sp, ss),
            "b": mirror_vector(out["b"][:, e], sp, ss), "xbar": mirror_vector(out["xbar"][:, e], sp, ss),
            "rbar": out["rbar"][:, e]}


@pytest.mark.parametrize("rule", ["ulr", "homeokinesis"])
@pytest.mark.parametrize("n, m, sign", [(2, 2, 1.0), (3, 2, -1.0)])
def test_kernel_is_bitwise_mirror_equivariant(rule, n, m, sign):
    T = 2000
    mm = _mirror_map(n, m, sign)
    x, r = _stream(T, n, seed=7)
    x[:, 1] = mirror_vector(x[:, 0], mm.sensor_partner, mm.sensor_sign)   # env 1 = mirror image of env 0
    r[:, 1] = r[:, 0]
    p = {"eps": 0.05, "delta_x": 1, "damping": 1e-3, "s4avg": 2, "reward_gain": 1.0, "h_init": 0.0}
    p.update(CLIPS)
    out = ts.replay(rule, x, p, rewards=r, m=m, mirror=mm)
    assert np.all(np.isfinite(out["C"]))
    assert np.abs(out["C"][-1, 0] - out["C"][0, 0]).max() > 0.05
    mirrored = _mirror_out(out, 0, mm)
    for key in KEYS:
        assert np.array_equal(mirrored[key], out[key][:, 1]), (key, np.abs(mirrored[key] - out[key][:, 1]).max())
    if rule == "homeokinesis":   # the pair basis is needed: plain Cholesky in the motor basis is not exact
        plain = ts.replay(rule, x, p, rewards=r, m=m)
        assert not np.array_equal(_mirror_out(plain, 0, mm)["C"], plain["C"][:, 1])
    # the check is sharp: a 1e-12 change of one sensor value of env 1 breaks it
    x[50, 1, 0] += 1e-12
    out = ts.replay(rule, x, p, rewards=r, m=m, mirror=mm)
    assert not np.array_equal(_mirror_out(out, 0, mm)["C"], out["C"][:, 1])


# -- replay API ----------------------------------------------------------------------------------

def test_replay_rejects_bad_input():
    x, _ = _stream(10, 2, seed=1)
    with pytest.raises(ParamError, match="'epsilon'"):
        ts.replay("ulr", x, {"epsilon": 0.1})
    with pytest.raises(ParamError, match="'eps'"):
        ts.replay("ulr", x, {"eps": np.ones((4, E))})
    with pytest.raises(ParamError, match="'eps'"):
        ts.replay("ulr", x, {"eps": -1.0})
    with pytest.raises(ParamError, match="rewards"):
        ts.replay("ulr", x, rewards=np.zeros(10))
    with pytest.raises(ParamError, match="sensors"):
        ts.replay("ulr", x[0])
    with pytest.raises(ParamError, match="output"):
        ts.replay("ulr", x, outputs=["W"])


# -- inside the Simulation ---------------------------------------------------------------------

def test_simulation_learns_stays_symmetric_and_set_params(tmp_path):
    sim = ts.Simulation("twowheeled", envs=1, controller="homeokinesis",
                        params=dict(CLIPS, eps=0.1, zeta_max=1.0, h_init=0.2))
    s = sim.snapshot()
    s["base_vel"][0] = [0.0, 0.7, 0.0, 1.2, 0.0, -0.1]
    s["qd"][0, 1:3] = 3.0
    sim.restore(s)
    assert mirror_defect(sim.mirror(sim.snapshot()), sim.snapshot()) == 0.0
    out = sim.run(steps=300)
    assert out["C"].shape == (300, 1, 2, 2) and out["A"].shape == (300, 1, 2, 2) and out["h"].shape == (300, 1, 2)
    s = sim.snapshot()
    assert np.array_equal(out["C"][-1], s["ctrl_C"]) and np.array_equal(out["A"][-1], s["ctrl_A"])
    assert np.abs(out["C"][-1] - out["C"][0]).max() > 1e-3          # it learned
    assert mirror_defect(sim.mirror(s), s) == 0.0                   # and stayed exactly symmetric
    assert s["ctrl_calls"][0] == 300

    sim.set_params({"learning": 0, "noise": 0.05})
    out = sim.run(steps=50)
    assert np.array_equal(out["C"], np.broadcast_to(s["ctrl_C"], out["C"].shape))   # frozen, not reset
    assert sim.snapshot()["ctrl_calls"][0] == 350
    sim.set_params({"learning": 1})
    out = sim.run(steps=20)
    assert not np.array_equal(out["C"][-1], s["ctrl_C"])
    assert sim.params["noise"][0] == 0.05                           # merged over the current values
    # save / load: the learned state and the changed parameters come back; the loaded copy
    # shares the pooled engine (the original's state is stashed and restored)
    sim.save(tmp_path / "hk.npz")
    other = ts.Simulation.load(tmp_path / "hk.npz")
    a, b = sim.run(steps=30), other.run(steps=30)
    assert np.array_equal(a["C"], b["C"]) and np.array_equal(a["y"], b["y"])
    assert other.params["noise"][0] == 0.05
    with pytest.raises(ParamError, match="body parameters are fixed"):
        sim.set_params({"wheel_size": 1.1})
    with pytest.raises(ParamError, match="'eps'"):
        sim.set_params({"eps": -1})
    with pytest.raises(ParamError, match="unknown parameter 'epsilon'"):
        sim.set_params({"epsilon": 0.1})


# -- PiMax and DEP -------------------------------------------------------------------------------

def _rule_params(rule, T):
    """Three envs of feature combinations; learning off for calls [T/3, T/2) in every env."""
    learning = np.ones((T, E))
    learning[T // 3:T // 2] = 0
    if rule == "pimax":
        return {"learning": learning, "eps": 0.01, "beta": 1.5, "c_init": 1.1, "h_init": 0.05,
                "delta_x": [3, 2, 0], "metric": [1, 0, 1], "sigma": [1, 1, 0], "learn_S": [0, 1, 1],
                "act_first": [1, 0, 1], "damping": [1e-5, 1e-3, 0], "s4avg": [1, 1, 3], "reward_gain": [0, 2.0, 0]}
    return {"learning": learning, "urate": [0.1, 0.05, 0.2], "chi_norm": [0, 1, 1], "indnorm": [1, 0, 2],
            "synboost": [5, 1.4, 0.5], "timedist": [1, 0, 4], "eps_A": [0, 0.05, 0.01], "s4avg": [1, 2, 1],
            "reward_gain": [0, 2.0, 0], "c_init": [0, 0.5, 1.0], "eps_h": [0.1, 0, 0.05]}


@pytest.mark.parametrize("rule", ["pimax", "dep"])
@pytest.mark.parametrize("n, m", [(2, 2), (3, 2)])
def test_new_rules_agree_with_reference(rule, n, m):
    x, r = _stream(T_REF, n, seed=20 + 10 * n + m)
    if rule == "pimax":
        # Full PiMax on an open-loop stream of std 0.5 grows C to ~7 and saturates (the 1/g′²
        # metric then scales by up to 400): rounding differences double every few hundred calls
        # (1e-15 at call 223, 1e-8 at call 9182 in the reference itself vs the kernel). At std
        # 0.25 it is not chaotic.
        x = 0.5 * x
    p = _rule_params(rule, T_REF)
    out = ts.replay(rule, x, p, rewards=r, m=m)
    ref = reference_replay(rule, x, p, rewards=r, m=m)
    assert set(out) == {"y", "C", "h", "A", "xbar", "rbar"} | ({"S", "b", "Sigma"} if rule == "pimax" else {"C_upd"})
    diffs = {k: float(np.max(np.abs(out[k] - ref[k])) / max(1.0, np.max(np.abs(ref[k])))) for k in out}
    print(f"{rule} n={n} m={m}: max relative difference over {T_REF} calls: "
          + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()))
    assert max(diffs.values()) < 1e-12, diffs
    assert all(np.all(np.isfinite(v)) for v in out.values())
    for e in range(E):                 # every env learned, and stood still while learning was off
        assert np.abs(out["C"][T_REF // 3 - 1, e] - out["C"][0, e]).max() > 0.01, e
    off = slice(T_REF // 3, T_REF // 2)
    for key in ("C", "h", "A", "rbar"):
        assert np.array_equal(out[key][off], np.broadcast_to(out[key][T_REF // 3 - 1], out[key][off].shape)), key
    assert not np.array_equal(out["C"][T_REF // 2 + 1], out["C"][T_REF // 2 - 1])


def test_pimax_without_its_features_is_the_ulr_with_propagated_errors():
    """Σ whitening, metric, clips, damping off, S learned, g′ = 1 − tanh² and learn-then-act:
    PiMax is the ULR with delta_x = 3 (docs/learning.md, PiMax)."""
    x, r = _stream(T_REF, 2, seed=31)
    common = {"eps": 0.01, "beta": 1.5, "eps_A": 0.1, "c_init": 1.1, "h_init": 0.05, "s_init": 0.05,
              "warmup": 2, "delta_x": 3, "clip_dx": 0.0, "clip_C": 0.0, "clip_h": 0.0, "clip_model": 0.0,
              "damping": 0.0, "reward_gain": [0, 1.0, 0], "s4avg": [1, 1, 2]}
    reduced = dict(common, sigma=0, metric=0, gp_offset=1.0, damping_A=0.0, learn_S=1, act_first=0)
    a = ts.replay("pimax", x, reduced, rewards=r, m=2)
    b = ts.replay("ulr", x, common, rewards=r, m=2)
    for key in KEYS:
        assert np.max(np.abs(a[key] - b[key])) < 1e-12, key
    assert np.abs(a["C"][-1] - a["C"][0]).max() > 0.05
    full = ts.replay("pimax", x, common, rewards=r, m=2)       # each PiMax feature changes the run
    for feature in ({"sigma": 1}, {"metric": 1}, {"gp_offset": 1.05}, {"act_first": 1}, {"learn_S": 0},
                    {"damping_A": 1e-3}):
        c = ts.replay("pimax", x, dict(reduced, **feature), rewards=r, m=2, outputs=("C",))
        assert not np.allclose(c["C"][-1], a["C"][-1], atol=1e-9), feature
    assert not np.allclose(full["C"][-1], a["C"][-1])


@pytest.mark.parametrize("rule", ["pimax", "dep"])
@pytest.mark.parametrize("n, m, sign", [(2, 2, 1.0), (3, 2, -1.0)])
def test_new_rules_are_bitwise_mirror_equivariant(rule, n, m, sign):
    T = 2000
    mm = _mirror_map(n, m, sign)
    x, r = _stream(T, n, seed=9)
    x[:, 1] = mirror_vector(x[:, 0], mm.sensor_partner, mm.sensor_sign)
    r[:, 1] = r[:, 0]
    if rule == "pimax":
        p = {"eps": 0.01, "beta": 1.5, "h_init": 0.0, "learn_S": 1, "reward_gain": 1.0, "warmup": 5}
        keys = KEYS + ("Sigma",)
    else:
        p = {"eps_A": 0.05, "chi_norm": 1, "timedist": 2, "reward_gain": 1.0, "c_init": 0.5}
        keys = ("y", "C", "h", "A", "xbar", "rbar", "C_upd")
    out = ts.replay(rule, x, p, rewards=r, m=m, mirror=mm)
    assert np.abs(out["C"][-1, 0] - out["C"][0, 0]).max() > 0.05

    sp, ss, mp, ms = mm.sensor_partner, mm.sensor_sign, mm.motor_partner, mm.motor_sign
    how = {"y": ("v", mp, ms), "h": ("v", mp, ms), "b": ("v", sp, ss), "xbar": ("v", sp, ss), "rbar": None,
           "C": ("M", mp, ms, sp, ss), "C_upd": ("M", mp, ms, sp, ss), "A": ("M", sp, ss, mp, ms),
           "S": ("M", sp, ss, sp, ss), "Sigma": ("M", sp, ss, sp, ss)}

    def image(o):
        """The mirror image of env 0's outputs."""
        im = {}
        for k in keys:
            h = how[k]
            im[k] = o[k][:, 0] if h is None else (mirror_vector(o[k][:, 0], *h[1:]) if h[0] == "v"
                                                 else mirror_rows_cols(o[k][:, 0], *h[1:]))
        return im

    mirrored = image(out)
    for key in keys:
        assert np.array_equal(mirrored[key], out[key][:, 1]), (key, np.abs(mirrored[key] - out[key][:, 1]).max())
    if rule == "pimax":   # the whitening solve needs the sensor pair basis
        plain = ts.replay(rule, x, p, rewards=r, m=m)
        assert not np.array_equal(image(plain)["C"], plain["C"][:, 1])
    x[50, 1, 0] += 1e-12          # sharp: a 1e-12 change of one sensor value of env 1 breaks it
    out = ts.replay(rule, x, p, rewards=r, m=m, mirror=mm)
    assert not np.array_equal(image(out)["C"], out["C"][:, 1])


@pytest.mark.parametrize("rule", ["pimax", "dep"])
def test_new_rules_in_the_simulation_set_params_and_symmetry(rule, tmp_path):
    # the physics step this plumbing test was written at (TWOWHEELED once needed 64 substeps)
    p = {"h_init": 0.2, "substeps": 64, **({"eps": 0.01} if rule == "pimax" else {})}   # PiMax's default 0.001 is slow
    sim = ts.Simulation("twowheeled", envs=1, controller=rule, params=p)
    s = sim.snapshot()
    s["base_vel"][0] = [0.0, 0.7, 0.0, 1.2, 0.0, -0.1]
    s["qd"][0, 1:3] = 3.0
    sim.restore(s)
    out = sim.run(steps=300)
    s = sim.snapshot()
    assert np.array_equal(out["C"][-1], s["ctrl_C"])
    assert np.abs(out["C"][-1] - out["C"][0]).max() > 1e-3          # it learned
    assert mirror_defect(sim.mirror(s), s) == 0.0                   # and stayed exactly symmetric
    sim.set_params({"learning": 0})
    out = sim.run(steps=50)
    assert np.array_equal(out["C"], np.broadcast_to(s["ctrl_C"], out["C"].shape))
    sim.set_params({"learning": 1})
    sim.run(steps=20)
    after = sim.snapshot()
    # learning resumed: C or h moved (a normalised DEP C can sit still while h learns)
    assert not (np.array_equal(after["ctrl_C"], s["ctrl_C"]) and np.array_equal(after["ctrl_h"], s["ctrl_h"]))
    sim.save(tmp_path / "s.npz")
    other = ts.Simulation.load(tmp_path / "s.npz")
    a, b = sim.run(steps=30), other.run(steps=30)
    assert np.array_equal(a["C"], b["C"]) and np.array_equal(a["y"], b["y"])
    with pytest.raises(ParamError, match="unknown parameter 'zeta_max'"):
        sim.set_params({"zeta_max": 1.0})


def test_new_rules_parameter_tables_match_the_reference():
    from taichi_so.controllers import DEP_PARAMS, PIMAX_PARAMS
    from taichi_so.reference import DEP_DEFAULTS, PIMAX_DEFAULTS
    assert {k: p.default for k, p in PIMAX_PARAMS.items()} == PIMAX_DEFAULTS
    assert {k: p.default for k, p in DEP_PARAMS.items()} == DEP_DEFAULTS
    shared = ("eps", "eps_A", "beta", "c_init", "h_init", "s4avg", "learning", "learn_model", "reward_gain",
              "reward_tau")
    for name in shared:            # shared names mean the same (same documented meaning) where present
        for table in (PIMAX_PARAMS, DEP_PARAMS):
            if name in table and name not in ("eps", "eps_A", "beta", "c_init"):
                a, b = table[name], LEARNING_PARAMS[name]
                assert (a.default, a.lo, a.hi, a.integer) == (b.default, b.lo, b.hi, b.integer), name
