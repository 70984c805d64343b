"""Plain numpy float64 reference of the learning controllers (docs/learning.md).

Written for clarity, not speed: one env at a time, one controller call at a time, with the
symbols of Der (2013). The Taichi kernels (`kernels/learning.py`) must agree with this to
about 1e-12 (they use pairwise tree sums and mirror-basis solves; this file uses plain `@`
and `np.linalg.solve`).

    controller    y = tanh(C x̄ + h)            C: m×n, h: m
    forward model x' = A y + S x + b            A: n×m, S: n×n, b: n

Entry points
    reference_replay(rule, sensors, params=None, rewards=None, ...) -> dict of (T, E, ...) arrays
    ReferenceController(rule, n, m=None, params=None).step(x, params_at_k, r=0.0) -> y
    ulr_increments(...), homeokinesis_increments(...), pimax_increments(...), model_increments(...):
    the pure maths of one learning call, returning every intermediate quantity by name.
    ReferenceDEP(n, m=None, params=None).step(x, params_at_k, r=0.0) -> y: DEP (Der & Martius 2015).

No Taichi is imported here.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import ParamError
from .params import reward_stream

RULES = {"ulr": "ulr", "homeokinesis": "homeokinesis", "hk": "homeokinesis", "pimax": "pimax", "dep": "dep"}

# name -> default, exactly as in docs/learning.md ("Parameters").
DEFAULTS = {
    "eps": 0.01,         # ε, controller learning rate
    "eps_A": 0.1,        # η of Eq. 7, model learning rate
    "beta": 1.5,         # β, sensitivity (ULR only)
    "s4avg": 1.0,        # window of the sensor average (≤ 1: no smoothing)
    "c_init": 1.0,       # C = c_init·I
    "c_angle": 0.0,      # α: C = c_init·R(α) instead (2 x 2 C only)
    "h_init": 0.0,       # h = h_init (all motors)
    "a_init": 1.0,       # A = a_init·I
    "s_init": 0.0,       # S = s_init·I
    "learning": 1.0,     # 0 = no parameter update at all
    "learn_model": 1.0,  # 0 = freeze A, S, b
    "delta_x": 0.0,      # 0 = sensor changes, 1 = model errors, 2 / 3 = δx₊ propagated (see ulr_increments)
    "clip_dx": 0.0,      # clip of the propagated δx₊ (0 = none)
    "warmup": 2.0,       # no updates while k < warmup
    "clip_C": 0.0,       # elementwise clipping of ΔC (0 = none)
    "clip_h": 0.0,       # ... of Δh
    "clip_model": 0.0,   # ... of ΔA, ΔS, Δb
    "damping": 0.0,      # cubic damping of C towards c_native·I
    "c_native": 1.2,
    "reg": 1e-8,         # λ, regularisation of the inverses (homeokinesis)
    "reward_gain": 0.0,  # κ, reward guidance (0 = unguided)
    "reward_tau": 100.0,  # time constant of the running mean reward r̄
    "zeta_max": 0.0,     # clip ζ elementwise to ±zeta_max (homeokinesis; 0 = off)
}

# PiMax (LPZRobots, tau = 2), docs/learning.md "PiMax". Shared names mean what they mean above;
# eps is the effective rate (LPZRobots' epsC / 100).
PIMAX_DEFAULTS = {
    "eps": 0.001, "eps_A": 0.05, "beta": 1.0, "s4avg": 1.0,
    "c_init": 1.0, "c_angle": 0.0, "h_init": 0.0, "a_init": 1.0, "s_init": 0.05, "sigma_init": 0.01,
    "learning": 1.0, "learn_model": 1.0,
    "learn_S": 0.0,       # 0: S stays s_init·I (LPZRobots useExtendedModel = false)
    "delta_x": 3.0,       # 3: δx = ξ_{k-1} (PiMax); 2: measured sensor change (footnote 2); 0, 1 as the ULR
    "clip_dx": 0.1, "warmup": 20.0,
    "clip_C": 0.015, "clip_h": 0.05, "clip_model": 0.1,
    "damping": 1e-5,      # cubic damping of C towards c_native·I
    "damping_A": 1e-5,    # cubic damping of A towards a_native·I, linear decay of S (x10) and b
    "c_native": 1.2, "a_native": 1.0,
    "sigma": 1.0,         # 1: whiten δx₊ by Σ⁻¹
    "eps_sigma": 0.01, "sigma_ridge": 1e-4,
    "metric": 1.0,        # 1: rows of ΔC and Δh scaled by 1/g′²
    "gp_offset": 1.05,    # g′ = gp_offset − tanh²
    "act_first": 1.0,     # 1: y_k from C before this call's update (LPZRobots); 0: after (the ULR)
    "reward_gain": 0.0, "reward_tau": 100.0,
}

# DEP (Der & Martius 2015; LPZRobots dep.cpp), docs/learning.md "DEP".
DEP_DEFAULTS = {
    "urate": 0.1,         # rate of the fast C dynamics
    "synboost": 5.0,      # κ, the gain of the normalised C
    "indnorm": 1.0,       # 1: each motor row normalised; 0: the whole matrix (and C clipped to ±5); 2: none
    "reg_exp": 12.0,      # the normalisation adds 10^-reg_exp to the norm
    "timedist": 1.0,      # θ: v = x̄_{k-θ} − x̄_{k-θ-1}
    "eps_h": 0.1,         # bias: Δh = −clip(eps_h y_{k-1}, 0.05) − 0.001 h
    "chi_norm": 0.0,      # 1: χ normalised to ~unit length (DEPNormRule)
    "eps_A": 0.0,         # inverse model learning rate (0: fixed model)
    "learn_model": 1.0, "clip_model": 0.05,
    "s4avg": 1.0, "c_init": 0.0, "c_angle": 0.0, "h_init": 0.0, "a_init": 1.0,
    "learning": 1.0, "warmup": 0.0,
    "reward_gain": 0.0, "reward_tau": 100.0,
}
DEP_HISTORY = 12          # slots of x̄ and y kept: timedist ≤ DEP_HISTORY − 2

RULE_DEFAULTS = {"ulr": DEFAULTS, "homeokinesis": DEFAULTS, "pimax": PIMAX_DEFAULTS, "dep": DEP_DEFAULTS}

# Parameters that only set the initial state: read at k = 0 only.
INIT_PARAMS = ("c_init", "c_angle", "h_init", "a_init", "s_init", "sigma_init")


def rect_identity(rows, cols):
    """Ones on (i, i) for i < min(rows, cols), zeros elsewhere."""
    I = np.zeros((rows, cols))
    for i in range(min(rows, cols)):
        I[i, i] = 1.0
    return I


def initial_C(n, m, p):
    """C = c_init·I, or c_init·R(α) = c_init [[cos α, −sin α], [sin α, cos α]] when c_angle α ≠ 0
    (2 x 2 C only)."""
    a = p.get("c_angle", 0.0)
    if a == 0.0:
        return p["c_init"] * rect_identity(m, n)
    if (m, n) != (2, 2):
        raise ParamError(f"reference: c_angle needs a 2 x 2 C, got {m} x {n}")
    return p["c_init"] * np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def clip(increment, r):
    """clip_r: each element of an increment clipped to [−r, r]; r = 0 means no clipping."""
    if r > 0:
        return np.clip(increment, -r, r)
    return increment


def check_names(p=None, rule="ulr"):
    """p (name -> scalar) as floats; names the rule does not have raise."""
    p = {} if p is None else p
    table = RULE_DEFAULTS[RULES[rule]]
    for name in p:
        if name not in table:
            raise ParamError(f"reference: unknown parameter '{name}'; allowed: {', '.join(table)}")
    return {name: float(value) for name, value in p.items()}


def full_params(p=None, rule="ulr"):
    """Defaults of the rule overridden by p (name -> scalar); unknown names raise."""
    out = dict(RULE_DEFAULTS[RULES[rule]])
    out.update(check_names(p, rule))
    return out


def initial_state(n, m, p):
    """The state table of docs/learning.md, for one env."""
    return {
        "C": initial_C(n, m, p),
        "h": p["h_init"] * np.ones(m),
        "A": p["a_init"] * rect_identity(n, m),
        "S": p["s_init"] * rect_identity(n, n),
        "b": np.zeros(n),
        "xbar": np.zeros(n),    # x̄_k of the latest call
        "xbar1": np.zeros(n),   # x̄_{k-1}
        "xbar2": np.zeros(n),   # x̄_{k-2}
        "y1": np.zeros(m),      # y_{k-1}, the output sent one call earlier
        "xi1": np.zeros(n),     # ξ_{k-1}, model error of the previous learning call
        "rbar": 0.0,            # r̄, running mean reward
        "calls": 0,             # k
        **({"Sigma": p["sigma_init"] * np.eye(n)} if "sigma_init" in p else {}),   # Σ (PiMax)
    }


# ---------------------------------------------------------------------------------------------
# The maths of one learning call (section 2 of docs/learning.md). Pure functions: they take the
# parameters *before* this call's update and return the increments plus every intermediate.
# ---------------------------------------------------------------------------------------------

def model_error(A, S, b, x1, x2, y1):
    """ξ = x2 − (A y1 + S x1 + b)."""
    return x2 - (A @ y1 + S @ x1 + b)


def ulr_increments(C, h, A, xi, xi1, x0, x1, x2, y1, eps, beta, delta_x, S=None, clip_dx=0.0):
    """ULR, Eqs. 8–11: (1/ε)ΔC = δy δxᵀ − (γ⊙y) xᵀ, (1/ε)Δh = −γ⊙y.
    delta_x: 0 (δx, δx₊) = (x1 − x0, x2 − x1); 1 = (ξ_{k−1}, ξ); 2 = (x1 − x0, L δx + ξ);
    3 = (ξ_{k−1}, L δx + ξ), with L = A G′ C + S (S = 0 if not given) and δx₊ clipped by clip_dx."""
    z = C @ x1 + h
    g_prime = 1.0 - np.tanh(z) ** 2
    if delta_x in (0, 2):
        dx = x1 - x0                            # one-step sensor change
    else:
        dx = xi1                                # previous prediction error ξ_{k-1}
    if delta_x == 0:
        dx_plus = x2 - x1
    elif delta_x == 1:
        dx_plus = xi
    else:
        S = np.zeros((len(x1), len(x1))) if S is None else S
        dx_plus = clip(A @ (g_prime * (C @ dx)) + S @ dx + xi, clip_dx)
    dy = g_prime * (A.T @ dx_plus)              # δy = Jᵀ δx₊, J = A G′
    dz = C @ dx                                 # δz = C δx
    gamma = 2.0 * beta * dy * dz                # γ = 2β δy ⊙ δz
    dC = eps * (np.outer(dy, dx) - np.outer(gamma * y1, x1))
    dh = -eps * gamma * y1
    return {"z": z, "g_prime": g_prime, "dx": dx, "dx_plus": dx_plus, "dy": dy, "dz": dz,
            "gamma": gamma, "dC": dC, "dh": dh}


def homeokinesis_increments(C, h, A, xi, x1, y1, eps, reg, zeta_max=0.0):
    """Homeokinesis (time-loop error), Eqs. 12–13:
    ζ = (A G′)⁻¹ ξ, μ = (CCᵀ)⁻¹ ζ, v = Cᵀ μ, E_TLE = vᵀv = ζᵀ(CCᵀ)⁻¹ζ,
    ΔC = ε (μ vᵀ − (γ⊙y) xᵀ), Δh = −ε γ⊙y, γ = 2 μ⊙ζ.
    zeta_max > 0 clips ζ elementwise to ±zeta_max (LPZRobots Sos uses 1)."""
    n, m = A.shape
    lam = reg
    z = C @ x1 + h
    g_prime = 1.0 - np.tanh(z) ** 2
    eta = np.linalg.solve(A.T @ A + lam * np.eye(m), A.T @ xi)   # η = A⁺ξ, A⁺ = (AᵀA+λI)⁻¹Aᵀ
    zeta = eta / g_prime                                         # ζ = η / g′
    if zeta_max > 0:
        zeta = np.clip(zeta, -zeta_max, zeta_max)
    mu = np.linalg.solve(C @ C.T + lam * np.eye(m), zeta)        # μ = (CCᵀ+λI)⁻¹ζ
    v = C.T @ mu                                                 # v = Cᵀμ (n-vector)
    gamma = 2.0 * mu * zeta                                      # γ = 2 μ⊙ζ
    dC = eps * (np.outer(mu, v) - np.outer(gamma * y1, x1))
    dh = -eps * gamma * y1
    return {"z": z, "g_prime": g_prime, "eta": eta, "zeta": zeta, "mu": mu, "v": v,
            "E_TLE": float(v @ v), "gamma": gamma, "dC": dC, "dh": dh}


def perturbations(C, A, S, g_prime, xi, xi1, x0, x1, x2, delta_x, clip_dx):
    """(δx, δx₊) by delta_x: 0 (x1 − x0, x2 − x1); 1 (ξ_{k−1}, ξ); 2 (x1 − x0, L δx + ξ);
    3 (ξ_{k−1}, L δx + ξ), with L = A G′ C + S and the propagated δx₊ clipped by clip_dx."""
    dx = x1 - x0 if delta_x in (0, 2) else xi1
    if delta_x == 0:
        dx_plus = x2 - x1
    elif delta_x == 1:
        dx_plus = xi
    else:
        dx_plus = clip(A @ (g_prime * (C @ dx)) + S @ dx + xi, clip_dx)
    return dx, dx_plus


def pimax_increments(C, h, A, S, Sigma, xi, xi1, x0, x1, x2, y1, p):
    """PiMax with τ = 2 (LPZRobots; controller rate eps = epsC/100), one learning call.
    δs₁ = δx, δs₀ = δx₊ (by delta_x, as the ULR; PiMax itself: 3), g′ = gp_offset − tanh²(C x1 + h),
    Σ ← Σ + ε_Σ(δs₀δs₀ᵀ − Σ) and u = (Σ + ridge·I)⁻¹δs₀ if sigma (else u = δs₀),
    δy = g′ ⊙ Aᵀu, γ = 2β (C δs₁) ⊙ δy, M = 1/g′² if metric (else 1),
    ΔC = eps·diag(M)(δy δs₁ᵀ − (γ⊙y1) x1ᵀ), Δh = −eps·M⊙γ⊙y1.
    Returns the increments, the new Σ and a = tanh(C x1 + h) (the model's recomputed action)."""
    z = C @ x1 + h
    a = np.tanh(z)
    g_prime = p["gp_offset"] - a ** 2
    ds1, ds0 = perturbations(C, A, S, g_prime, xi, xi1, x0, x1, x2, p["delta_x"], p["clip_dx"])
    n = len(x1)
    if p["sigma"] != 0:
        Sigma = Sigma + p["eps_sigma"] * (np.outer(ds0, ds0) - Sigma)
        u = np.linalg.solve(Sigma + p["sigma_ridge"] * np.eye(n), ds0)
    else:
        u = ds0
    dy = g_prime * (A.T @ u)
    dz = C @ ds1
    gamma = 2.0 * p["beta"] * dy * dz
    em = p["eps"] / g_prime ** 2 if p["metric"] != 0 else p["eps"] * np.ones(len(z))
    dC = em[:, None] * (np.outer(dy, ds1) - np.outer(gamma * y1, x1))
    dh = -em * gamma * y1
    return {"z": z, "a": a, "g_prime": g_prime, "dx": ds1, "dx_plus": ds0, "Sigma": Sigma, "u": u,
            "dy": dy, "dz": dz, "gamma": gamma, "dC": dC, "dh": dh}


def pimax_model_update(A, S, b, xi, x1, a, p):
    """PiMax's model step: A += clip(ε_A ξ aᵀ), then A += clip(d_A (a_native·I − A)^∘3);
    S += clip(ε_A ξ x1ᵀ − 10 d_A S) if learn_S; b += clip(ε_A ξ − d_A b); clip = clip_model."""
    cm, eA, dA = p["clip_model"], p["eps_A"], p["damping_A"]
    A = A + clip(eA * np.outer(xi, a), cm)
    if dA > 0:
        n, m = A.shape
        A = A + clip(dA * (p["a_native"] * rect_identity(n, m) - A) ** 3, cm)
    if p["learn_S"] != 0:
        S = S + clip(eA * np.outer(xi, x1) - 10.0 * dA * S, cm)
    b = b + clip(eA * xi - dA * b, cm)
    return A, S, b


def damping_increment(C, damping, c_native):
    """damping · (c_native·I − C)^∘3 (elementwise cube)."""
    m, n = C.shape
    return damping * (c_native * rect_identity(m, n) - C) ** 3


def reward_weight(r, rbar, kappa):
    """w = 2 / (1 + exp(−κ (r − r̄))) ∈ (0, 2); exactly 1 when κ = 0 (written overflow-free)."""
    u = kappa * (r - rbar)
    if u >= 0:
        return 2.0 / (1.0 + math.exp(-u))
    e = math.exp(u)
    return 2.0 * e / (1.0 + e)


def model_increments(xi, x1, y1, eps_A):
    """Eq. 7: ΔA = η ξ y1ᵀ, ΔS = η ξ x1ᵀ, Δb = η ξ (η = eps_A)."""
    return {"dA": eps_A * np.outer(xi, y1), "dS": eps_A * np.outer(xi, x1), "db": eps_A * xi}


# ---------------------------------------------------------------------------------------------
# One controller, one env.
# ---------------------------------------------------------------------------------------------

class ReferenceController:
    """One env of the learning controller. `state` is the table of docs/learning.md;
    `last` holds the intermediates of the latest learning call (empty if it did not learn).
    `params` (name -> scalar) sets the initial state and the parameters of every call;
    `step(..., params_at_k)` overrides them for that call only."""

    def __init__(self, rule, n, m=None, params=None):
        if rule not in RULES:
            raise ParamError(f"reference: unknown rule '{rule}'; allowed: {', '.join(RULES)}")
        self.rule = RULES[rule]
        self.n = int(n)
        self.m = self.n if m is None else int(m)
        if self.rule == "dep":
            raise ParamError("reference: DEP is ReferenceDEP (reference_replay('dep', ...) picks it)")
        self.params = full_params(params, self.rule)
        self.state = initial_state(self.n, self.m, self.params)
        self.last: dict = {}

    def step(self, x, params_at_k=None, r=0.0):
        """One call k: smooth, learn, act, shift. Returns y_k."""
        p = dict(self.params)
        p.update(check_names(params_at_k, self.rule))
        if self.rule == "pimax":
            return self._step_pimax(np.asarray(x, dtype=np.float64), p, float(r))
        s = self.state
        x = np.asarray(x, dtype=np.float64)
        k = s["calls"]
        r = float(r)
        self.last = {}

        # 1. Smooth.
        if p["s4avg"] <= 1:
            xbar = x.copy()
        else:
            xbar = s["xbar"] + (x - s["xbar"]) / p["s4avg"]
        x0, x1, x2 = s["xbar2"], s["xbar1"], xbar
        y1 = s["y1"]
        xi = None

        # 2. Learn (all increments from the parameters before this call, then added).
        if p["learning"] != 0 and k >= p["warmup"]:
            C, h, A, S, b = s["C"], s["h"], s["A"], s["S"], s["b"]
            xi = model_error(A, S, b, x1, x2, y1)
            if self.rule == "ulr":
                q = ulr_increments(C, h, A, xi, s["xi1"], x0, x1, x2, y1,
                                   p["eps"], p["beta"], p["delta_x"], S=S, clip_dx=p["clip_dx"])
            else:
                q = homeokinesis_increments(C, h, A, xi, x1, y1, p["eps"], p["reg"], p["zeta_max"])
            dC, dh = q["dC"], q["dh"]
            if p["damping"] > 0:
                dC = dC + damping_increment(C, p["damping"], p["c_native"])
            w = reward_weight(r, s["rbar"], p["reward_gain"])
            dC, dh = w * dC, w * dh
            s["rbar"] = s["rbar"] + (r - s["rbar"]) / p["reward_tau"]
            s["C"] = C + clip(dC, p["clip_C"])
            s["h"] = h + clip(dh, p["clip_h"])
            if p["learn_model"] != 0:
                dm = model_increments(xi, x1, y1, p["eps_A"])
                s["A"] = A + clip(dm["dA"], p["clip_model"])
                s["S"] = S + clip(dm["dS"], p["clip_model"])
                s["b"] = b + clip(dm["db"], p["clip_model"])
                q.update(dm)
            q.update({"xi": xi, "w": w, "dC_total": dC, "dh_total": dh})
            self.last = q

        # 3. Act, with the updated C and h.
        y = np.tanh(s["C"] @ xbar + s["h"])

        # 4. Shift.
        s["xbar"] = xbar
        s["xbar2"], s["xbar1"] = s["xbar1"], xbar
        s["y1"] = y
        if xi is not None:        # calls that do not learn leave ξ_{k-1} as it was
            s["xi1"] = xi
        s["calls"] = k + 1
        return y


    def _step_pimax(self, x, p, r):
        """One PiMax call: smooth, act (act_first), learn, act (otherwise), shift."""
        s = self.state
        k = s["calls"]
        self.last = {}
        xbar = x.copy() if p["s4avg"] <= 1 else s["xbar"] + (x - s["xbar"]) / p["s4avg"]
        if p["act_first"] != 0:
            y = np.tanh(s["C"] @ xbar + s["h"])
        xi = None
        if p["learning"] != 0 and k >= p["warmup"]:
            C, h, A, S, b = s["C"], s["h"], s["A"], s["S"], s["b"]
            x0, x1, y1 = s["xbar2"], s["xbar1"], s["y1"]
            xi = model_error(A, S, b, x1, xbar, y1)
            q = pimax_increments(C, h, A, S, s["Sigma"], xi, s["xi1"], x0, x1, xbar, y1, p)
            w = reward_weight(r, s["rbar"], p["reward_gain"])
            s["rbar"] = s["rbar"] + (r - s["rbar"]) / p["reward_tau"]
            C = C + clip(w * q["dC"], p["clip_C"])
            s["h"] = h + clip(w * q["dh"], p["clip_h"])
            if p["damping"] > 0 and p["eps"] > 0:     # LPZRobots damps C only while C learns
                C = C + clip(damping_increment(C, p["damping"], p["c_native"]), 0.05)
            s["C"], s["Sigma"] = C, q["Sigma"]
            if p["learn_model"] != 0:
                s["A"], s["S"], s["b"] = pimax_model_update(A, S, b, xi, x1, q["a"], p)
            q.update({"xi": xi, "w": w})
            self.last = q
        if p["act_first"] == 0:
            y = np.tanh(s["C"] @ xbar + s["h"])
        s["xbar"] = xbar
        s["xbar2"], s["xbar1"] = s["xbar1"], xbar
        s["y1"] = y
        if xi is not None:
            s["xi1"] = xi
        s["calls"] = k + 1
        return y


class ReferenceDEP:
    """One env of DEP (docs/learning.md "DEP"). State: C (acting), C_upd, h, A (n×m, the
    inverse model is Aᵀ), xbar, X (X[i] = x̄_{k−1−i}), Y (Y[i] = y_{k−1−i}), rbar, calls."""

    def __init__(self, n, m=None, params=None):
        self.rule = "dep"
        self.n = int(n)
        self.m = self.n if m is None else int(m)
        self.params = full_params(params, "dep")
        self.state = dep_initial_state(self.n, self.m, self.params)
        self.last: dict = {}

    def step(self, x, params_at_k=None, r=0.0):
        """One call k: smooth, learn C and h, act, learn the model, shift. Returns y_k."""
        p = dict(self.params)
        p.update(check_names(params_at_k, "dep"))
        s = self.state
        x = np.asarray(x, dtype=np.float64)
        r = float(r)
        k = s["calls"]
        self.last = {}
        xbar = x.copy() if p["s4avg"] <= 1 else s["xbar"] + (x - s["xbar"]) / p["s4avg"]
        X, Y, A = s["X"], s["Y"], s["A"]
        th = int(p["timedist"])
        x_at = lambda i: xbar if i == 0 else X[i - 1]          # noqa: E731  x̄_{k-i}
        learn = p["learning"] != 0 and k >= p["warmup"]
        if learn:
            q = dep_increments(s["C_upd"], s["h"], A, xbar, X, Y[0], p)
            w = reward_weight(r, s["rbar"], p["reward_gain"])
            s["rbar"] = s["rbar"] + (r - s["rbar"]) / p["reward_tau"]
            s["C_upd"] = s["C_upd"] + w * q["dC_upd"]
            s["C"] = dep_normalise(s["C_upd"], A, p)
            s["h"] = s["h"] + w * q["dh"]
            q["w"] = w
            self.last = q
        y = np.tanh(s["C"] @ xbar + s["h"])
        if learn and p["eps_A"] != 0 and p["learn_model"] != 0:
            y_at = lambda i: y if i == 0 else Y[i - 1]          # noqa: E731  y_{k-i}
            ydot = y_at(th) - y_at(th + 1)
            xf = x_at(0) - x_at(1)
            xi = ydot - A.T @ xf                              # error of the inverse model ẏ ≈ Aᵀ ẋ
            s["A"] = A + clip(p["eps_A"] * np.outer(xf, xi), p["clip_model"])
            self.last.update(xi=xi)
        s["xbar"] = xbar
        s["X"] = np.concatenate([xbar[None], X[:-1]])
        s["Y"] = np.concatenate([y[None], Y[:-1]])
        s["calls"] = k + 1
        return y


def dep_initial_state(n, m, p):
    """C_upd = C = c_init·I or c_init·R(c_angle) (initial_C; acting, until the first learning call), h = h_init,
    A = a_init·[I; I] stacked if n ≥ 2m (LPZRobots' initModel), else a_init·I."""
    A = rect_identity(n // 2, m) if n >= 2 * m else None
    A = np.vstack([A, A, np.zeros((n - 2 * (n // 2), m))]) if A is not None else rect_identity(n, m)
    return {"C": initial_C(n, m, p), "C_upd": initial_C(n, m, p),
            "h": p["h_init"] * np.ones(m), "A": p["a_init"] * A, "xbar": np.zeros(n),
            "X": np.zeros((DEP_HISTORY, n)), "Y": np.zeros((DEP_HISTORY, m)), "rbar": 0.0, "calls": 0}


def dep_increments(C_upd, h, A, xbar, X, y1, p):
    """DEP's controller step. χ = x̄_k − x̄_{k−1} (normalised, χ/(‖χ‖ + 0.001), if chi_norm),
    v = x̄_{k−θ} − x̄_{k−θ−1}, μ = Aᵀχ, ΔC_upd = urate (μ vᵀ − C_upd),
    Δh = −clip(eps_h y_{k−1}, 0.05) − 0.001 h."""
    th = int(p["timedist"])
    x_at = lambda i: xbar if i == 0 else X[i - 1]           # noqa: E731
    chi = xbar - X[0]
    if p["chi_norm"] != 0:
        chi = chi / (math.sqrt(chi @ chi) + 0.001)
    v = x_at(th) - x_at(th + 1)
    mu = A.T @ chi
    dC_upd = p["urate"] * (np.outer(mu, v) - C_upd)
    dh = -clip(p["eps_h"] * y1, 0.05) - 0.001 * h
    return {"chi": chi, "v": v, "mu": mu, "dC_upd": dC_upd, "dh": dh}


def dep_normalise(C_upd, A, p):
    """The acting C from C_upd, with r = 10^-reg_exp: indnorm 1: row i scaled by
    0.3·synboost / (‖(C_upd A)_i‖ + r); 0: C_upd·synboost / (‖C_upd A‖_F + r), clipped to ±5;
    2: synboost·C_upd."""
    reg = 10.0 ** (-p["reg_exp"])
    CA = C_upd @ A
    if p["indnorm"] == 1:
        f = 0.3 * p["synboost"] / (np.sqrt((CA ** 2).sum(axis=1)) + reg)
        return C_upd * f[:, None]
    if p["indnorm"] == 0:
        return np.clip(C_upd * (p["synboost"] / (math.sqrt((CA ** 2).sum()) + reg)), -5.0, 5.0)
    return p["synboost"] * C_upd


# ---------------------------------------------------------------------------------------------
# Replay of a recorded sensor sequence, E envs.
# ---------------------------------------------------------------------------------------------

def _schedules(params, T, E, rule="ulr"):
    """name -> (T, E) float64 array. A value may be a scalar, (E,) (per env) or (T, E)
    (per call and env); anything that numpy broadcasts to (T, E) after that is accepted."""
    params = {} if params is None else params
    check_names({name: 0.0 for name in params}, rule)
    out = {}
    for name, default in RULE_DEFAULTS[RULES[rule]].items():
        a = np.asarray(params.get(name, default), dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]                            # (E,) is per env
        try:
            out[name] = np.broadcast_to(a, (T, E))
        except ValueError:
            raise ParamError(f"reference: parameter '{name}' has shape {np.shape(params[name])}; "
                             f"allowed: a scalar, ({E},) or ({T}, {E})") from None
    return out


def reference_replay(rule, sensors, params=None, rewards=None, sensor_mirror=None,
                     motor_mirror=None, m=None):
    """Run the controller alone on sensors (T, E, n) and return the state after every call:
    y (T,E,m), C (T,E,m,n), h (T,E,m), A (T,E,n,m), S (T,E,n,n), b (T,E,n), xbar (T,E,n),
    rbar (T,E), and xi1 (T,E,n) (PiMax also Sigma (T,E,n,n); DEP has C, h, A, xbar, rbar and
    C_upd). sensor_mirror / motor_mirror are accepted and ignored."""
    del sensor_mirror, motor_mirror
    if rule not in RULES:
        raise ParamError(f"reference: unknown rule '{rule}'; allowed: {', '.join(RULES)}")
    rule = RULES[rule]
    x = np.asarray(sensors, dtype=np.float64)
    if x.ndim != 3:
        raise ParamError(f"reference: sensors must have shape (T, E, n), got {x.shape}")
    T, E, n = x.shape
    m = n if m is None else int(m)
    sched = _schedules(params, T, E, rule)
    table = RULE_DEFAULTS[rule]
    r = reward_stream(rewards, T, E, "reference")

    keys = {"dep": ("C", "h", "A", "xbar", "rbar", "C_upd"),
            "pimax": ("C", "h", "A", "S", "b", "xbar", "rbar", "xi1", "Sigma")}.get(
        rule, ("C", "h", "A", "S", "b", "xbar", "rbar", "xi1"))
    out = {"y": np.zeros((T, E, m))}
    for e in range(E):
        init = {name: sched[name][0, e] for name in INIT_PARAMS if name in table}
        ctrl = ReferenceDEP(n, m, init) if rule == "dep" else ReferenceController(rule, n, m, init)
        for k in range(T):
            p_k = {name: sched[name][k, e] for name in table}
            out["y"][k, e] = ctrl.step(x[k, e], p_k, r[k, e])
            for key in keys:
                v = np.asarray(ctrl.state[key], dtype=np.float64)
                if key not in out:
                    out[key] = np.zeros((T, E) + v.shape)
                out[key][k, e] = v
    return out
