"""The numpy reference of the learning controllers (taichi_so/reference.py) against
docs/learning.md: hand computations, the TLE gradient, reward guidance, warm-up and
learning on/off. No Taichi is used here."""
import math

import numpy as np
import pytest

from taichi_so.reference import (DEFAULTS, ReferenceController, homeokinesis_increments,
                                 reference_replay, reward_weight)


def _sensors(T, E, n, seed=0, scale=0.5):
    return scale * np.random.default_rng(seed).standard_normal((T, E, n))


# 1. learning = 0 ------------------------------------------------------------------------------

@pytest.mark.parametrize("rule", ["ulr", "homeokinesis", "hk"])
def test_learning_off_freezes_parameters_and_y_is_the_fixed_map(rule):
    T, E, n, m = 12, 2, 3, 2
    x = _sensors(T, E, n)
    p = {"learning": 0, "c_init": 0.7, "h_init": 0.1, "a_init": 0.9, "s_init": 0.2, "s4avg": 3}
    out = reference_replay(rule, x, p, m=m)
    C0 = np.zeros((m, n))
    C0[0, 0] = C0[1, 1] = 0.7
    A0 = np.zeros((n, m))
    A0[0, 0] = A0[1, 1] = 0.9
    assert np.array_equal(out["C"], np.broadcast_to(C0, (T, E, m, n)))
    assert np.array_equal(out["h"], np.full((T, E, m), 0.1))
    assert np.array_equal(out["A"], np.broadcast_to(A0, (T, E, n, m)))
    assert np.array_equal(out["S"], np.broadcast_to(0.2 * np.eye(n), (T, E, n, n)))
    assert np.array_equal(out["b"], np.zeros((T, E, n)))
    assert np.array_equal(out["rbar"], np.zeros((T, E)))
    for k in range(T):
        for e in range(E):
            assert np.array_equal(out["y"][k, e], np.tanh(C0 @ out["xbar"][k, e] + 0.1 * np.ones(m)))


# 2. s4avg -------------------------------------------------------------------------------------

def test_s4avg_is_the_ema_and_one_means_no_smoothing():
    T, E, n = 10, 3, 2
    x = _sensors(T, E, n, seed=1)
    out = reference_replay("ulr", x, {"s4avg": [1.0, 4.0, 0.5]})
    assert np.array_equal(out["xbar"][:, 0], x[:, 0])      # s4avg = 1
    assert np.array_equal(out["xbar"][:, 2], x[:, 2])      # s4avg <= 1
    xbar = np.zeros(n)
    for k in range(T):
        xbar = xbar + (x[k, 1] - xbar) / 4.0
        assert np.array_equal(out["xbar"][k, 1], xbar)


# 3. ULR by hand, n = m = 1 --------------------------------------------------------------------

def test_ulr_hand_check_scalar_three_steps():
    x0, x1, x2 = 0.3, -0.2, 0.5
    c, h, a, s = 1.2, 0.1, 0.8, 0.1
    eps, eps_A, beta = 0.05, 0.2, 1.5
    p = {"eps": eps, "eps_A": eps_A, "beta": beta, "c_init": c, "h_init": h, "a_init": a,
         "s_init": s}
    out = reference_replay("ulr", np.array([x0, x1, x2]).reshape(3, 1, 1), p)

    y0 = math.tanh(c * x0 + h)
    y1 = math.tanh(c * x1 + h)
    # k = 2, the first learning call (warmup = 2)
    xi = x2 - (a * y1 + s * x1 + 0.0)
    gp = 1 - math.tanh(c * x1 + h) ** 2
    dx, dx_plus = x1 - x0, x2 - x1
    dy = gp * a * dx_plus
    dz = c * dx
    gamma = 2 * beta * dy * dz
    dC = eps * (dy * dx - gamma * y1 * x1)
    dh = -eps * gamma * y1
    c2, h2 = c + dC, h + dh
    y2 = math.tanh(c2 * x2 + h2)

    assert out["y"][:, 0, 0] == pytest.approx([y0, y1, y2], abs=1e-15)
    assert out["C"][:, 0, 0, 0] == pytest.approx([c, c, c2], abs=1e-15)
    assert out["h"][:, 0, 0] == pytest.approx([h, h, h2], abs=1e-15)
    assert out["A"][:, 0, 0, 0] == pytest.approx([a, a, a + eps_A * xi * y1], abs=1e-15)
    assert out["S"][:, 0, 0, 0] == pytest.approx([s, s, s + eps_A * xi * x1], abs=1e-15)
    assert out["b"][:, 0, 0] == pytest.approx([0, 0, eps_A * xi], abs=1e-15)
    assert dC != 0 and dh != 0


# 4. Homeokinesis: the time-loop error and its gradient ---------------------------------------

def _tle(C, h, A, xi, x1, lam):
    """E_TLE(C, h) = ζᵀ(CCᵀ+λI)⁻¹ζ with ζ = (A G′(C x1 + h))⁻¹ ξ, at fixed ξ, x1."""
    m = C.shape[0]
    g_prime = 1 - np.tanh(C @ x1 + h) ** 2
    zeta = np.linalg.solve(A.T @ A + lam * np.eye(m), A.T @ xi) / g_prime
    return zeta @ np.linalg.solve(C @ C.T + lam * np.eye(m), zeta)


def _tle_fixed_zeta(C, zeta, lam):
    return zeta @ np.linalg.solve(C @ C.T + lam * np.eye(C.shape[0]), zeta)


def _fd_grad(f, M, d=1e-6):
    G = np.zeros_like(M)
    for idx in np.ndindex(M.shape):
        Mp, Mm = M.copy(), M.copy()
        Mp[idx] += d
        Mm[idx] -= d
        G[idx] = (f(Mp) - f(Mm)) / (2 * d)
    return G


@pytest.mark.parametrize("seed", range(5))
def test_homeokinesis_tle_and_gradient(seed):
    rng = np.random.default_rng(100 + seed)
    n = m = 2
    lam, eps = 1e-12, 0.01
    C = np.eye(2) + 0.4 * rng.standard_normal((2, 2))
    A = np.eye(2) + 0.4 * rng.standard_normal((2, 2))
    h = 0.2 * rng.standard_normal(2)
    x1, x2 = 0.5 * rng.standard_normal(2), 0.5 * rng.standard_normal(2)
    y1 = np.tanh(C @ x1 + h)          # the output actually sent at k-1 (as in a run)
    xi = x2 - A @ y1

    q = homeokinesis_increments(C, h, A, xi, x1, y1, eps, lam)
    zeta, mu, v = q["zeta"], q["mu"], q["v"]
    # vᵀv = ζᵀ(CCᵀ)⁻¹ζ, Eq. 12
    assert v @ v == pytest.approx(zeta @ np.linalg.solve(C @ C.T, zeta), rel=1e-8)
    # ζ = (A G′)⁻¹ ξ for square A
    assert zeta == pytest.approx(np.linalg.solve(A @ np.diag(q["g_prime"]), xi), rel=1e-8)
    # μvᵀ = −½ ∂/∂C [ζᵀ(CCᵀ)⁻¹ζ] at fixed ζ (the exact gradient is −2 μ μᵀ C = −2 μ vᵀ)
    G_zeta = _fd_grad(lambda M: _tle_fixed_zeta(M, zeta, lam), C)
    assert np.outer(mu, v) == pytest.approx(-0.5 * G_zeta, rel=1e-5, abs=1e-7)
    # With y1 = tanh(C x1 + h) the whole rule is the gradient of E_TLE(C, h) at fixed ξ, x1
    # (the γ term is the derivative through g′): ΔC = −(ε/2) ∂E/∂C, Δh = −(ε/2) ∂E/∂h.
    G_C = _fd_grad(lambda M: _tle(M, h, A, xi, x1, lam), C)
    G_h = _fd_grad(lambda v_: _tle(C, v_, A, xi, x1, lam), h)
    assert q["dC"] == pytest.approx(-0.5 * eps * G_C, rel=1e-5, abs=1e-9)
    assert q["dh"] == pytest.approx(-0.5 * eps * G_h, rel=1e-5, abs=1e-9)
    # so the update is a descent direction
    assert np.sum(q["dC"] * G_C) < 0
    assert _tle(C + q["dC"], h + q["dh"], A, xi, x1, lam) < _tle(C, h, A, xi, x1, lam)

    # The controller's step does the same thing (learn_model = 0 keeps A fixed).
    ctrl = ReferenceController("hk", n, m, {"c_init": 1.0})
    ctrl.state.update(C=C.copy(), h=h.copy(), A=A.copy(), xbar=x1.copy(), xbar1=x1.copy(),
                      y1=y1.copy(), calls=5)
    y = ctrl.step(x2, {"eps": eps, "reg": lam, "learn_model": 0})
    assert np.array_equal(ctrl.state["C"], C + q["dC"])
    assert np.array_equal(ctrl.state["h"], h + q["dh"])
    assert np.array_equal(ctrl.state["A"], A)
    assert np.array_equal(y, np.tanh((C + q["dC"]) @ x2 + (h + q["dh"])))


# Unclipped homeokinesis on open-loop random sensors saturates within tens of calls (g′ → 0,
# ζ → ∞); the runs below use LPZRobots' update clipping.
CLIPS = {"clip_C": 0.05, "clip_h": 0.05, "clip_model": 0.1}


def test_homeokinesis_nonsquare_runs():
    out = reference_replay("homeokinesis", _sensors(200, 2, 3, seed=3), dict(CLIPS, eps=0.05), m=2)
    assert out["C"].shape == (200, 2, 2, 3) and out["A"].shape == (200, 2, 3, 2)
    assert np.all(np.isfinite(out["C"])) and not np.array_equal(out["C"][-1], out["C"][0])


# 5. Reward guidance ---------------------------------------------------------------------------

@pytest.mark.parametrize("rule", ["ulr", "hk"])
def test_reward_gain_zero_is_exactly_unguided(rule):
    x = _sensors(30, 2, 2, seed=4)
    r = np.random.default_rng(5).standard_normal((30, 2))
    p = dict(CLIPS, eps=0.1, damping=1e-3)
    a = reference_replay(rule, x, p)
    b = reference_replay(rule, x, p, rewards=r)
    assert np.all(np.isfinite(a["C"]))
    for key in ("y", "C", "h", "A", "S", "b", "xbar"):
        assert np.array_equal(a[key], b[key]), key
    assert not np.array_equal(a["rbar"], b["rbar"])   # r̄ still tracks the reward


def test_constant_reward_weight_tends_to_one():
    T, tau, r, kappa, warmup = 400, 20.0, 0.8, 3.0, 2
    x = _sensors(T, 1, 2, seed=6)
    ctrl = ReferenceController("ulr", 2)
    w = []
    for k in range(T):
        ctrl.step(x[k, 0], {"reward_gain": kappa, "reward_tau": tau}, r)
        w.append(ctrl.last.get("w"))
    # r̄ after the first k - warmup + 1 learning calls: r (1 − (1 − 1/τ)^(calls))
    assert ctrl.state["rbar"] == pytest.approx(r * (1 - (1 - 1 / tau) ** (T - warmup)), rel=1e-12)
    assert w[warmup] == pytest.approx(2 / (1 + math.exp(-kappa * r)), rel=1e-15)
    assert w[-1] == pytest.approx(1.0, abs=1e-6)
    assert all(w[k] > w[k + 1] > 1 for k in range(warmup, T - 1))


@pytest.mark.parametrize("rule", ["ulr", "hk"])
def test_reward_above_mean_scales_first_update(rule):
    T, kappa, r = 3, 2.0, 0.5                      # warmup 2: one learning call, r̄ = 0
    x = _sensors(T, 1, 2, seed=7)
    rewards = np.full((T, 1), r)
    p = {"eps": 0.1, "eps_A": 0.3}
    plain = reference_replay(rule, x, p, rewards=rewards)
    guided = reference_replay(rule, x, dict(p, reward_gain=kappa), rewards=rewards)
    w = 2 / (1 + math.exp(-kappa * r))
    assert w > 1 and reward_weight(r, 0.0, kappa) == pytest.approx(w, rel=1e-15)
    C0, h0 = plain["C"][1, 0], plain["h"][1, 0]
    dC, dh = plain["C"][2, 0] - C0, plain["h"][2, 0] - h0
    assert np.abs(dC).max() > 1e-4
    assert guided["C"][2, 0] - C0 == pytest.approx(w * dC, rel=1e-9, abs=1e-15)
    assert guided["h"][2, 0] - h0 == pytest.approx(w * dh, rel=1e-9, abs=1e-15)
    for key in ("A", "S", "b"):                      # the model is not reward-weighted
        assert np.array_equal(guided[key], plain[key])
    assert guided["rbar"][2, 0] == pytest.approx(r / DEFAULTS["reward_tau"], rel=1e-15)


# 6. delta_x = 1: prediction errors -----------------------------------------------------------

def test_ulr_prediction_error_hand_check_scalar_four_steps():
    xs = [0.3, -0.2, 0.5, 0.1]
    c, h, a, s, b = 1.1, -0.05, 0.9, 0.0, 0.0
    eps, eps_A, beta = 0.2, 0.3, 1.5
    p = {"eps": eps, "eps_A": eps_A, "beta": beta, "c_init": c, "h_init": h, "a_init": a,
         "delta_x": 1}
    out = reference_replay("ulr", np.array(xs).reshape(4, 1, 1), p)

    y0 = math.tanh(c * xs[0] + h)
    y1 = math.tanh(c * xs[1] + h)
    # k = 2: first learning call; ξ_{k-1} = 0, so δx = 0 and the controller does not move
    xi2 = xs[2] - (a * y1 + s * xs[1] + b)
    dy = (1 - math.tanh(c * xs[1] + h) ** 2) * a * xi2
    gamma = 2 * beta * dy * (c * 0.0)
    dC2 = eps * (dy * 0.0 - gamma * y1 * xs[1])
    assert dC2 == 0.0
    a, s, b = a + eps_A * xi2 * y1, s + eps_A * xi2 * xs[1], b + eps_A * xi2
    y2 = math.tanh(c * xs[2] + h)
    # k = 3: δx = ξ_2, δx₊ = ξ_3 (with the model after the k = 2 update)
    xi3 = xs[3] - (a * y2 + s * xs[2] + b)
    gp = 1 - math.tanh(c * xs[2] + h) ** 2
    dy = gp * a * xi3
    dz = c * xi2
    gamma = 2 * beta * dy * dz
    dC3 = eps * (dy * xi2 - gamma * y2 * xs[2])
    dh3 = -eps * gamma * y2
    c3, h3 = c + dC3, h + dh3
    a3 = a + eps_A * xi3 * y2
    y3 = math.tanh(c3 * xs[3] + h3)

    assert out["y"][:, 0, 0] == pytest.approx([y0, y1, y2, y3], abs=1e-15)
    assert out["C"][:, 0, 0, 0] == pytest.approx([1.1, 1.1, 1.1, c3], abs=1e-15)
    assert out["h"][:, 0, 0] == pytest.approx([-0.05, -0.05, -0.05, h3], abs=1e-15)
    assert out["A"][3, 0, 0, 0] == pytest.approx(a3, abs=1e-15)
    assert out["xi1"][:, 0, 0] == pytest.approx([0, 0, xi2, xi3], abs=1e-15)
    assert abs(dC3) > 1e-4
    # and it differs from delta_x = 0
    out0 = reference_replay("ulr", np.array(xs).reshape(4, 1, 1), dict(p, delta_x=0))
    assert out0["C"][2, 0, 0, 0] != out["C"][2, 0, 0, 0]


# 7. Warm-up and learning schedules ------------------------------------------------------------

@pytest.mark.parametrize("rule", ["ulr", "hk"])
def test_no_change_during_warmup(rule):
    T, warmup = 9, 5
    x = _sensors(T, 2, 2, seed=8)
    out = reference_replay(rule, x, {"warmup": warmup, "eps": 0.1, "damping": 1e-3},
                           rewards=np.ones((T, 2)))
    for key in ("C", "h", "A", "S", "b", "rbar"):
        for k in range(1, warmup):
            assert np.array_equal(out[key][k], out[key][0]), (key, k)
    for key in ("C", "A", "b", "rbar"):
        assert not np.array_equal(out[key][warmup], out[key][warmup - 1]), key


def test_learning_schedule_off_then_on():
    T, E = 30, 2
    x = _sensors(T, E, 2, seed=9)
    learning = np.ones((T, E))
    learning[10:20] = 0
    out = reference_replay("ulr", x, {"learning": learning, "eps": 0.1})
    for key in ("C", "h", "A", "S", "b"):
        for k in range(10, 20):
            assert np.array_equal(out[key][k], out[key][9]), (key, k)
        assert not np.array_equal(out[key][20], out[key][19]), key
    for k in range(10, 20):
        for e in range(E):
            assert np.array_equal(out["y"][k, e], np.tanh(out["C"][9, e] @ x[k, e] + out["h"][9, e]))
    # a run that never switches learning off differs
    full = reference_replay("ulr", x, {"eps": 0.1})
    assert np.array_equal(full["C"][:10], out["C"][:10])
    assert not np.array_equal(full["C"][10], out["C"][10])


# Parameters and envs ----------------------------------------------------------------------------

def test_per_env_params_equal_separate_runs():
    x = _sensors(15, 2, 2, seed=10)
    both = reference_replay("ulr", x, {"eps": [0.05, 0.2], "c_init": np.array([1.0, -1.2])})
    for e, (eps, c) in enumerate([(0.05, 1.0), (0.2, -1.2)]):
        one = reference_replay("ulr", x[:, e:e + 1], {"eps": eps, "c_init": c})
        for key in ("y", "C", "h", "A"):
            assert np.array_equal(both[key][:, e], one[key][:, 0]), key


def test_unknown_parameter_and_bad_shapes_raise():
    x = _sensors(4, 2, 2)
    with pytest.raises(ValueError, match="'epsilon'"):
        reference_replay("ulr", x, {"epsilon": 0.1})
    with pytest.raises(ValueError, match="'eps'"):
        reference_replay("ulr", x, {"eps": np.ones(3)})
    with pytest.raises(ValueError, match="rule"):
        reference_replay("sox", x)
    with pytest.raises(ValueError, match="'zeta_max'"):
        reference_replay("dep", x, {"zeta_max": 1.0})
    with pytest.raises(ValueError):
        reference_replay("ulr", x[0])
    with pytest.raises(ValueError, match="rewards"):
        reference_replay("ulr", x, rewards=np.zeros(4))


def test_clipping_bounds_the_increments():
    x = _sensors(20, 1, 2, seed=11, scale=2.0)
    out = reference_replay("ulr", x, {"eps": 5.0, "eps_A": 5.0, "clip_C": 0.01, "clip_h": 0.02,
                                      "clip_model": 0.03})
    assert np.abs(np.diff(out["C"], axis=0)).max() <= 0.01 + 1e-15
    assert np.abs(np.diff(out["h"], axis=0)).max() <= 0.02 + 1e-15
    for key in ("A", "S", "b"):
        assert np.abs(np.diff(out[key], axis=0)).max() <= 0.03 + 1e-15
    assert np.abs(np.diff(out["C"], axis=0)).max() == pytest.approx(0.01)


def test_controller_params_persist_and_step_overrides():
    x = _sensors(12, 1, 2, seed=12)
    p = {"eps": 0.2, "beta": 2.0, "c_init": -1.2}
    ref = reference_replay("ulr", x, p)
    ctrl = ReferenceController("ulr", 2, params=p)
    ys = np.array([ctrl.step(x[k, 0]) for k in range(12)])
    assert np.array_equal(ys, ref["y"][:, 0])
    assert np.array_equal(ctrl.state["C"], ref["C"][-1, 0])
    ctrl.step(x[0, 0], {"learning": 0})
    assert np.array_equal(ctrl.state["C"], ref["C"][-1, 0])
    assert ctrl.params["learning"] == 1.0


# 8. PiMax and DEP by hand ----------------------------------------------------------------------

def test_pimax_first_learning_call_by_hand():
    """n = m = 1, LPZRobots' defaults except warmup 2: the first learning call (k = 2) with
    ξ_{k−1} = 0, so δs₁ = 0 and only the model and Σ move; then k = 3 by hand."""
    from taichi_so.reference import PIMAX_DEFAULTS as P
    xs = [0.3, -0.2, 0.5, 0.1]
    out = reference_replay("pimax", np.array(xs).reshape(4, 1, 1), {"warmup": 2, "eps": 0.01, "beta": 1.5})
    c, h, a, s, b, sig = 1.0, 0.0, 1.0, 0.05, 0.0, 0.01
    y = [math.tanh(c * xs[0]), math.tanh(c * xs[1])]       # act first: y_k with C before the update
    # k = 2
    y.append(math.tanh(c * xs[2]))
    xi2 = xs[2] - (a * y[1] + s * xs[1] + b)
    t = math.tanh(c * xs[1] + h)
    gp = 1.05 - t * t
    ds0 = float(np.clip((a * gp * c + s) * 0.0 + xi2, -0.1, 0.1))
    sig = sig + 0.01 * (ds0 * ds0 - sig)
    a = a + float(np.clip(P["eps_A"] * xi2 * t, -0.1, 0.1))
    a = a + float(np.clip(1e-5 * (1.0 - a) ** 3, -0.1, 0.1))
    b = b + float(np.clip(P["eps_A"] * xi2 - 1e-5 * b, -0.1, 0.1))
    c = c + float(np.clip(1e-5 * (1.2 - c) ** 3, -0.05, 0.05))     # δs₁ = 0: only the damping moves C
    assert out["C"][2, 0, 0, 0] == pytest.approx(c, abs=1e-15)
    assert out["Sigma"][2, 0, 0, 0] == pytest.approx(sig, abs=1e-15)
    assert out["A"][2, 0, 0, 0] == pytest.approx(a, abs=1e-15)
    assert out["b"][2, 0, 0] == pytest.approx(b, abs=1e-15)
    # k = 3: δs₁ = ξ₂, δs₀ = clip(L ξ₂ + ξ₃)
    y.append(math.tanh(c * xs[3] + h))
    xi3 = xs[3] - (a * y[2] + s * xs[2] + b)
    t = math.tanh(c * xs[2] + h)
    gp = 1.05 - t * t
    ds0 = float(np.clip((a * gp * c + s) * xi2 + xi3, -0.1, 0.1))
    sig = sig + 0.01 * (ds0 * ds0 - sig)
    u = ds0 / (sig + 1e-4)
    dy = gp * a * u
    gamma = 2 * 1.5 * (c * xi2) * dy
    em = 0.01 / gp ** 2
    dC = float(np.clip(em * (dy * xi2 - gamma * y[2] * xs[2]), -0.015, 0.015))
    dh = float(np.clip(-em * gamma * y[2], -0.05, 0.05))
    c3 = c + dC
    c3 = c3 + float(np.clip(1e-5 * (1.2 - c3) ** 3, -0.05, 0.05))
    assert out["y"][:, 0, 0] == pytest.approx(y, abs=1e-15)
    assert out["C"][3, 0, 0, 0] == pytest.approx(c3, abs=1e-14)
    assert out["h"][3, 0, 0] == pytest.approx(h + dh, abs=1e-15)
    assert abs(dC) > 1e-4 and abs(dh) > 1e-5


def test_dep_two_calls_by_hand():
    """n = m = 2, defaults (urate 0.1, synboost 5, per-motor normalisation, θ = 1, eps_h 0.1)."""
    x = np.array([[0.2, -0.1], [0.5, 0.3], [0.1, 0.4]]).reshape(3, 1, 2)
    out = reference_replay("dep", x, {"c_init": 0.5})
    Cu = 0.5 * np.eye(2)
    h = np.zeros(2)
    X = np.zeros((3, 2))                                       # x̄ history, newest first
    Y = np.zeros((2, 2))
    for k in range(3):
        chi = x[k, 0] - X[0]
        v = X[0] - X[1]                                        # θ = 1
        Cu = Cu + 0.1 * (np.outer(chi, v) - Cu)                # A = I: μ = χ
        C = Cu * (1.5 / (np.sqrt((Cu ** 2).sum(axis=1)) + 1e-12))[:, None]
        h = h + (-np.clip(0.1 * Y[0], -0.05, 0.05) - 0.001 * h)
        y = np.tanh(C @ x[k, 0] + h)
        assert out["C_upd"][k, 0] == pytest.approx(Cu, abs=1e-15)
        assert out["C"][k, 0] == pytest.approx(C, abs=1e-13)
        assert out["y"][k, 0] == pytest.approx(y, abs=1e-14)
        X = np.vstack([x[k, 0], X[:-1]])
        Y = np.vstack([y, Y[:-1]])
    norms = np.sqrt((out["C"][2, 0] ** 2).sum(axis=1))
    assert norms == pytest.approx([1.5, 1.5], abs=1e-9), norms   # rows of C A: norm 0.3 κ (less the 1e-12 regulariser)


def test_pimax_damps_C_only_while_C_learns():
    x = _sensors(40, 1, 2, seed=13)
    frozen = reference_replay("pimax", x, {"eps": 0.0, "warmup": 2, "damping": 1e-3})
    assert np.array_equal(frozen["C"][-1, 0], np.eye(2))               # eps = 0: C stays c_init·I
    assert not np.array_equal(frozen["A"][-1, 0], frozen["A"][0, 0])   # while the model learns
    moving = reference_replay("pimax", x, {"eps": 1e-9, "warmup": 2, "damping": 1e-3})
    assert moving["C"][-1, 0, 0, 0] > 1.0                               # damped towards 1.2·I
