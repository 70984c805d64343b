"""DEP, differential extrinsic plasticity (Der & Martius 2015), inside the fused kernel
(docs/learning.md "DEP"; numpy reference `taichi_so.reference.ReferenceDEP`).

    controller    y = tanh(C x̄ + h)                     C: m×n, h: m
    inverse model ẏ ≈ Aᵀ ẋ                               A: n×m

One call k: smooth x̄_k; learn (χ = x̄_k − x̄_{k−1}, v = x̄_{k−θ} − x̄_{k−θ−1}, μ = Aᵀχ,
C_upd += urate (μ vᵀ − C_upd), C = the normalised C_upd, h += −clip(eps_h y_{k−1}, 0.05)
− 0.001 h); act y_k = tanh(C x̄_k + h); learn the inverse model; shift the histories.

State per env: C (acting), C_upd, h, A, xbar, the history X[i] = x̄_{k−1−i} and
Y[i] = y_{k−1−i} (HISTORY slots, so timedist θ ≤ HISTORY − 2), rbar, calls. Every sum over
channels is a pairwise tree sum on a per-env scratch row, as in kernels/learning.py, so a
mirrored input gives a bitwise mirrored output.
"""
import taichi as ti

from .learning import clip, record_C_h_A, reward_weight
from .matvec import MOTORS, SENSORS, TreeSums, allocate

HISTORY = 12
KERNEL_PARAMS = ("urate", "synboost", "indnorm", "reg_exp", "timedist", "eps_h", "chi_norm", "eps_A", "learn_model",
                 "clip_model", "s4avg", "learning", "warmup", "reward_gain", "reward_tau")
H_CLIP, H_DECAY, ROW_GAIN, C_MAX, CHI_EPS = 0.05, 0.001, 0.3, 5.0, 0.001   # LPZRobots' constants
F = ti.f64
# DEP's arrays (matvec.allocate): name, shape (m motors, n sensors, H history slots), dtype, role
ARRAYS = (
    ("C", "mn", F, "state"), ("C_upd", "mn", F, "state"), ("h", "m", F, "state"), ("A", "nm", F, "state"),
    ("xbar", "n", F, "state"), ("X", "Hn", F, "state"), ("Y", "Hm", F, "state"), ("rbar", "", F, "state"),
    ("calls", "", ti.i32, "state"),
    *((name, "n", F, "scratch") for name in ("xn", "chi", "v", "xf", "bn")),
    *((name, "m", F, "scratch") for name in ("mu", "norm", "bm")),
    ("CA", "mm", F, "scratch"),
)


@ti.data_oriented
class DEPKernel(TreeSums):
    def __init__(self, ns, nm):
        self.ns, self.nm = int(ns), int(nm)
        self.rule = "dep"

    def allocate(self, f):
        params = tuple(("p_" + name, "", F, "param") for name in KERNEL_PARAMS)
        allocate(self, f, ARRAYS + params, dict(n=max(self.ns, 1), m=max(self.nm, 1), H=HISTORY))

    @ti.func
    def x_at(self, e, i, j):
        """x̄_{k−i}, channel j (i = 0: this call's smoothed sensors)."""
        out = self.xn[e, j]
        if i > 0:
            out = self.X[e, i - 1, j]
        return out

    @ti.func
    def normalise(self, e):
        """C from C_upd: indnorm 1 rows scaled by 0.3 κ/(‖(C_upd A)_i‖ + r); 0 the whole
        matrix by κ/(‖C_upd A‖ + r), clipped to ±5; 2 κ C_upd (κ = synboost, r = 10^-reg_exp)."""
        n, m = ti.static(self.ns, self.nm)
        kappa, mode = self.p_synboost[e], self.p_indnorm[e]
        reg = ti.pow(10.0, -self.p_reg_exp[e])
        for i in range(m):
            for k in range(m):
                for j in range(n):
                    self.bn[e, j] = self.C_upd[e, i, j] * self.A[e, j, k]
                self.CA[e, i, k] = self.tree_n(e)                       # (C_upd A)_ik
            for k in range(m):
                self.bm[e, k] = self.CA[e, i, k] * self.CA[e, i, k]
            self.norm[e, i] = self.tree_m(e)            # ‖(C_upd A)_i‖²
        total = 0.0
        if mode == 0.0:
            for i in range(m):
                self.bm[e, i] = self.norm[e, i]
            total = ti.sqrt(self.tree_m(e))
        for i in range(m):
            f = kappa
            if mode == 1.0:
                f = ROW_GAIN * kappa / (ti.sqrt(self.norm[e, i]) + reg)
            elif mode == 0.0:
                f = kappa / (total + reg)
            for j in range(n):
                c = self.C_upd[e, i, j] * f
                if mode == 0.0:
                    c = clip(c, C_MAX)
                self.C[e, i, j] = c

    @ti.func
    def learn_controller(self, e, r):
        n, m = ti.static(self.ns, self.nm)
        th = ti.cast(self.p_timedist[e], ti.i32)
        for j in range(n):
            self.chi[e, j] = self.xn[e, j] - self.X[e, 0, j]
            self.v[e, j] = self.x_at(e, th, j) - self.x_at(e, th + 1, j)
        if self.p_chi_norm[e] != 0.0:
            for j in range(n):
                self.bn[e, j] = self.chi[e, j] * self.chi[e, j]
            s = 1.0 / (ti.sqrt(self.tree_n(e)) + CHI_EPS)
            for j in range(n):
                self.chi[e, j] = self.chi[e, j] * s
        for i in range(m):                          # μ = Aᵀχ
            self.mu[e, i] = self.matT_vec(e, self.A, i, self.chi, SENSORS)
        w = reward_weight(r, self.rbar[e], self.p_reward_gain[e])
        self.rbar[e] = self.rbar[e] + (r - self.rbar[e]) / self.p_reward_tau[e]
        ur, eh = self.p_urate[e], self.p_eps_h[e]
        for i in range(m):
            for j in range(n):
                d = ur * (self.mu[e, i] * self.v[e, j] - self.C_upd[e, i, j])
                self.C_upd[e, i, j] = self.C_upd[e, i, j] + w * d
            dh = -clip(eh * self.Y[e, 0, i], H_CLIP) - H_DECAY * self.h[e, i]
            self.h[e, i] = self.h[e, i] + w * dh
        self.normalise(e)

    @ti.func
    def learn_model(self, e, io: ti.template()):
        """A += clip(ε_A ẋ ξᵀ, clip_model), ξ = ẏ − Aᵀẋ, ẋ = x̄_k − x̄_{k−1}, ẏ = y_{k−θ} − y_{k−θ−1}."""
        n, m = ti.static(self.ns, self.nm)
        th = ti.cast(self.p_timedist[e], ti.i32)
        for j in range(n):
            self.xf[e, j] = self.xn[e, j] - self.X[e, 0, j]
        eA, cm = self.p_eps_A[e], self.p_clip_model[e]
        for i in range(m):
            ya = io.y[e, i]
            if th > 0:
                ya = self.Y[e, th - 1, i]
            yb = self.Y[e, th, i]
            self.mu[e, i] = (ya - yb) - self.matT_vec(e, self.A, i, self.xf, SENSORS)     # ξ_i (μ is free scratch here)
        for j in range(n):
            for i in range(m):
                self.A[e, j, i] = self.A[e, j, i] + clip(eA * (self.xf[e, j] * self.mu[e, i]), cm)

    @ti.func
    def act(self, e, step, t, io: ti.template()):
        n, m = ti.static(self.ns, self.nm)
        k = self.calls[e]
        self.smooth(e, io)
        learn = self.p_learning[e] != 0.0 and ti.cast(k, ti.f64) >= self.p_warmup[e]
        if learn:
            self.learn_controller(e, io.reward[e])
        self.output(e, io)
        if learn and self.p_eps_A[e] != 0.0 and self.p_learn_model[e] != 0.0:
            self.learn_model(e, io)
        for ii in range(HISTORY - 1):                    # shift: X[i] <- X[i-1], X[0] <- x̄_k
            s = HISTORY - 1 - ii
            for j in range(n):
                self.X[e, s, j] = self.X[e, s - 1, j]
            for i in range(m):
                self.Y[e, s, i] = self.Y[e, s - 1, i]
        for j in range(n):
            self.X[e, 0, j] = self.xn[e, j]
            self.xbar[e, j] = self.xn[e, j]
        for i in range(m):
            self.Y[e, 0, i] = io.y[e, i]
        self.calls[e] = k + 1

    @ti.func
    def record(self, e, rec: ti.template(), slot, offset):
        record_C_h_A(self.C, self.h, self.A, self.ns, self.nm, e, rec, slot, offset)
