"""The learning controllers inside the fused kernel: ULR, homeokinesis and PiMax (docs/learning.md).
DEP, whose state differs, is `kernels/dep.py`.

    controller    y = tanh(C x̄ + h)            C: m×n, h: m
    forward model x' = A y + S x + b            A: n×m, S: n×n, b: n

`LearningKernel(ns, nm, rule)` plugs into the engine like the fixed controllers of
`kernels/fixed_controllers.py` (allocate / act / record); `rule` ("ulr", "homeokinesis", "pimax") is a
Python constant, so the rule is chosen by `ti.static` branches at compile time. One call of
`act` is one controller call k of docs/learning.md: smooth, learn, act, shift.

Everything is per env and lives in per-env fields (state, parameters and scratch); loops over
channels are runtime loops, no local matrix is used. Every sum over sensor or motor channels
is `spatial.tree_sum` on a per-env scratch row, so that a mirrored input gives a bitwise
mirrored output (the model compiler checks that the channel order is mirror-closed).

Homeokinesis solves two m×m SPD systems, (AᵀA + λI) η = Aᵀξ and (CCᵀ + λI) μ = ζ. They are
solved in the mirror pair basis of the motor channels: for a partner pair (a, b) with sign σ,
u_a = x_a + σ x_b, u_b = x_a − σ x_b (singles unchanged), i.e. u = T x. With M μ = ζ,
(T M Tᵀ) w = T ζ and μ = Tᵀ w; T M Tᵀ = (TC)(TC)ᵀ + λ T Tᵀ (T Tᵀ is diagonal: 2 on paired,
1 on single channels), and likewise T(AᵀA)Tᵀ = (ATᵀ)ᵀ(ATᵀ). In that basis the mirror is a
diagonal sign matrix D and the system matrix of a mirrored state is exactly D K D, which a
Cholesky factorisation maps to D L D operation by operation: the solve is bitwise
mirror-equivariant. The pair structure (pair_role, pair_partner, pair_sign; shared fields)
is set from Python, from the body's 'y' mirror map (identity basis without one).

PiMax whitens δx₊ by its running covariance, u = (Σ + ridge·I)⁻¹ δx₊, an n×n SPD solve done
the same way in the pair basis of the sensor channels (s_role, s_partner, s_sign): K = T Σ Tᵀ
is formed by transforming the columns, then the rows, of Σ (each step exact under the mirror).
"""
import taichi as ti

from ..enums import PAIR_A, PAIR_B, PAIR_SINGLE
from .matvec import MOTORS, SENSORS, TreeSums, allocate

RULES = ("ulr", "homeokinesis", "pimax")

# Parameters the kernel reads on every call (per-env f64 fields named p_<name>). The initial
# state parameters (c_init, h_init, a_init, s_init, sigma_init) are applied by the Python side only.
KERNEL_PARAMS = ("eps", "eps_A", "beta", "s4avg", "learning", "learn_model", "delta_x", "clip_dx", "warmup",
                 "clip_C", "clip_h", "clip_model", "damping", "c_native", "reg", "reward_gain",
                 "reward_tau", "zeta_max")
PIMAX_KERNEL_PARAMS = ("eps", "eps_A", "beta", "s4avg", "learning", "learn_model", "learn_S", "delta_x", "clip_dx",
                       "warmup", "clip_C", "clip_h", "clip_model", "damping", "damping_A", "c_native", "a_native",
                       "sigma", "eps_sigma", "sigma_ridge", "metric", "gp_offset", "act_first", "reward_gain",
                       "reward_tau")
PIMAX_DAMPING_CLIP = 0.05     # LPZRobots clips the damping increment of C at 0.05

F, I = ti.f64, ti.i32
# The learning kernels' arrays (matvec.allocate): name, shape (m motors, n sensors), dtype, role
ARRAYS = (
    # state (docs/learning.md "State")
    ("C", "mn", F, "state"), ("h", "m", F, "state"), ("A", "nm", F, "state"), ("S", "nn", F, "state"),
    ("b", "n", F, "state"), ("xbar", "n", F, "state"), ("xbar1", "n", F, "state"), ("xbar2", "n", F, "state"),
    ("y1", "m", F, "state"), ("xi1", "n", F, "state"), ("rbar", "", F, "state"), ("calls", "", I, "state"),
    # mirror pair basis of the motor channels (shared by all envs)
    ("pair_role", "m", I, "shared"), ("pair_partner", "m", I, "shared"), ("pair_sign", "m", F, "shared"),
    # scratch, sensor-sized: x̄_k of this call, ξ, δx, δx₊, Cᵀμ, the tree-sum row over sensors
    ("xn", "n", F, "scratch"), ("xi", "n", F, "scratch"), ("dx", "n", F, "scratch"), ("dxp", "n", F, "scratch"),
    ("v", "n", F, "scratch"), ("bn", "n", F, "scratch"),
    # scratch, motor-sized: the tree-sum row over motors, g′, δy, δz, C δx (propagated modes), γ, Δh, ...
    *((name, "m", F, "scratch") for name in ("bm", "gp", "dy", "dz", "cdx", "gam", "dh", "eta", "zeta", "mu", "rhs",
                                              "sol")),
    ("dC", "mn", F, "scratch"),
)
PIMAX_ARRAYS = (
    ("Sigma", "nn", F, "state"),                 # Σ, running covariance of δx₊
    ("s_role", "n", I, "shared"), ("s_partner", "n", I, "shared"), ("s_sign", "n", F, "shared"),  # sensor pair basis
    ("Kn", "nn", F, "scratch"),                  # T (Σ + ridge I) Tᵀ, then its Cholesky factor
    ("TS", "nn", F, "scratch"),                  # Σ Tᵀ
    ("rhs_n", "n", F, "scratch"), ("sol_n", "n", F, "scratch"),
    ("u", "n", F, "scratch"),                    # Σ⁻¹ δx₊
    ("a", "m", F, "scratch"),                    # tanh(C x1 + h), the action the model learns with
)
HOMEOKINESIS_ARRAYS = (
    ("K", "mm", F, "scratch"),                   # T M Tᵀ, then its Cholesky factor L (lower)
    ("TA", "nm", F, "scratch"),                  # A Tᵀ
    ("TC", "mn", F, "scratch"),                  # T C
)


def kernel_params(rule):
    return PIMAX_KERNEL_PARAMS if rule == "pimax" else KERNEL_PARAMS



@ti.func
def pair_forward(role, s, x_self, x_partner):
    """One channel of T x, the mirror pair basis: x_a + s x_b for the first of a pair,
    x_a - s x_b (written x_partner - s x_self) for the second, x for a single channel."""
    out = x_self
    if role == PAIR_A:
        out = x_self + s * x_partner
    elif role == PAIR_B:
        out = x_partner - s * x_self
    return out


@ti.func
def pair_solve(e, size: ti.template(), K: ti.template(), rhs: ti.template(), tmp: ti.template(),
               sol: ti.template(), role: ti.template(), partner: ti.template(), sign: ti.template(),
               out: ti.template()):
    """Cholesky solve K w = rhs in the pair basis (K's lower triangle, overwritten by its factor
    L), then out = Tᵀ w. tmp and sol are per-env rows of at least `size` entries."""
    for j in range(size):
        d = K[e, j, j]
        for k in range(j):
            d = d - K[e, j, k] * K[e, j, k]
        d = ti.sqrt(d)
        K[e, j, j] = d
        for i in range(j + 1, size):
            s = K[e, i, j]
            for k in range(j):
                s = s - K[e, i, k] * K[e, j, k]
            K[e, i, j] = s / d
    for i in range(size):                  # L y = rhs (y in tmp)
        s = rhs[e, i]
        for k in range(i):
            s = s - K[e, i, k] * tmp[e, k]
        tmp[e, i] = s / K[e, i, i]
    for ii in range(size):                 # Lᵀ w = y
        i = size - 1 - ii
        s = tmp[e, i]
        for k in range(i + 1, size):
            s = s - K[e, k, i] * sol[e, k]
        sol[e, i] = s / K[e, i, i]
    for i in range(size):                  # out = Tᵀ w
        r, p, s = role[i], partner[i], sign[i]
        if r == PAIR_A:
            out[e, i] = sol[e, i] + sol[e, p]
        elif r == PAIR_B:
            out[e, i] = s * sol[e, p] - s * sol[e, i]
        else:
            out[e, i] = sol[e, i]


@ti.func
def record_C_h_A(C: ti.template(), h: ti.template(), A: ti.template(), n: ti.template(), m: ti.template(), e,
                 rec: ti.template(), slot, offset):
    """A record row's controller channels: C (m×n, row-major), h (m), A (n×m, row-major)."""
    for i in range(m):
        for j in range(n):
            rec[e, slot, offset + i * n + j] = C[e, i, j]
        rec[e, slot, offset + m * n + i] = h[e, i]
    for j in range(n):
        for i in range(m):
            rec[e, slot, offset + m * n + m + j * m + i] = A[e, j, i]


@ti.func
def cube_toward(v, target, diagonal):
    """(t − v)³ with t = target on the diagonal and 0 off it: the cubic damping term."""
    u = -v
    if diagonal:
        u = target - v
    return u * u * u


@ti.func
def clip(d, r):
    """clip_r: d clipped to [-r, r]; r <= 0 means no clipping."""
    out = d
    if r > 0.0:
        out = ti.min(ti.max(d, -r), r)
    return out


@ti.func
def reward_weight(r, rbar, kappa):
    """w = 2 / (1 + exp(-κ (r - r̄))), written overflow-free (exactly 1 for κ = 0)."""
    u = kappa * (r - rbar)
    w = 0.0
    if u >= 0.0:
        w = 2.0 / (1.0 + ti.exp(-u))
    else:
        ex = ti.exp(u)
        w = 2.0 * ex / (1.0 + ex)
    return w


@ti.data_oriented
class LearningKernel(TreeSums):
    def __init__(self, ns, nm, rule):
        if rule not in RULES:
            raise ValueError(f"LearningKernel: unknown rule '{rule}'; allowed: {', '.join(RULES)}")
        self.ns, self.nm, self.rule = int(ns), int(nm), rule
        self.homeo = rule == "homeokinesis"
        self.pimax = rule == "pimax"

    # -- fields ------------------------------------------------------------------------------
    def allocate(self, f):
        tables = ARRAYS + (PIMAX_ARRAYS if self.pimax else ()) + (HOMEOKINESIS_ARRAYS if self.homeo else ())
        params = tuple(("p_" + name, "", F, "param") for name in kernel_params(self.rule))
        allocate(self, f, tables + params, dict(n=max(self.ns, 1), m=max(self.nm, 1)))

    # -- helpers -----------------------------------------------------------------------------
    @ti.func
    def pair_transform_rhs(self, e, src: ti.template()):
        """rhs = T src (motor space)."""
        for i in range(self.nm):
            p = self.pair_partner[i]
            self.rhs[e, i] = pair_forward(self.pair_role[i], self.pair_sign[i], src[e, i], src[e, p])

    @ti.func
    def add_reg(self, e, lam):
        """K += λ T Tᵀ (diagonal: 2 on paired channels, 1 on singles)."""
        for i in range(self.nm):
            d = 1.0
            if self.pair_role[i] != PAIR_SINGLE:
                d = 2.0
            self.K[e, i, i] = self.K[e, i, i] + lam * d

    @ti.func
    def solve_pair_basis(self, e, out: ti.template()):
        """K w = rhs (motor space), out = Tᵀ w."""
        pair_solve(e, self.nm, self.K, self.rhs, self.bm, self.sol, self.pair_role, self.pair_partner,
                   self.pair_sign, out)

    # -- the learning rules ------------------------------------------------------------------
    @ti.func
    def propagate(self, e):
        """δx₊ = clip(L δx + ξ, clip_dx) with L = A G′ C + S: the perturbation δx carried one
        step forward through the model of the loop, plus the new model error (PiMax, τ = 2)."""
        n, m = ti.static(self.ns, self.nm)
        for i in range(m):
            self.cdx[e, i] = self.mat_vec(e, self.C, i, self.dx, SENSORS)   # C δx, reused as δz
            self.dz[e, i] = self.gp[e, i] * self.cdx[e, i]          # G′ C δx (scratch)
        cd = self.p_clip_dx[e]
        for j in range(n):
            ag = self.mat_vec(e, self.A, j, self.dz, MOTORS)
            self.dxp[e, j] = clip((ag + self.mat_vec(e, self.S, j, self.dx, SENSORS)) + self.xi[e, j], cd)

    @ti.func
    def perturbations(self, e):
        """δx and δx₊ by delta_x (docs/learning.md): 0 measured changes, 1 model errors,
        2 / 3 δx measured / ξ_{k−1} and δx₊ = clip(L δx + ξ, clip_dx)."""
        n = ti.static(self.ns)
        mode = self.p_delta_x[e]
        for j in range(n):
            if mode == 0.0 or mode == 2.0:
                self.dx[e, j] = self.xbar1[e, j] - self.xbar2[e, j]    # measured sensor change
            else:
                self.dx[e, j] = self.xi1[e, j]                        # previous model error
            if mode == 0.0:
                self.dxp[e, j] = self.xn[e, j] - self.xbar1[e, j]
            elif mode == 1.0:
                self.dxp[e, j] = self.xi[e, j]
        if mode >= 2.0:
            self.propagate(e)

    @ti.func
    def two_term_increments(self, e, dplus: ti.template(), metric):
        """Eqs. 8–11 with δx₊ := dplus: δy = g′ ⊙ Aᵀ dplus, δz = C δx, γ = 2β δy ⊙ δz,
        ΔC = ε_i (δy δxᵀ − (γ⊙y1) x1ᵀ), Δh = −ε_i γ⊙y1 with ε_i = ε (metric 0) or ε / g′_i² (1)."""
        n, m = ti.static(self.ns, self.nm)
        eps, beta = self.p_eps[e], self.p_beta[e]
        propagated = self.p_delta_x[e] >= 2.0        # propagate() has left C δx in cdx
        for i in range(m):
            self.dy[e, i] = self.gp[e, i] * self.matT_vec(e, self.A, i, dplus, SENSORS)   # δy = g′ ⊙ Aᵀδx₊
            if propagated:
                self.dz[e, i] = self.cdx[e, i]                      # δz = C δx, from propagate
            else:
                self.dz[e, i] = self.mat_vec(e, self.C, i, self.dx, SENSORS)   # δz = C δx
            self.gam[e, i] = 2.0 * beta * self.dy[e, i] * self.dz[e, i]
            gy = self.gam[e, i] * self.y1[e, i]
            em = eps
            if metric != 0.0:
                em = eps / (self.gp[e, i] * self.gp[e, i])
            self.dh[e, i] = -em * self.gam[e, i] * self.y1[e, i]
            for j in range(n):
                self.dC[e, i, j] = em * (self.dy[e, i] * self.dx[e, j] - gy * self.xbar1[e, j])

    @ti.func
    def ulr(self, e):
        """The paper's unified learning rule, Eqs. 8–11 (docs/learning.md "One call k"): the
        perturbations δx, δx₊ (by delta_x), then ΔC = ε (δy δxᵀ − (γ⊙y) xᵀ), Δh = −ε γ⊙y."""
        self.perturbations(e)
        self.two_term_increments(e, self.dxp, 0.0)

    @ti.func
    def whiten(self, e):
        """PiMax: Σ ← Σ + ε_Σ (δx₊ δx₊ᵀ − Σ), then u = (Σ + ridge I)⁻¹ δx₊ in the sensor pair basis."""
        n = ti.static(self.ns)
        es = self.p_eps_sigma[e]
        for i in range(n):                       # Σ stays exactly symmetric: update one triangle
            for j in range(i + 1):
                s = self.Sigma[e, i, j] + es * (self.dxp[e, i] * self.dxp[e, j] - self.Sigma[e, i, j])
                self.Sigma[e, i, j] = s
                self.Sigma[e, j, i] = s
        for j in range(n):                       # TS = Σ Tᵀ (columns)
            for b in range(n):
                q = self.s_partner[b]
                self.TS[e, j, b] = pair_forward(self.s_role[b], self.s_sign[b], self.Sigma[e, j, b], self.Sigma[e, j, q])
        ridge = self.p_sigma_ridge[e]
        for a in range(n):                       # K = T TS (rows), + ridge T Tᵀ
            p = self.s_partner[a]
            for b in range(a + 1):
                self.Kn[e, a, b] = pair_forward(self.s_role[a], self.s_sign[a], self.TS[e, a, b], self.TS[e, p, b])
            d = 1.0
            if self.s_role[a] != PAIR_SINGLE:
                d = 2.0
            self.Kn[e, a, a] = self.Kn[e, a, a] + ridge * d
            self.rhs_n[e, a] = pair_forward(self.s_role[a], self.s_sign[a], self.dxp[e, a], self.dxp[e, p])
        pair_solve(e, self.ns, self.Kn, self.rhs_n, self.bn, self.sol_n, self.s_role, self.s_partner, self.s_sign,
                   self.u)

    @ti.func
    def pimax_rule(self, e):
        """PiMax, τ = 2 (docs/learning.md "PiMax"): the ULR's two terms with δx₊ whitened by Σ
        (sigma ≠ 0) and the rows scaled by 1/g′² (metric ≠ 0)."""
        self.perturbations(e)
        if self.p_sigma[e] != 0.0:
            self.whiten(e)
            self.two_term_increments(e, self.u, self.p_metric[e])
        else:
            self.two_term_increments(e, self.dxp, self.p_metric[e])

    @ti.func
    def homeokinesis(self, e):
        """Homeokinesis, the gradient of the time-loop error E = ζᵀ (CCᵀ)⁻¹ ζ (the paper's
        Eq. 12): η = (AᵀA + λI)⁻¹ Aᵀ ξ, ζ = η / g′, μ = (CCᵀ + λI)⁻¹ ζ, v = Cᵀ μ, and the
        updates of Eq. 13, ΔC = ε (μ vᵀ − (γ⊙y) xᵀ), Δh = −ε γ⊙y with γ = 2 μ⊙ζ."""
        n, m = ti.static(self.ns, self.nm)
        lam = self.p_reg[e]
        # η = (AᵀA + λI)⁻¹ Aᵀξ, in the pair basis: TA = A Tᵀ (columns transformed)
        for j in range(n):
            for i in range(m):
                p = self.pair_partner[i]
                self.TA[e, j, i] = pair_forward(self.pair_role[i], self.pair_sign[i], self.A[e, j, i], self.A[e, j, p])
        for i in range(m):
            for k in range(i + 1):
                for j in range(n):
                    self.bn[e, j] = self.TA[e, j, i] * self.TA[e, j, k]
                self.K[e, i, k] = self.tree_n(e)
            self.rhs[e, i] = self.matT_vec(e, self.TA, i, self.xi, SENSORS)
        self.add_reg(e, lam)
        self.solve_pair_basis(e, self.eta)
        # ζ = η / g′, optionally clipped
        zm = self.p_zeta_max[e]
        for i in range(m):
            self.zeta[e, i] = clip(self.eta[e, i] / self.gp[e, i], zm)
        # μ = (CCᵀ + λI)⁻¹ ζ, in the pair basis: TC = T C (rows transformed)
        for i in range(m):
            role, p, s = self.pair_role[i], self.pair_partner[i], self.pair_sign[i]
            for j in range(n):
                self.TC[e, i, j] = pair_forward(role, s, self.C[e, i, j], self.C[e, p, j])
        for i in range(m):
            for k in range(i + 1):
                for j in range(n):
                    self.bn[e, j] = self.TC[e, i, j] * self.TC[e, k, j]
                self.K[e, i, k] = self.tree_n(e)
        self.add_reg(e, lam)
        self.pair_transform_rhs(e, self.zeta)
        self.solve_pair_basis(e, self.mu)
        # v = Cᵀμ, γ = 2 μ⊙ζ, ΔC = ε (μ vᵀ − (γ⊙y1) x1ᵀ)
        for j in range(n):
            self.v[e, j] = self.matT_vec(e, self.C, j, self.mu, MOTORS)
        eps = self.p_eps[e]
        for i in range(m):
            self.gam[e, i] = 2.0 * self.mu[e, i] * self.zeta[e, i]
            gy = self.gam[e, i] * self.y1[e, i]
            self.dh[e, i] = -eps * self.gam[e, i] * self.y1[e, i]
            for j in range(n):
                self.dC[e, i, j] = eps * (self.mu[e, i] * self.v[e, j] - gy * self.xbar1[e, j])

    @ti.func
    def model_error_and_gain(self, e):
        """ξ = x2 − φ(x1, y1) with the model φ = A y + S x + b (the paper's Eq. 6); z = C x1 + h,
        a = tanh z, g′ = 1 − a² (PiMax: gp_offset − a²)."""
        n, m = ti.static(self.ns, self.nm)
        for j in range(n):
            ay = self.mat_vec(e, self.A, j, self.y1, MOTORS)
            sx = self.mat_vec(e, self.S, j, self.xbar1, SENSORS)
            self.xi[e, j] = self.xn[e, j] - ((ay + sx) + self.b[e, j])
        off = 1.0
        if ti.static(self.pimax):
            off = self.p_gp_offset[e]
        for i in range(m):
            t = ti.tanh(self.mat_vec(e, self.C, i, self.xbar1, SENSORS) + self.h[e, i])
            self.gp[e, i] = off - t * t
            if ti.static(self.pimax):
                self.a[e, i] = t

    @ti.func
    def learn(self, e, r):
        """Step 2 of docs/learning.md: x0 = xbar2, x1 = xbar1, x2 = xn, y1 = y1."""
        n, m = ti.static(self.ns, self.nm)
        self.model_error_and_gain(e)
        if ti.static(self.homeo):
            self.homeokinesis(e)
        elif ti.static(self.pimax):
            self.pimax_rule(e)
        else:
            self.ulr(e)
        w = reward_weight(r, self.rbar[e], self.p_reward_gain[e])
        self.rbar[e] = self.rbar[e] + (r - self.rbar[e]) / self.p_reward_tau[e]
        if ti.static(self.pimax):
            self.update_pimax(e, w)
        else:
            self.update_ulr(e, w)

    @ti.func
    def update_ulr(self, e, w):
        """ULR and homeokinesis: C += clip(w (ΔC + damping (c_native I − C)^∘3)), h += clip(w Δh),
        then the model of Eq. 7."""
        n, m = ti.static(self.ns, self.nm)
        damping, cn = self.p_damping[e], self.p_c_native[e]
        cC, ch = self.p_clip_C[e], self.p_clip_h[e]
        for i in range(m):
            for j in range(n):
                d = self.dC[e, i, j]
                if damping > 0.0:
                    d = d + damping * cube_toward(self.C[e, i, j], cn, i == j)
                self.C[e, i, j] = self.C[e, i, j] + clip(w * d, cC)
            self.h[e, i] = self.h[e, i] + clip(w * self.dh[e, i], ch)
        # model, Eq. 7
        if self.p_learn_model[e] != 0.0:
            eA, cm = self.p_eps_A[e], self.p_clip_model[e]
            for j in range(n):
                xij = self.xi[e, j]
                for i in range(m):
                    self.A[e, j, i] = self.A[e, j, i] + clip(eA * (xij * self.y1[e, i]), cm)
                for k in range(n):
                    self.S[e, j, k] = self.S[e, j, k] + clip(eA * (xij * self.xbar1[e, k]), cm)
                self.b[e, j] = self.b[e, j] + clip(eA * xij, cm)

    @ti.func
    def update_pimax(self, e, w):
        """PiMax: C += clip(w ΔC, clip_C), h += clip(w Δh, clip_h), then C += clip(damping
        (c_native I − C)^∘3, 0.05) if eps > 0; model: A += clip(ε_A ξ aᵀ) and clip(d_A (a_native I − A)^∘3),
        S += clip(ε_A ξ x1ᵀ − 10 d_A S) if learn_S, b += clip(ε_A ξ − d_A b) (clip = clip_model)."""
        n, m = ti.static(self.ns, self.nm)
        damping, cn = self.p_damping[e], self.p_c_native[e]
        if self.p_eps[e] <= 0.0:       # LPZRobots damps C only while C learns
            damping = 0.0
        cC, ch = self.p_clip_C[e], self.p_clip_h[e]
        for i in range(m):
            for j in range(n):
                c = self.C[e, i, j] + clip(w * self.dC[e, i, j], cC)
                if damping > 0.0:
                    c = c + clip(damping * cube_toward(c, cn, i == j), PIMAX_DAMPING_CLIP)
                self.C[e, i, j] = c
            self.h[e, i] = self.h[e, i] + clip(w * self.dh[e, i], ch)
        if self.p_learn_model[e] != 0.0:
            eA, cm, dA, an = self.p_eps_A[e], self.p_clip_model[e], self.p_damping_A[e], self.p_a_native[e]
            learn_S = self.p_learn_S[e] != 0.0
            for j in range(n):
                xij = self.xi[e, j]
                for i in range(m):
                    a = self.A[e, j, i] + clip(eA * (xij * self.a[e, i]), cm)
                    if dA > 0.0:
                        a = a + clip(dA * cube_toward(a, an, i == j), cm)
                    self.A[e, j, i] = a
                if learn_S:
                    for k in range(n):
                        self.S[e, j, k] = self.S[e, j, k] + clip(eA * (xij * self.xbar1[e, k]) - 10.0 * dA * self.S[e, j, k], cm)
                self.b[e, j] = self.b[e, j] + clip(eA * xij - dA * self.b[e, j], cm)

    # -- the controller hook -----------------------------------------------------------------
    @ti.func
    def act(self, e, step, t, io: ti.template()):
        n, m = ti.static(self.ns, self.nm)
        k = self.calls[e]
        self.smooth(e, io)                      # 1. smooth
        # 2. learn and 3. act (PiMax with act_first: act with the C before this call's update)
        act_first = False
        if ti.static(self.pimax):
            act_first = self.p_act_first[e] != 0.0
        if act_first:
            self.output(e, io)
        learned = 0
        if self.p_learning[e] != 0.0 and ti.cast(k, ti.f64) >= self.p_warmup[e]:
            learned = 1
            self.learn(e, io.reward[e])
        if not act_first:
            self.output(e, io)
        # 4. shift
        for i in range(m):
            self.y1[e, i] = io.y[e, i]
        for j in range(n):
            self.xbar2[e, j] = self.xbar1[e, j]
            self.xbar1[e, j] = self.xn[e, j]
            self.xbar[e, j] = self.xn[e, j]
            if learned != 0:
                self.xi1[e, j] = self.xi[e, j]
        self.calls[e] = k + 1

    @ti.func
    def record(self, e, rec: ti.template(), slot, offset):
        record_C_h_A(self.C, self.h, self.A, self.ns, self.nm, e, rec, slot, offset)
