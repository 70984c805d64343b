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
    ulr_increments(...), homeokinesis_increments(...), model_increments(...): the pure maths of
    one learning call, returning every intermediate quantity by name.

No Taichi is imported here.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import ParamError

RULES = {"ulr": "ulr", "homeokinesis": "homeokinesis", "hk": "homeokinesis"}

# name -> default, exactly as in docs/learning.md ("Parameters").
DEFAULTS = {
    "eps": 0.01,         # ε, controller learning rate
    "eps_A": 0.1,        # η of Eq. 7, model learning rate
    "beta": 1.5,         # β, sensitivity (ULR only)
    "s4avg": 1.0,        # window of the sensor average (≤ 1: no smoothing)
    "c_init": 1.0,       # C = c_init·I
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

# Parameters that only set the initial state: read at k = 0 only.
INIT_PARAMS = ("c_init", "h_init", "a_init", "s_init")


def rect_identity(rows, cols):
    """Ones on (i, i) for i < min(rows, cols), zeros elsewhere."""
    I = np.zeros((rows, cols))
    for i in range(min(rows, cols)):
        I[i, i] = 1.0
    return I


def clip(increment, r):
    """clip_r: each element of an increment clipped to [−r, r]; r = 0 means no clipping."""
    if r > 0:
        return np.clip(increment, -r, r)
    return increment


def check_names(p=None):
    """p (name -> scalar) as floats; unknown names raise."""
    p = {} if p is None else p
    for name in p:
        if name not in DEFAULTS:
            raise ParamError(f"reference: unknown parameter '{name}'; allowed: {', '.join(DEFAULTS)}")
    return {name: float(value) for name, value in p.items()}


def full_params(p=None):
    """Defaults overridden by p (name -> scalar); unknown names raise."""
    out = dict(DEFAULTS)
    out.update(check_names(p))
    return out


def initial_state(n, m, p):
    """The state table of docs/learning.md, for one env."""
    return {
        "C": p["c_init"] * rect_identity(m, n),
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
        self.params = full_params(params)
        self.state = initial_state(self.n, self.m, self.params)
        self.last: dict = {}

    def step(self, x, params_at_k=None, r=0.0):
        """One call k: smooth, learn, act, shift. Returns y_k."""
        p = dict(self.params)
        p.update(check_names(params_at_k))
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


# ---------------------------------------------------------------------------------------------
# Replay of a recorded sensor sequence, E envs.
# ---------------------------------------------------------------------------------------------

def _schedules(params, T, E):
    """name -> (T, E) float64 array. A value may be a scalar, (E,) (per env) or (T, E)
    (per call and env); anything that numpy broadcasts to (T, E) after that is accepted."""
    params = {} if params is None else params
    check_names({name: 0.0 for name in params})
    out = {}
    for name, default in DEFAULTS.items():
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
    rbar (T,E), and xi1 (T,E,n). sensor_mirror / motor_mirror are accepted and ignored."""
    del sensor_mirror, motor_mirror
    x = np.asarray(sensors, dtype=np.float64)
    if x.ndim != 3:
        raise ParamError(f"reference: sensors must have shape (T, E, n), got {x.shape}")
    T, E, n = x.shape
    m = n if m is None else int(m)
    sched = _schedules(params, T, E)
    if rewards is None:
        r = np.zeros((T, E))
    else:
        r = np.asarray(rewards, dtype=np.float64)
        if r.shape != (T, E):
            raise ParamError(f"reference: rewards must have shape ({T}, {E}), got {r.shape}")

    out = {"y": np.zeros((T, E, m)), "C": np.zeros((T, E, m, n)), "h": np.zeros((T, E, m)),
           "A": np.zeros((T, E, n, m)), "S": np.zeros((T, E, n, n)), "b": np.zeros((T, E, n)),
           "xbar": np.zeros((T, E, n)), "rbar": np.zeros((T, E)), "xi1": np.zeros((T, E, n))}
    for e in range(E):
        init = {name: sched[name][0, e] for name in INIT_PARAMS}
        ctrl = ReferenceController(rule, n, m, init)
        for k in range(T):
            p_k = {name: sched[name][k, e] for name in DEFAULTS}
            out["y"][k, e] = ctrl.step(x[k, e], p_k, r[k, e])
            for key in ("C", "h", "A", "S", "b", "xbar", "rbar", "xi1"):
                out[key][k, e] = ctrl.state[key]
    return out
