"""Linearised theory of the mirror-odd part C_J = (C21 - C12) / 2 on the ideal plant
(docs/atlas.md, "Theory: the growth rate of the mirror-odd part C_J"). Plain numpy, no Taichi.

Plant: x_{k+1} = y_k + nu_{k+1}, two channels (the 'autistic' map with a = 1), nu the sensor
noise, white, variance sigma2 per channel (noise * U(-1, 1): sigma2 = noise^2 / 3). Controller
y = tanh(C x + h), every rule with its kernels' time indexing (docs/learning.md). For a small rate
the rule's update averages over the loop's fluctuations; to leading order in sigma2 its mean per
call is a function of (C, h) evaluated at the loop's stable fixed point x = tanh(C x + h), with
the fluctuations those of the loop linearised there, dx_{k+1} = L dx_k + nu_{k+1}, L = G' C,
G' = diag(1 - x^2). `drift` computes that mean (Delta C, Delta h) per call; `odd_jacobian` its
linearisation in the mirror-odd directions q = (C_J, (C11 - C22) / 2, (h1 - h2) / 2) at a
mirror-symmetric point; `closed_form` the C_J eigenvalue in closed form at C = c I, h = 0,
|c| < 1 (x = 0), where C_J decouples; `predict` integrates dq/dk = K(k) q along a given
mirror-even trajectory (c, e, h_e)(k) and returns C_J(k).

Assumptions (each gives a correction of the order stated, not included):
  the forward model is exact, A = I, S = 0, b = 0 (learned: it fluctuates by ~sqrt(eps_A/2) sigma
  around it, and its mean does not respond to C; O(eps_A sigma^2));
  the increments are not clipped; the noise is small (O(sigma2 / (1 - |L|^2)) relative);
  the rate is slow against the loop's correlation time 1 / (1 - |L|) (O(rate));
  PiMax's running Sigma is its stationary value (O(eps_sigma): the current sample is in Sigma).
"""
from __future__ import annotations

import numpy as np

from taichi_so.reference import RULE_DEFAULTS, RULES

I2 = np.eye(2)
J2 = np.array([[0.0, -1.0], [1.0, 0.0]])           # C_J's direction: C = c I + C_J J2 + ...
D2 = np.diag([1.0, -1.0])                            # (C11 - C22) / 2
E2 = np.array([[0.0, 1.0], [1.0, 0.0]])              # (C12 + C21) / 2 (mirror-even)
GAIN_MAX = 0.9    # the theory applies while the loop's linearised gain |L| stays below this


class TheoryError(ValueError):
    pass


def params(rule, p=None):
    """The rule's defaults (taichi_so.reference) overridden by p."""
    out = dict(RULE_DEFAULTS[RULES[rule]])
    out.update({k: float(v) for k, v in (p or {}).items() if k in out})
    return out


def compose(c, j=0.0, d=0.0, e=0.0, he=0.0, ho=0.0):
    """(C, h) from the even (c, e, he) and odd (j, d, ho) coordinates."""
    return c * I2 + j * J2 + d * D2 + e * E2, np.array([he + ho, he - ho])


def fixed_point(C, h, x0):
    """The loop's fixed point x = tanh(C x + h) reached by Newton's method from x0."""
    x = np.array(x0, dtype=float)
    for _ in range(100):
        f = np.tanh(C @ x + h)
        Jf = (1 - f ** 2)[:, None] * C - I2
        step = np.linalg.solve(Jf, -(f - x))
        x = x + step
        if np.abs(step).max() < 1e-15:
            break
    if np.abs(np.tanh(C @ x + h) - x).max() > 1e-12:
        raise TheoryError("no fixed point of the loop found")
    return x


def lyapunov(L, sigma2):
    """Sigma = L Sigma L^T + sigma2 I (stationary covariance of dx' = L dx + nu)."""
    n = L.shape[0]
    vec = np.linalg.solve(np.eye(n * n) - np.kron(L, L), sigma2 * np.eye(n).ravel())
    return vec.reshape(n, n)


def loop(C, h, sigma2, x0=(0.0, 0.0)):
    """The loop at its fixed point: x, G' = diag(1 - x^2), L = G' C, its spectral radius, and
    the stationary covariance Sigma of the fluctuations."""
    x = fixed_point(C, h, x0)
    G = np.diag(1 - x ** 2)
    L = G @ C
    gain = float(np.abs(np.linalg.eigvals(L)).max())
    Sigma = lyapunov(L, sigma2) if gain < 1 else np.full((2, 2), np.nan)
    return dict(x=x, G=G, L=L, gain=gain, Sigma=Sigma)


def pair_moment(mode, L, Sigma, sigma2):
    """E[dx_plus dx^T] and E[dx dx^T] of the ULR's perturbations (docs/learning.md, delta_x) for
    the exact model (xi = nu): 0 measured (dx = x_{k-1} - x_{k-2}, dx_plus = x_k - x_{k-1});
    1 (xi_{k-1}, xi_k); 2 (measured dx, L dx + xi); 3 (xi_{k-1}, L xi_{k-1} + xi_k)."""
    Dm = 2 * Sigma - L @ Sigma - Sigma @ L.T            # E[dx dx^T], measured dx
    if mode == 0:
        return -(I2 - L) @ (I2 - L) @ Sigma, Dm
    if mode == 1:
        return np.zeros((2, 2)), sigma2 * I2
    if mode == 2:
        return L @ Dm, Dm
    if mode == 3:
        return sigma2 * L, sigma2 * I2
    raise TheoryError(f"delta_x must be 0-3, got {mode}")


def drift(rule, C, h, sigma2, p=None, x0=(0.0, 0.0)):
    """The mean (Delta C, Delta h) of one call of `rule` (ulr, homeokinesis, pimax) at (C, h) on
    the ideal plant, to leading order in sigma2 (module docstring). Returns (dC, dh, loop)."""
    rule = RULES[rule]
    p = params(rule, p)
    lp = loop(C, h, sigma2, x0)
    if lp["gain"] >= 1:
        raise TheoryError("the loop's fixed point is unstable")
    x, G, L, Sigma = lp["x"], lp["G"], lp["L"], lp["Sigma"]
    y = x                                              # a = 1: the sensors' mean is the motors' mean
    eps = p["eps"]
    if rule == "ulr":
        # Eqs. 8-11: dy = G' A^T dx_plus, gamma = 2 beta dy (C dx), Delta C = eps (dy dx^T - (gamma y) x^T)
        M, _ = pair_moment(int(p["delta_x"]), L, Sigma, sigma2)
        hebb = G @ M
        gam = 2 * p["beta"] * np.diag(hebb @ C.T)
        dC = eps * (hebb - np.outer(gam * y, x))
        dh = -eps * gam * y
    elif rule == "homeokinesis":
        # Eqs. 12-13: zeta = xi / g', mu = (C C^T + reg)^-1 zeta, v = C^T mu, gamma = 2 mu zeta
        Z = sigma2 * np.diag(1 / np.diag(G) ** 2)
        P = np.linalg.inv(C @ C.T + p["reg"] * I2)
        gam = 2 * np.diag(P @ Z)
        dC = eps * (P @ Z @ P @ C - np.outer(gam * y, x))
        dh = -eps * gam * y
    elif rule == "pimax":
        if p["learn_model"] != 0 or p["s_init"] != 0 or p["a_init"] != 1:
            raise TheoryError("pimax theory needs the exact model: learn_model 0, s_init 0, a_init 1")
        gp = np.diag(p["gp_offset"] - x ** 2)              # PiMax's g'
        Lm = gp @ C                                        # the model's L = A G' C + S
        mode = int(p["delta_x"])
        if mode == 3:
            cross, sw = sigma2 * Lm, sigma2 * (Lm @ Lm.T + I2)
        elif mode == 2:
            _, Dm = pair_moment(0, L, Sigma, sigma2)
            cross, sw = Lm @ Dm, Lm @ Dm @ Lm.T + sigma2 * I2
        else:
            raise TheoryError("pimax theory: delta_x 2 or 3")
        W = np.linalg.inv(sw + p["sigma_ridge"] * I2) if p["sigma"] != 0 else I2
        hebb = gp @ W @ cross                              # E[dy ds1^T], dy = g' A^T u
        gam = 2 * p["beta"] * np.diag(hebb @ C.T)
        metric = np.diag(1 / np.diag(gp) ** 2) if p["metric"] != 0 else I2
        dC = eps * metric @ (hebb - np.outer(gam * y, x))
        dh = -eps * np.diag(metric) * gam * y
    else:
        raise TheoryError(f"no drift theory for rule '{rule}'")
    if p.get("damping", 0) > 0 and eps > 0:
        dC = dC + p["damping"] * (p["c_native"] * I2 - C) ** 3
    return dC, dh, lp


def _odd(dC, dh):
    return np.array([0.5 * (dC[1, 0] - dC[0, 1]), 0.5 * (dC[0, 0] - dC[1, 1]), 0.5 * (dh[0] - dh[1])])


def _even(dC, dh):
    return np.array([0.5 * (dC[0, 0] + dC[1, 1]), 0.5 * (dC[0, 1] + dC[1, 0]), 0.5 * (dh[0] + dh[1])])


def odd_jacobian(rule, c, sigma2, p=None, e=0.0, he=0.0, x0=None, step=1e-6):
    """K (3 x 3): d(mean odd increment per call)/dq at the mirror-symmetric point (c, e, he),
    q = (C_J, (C11 - C22) / 2, (h1 - h2) / 2), by central differences. x0: where the fixed point is
    sought (default the symmetric one nearest to (1, 1) sign(c) for c > 1, else 0)."""
    if x0 is None:
        x0 = (0.0, 0.0) if abs(c) < 1 else (np.sign(c), np.sign(c))
    K = np.zeros((3, 3))
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = step
        up = _odd(*drift(rule, *compose(c, *dq[:2], e, he, dq[2]), sigma2, p, x0)[:2])
        dn = _odd(*drift(rule, *compose(c, *(-dq[:2]), e, he, -dq[2]), sigma2, p, x0)[:2])
        K[:, i] = (up - dn) / (2 * step)
    return K


def even_drift(rule, c, sigma2, p=None, e=0.0, he=0.0, x0=None):
    """The mean even increment per call (c, e, he) at the symmetric point, and the loop there."""
    if x0 is None:
        x0 = (0.0, 0.0) if abs(c) < 1 else (np.sign(c), np.sign(c))
    dC, dh, lp = drift(rule, *compose(c, 0.0, 0.0, e, he, 0.0), sigma2, p, x0)
    return _even(dC, dh), lp


def closed_form(rule, c, sigma2, p=None):
    """lambda_J per call at C = c I, h = 0, |c| < 1 (the loop rests at x = 0; docs/atlas.md), or
    None where the rule has none. ULR by delta_x: 0 and 2: 2 eps sigma2 / (1 + c); 1: 0;
    3: eps sigma2. Homeokinesis: eps sigma2 / (c^2 + reg)^2. PiMax (exact model, whitening,
    metric): delta_x 3: eps sigma2 / (sigma2 (1 + g0^2 c^2) + ridge); delta_x 2:
    eps m / (g0^2 c^2 m + sigma2 + ridge) with m = 2 sigma2 / (1 + c), g0 = gp_offset.
    DEP (indnorm 1, timedist 1, chi_norm 0, fixed model A = I, g = 0.3 synboost < 1), about its
    symmetric state C = -g I, whatever c (its C_upd forgets c_init): ln(1 - urate (1 - g) / (1 + g))."""
    rule = RULES[rule]
    q = params(rule, p)
    if rule != "dep" and not abs(c) < 1:
        return None
    if rule == "ulr":
        mode = int(q["delta_x"])
        return {0: 2 * q["eps"] * sigma2 / (1 + c), 1: 0.0, 2: 2 * q["eps"] * sigma2 / (1 + c),
                3: q["eps"] * sigma2}[mode]
    if rule == "homeokinesis":
        return q["eps"] * sigma2 / (c * c + q["reg"]) ** 2
    if rule == "pimax":
        if q["learn_model"] != 0 or q["s_init"] != 0 or q["sigma"] == 0 or q["metric"] == 0:
            return None
        g0, r = q["gp_offset"], q["sigma_ridge"]
        if int(q["delta_x"]) == 3:
            return q["eps"] * sigma2 / (sigma2 * (1 + g0 ** 2 * c * c) + r)
        if int(q["delta_x"]) == 2:
            m = 2 * sigma2 / (1 + c)
            return q["eps"] * m / (g0 ** 2 * c * c * m + sigma2 + r)
        return None
    if rule == "dep":
        g = 0.3 * q["synboost"]
        ok = (q["indnorm"] == 1 and q["timedist"] == 1 and q["chi_norm"] == 0 and q["s4avg"] <= 1
              and (q["eps_A"] == 0 or q["learn_model"] == 0) and q["a_init"] == 1 and g < GAIN_MAX
              and sigma2 > 0)
        return float(np.log(1 - q["urate"] * (1 - g) / (1 + g))) if ok else None
    return None


def expm(M):
    """exp(M) by scaling and squaring of a Taylor series (small matrices)."""
    nrm = float(np.abs(M).sum(axis=1).max())
    s = max(0, int(np.ceil(np.log2(nrm / 0.25))) if nrm > 0 else 0)
    A = M / 2.0 ** s
    out, term = np.eye(len(M)), np.eye(len(M))
    for n in range(1, 16):
        term = term @ A / n
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def predict(rule, k, even, sigma2, p=None, j0=1e-4, x0=None, stride=5):
    """C_J(k) predicted by the linear odd dynamics dq/dk = K(k) q, q(0) = (j0, 0, 0), along the
    mirror-even trajectory even = (c, e, he) at the calls k (arrays of the same length; K is held
    constant between them). sigma2 may be an array over k (0 after a kick). Returns (cj, gain):
    gain the loop's linearised gain |L| at each k (NaN where no stable fixed point). Where the
    gain reaches GAIN_MAX the theory ends: cj is NaN from there on. K is recomputed every `stride`
    records (the even state moves little over a few records) and after a change of sigma2."""
    k = np.asarray(k, dtype=float)
    c, e, he = (np.broadcast_to(np.asarray(v, dtype=float), k.shape) for v in even)
    s2 = np.broadcast_to(np.asarray(sigma2, dtype=float), k.shape)
    q = np.array([j0, 0.0, 0.0])
    cj, gain = np.full(len(k), np.nan), np.full(len(k), np.nan)
    xs = x0
    for i in range(len(k)):
        try:
            if xs is None:
                xs = (0.0, 0.0) if abs(c[i]) < 1 else (np.sign(c[i]), np.sign(c[i]))
            lp = loop(*compose(c[i], 0.0, 0.0, e[i], he[i], 0.0), max(s2[i], 1e-300), xs)
        except (TheoryError, np.linalg.LinAlgError):
            break
        xs = lp["x"]
        gain[i] = lp["gain"]
        if not lp["gain"] < GAIN_MAX:
            break
        cj[i] = q[0]
        if i + 1 < len(k):
            if i % stride == 0 or (i > 0 and s2[i] != s2[i - 1]):
                K = odd_jacobian(rule, c[i], s2[i], p, e[i], he[i], xs) if s2[i] > 0 else np.zeros((3, 3))
            q = expm(K * (k[i + 1] - k[i])) @ q
    return cj, gain
