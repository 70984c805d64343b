"""Parameter tables and their resolution into per-env arrays.

Body files, controllers and the run loop each declare a table of `Param`s. A user's
`params={...}` maps names to scalars or to arrays with one value per env; `resolve`
checks every name, range and length and returns one float64 array of shape (E,) per
parameter. `shared` parameters (the time step, the substep count) must be equal in all
envs because they set the loop structure of the fused kernel.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParamError


@dataclass(frozen=True)
class Param:
    default: float
    lo: float = -np.inf
    hi: float = np.inf
    doc: str = ""
    integer: bool = False
    shared: bool = False

    def allowed(self) -> str:
        kind = "an integer" if self.integer else "a number"
        return f"{kind} in [{self.lo:g}, {self.hi:g}]" + (" (one value for all envs)" if self.shared else "")


RUN_PARAMS = {
    "dt": Param(0.01, 1e-5, 1.0, "control period [s] (LPZRobots simstepsize x controlinterval)", shared=True),
    "substeps": Param(10, 1, 1000, "physics substeps per control step", integer=True, shared=True),
    "gravity": Param(-9.81, -100.0, 100.0, "gravity along world z [m/s^2]"),
    "noise": Param(0.0, 0.0, 10.0, "sensor noise strength (uniform, added to every sensor)"),
    "noise_tau": Param(1.0, 0.0, 1.0, "noise colour: 1 = white; < 1 = LPZRobots coloured noise m += sqrt(tau)*U*noise - tau*m"),
    "noise_seconds": Param(np.inf, 0.0, np.inf, "noise only during the first noise_seconds of simulated time"),
    "noise_after": Param(0.0, 0.0, 10.0, "sensor noise strength after the first noise_seconds (0: none, a "
                                         "deterministic run; > 0: a permanent noise after the kick)"),
    "noise_after_tau": Param(1.0, 0.0, 1.0, "colour of the noise after noise_seconds, as noise_tau (1 = white); "
                                            "the coloured state m carries over from the kick"),
    "ground_hardness": Param(40.0, 0.1, 1e6, "ground hardness (LPZRobots substance; plastic 40)"),
    "ground_elasticity": Param(0.5, 0.0, 1.0, "ground elasticity (plastic 0.5)"),
    "ground_roughness": Param(0.8, 0.0, 100.0, "ground roughness (friction factor; plastic 0.8)"),
    "ground_slip": Param(0.01, 0.0, 10.0, "ground force-dependent slip [m/(s N)] (plastic 0.01)"),
    "slip_min": Param(1e-3, 1e-9, 10.0, "smallest slip used by the friction law (regularises Coulomb friction)"),
    "contact_implicit": Param(1.0, 0.0, 1.0, "implicit weight theta of the ground contact and rope laws (1: implicit "
                                             "Euler of their impedance, 0: the explicit law; docs/physics.md)"),
    "servo_rate_theta": Param(0.5, 0.0, 1.0, "where in the step the velocity-controlled servo takes its desired rate "
                                             "(V/2) e: 0 at the step's start (explicit, first order), 0.5 at its "
                                             "midpoint (second order), 1 at its end (docs/physics.md)"),
    "momentum_projection": Param(1.0, 0.0, 1.0, "1: a floating robot's linear momentum follows P+ = P + h dP/dt "
                                                "exactly (no O(h) drift); 0: plain semi-implicit Euler (docs/physics.md)",
                                 integer=True),
    "contact_layer": Param(0.001, 0.0, 0.1, "penetration allowed before the ground pushes (ODE surface layer) [m]"),
    "limit_k": Param(2e4, 0.0, 1e9, "joint-limit spring [N m/rad]"),
    "limit_c": Param(50.0, 0.0, 1e9, "joint-limit damper [N m s/rad]"),
}


def check_table_values(table: dict, values: dict, where: str):
    for name, v in values.items():
        p = table[name]
        v = np.asarray(v, dtype=np.float64)
        if not np.all(np.isfinite(v) | np.isinf(v) & np.isinf(p.hi)):
            raise ParamError(f"{where}: parameter '{name}' must be finite; allowed: {p.allowed()}")
        if np.any(v < p.lo) or np.any(v > p.hi):
            bad = v[(v < p.lo) | (v > p.hi)].ravel()[0]
            raise ParamError(f"{where}: parameter '{name}' = {bad:g} is out of range; allowed: {p.allowed()}")
        if p.integer and np.any(v != np.round(v)):
            raise ParamError(f"{where}: parameter '{name}' must be an integer; allowed: {p.allowed()}")


def tables_of(body=None, controller=None, run=True) -> list[tuple[str, dict]]:
    """The parameter tables `resolve` reads, named as its errors name them: the body's, the run
    parameters, the controller's (each where given)."""
    out = [(f"body '{body.NAME}'", body.PARAMS)] if body is not None else []
    out += [("run", RUN_PARAMS)] if run else []
    return out + ([(f"controller '{controller.name}'", controller.PARAMS)] if controller is not None else [])


def resolve(user: dict, tables: list[tuple[str, dict]], envs: int, where: str = "params") -> dict:
    """Merge defaults with `user` into {name: float64 array (envs,)}; every error names the parameter."""
    known = {}
    for _, table in tables:
        known.update(table)
    out = {name: np.full(envs, float(p.default)) for name, p in known.items()}
    for name, value in (user or {}).items():
        if name not in known:
            groups = "; ".join(f"{owner}: {', '.join(sorted(t))}" for owner, t in tables if t)
            raise ParamError(f"{where}: unknown parameter '{name}'; allowed: {groups}")
        p = known[name]
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParamError(f"{where}: parameter '{name}' must be a number or an array of {envs} numbers") from None
        if a.ndim == 0:
            a = np.full(envs, float(a))
        elif a.shape != (envs,):
            raise ParamError(f"{where}: parameter '{name}' has shape {a.shape}; allowed: a scalar or "
                             f"an array of shape ({envs},), one value per env")
        if p.shared and np.any(a != a[0]):
            raise ParamError(f"{where}: parameter '{name}' must have one value for all envs; allowed: {p.allowed()}")
        check_table_values(known, {name: a}, where)
        out[name] = a.copy()
    return out


def describe(table: dict) -> str:
    return "\n".join(f"  {n:<20} default {p.default:<10g} {p.allowed():<40} {p.doc}" for n, p in sorted(table.items()))


def reward_stream(rewards, T, E, where):
    """(T, E) float64 rewards of a replay (zeros when None); one-line error for another shape."""
    if rewards is None:
        return np.zeros((T, E))
    r = np.asarray(rewards, dtype=np.float64)
    if r.shape != (T, E):
        raise ParamError(f"{where}: rewards must have shape ({T}, {E}), got {r.shape}")
    return r
