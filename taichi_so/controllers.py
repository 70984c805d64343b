"""Controllers as the Simulation sees them: a parameter table, the kernel object that runs
inside the fused step (`kernels/controllers.py`), its state for snapshots, and how that
state mirrors.

Controllers of the engine: "constant" (y = u), "sine" (open loop), "fixed"
(y = tanh(C x + h) with C = c*I or a given C), "so2" (C = rho*R(alpha), the paper's
Fig. 4 bottom right). Pass a name or an instance, e.g. Linear(C=..., h=...).
"""
from __future__ import annotations

import numpy as np

from .errors import ParamError
from .params import Param


class Controller:
    name = "controller"
    PARAMS: dict = {}

    def make_kernel(self, ns, nm):
        raise NotImplementedError

    def kernel_key(self):
        """Controllers whose kernels are interchangeable (same class, same fields) share a key."""
        return type(self.make_kernel(1, 1)).__name__

    def init_state(self, kernel, p: dict, envs: int):
        """Fill the kernel's fields from the resolved parameters p (name -> (E,) arrays)."""

    def state(self, kernel) -> dict:
        """Name -> field of everything that defines the controller's future."""
        return {}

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
        from .kernels.controllers import ConstantKernel
        return ConstantKernel(ns, nm)

    def init_state(self, k, p, envs):
        k.u.from_numpy(p["u"])


class Sine(Controller):
    name = "sine"
    PARAMS = {"amplitude": Param(1.0, -1.0, 1.0, "motor command amplitude"),
              "frequency": Param(0.5, 0.0, 1e3, "frequency [Hz]"),
              "phase": Param(0.0, -1e3, 1e3, "phase step between consecutive motors [rad]")}

    def make_kernel(self, ns, nm):
        from .kernels.controllers import SineKernel
        return SineKernel(ns, nm)

    def init_state(self, k, p, envs):
        k.amplitude.from_numpy(p["amplitude"])
        k.frequency.from_numpy(p["frequency"])
        k.phase.from_numpy(p["phase"])


class Linear(Controller):
    """y = tanh(C x + h), fixed (no learning). C defaults to c*I (the Braitenberg wiring);
    pass C of shape (m, n) or (E, m, n) and h of shape (m,) or (E, m) to set them directly."""
    name = "fixed"
    PARAMS = {"c": Param(0.0, -100.0, 100.0, "diagonal of C = c*I"),
              "h0": Param(0.0, -100.0, 100.0, "initial bias h (all motors)")}

    def __init__(self, C=None, h=None):
        self.C = None if C is None else np.asarray(C, dtype=np.float64)
        self.h = None if h is None else np.asarray(h, dtype=np.float64)

    def make_kernel(self, ns, nm):
        from .kernels.controllers import LinearKernel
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
        k.C.from_numpy(_pad(C, (envs, max(nm, 1), max(ns, 1))))
        k.h.from_numpy(_pad(h, (envs, max(nm, 1))))

    def state(self, k):
        return {"C": k.C, "h": k.h}

    def mirror_state(self, snap, mm):
        out = dict(snap)
        n, m = len(mm.sensor_partner), len(mm.motor_partner)
        C = snap["C"].copy()
        C[:, :m, :n] = mirror_matrix(C[:, :m, :n], mm)
        h = snap["h"].copy()
        h[:, :m] = mirror_vector(h[:, :m], mm.motor_partner, mm.motor_sign)
        out["C"], out["h"] = C, h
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
              "h0": Param(0.2, -100.0, 100.0, "bias h (all motors); > 0 selects the forward circle")}

    def initial_C(self, p, envs, nm, ns):
        if nm != 2 or ns != 2:
            raise ParamError(f"controller 'so2' needs 2 sensors and 2 motors, the body has "
                             f"{ns} sensors and {nm} motors")
        c, s = np.cos(p["alpha"]), np.sin(p["alpha"])
        return p["rho"][:, None, None] * np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], 1)


def _broadcast(a, shape, name):
    if a.shape == shape[1:]:
        return np.broadcast_to(a, shape).copy()
    if a.shape == shape:
        return a.copy()
    raise ParamError(f"controller: '{name}' must have shape {shape[1:]} or {shape}, got {a.shape}")


def _pad(a, shape):
    out = np.zeros(shape)
    out[tuple(slice(0, n) for n in a.shape)] = a
    return out


CONTROLLERS = {"constant": Constant, "sine": Sine, "fixed": Linear, "so2": SO2}


def make(spec) -> Controller:
    if isinstance(spec, Controller):
        return spec
    if isinstance(spec, str):
        if spec not in CONTROLLERS:
            raise ParamError(f"controller: unknown controller '{spec}'; allowed: {', '.join(sorted(CONTROLLERS))}")
        return CONTROLLERS[spec]()
    raise ParamError(f"controller: must be a name ({', '.join(sorted(CONTROLLERS))}) or a Controller instance")
