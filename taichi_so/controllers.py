"""Controllers as the Simulation sees them: a parameter table, the kernel object that runs
inside the fused step (`kernels/fixed_controllers.py`), its state for snapshots, and how that
state mirrors.

Controllers of the engine: "constant" (y = u), "sine" (open loop), "fixed"
(y = tanh(C x + h) with C = c*I or a given C), "so2" (C = rho*R(alpha), the paper's
Fig. 4 bottom right), and the learning controllers "ulr" and "homeokinesis" (the paper's
rules), "pimax" (the ULR's carrier in the paper's lab) and "dep" (its successor)
(docs/learning.md, kernels/learning.py, kernels/dep.py). Pass a name or an instance, e.g.
Linear(C=..., h=...).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .enums import PAIR_A, PAIR_B
from .errors import ParamError
from .transfer import put, shape_of
from .params import Param


class Controller:
    name = "controller"
    PARAMS: dict = {}

    def make_kernel(self, ns, nm):
        raise NotImplementedError

    def kernel_key(self):
        """Controllers whose kernels are interchangeable (same class, same fields) share a key."""
        return type(self.make_kernel(1, 1)).__name__

    def bind(self, model):
        """Called by the Simulation with its compiled Model before the first init_state."""

    def init_state(self, kernel, p: dict, envs: int):
        """Fill the kernel's fields from the resolved parameters p (name -> (E,) arrays)."""

    def set_params(self, kernel, p: dict):
        """Upload changed parameters p (name -> (E,) arrays) without touching the state.
        Parameters that only set the initial state take effect at the next reset."""

    def state(self, kernel) -> dict:
        """Name -> field of everything that defines the controller's future: the "state" rows of
        the kernel's declaration table (kernels/matvec.allocate); none for a kernel without one."""
        return {name: getattr(kernel, name) for name, _, _, role in getattr(kernel, "arrays", ()) if role == "state"}

    OUTPUTS: dict = {}    # state arrays `replay` can record: name -> per-env shape, "m" motors, "n" sensors

    def output_shapes(self, ns, nm) -> dict:
        """Name -> per-env shape of each state array `replay` can record (y is always there)."""
        dims = {"m": nm, "n": ns}
        return {name: tuple(dims[c] for c in shape) for name, shape in self.OUTPUTS.items()}

    def mirror_state(self, snap: dict, mm) -> dict:
        return dict(snap)

    def record_layout(self, ns, nm) -> list:
        """[(name, shape)] of the channels the kernel writes per record row."""
        return []

    def describe(self) -> dict:
        return {"name": self.name}


def mirror_matrix(C, mm):
    """C'[pm(i), pn(j)] = sm(i) sn(j) C[i, j] for C of shape (E, m, n)."""
    out = np.empty_like(C)
    out[:, mm.motor_partner[:, None], mm.sensor_partner[None, :]] = (
        mm.motor_sign[:, None] * mm.sensor_sign[None, :] * C)
    return out


def mirror_vector(h, partner, sign):
    out = np.empty_like(h)
    out[:, partner] = sign * h
    return out


class Constant(Controller):
    name = "constant"
    PARAMS = {"u": Param(0.0, -1.0, 1.0, "constant motor command for every motor")}

    def make_kernel(self, ns, nm):
        from .kernels.fixed_controllers import ConstantKernel
        return ConstantKernel(ns, nm)

    def init_state(self, k, p, envs):
        put(k.u, p["u"])

    def set_params(self, k, p):
        self.init_state(k, p, len(p["u"]))


class Sine(Controller):
    name = "sine"
    PARAMS = {"amplitude": Param(1.0, -1.0, 1.0, "motor command amplitude"),
              "frequency": Param(0.5, 0.0, 1e3, "frequency [Hz]"),
              "phase": Param(0.0, -1e3, 1e3, "phase step between consecutive motors [rad]")}

    def make_kernel(self, ns, nm):
        from .kernels.fixed_controllers import SineKernel
        return SineKernel(ns, nm)

    def init_state(self, k, p, envs):
        put(k.amplitude, p["amplitude"])
        put(k.frequency, p["frequency"])
        put(k.phase, p["phase"])

    def set_params(self, k, p):
        self.init_state(k, p, len(p["phase"]))


class Linear(Controller):
    """y = tanh(C x + h), fixed (no learning). C defaults to c*I (the Braitenberg wiring);
    pass C of shape (m, n) or (E, m, n) and h of shape (m,) or (E, m) to set them directly."""
    name = "fixed"
    OUTPUTS = {"C": "mn", "h": "m"}
    PARAMS = {"c": Param(0.0, -100.0, 100.0, "diagonal of C = c*I"),
              "h0": Param(0.0, -100.0, 100.0, "initial bias h (all motors)"),
              "s4avg": Param(1.0, 1.0, 1e6, "sensor averaging x̄ <- x̄ + (x - x̄)/s4avg (1 = none)")}

    def __init__(self, C=None, h=None):
        self.C = None if C is None else np.asarray(C, dtype=np.float64)
        self.h = None if h is None else np.asarray(h, dtype=np.float64)

    def make_kernel(self, ns, nm):
        from .kernels.fixed_controllers import LinearKernel
        return LinearKernel(ns, nm)

    def initial_C(self, p, envs, nm, ns):
        C = np.zeros((envs, nm, ns))
        for i in range(min(nm, ns)):
            C[:, i, i] = p["c"]
        return C

    def init_state(self, k, p, envs):
        nm, ns = k.nm, k.ns
        C = self.initial_C(p, envs, nm, ns)
        if self.C is not None:
            C = _broadcast(self.C, (envs, nm, ns), "C")
        h = np.repeat(p["h0"][:, None], max(nm, 1), axis=1)[:, :nm]
        if self.h is not None:
            h = _broadcast(self.h, (envs, nm), "h")
        put(k.C, _pad(C, (envs, max(nm, 1), max(ns, 1))))
        put(k.h, _pad(h, (envs, max(nm, 1))))
        put(k.xbar, np.zeros((envs, max(ns, 1))))
        self.set_params(k, p)

    def set_params(self, k, p):
        put(k.p_s4avg, np.asarray(p["s4avg"], dtype=np.float64))

    def mirror_state(self, snap, mm):
        out = dict(snap)
        n, m = len(mm.sensor_partner), len(mm.motor_partner)
        C = snap["C"].copy()
        C[:, :m, :n] = mirror_matrix(C[:, :m, :n], mm)
        h = snap["h"].copy()
        h[:, :m] = mirror_vector(h[:, :m], mm.motor_partner, mm.motor_sign)
        out["C"], out["h"] = C, h
        xb = snap["xbar"].copy()
        xb[:, :n] = mirror_vector(xb[:, :n], mm.sensor_partner, mm.sensor_sign)
        out["xbar"] = xb
        return out

    def record_layout(self, ns, nm):
        return [("C", (nm, ns)), ("h", (nm,))]

    def describe(self):
        d = {"name": self.name}
        if self.C is not None:
            d["C"] = self.C.tolist()
        if self.h is not None:
            d["h"] = self.h.tolist()
        return d


class SO2(Linear):
    """C = rho * R(alpha) = rho [[cos a, -sin a], [sin a, cos a]]: a fixed rotation in the
    two-dimensional sensor space (two sensors, two motors). With TWOWHEELED the loop
    x = tanh(C x + h) settles on unequal wheel rates: the robot drives a circle. Without a
    bias it can also settle on spinning on the spot (one wheel forward, one back) or on the
    backward circle; the default h = 0.2 selects the forward circle (8 of 8 seeds)."""
    name = "so2"
    PARAMS = {"rho": Param(1.5, -100.0, 100.0, "stretching factor of C"),
              "alpha": Param(0.15, -np.pi, np.pi, "rotation angle of C [rad]"),
              "h0": Param(0.2, -100.0, 100.0, "bias h (all motors); > 0 selects the forward circle"),
              "s4avg": Param(1.0, 1.0, 1e6, "sensor averaging x̄ <- x̄ + (x - x̄)/s4avg (1 = none)")}

    def initial_C(self, p, envs, nm, ns):
        if nm != 2 or ns != 2:
            raise ParamError(f"controller 'so2' needs 2 sensors and 2 motors, the body has "
                             f"{ns} sensors and {nm} motors")
        c, s = np.cos(p["alpha"]), np.sin(p["alpha"])
        return p["rho"][:, None, None] * np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], 1)


# ---------------------------------------------------------------------------------------------
# Learning controllers (docs/learning.md; kernels/learning.py; numpy reference in reference.py)
# ---------------------------------------------------------------------------------------------

LEARNING_PARAMS = {
    "eps": Param(0.01, 0.0, 100.0, "ε, controller learning rate"),
    "eps_A": Param(0.1, 0.0, 100.0, "η, forward-model learning rate (Eq. 7)"),
    "beta": Param(1.5, 0.0, 100.0, "β, sensitivity (ULR only)"),
    "s4avg": Param(1.0, 1.0, 1e6, "window of the sensor average (1: no smoothing)"),
    "c_init": Param(1.0, -100.0, 100.0, "initial C = c_init·I (rectangular identity)"),
    "c_angle": Param(0.0, -np.pi, np.pi, "α of an initial C = c_init·R(α), a scaled rotation (Fig. 5's ρR(α); "
                                         "2 x 2 C only; 0 = c_init·I)"),
    "h_init": Param(0.0, -100.0, 100.0, "initial bias h (all motors)"),
    "a_init": Param(1.0, -100.0, 100.0, "initial A = a_init·I"),
    "s_init": Param(0.0, -100.0, 100.0, "initial S = s_init·I"),
    "learning": Param(1.0, 0.0, 1.0, "0 = off: no parameter update at all", integer=True),
    "learn_model": Param(1.0, 0.0, 1.0, "0 = freeze the forward model A, S, b", integer=True),
    "delta_x": Param(0.0, 0.0, 3.0, "ULR (δx, δx₊): 0 = measured one-step sensor changes; 1 = model errors "
                                    "(ξ_{k-1}, ξ_k); 2 = sensor change, δx₊ = L δx + ξ propagated through the "
                                    "model; 3 = PiMax: δx = ξ_{k-1}, δx₊ = L δx + ξ", integer=True),
    "clip_dx": Param(0.0, 0.0, 1e6, "clip of the propagated δx₊ (delta_x 2, 3; 0 = none; LPZRobots PiMax 0.1)"),
    "warmup": Param(2.0, 0.0, 2.0 ** 31 - 1, "no updates while the call count k < warmup", integer=True),
    "clip_C": Param(0.0, 0.0, 1e6, "elementwise clipping of ΔC (0 = none; LPZRobots 0.05)"),
    "clip_h": Param(0.0, 0.0, 1e6, "elementwise clipping of Δh (0 = none; LPZRobots 0.05)"),
    "clip_model": Param(0.0, 0.0, 1e6, "elementwise clipping of ΔA, ΔS, Δb (0 = none; LPZRobots 0.1)"),
    "damping": Param(0.0, 0.0, 1e3, "cubic damping of C towards c_native·I (LPZRobots 1e-5)"),
    "c_native": Param(1.2, -100.0, 100.0, "target of the damping: c_native·I"),
    "reg": Param(1e-8, 0.0, 1e6, "λ, regularisation of the inverses (homeokinesis)"),
    "reward_gain": Param(0.0, 0.0, 1e6, "κ, reward guidance (0 = unguided)"),
    "reward_tau": Param(100.0, 1.0, 1e9, "time constant of the running mean reward r̄ [calls]"),
    "zeta_max": Param(0.0, 0.0, 1e6, "homeokinesis: clip ζ elementwise to ±zeta_max (0 = off; LPZRobots Sos 1)"),
}
LEARNING_INIT_PARAMS = ("c_init", "c_angle", "h_init", "a_init", "s_init")

# PiMax (LPZRobots, tau = 2): the shared names mean what they mean for the ULR; defaults are
# LPZRobots' (eps is its epsC / 100, the rate actually applied).
_SHARED = ("eps", "eps_A", "beta", "s4avg", "c_init", "c_angle", "h_init", "a_init", "s_init", "learning", "learn_model",
           "delta_x", "clip_dx", "warmup", "clip_C", "clip_h", "clip_model", "damping", "c_native",
           "reward_gain", "reward_tau")
PIMAX_PARAMS = {name: LEARNING_PARAMS[name] for name in _SHARED}


def _default(name, value, doc=None):
    """LEARNING_PARAMS[name] with another default (and doc)."""
    p = LEARNING_PARAMS[name]
    return dataclasses.replace(p, default=value, doc=p.doc if doc is None else doc)


PIMAX_PARAMS.update({
    "eps": Param(0.001, 0.0, 100.0, "ε, controller learning rate (LPZRobots' epsC / 100)"),
    "eps_A": Param(0.05, 0.0, 100.0, "forward-model learning rate"),
    "beta": Param(1.0, 0.0, 100.0, "β, PiMax's 'sense'"),
    "s_init": Param(0.05, -100.0, 100.0, "initial S = s_init·I (kept fixed unless learn_S)"),
    "delta_x": Param(3.0, 0.0, 3.0, "(δx, δx₊): 3 = PiMax (ξ_{k-1}, L δx + ξ); 2 = footnote 2: measured sensor "
                                    "change, δx₊ = L δx + ξ; 0 = both measured; 1 = (ξ_{k-1}, ξ_k)", integer=True),
    "clip_dx": _default("clip_dx", 0.1, "clip of the propagated δx₊ (0 = none)"),
    "warmup": _default("warmup", 20.0),
    "clip_C": _default("clip_C", 0.015, "elementwise clipping of ΔC (0 = none)"),
    "clip_h": _default("clip_h", 0.05, "elementwise clipping of Δh (0 = none)"),
    "clip_model": _default("clip_model", 0.1, "elementwise clipping of the model updates (0 = none)"),
    "damping": _default("damping", 1e-5, "cubic damping of C towards c_native·I (0 = off)"),
    "damping_A": Param(1e-5, 0.0, 1e3, "cubic damping of A towards a_native·I, decay of S (x10) and b (0 = off)"),
    "a_native": Param(1.0, -100.0, 100.0, "target of the model damping: a_native·I"),
    "learn_S": Param(0.0, 0.0, 1.0, "1 = learn S (LPZRobots' extended model)", integer=True),
    "sigma": Param(1.0, 0.0, 1.0, "1 = whiten δx₊ by the running covariance Σ", integer=True),
    "eps_sigma": Param(0.01, 0.0, 1.0, "rate of Σ"),
    "sigma_init": Param(0.01, 1e-12, 1e6, "initial Σ = sigma_init·I"),
    "sigma_ridge": Param(1e-4, 1e-15, 1e6, "ridge of the whitening solve (Σ + ridge·I)⁻¹"),
    "metric": Param(1.0, 0.0, 1.0, "1 = rows of ΔC, Δh scaled by 1/g′²", integer=True),
    "gp_offset": Param(1.05, 0.0, 100.0, "g′ = gp_offset − tanh² (1 = the exact derivative)"),
    "act_first": Param(1.0, 0.0, 1.0, "1 = y_k from C before this call's update (LPZRobots); 0 = after (ULR)",
                       integer=True),
})
PIMAX_INIT_PARAMS = LEARNING_INIT_PARAMS + ("sigma_init",)

# DEP (Der & Martius 2015; LPZRobots' dep.cpp defaults).
DEP_PARAMS = {
    "urate": Param(0.1, 0.0, 1.0, "rate of C's fast dynamics C_upd += urate (μ vᵀ − C_upd)"),
    "synboost": Param(5.0, 0.0, 1e3, "κ, gain of the normalised C"),
    "indnorm": Param(1.0, 0.0, 2.0, "normalisation: 1 = each motor row, 0 = whole matrix (C clipped to ±5), 2 = none",
                     integer=True),
    "reg_exp": Param(12.0, 0.0, 300.0, "the norm is regularised by 10^-reg_exp"),
    "timedist": Param(1.0, 0.0, 10.0, "θ: v = x̄_{k-θ} − x̄_{k-θ-1} (time distance of the product terms)",
                      integer=True),
    "eps_h": Param(0.1, 0.0, 100.0, "bias: Δh = −clip(eps_h y_{k-1}, 0.05) − 0.001 h"),
    "chi_norm": Param(0.0, 0.0, 1.0, "1 = normalised χ / (‖χ‖ + 0.001) (DEPNormRule); 0 = the plain rule",
                      integer=True),
    "eps_A": Param(0.0, 0.0, 100.0, "inverse-model learning rate (0 = fixed model A)"),
    "learn_model": Param(1.0, 0.0, 1.0, "0 = freeze the inverse model A", integer=True),
    "clip_model": Param(0.05, 0.0, 1e6, "elementwise clipping of ΔA (0 = none)"),
    "s4avg": LEARNING_PARAMS["s4avg"],
    "c_init": Param(0.0, -100.0, 100.0, "initial C_upd = C = c_init·I"),
    "c_angle": Param(0.0, -np.pi, np.pi, "α of an initial C_upd = C = c_init·R(α) (2 x 2 C only; 0 = c_init·I)"),
    "h_init": LEARNING_PARAMS["h_init"],
    "a_init": Param(1.0, -100.0, 100.0, "initial A = a_init·I, or a_init·[I; I] if n >= 2m"),
    "learning": LEARNING_PARAMS["learning"],
    "warmup": Param(0.0, 0.0, 2.0 ** 31 - 1, "no updates while the call count k < warmup", integer=True),
    "reward_gain": LEARNING_PARAMS["reward_gain"],
    "reward_tau": LEARNING_PARAMS["reward_tau"],
}
DEP_INIT_PARAMS = ("c_init", "c_angle", "h_init", "a_init")


def upload_params(k, names, p):
    """The per-env parameter fields k.p_<name> from p (name -> (E,) arrays)."""
    for name in names:
        put(getattr(k, "p_" + name), np.ascontiguousarray(p[name], dtype=np.float64))


def rect_identity(rows, cols):
    I = np.zeros((rows, cols))
    for i in range(min(rows, cols)):
        I[i, i] = 1.0
    return I


def initial_C(p, m, n, where="controller"):
    """(E, m, n): C = c_init·I, or c_init·R(c_angle) = c_init [[cos α, −sin α], [sin α, cos α]]
    in the envs whose c_angle is not 0 (2 x 2 C only; the others keep c_init·I bit for bit)."""
    c = np.asarray(p["c_init"], dtype=np.float64)
    C = c[:, None, None] * rect_identity(m, n)
    angle = np.asarray(p.get("c_angle", np.zeros_like(c)), dtype=np.float64)
    turned = angle != 0.0
    if turned.any():
        if (m, n) != (2, 2):
            raise ParamError(f"{where}: parameter 'c_angle' needs a 2 x 2 C (2 sensors, 2 motors), this C is "
                             f"{m} x {n}; allowed: 0")
        co, si = np.cos(angle[turned]), np.sin(angle[turned])
        C[turned] = c[turned, None, None] * np.stack([np.stack([co, -si], -1), np.stack([si, co], -1)], 1)
    return C


def pair_basis(m, partner=None, sign=None, what="motor"):
    """(role, partner, sign) arrays of the pair basis of m channels (kernels/learning.py): role 0
    single, 1 first of a pair (u_a = x_a + σ x_b), 2 second (u_b = x_a − σ x_b). No map: all singles."""
    role = np.zeros(m, dtype=np.int32)
    part = np.arange(m, dtype=np.int32)
    sgn = np.ones(m)
    if partner is None:
        return role, part, sgn
    partner = np.asarray(partner, dtype=np.int64)
    sign = np.ones(m) if sign is None else np.asarray(sign, dtype=np.float64)
    if partner.shape != (m,) or sign.shape != (m,):
        raise ParamError(f"controller: the {what} mirror map must have {m} partners and signs")
    for i in range(m):
        p = int(partner[i])
        if not 0 <= p < m or partner[p] != i or sign[i] not in (1.0, -1.0) or sign[p] != sign[i]:
            raise ParamError(f"controller: the {what} mirror map must be an involution with equal "
                             "signs of ±1 on partners")
        if p != i:
            role[i] = PAIR_A if i < p else PAIR_B
            part[i] = p
            sgn[i] = sign[i]
    return role, part, sgn


def mirror_rows_cols(M, prow, srow, pcol, scol):
    """M'[prow(i), pcol(j)] = srow(i) scol(j) M[i, j] for M of shape (E, r, c)."""
    out = np.empty_like(M)
    out[:, prow[:, None], pcol[None, :]] = srow[:, None] * scol[None, :] * M
    return out


class Learning(Controller):
    """y = tanh(C x̄ + h) with online learning of C, h and a forward model A, S, b
    (docs/learning.md). The motor pair basis of the homeokinesis solves follows the body's
    'y' mirror map (set by `bind`; a replay passes `mirror=`)."""
    rule = "ulr"
    PARAMS = LEARNING_PARAMS
    INIT_PARAMS = LEARNING_INIT_PARAMS   # read at k = 0 only
    OUTPUTS = {"C": "mn", "h": "m", "A": "nm", "S": "nn", "b": "n", "xbar": "n", "rbar": ""}

    def __init__(self):
        self.motor_mirror = None   # (partner, sign) of the motor channels, or None

    def bind(self, model):
        mm = getattr(model, "mirrors", {}).get("y")
        self.motor_mirror = None if mm is None else (np.asarray(mm.motor_partner), np.asarray(mm.motor_sign))
        self.sensor_mirror = None if mm is None or not hasattr(mm, "sensor_partner") else (
            np.asarray(mm.sensor_partner), np.asarray(mm.sensor_sign))

    def make_kernel(self, ns, nm):
        from .kernels.learning import LearningKernel
        if ns < 1 or nm < 1:
            raise ParamError(f"controller '{self.name}' needs at least one sensor and one motor, the body "
                             f"has {ns} sensors and {nm} motors")
        return LearningKernel(ns, nm, self.rule)

    def kernel_key(self):
        return f"LearningKernel:{self.rule}"

    def init_state(self, k, p, envs):
        n, m = k.ns, k.nm
        c = lambda name: np.asarray(p[name], dtype=np.float64)[:, None, None]  # noqa: E731
        put(k.C, initial_C(p, m, n, f"controller '{self.name}'"))
        put(k.h, np.repeat(np.asarray(p["h_init"], dtype=np.float64)[:, None], m, axis=1))
        put(k.A, c("a_init") * rect_identity(n, m))
        put(k.S, c("s_init") * rect_identity(n, n))
        for name, size in (("b", n), ("xbar", n), ("xbar1", n), ("xbar2", n), ("y1", m), ("xi1", n)):
            put(getattr(k, name), np.zeros((envs, size)))
        put(k.rbar, np.zeros(envs))
        put(k.calls, np.zeros(envs, dtype=np.int32))
        role, part, sgn = pair_basis(m, *(self.motor_mirror or (None, None)))
        put(k.pair_role, role)
        put(k.pair_partner, part)
        put(k.pair_sign, sgn)
        if self.rule == "pimax":
            put(k.Sigma, np.asarray(p["sigma_init"], dtype=np.float64)[:, None, None] * np.eye(n))
            role, part, sgn = pair_basis(n, *(getattr(self, "sensor_mirror", None) or (None, None)), what="sensor")
            put(k.s_role, role)
            put(k.s_partner, part)
            put(k.s_sign, sgn)
        self.set_params(k, p)

    def set_params(self, k, p):
        from .kernels.learning import kernel_params
        upload_params(k, kernel_params(self.rule), p)

    def mirror_state(self, snap, mm):
        out = dict(snap)
        sp, ss = np.asarray(mm.sensor_partner), np.asarray(mm.sensor_sign)
        mp, ms = np.asarray(mm.motor_partner), np.asarray(mm.motor_sign)
        out["C"] = mirror_rows_cols(snap["C"], mp, ms, sp, ss)
        out["A"] = mirror_rows_cols(snap["A"], sp, ss, mp, ms)
        out["S"] = mirror_rows_cols(snap["S"], sp, ss, sp, ss)
        for name in ("h", "y1"):
            out[name] = mirror_vector(snap[name], mp, ms)
        for name in ("b", "xbar", "xbar1", "xbar2", "xi1"):
            out[name] = mirror_vector(snap[name], sp, ss)
        if "Sigma" in snap:
            out["Sigma"] = mirror_rows_cols(snap["Sigma"], sp, ss, sp, ss)
        return out

    def record_layout(self, ns, nm):
        return [("C", (nm, ns)), ("h", (nm,)), ("A", (ns, nm))]


class ULR(Learning):
    """Der (2013) Eqs. 8–11: the unified learning rule."""
    name = "ulr"
    rule = "ulr"


class Homeokinesis(Learning):
    """Der (2013) Eqs. 12–13: gradient descent on the time-loop error."""
    name = "homeokinesis"
    rule = "homeokinesis"


class PiMax(Learning):
    """LPZRobots' PiMax with τ = 2 (Martius, Der & Ay 2013), the ULR's carrier in the paper's
    lab: the ULR's two terms with δx₊ whitened by the running covariance Σ, the 1/g′² metric,
    g′ = 1.05 − tanh², clipped and damped updates, act-then-learn (docs/learning.md "PiMax")."""
    name = "pimax"
    rule = "pimax"
    PARAMS = PIMAX_PARAMS
    INIT_PARAMS = PIMAX_INIT_PARAMS
    OUTPUTS = dict(Learning.OUTPUTS, Sigma="nn")


def mirror_last(a, partner, sign):
    """a'[..., partner] = sign * a for arrays whose last axis is a channel axis."""
    out = np.empty_like(a)
    out[..., partner] = sign * a
    return out


def dep_initial_A(n, m):
    """LPZRobots' DEP model start: [I; I] stacked if n >= 2m (each motor seen by two sensors), else I."""
    if n >= 2 * m:
        half = rect_identity(n // 2, m)
        return np.vstack([half, half, np.zeros((n - 2 * (n // 2), m))])
    return rect_identity(n, m)


class DEP(Controller):
    """DEP, differential extrinsic plasticity (Der & Martius 2015), the ULR's successor:
    C follows μ vᵀ with μ = Aᵀ(x̄_k − x̄_{k−1}) and v the sensor change θ steps earlier, and is
    normalised (docs/learning.md "DEP", kernels/dep.py)."""
    name = "dep"
    rule = "dep"
    PARAMS = DEP_PARAMS
    INIT_PARAMS = DEP_INIT_PARAMS
    OUTPUTS = {"C": "mn", "C_upd": "mn", "h": "m", "A": "nm", "xbar": "n", "rbar": ""}

    def make_kernel(self, ns, nm):
        from .kernels.dep import DEPKernel
        if ns < 1 or nm < 1:
            raise ParamError(f"controller 'dep' needs at least one sensor and one motor, the body "
                             f"has {ns} sensors and {nm} motors")
        return DEPKernel(ns, nm)

    def kernel_key(self):
        return "DEPKernel"

    def init_state(self, k, p, envs):
        from .kernels.dep import HISTORY
        n, m = k.ns, k.nm
        c = lambda name: np.asarray(p[name], dtype=np.float64)[:, None, None]  # noqa: E731
        C = initial_C(p, m, n, "controller 'dep'")
        put(k.C, C)
        put(k.C_upd, C.copy())
        put(k.h, np.repeat(np.asarray(p["h_init"], dtype=np.float64)[:, None], m, axis=1))
        put(k.A, c("a_init") * dep_initial_A(n, m))
        put(k.xbar, np.zeros((envs, n)))
        put(k.X, np.zeros((envs, HISTORY, n)))
        put(k.Y, np.zeros((envs, HISTORY, m)))
        put(k.rbar, np.zeros(envs))
        put(k.calls, np.zeros(envs, dtype=np.int32))
        self.set_params(k, p)

    def set_params(self, k, p):
        from .kernels.dep import KERNEL_PARAMS
        upload_params(k, KERNEL_PARAMS, p)

    def mirror_state(self, snap, mm):
        out = dict(snap)
        sp, ss = np.asarray(mm.sensor_partner), np.asarray(mm.sensor_sign)
        mp, ms = np.asarray(mm.motor_partner), np.asarray(mm.motor_sign)
        for name in ("C", "C_upd"):
            out[name] = mirror_rows_cols(snap[name], mp, ms, sp, ss)
        out["A"] = mirror_rows_cols(snap["A"], sp, ss, mp, ms)
        out["h"] = mirror_vector(snap["h"], mp, ms)
        out["xbar"] = mirror_vector(snap["xbar"], sp, ss)
        out["X"] = mirror_last(snap["X"], sp, ss)
        out["Y"] = mirror_last(snap["Y"], mp, ms)
        return out

    def record_layout(self, ns, nm):
        return [("C", (nm, ns)), ("h", (nm,)), ("A", (ns, nm))]


def _broadcast(a, shape, name):
    if a.shape == shape[1:]:
        return np.broadcast_to(a, shape).copy()
    if a.shape == shape:
        return a.copy()
    raise ParamError(f"controller: '{name}' must have shape {shape[1:]} or {shape}, got {a.shape}")


class External(Controller):
    """Motor commands from outside (an RL policy, a user's own loop): y = clip(a + y_inner, -1, 1)
    with a the action written by `set_action` before each launch, y_inner the motor output of
    an optional inner controller (a learning rule as exploration, as depRL uses DEP), else 0.
    The inner controller's parameters, state, record and mirror map are its own."""
    name = "external"

    def __init__(self, inner=None):
        self.inner = None if inner is None else make(inner)
        if isinstance(self.inner, External):
            raise ParamError("controller: an external controller's inner controller cannot be external")
        self.PARAMS = dict(self.inner.PARAMS) if self.inner else {}
        self.OUTPUTS = dict(self.inner.OUTPUTS) if self.inner else {}

    def make_kernel(self, ns, nm):
        from .kernels.fixed_controllers import ExternalKernel
        return ExternalKernel(ns, nm, None if self.inner is None else self.inner.make_kernel(ns, nm))

    def kernel_key(self):
        return "ExternalKernel/" + (self.inner.kernel_key() if self.inner else "none")

    def bind(self, model):
        if self.inner:
            self.inner.bind(model)

    def init_state(self, kernel, p, envs):
        put(kernel.action, np.zeros(shape_of(kernel.action)))
        if self.inner:
            self.inner.init_state(kernel.inner, p, envs)

    def set_params(self, kernel, p):
        if self.inner:
            self.inner.set_params(kernel.inner, p)

    def set_action(self, kernel, a):
        put(kernel.action, a)

    def state(self, kernel):
        return self.inner.state(kernel.inner) if self.inner else {}

    def mirror_state(self, snap, mm):
        return self.inner.mirror_state(snap, mm) if self.inner else dict(snap)

    def record_layout(self, ns, nm):
        return self.inner.record_layout(ns, nm) if self.inner else []

    def describe(self):
        return {"name": self.name, "inner": self.inner.describe() if self.inner else None}


def _pad(a, shape):
    out = np.zeros(shape)
    out[tuple(slice(0, n) for n in a.shape)] = a
    return out


CONTROLLERS = {"constant": Constant, "sine": Sine, "fixed": Linear, "so2": SO2, "ulr": ULR,
               "homeokinesis": Homeokinesis, "pimax": PiMax, "dep": DEP, "external": External}


def make(spec) -> Controller:
    if isinstance(spec, Controller):
        return spec
    if isinstance(spec, str):
        if spec not in CONTROLLERS:
            raise ParamError(f"controller: unknown controller '{spec}'; allowed: {', '.join(sorted(CONTROLLERS))}")
        return CONTROLLERS[spec]()
    raise ParamError(f"controller: must be a name ({', '.join(sorted(CONTROLLERS))}) or a Controller instance")


def rebuild(desc: dict, where: str = "controller") -> Controller:
    """The controller whose describe() gave `desc` (Simulation.load): its class, a fixed C and h
    where it had them, and an external controller's inner one."""
    name = desc.get("name") if isinstance(desc, dict) else None
    if name not in CONTROLLERS:
        raise ParamError(f"{where}: unknown controller '{name}'; allowed: {', '.join(sorted(CONTROLLERS))}")
    cls = CONTROLLERS[name]
    if cls is External:
        inner = desc.get("inner")
        return External(None if inner is None else rebuild(inner, where))
    kwargs = {k: np.asarray(desc[k]) for k in ("C", "h") if k in desc}
    return cls(**kwargs)
