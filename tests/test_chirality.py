"""The measure of the symmetry breaking (issue 29): chirality() and growth_rate() on data with
known answers, the theory's closed forms against its own linearisation, the mirror image of the
seed, and the measured lambda_J on the ideal plant against the linearised theory."""
import numpy as np
import pytest

import taichi_so as ts
from taichi_so import metrics
from taichi_so.figures import _chirality_theory as th
from taichi_so.figures import chirality_growth as cg

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def rot(rho, a):
    return rho * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def test_chirality_known_values():
    C = np.stack([rot(1.3, 0.4), 0.9 * np.eye(2), rot(2.0, np.pi / 2), np.zeros((2, 2)),
                  np.array([[1.0, 0.3], [0.3, 0.5]]), rot(1.0, -0.2)])[None]       # (1, 6, 2, 2)
    chi = metrics.chirality(C)[0]
    assert chi == pytest.approx([np.sin(0.4) / np.sqrt(2), 0.0, 1 / np.sqrt(2), 0.0, 0.0, np.sin(-0.2) / np.sqrt(2)],
                                abs=1e-15)
    assert metrics.mirror_odd(C)[0, 0] == pytest.approx(1.3 * np.sin(0.4))
    assert np.all(np.abs(metrics.chirality(np.random.default_rng(0).normal(size=(50, 2, 2)))) <= 1 / np.sqrt(2))
    assert metrics.chirality(5.0 * C)[0] == pytest.approx(chi)                      # scale-free
    with pytest.raises(ts.ParamError, match=r"shape \(\.\.\., 2, 2\)"):
        metrics.chirality(np.zeros((3, 2, 3)))


def test_chirality_late_is_the_mean_of_the_last_third():
    T = 9
    a = np.linspace(0.0, 0.8, T)
    C = np.stack([rot(1.0, x) for x in a])[:, None]                                  # (T, 1, 2, 2)
    assert metrics.chirality_late(C)[0] == pytest.approx(np.mean(np.sin(a[6:]) / np.sqrt(2)))
    with pytest.raises(ts.ParamError, match="late"):
        metrics.chirality_late(C, late=0.0)


def test_growth_rate_recovers_known_rates_after_a_transient():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 300.0)
    lam = np.array([0.01, -0.02, 0.0, 0.005])
    y = 1e-4 * np.exp(np.outer(t, lam)) * (1 + 0.01 * rng.standard_normal((len(t), 4)))
    y[:100] *= np.exp(-0.05 * (100 - t[:100]))[:, None]     # a transient in the first third only
    y[:, 1] *= -1                                             # a negative seed: |C_J| is what grows
    g = metrics.growth_rate(t, y)
    assert g["t0"] == 100.0 and g["t1"] == 299.0 and g["n_envs"] == 4
    assert g["per_env"] == pytest.approx(lam, abs=2e-4)
    assert g["ensemble"] == pytest.approx(np.median(lam), abs=2e-4)
    # the sign-aligned mean curve of envs with one rate is that rate
    same = 1e-4 * np.exp(0.01 * t)[:, None] * np.array([1.0, -2.0, 0.5])
    assert metrics.growth_rate(t, same)["mean_curve"] == pytest.approx(0.01, rel=1e-9)


def test_growth_rate_edge_cases_and_bad_input():
    t = np.arange(10.0)
    y = np.ones((10, 2))
    y[:, 1] = 0.0                                             # no C_J at all: no rate
    g = metrics.growth_rate(t, y)
    assert g["per_env"][0] == 0.0 and np.isnan(g["per_env"][1]) and g["ensemble"] == 0.0 and g["n_envs"] == 1
    assert metrics.growth_rate(t, np.exp(0.1 * t))["ensemble"] == pytest.approx(0.1)   # (time,) works
    with pytest.raises(ts.ParamError, match="increase"):
        metrics.growth_rate(t[::-1], y)
    with pytest.raises(ts.ParamError, match="same time axis"):
        metrics.growth_rate(t, np.ones((9, 2)))
    with pytest.raises(ts.ParamError, match="start"):
        metrics.growth_rate(t, y, start=1.0)


@pytest.mark.parametrize("rule,p", [("ulr", dict(delta_x=0)), ("ulr", dict(delta_x=1)), ("ulr", dict(delta_x=2)),
                                    ("ulr", dict(delta_x=3)), ("homeokinesis", {}),
                                    ("pimax", dict(learn_model=0, s_init=0.0)),
                                    ("pimax", dict(learn_model=0, s_init=0.0, delta_x=2))])
def test_closed_forms_are_the_linearised_drift(rule, p):
    """docs/atlas.md's formulas = the numerical linearisation of the mean drift at C = c I, where
    C_J decouples from the other mirror-odd directions."""
    s2 = 0.05 ** 2 / 3
    for c in (0.3, 0.6, -0.4):
        K = th.odd_jacobian(rule, c, s2, p)
        assert K[0, 0] == pytest.approx(th.closed_form(rule, c, s2, p), rel=1e-7, abs=1e-13)
        assert np.abs(K[0, 1:]).max() < 1e-12 * max(abs(K[0, 0]), 1e-3) and np.abs(K[1:, 0]).max() < 1e-12


def test_mirror_image_of_the_seed_gives_exactly_minus_cj():
    """Env 1 starts as the mirror image of env 0 (a symmetric, moving robot with C = I + 1e-4 J):
    its C_J and chirality are the negated ones, bit for bit, while C_J changes."""
    sim = ts.Simulation("twowheeled", envs=2, controller="ulr", params={"eps": 0.05, "c_init": 1.0})
    s = sim.snapshot()
    s["base_vel"][0] = [0.0, 0.7, 0.0, 1.2, 0.0, -0.1]       # pitch rate, forward and vertical velocity
    s["qd"][0, 1:3] = 3.0
    s["ctrl_C"][0] = np.eye(2) + cg.SEED_CJ * J
    m = sim.mirror(s)
    for key, v in s.items():
        if np.ndim(v):
            v[1] = m[key][0]
    sim.restore(s)
    C = sim.run(steps=600, record=("controller",), record_every=10)["C"]
    cj, chi = metrics.mirror_odd(C), metrics.chirality(C)
    assert cj[0, 1] == -cj[0, 0]
    assert np.array_equal(cj[:, 1], -cj[:, 0]) and np.array_equal(chi[:, 1], -chi[:, 0])
    assert cj[-1, 0] != cj[0, 0] and np.abs(C[-1, 0] - C[0, 0]).max() > 1e-6     # learning moved C (1e-5) and C_J


def test_ideal_plant_growth_rate_agrees_with_theory():
    """The ULR on x' = y + noise with its model at the truth (the theory's assumption; a learned
    model drifts by O(eps_A), docs/atlas.md): the seed's response grows at the linearised rate
    2 eps sigma2 / (1 + c) (integrated along the measured c(t)) for the measured and the
    propagated reading; the model-error reading and the paper's kick give 0. Tolerance fixed in
    chirality_growth."""
    ex = cg.EXACT                                             # the theory's assumption: the model is the plant's truth
    conds = [("ulr measured", "ulr", dict(delta_x=0, **ex), 0.1, "noise 0.05", 0.6),
             ("ulr propagated", "ulr", dict(delta_x=2, **ex), 0.1, "noise 0.05", 0.3),
             ("ulr xi", "ulr", dict(delta_x=1, **ex), 0.1, "noise 0.05", 0.6),
             ("ulr measured", "ulr", dict(delta_x=0, **ex), 0.1, "kick", 0.6)]
    seeds, calls = 8, 6000
    k, C, h = cg.run_batch("autistic", "ulr", conds, cg.PERTURBATIONS, seeds, 1, calls)
    got = []
    for i, (label, ctrl, p, rate, pert, c) in enumerate(conds):
        sl = slice(2 * seeds * i, 2 * seeds * (i + 1))
        m, even, resp = cg.measure(k, C[:, sl], h[:, sl], seeds)
        row = dict(m, unit=cg.rate_unit(ctrl, rate, cg.PERTURBATIONS[pert]["noise"]),
                   **cg.theory(ctrl, p, rate, pert, c, k, even, resp, cg.PERTURBATIONS))
        row.pop("theory_curve", None)
        got.append((label, pert, row["lambda_J"], row["theory"], cg.agrees(row)))
    assert got[0][3] > 0.5 * 2 * 0.1 * 0.05 ** 2 / 3 / 1.6 and got[1][3] > 0     # the theory predicts growth
    assert got[2][3] == 0.0 and got[3][3] == 0.0
    assert all(a for *_, a in got), got


def test_figure_smoke(tmp_path):
    res = cg.main(["--smoke", "--out", str(tmp_path)])
    assert (tmp_path / "chirality_growth.png").exists() and (tmp_path / "chirality_growth.json").exists()
    assert {r["body"] for r in res["rows"]} == {"autistic", "twowheeled"}
    assert res["claims"]["theory"]["of"] == 2
