"""Controller-only replay: run a controller alone on a recorded sensor stream (no physics).

    out = replay("homeokinesis", sensors, params={"eps": 0.05, "learning": schedule}, m=2)
    out["C"]   # (T, E, m, n): C after every call

`sensors` is (T, E, n): call k of env e sees sensors[k, e]. The result holds the state after
every call: y (T, E, m), C (T, E, m, n), h (T, E, m), A (T, E, n, m), S (T, E, n, n),
b (T, E, n), xbar (T, E, n), rbar (T, E), Sigma (T, E, n, n; PiMax), C_upd (T, E, m, n; DEP)
— the fields the controller has (a "fixed" controller has only y, C and h; DEP has no S, b). It is the same kernel code (`kernels/learning.py`) that
runs inside the fused physics step, so `taichi_so.reference.reference_replay` checks both.

Parameters: each value is a scalar, an array (E,) (per env) or (T, E) (per call and env: a
schedule, e.g. learning switched off and on again). The stream is split at the calls where a
scheduled value changes and the parameters are re-uploaded between the segments; the
initial-state parameters (c_init, ...) are read at k = 0 only. `rewards` is (T, E) (default 0).
`mirror`: the body's MirrorMap (anything with motor_partner and motor_sign), which sets the
motor pair basis of the homeokinesis solves; without it the basis is the identity (mirror
equivariance of the solves then holds only for mirrors that do not swap motors).
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from . import controllers as ctl
from . import runtime
from .errors import ParamError
from .params import check_table_values, reward_stream

MAX_CHUNK = 1024
MAX_CHUNK_DOUBLES = 4_000_000

_POOL: dict = {}


def _schedules(ctrl, params, T, E):
    """name -> (T, E) float64 array for every parameter of the controller."""
    params = {} if params is None else dict(params)
    table = ctrl.PARAMS
    for name in params:
        if name not in table:
            raise ParamError(f"replay: unknown parameter '{name}' of controller '{ctrl.name}'; "
                             f"allowed: {', '.join(sorted(table))}")
    out = {}
    for name, p in table.items():
        try:
            a = np.asarray(params.get(name, p.default), dtype=np.float64)
        except (TypeError, ValueError):
            raise ParamError(f"replay: parameter '{name}' must be numbers") from None
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim > 2 or (a.ndim == 2 and a.shape not in ((1, E), (T, E))):
            raise ParamError(f"replay: parameter '{name}' has shape {np.shape(params[name])}; allowed: "
                             f"a scalar, ({E},) (per env) or ({T}, {E}) (per call and env)")
        a = np.ascontiguousarray(np.broadcast_to(a, (T, E)))
        check_table_values(table, {name: a}, "replay")
        out[name] = a
    return out


def _chunk(T, E, per_call):
    c = max(1, min(MAX_CHUNK, MAX_CHUNK_DOUBLES // max(1, E * per_call)))
    c = 1 << (int(c).bit_length() - 1)                       # a power of two: few shapes to compile
    return min(c, 1 << max(0, int(T - 1).bit_length()))      # no bigger than T needs


def _replayer(ctrl, E, n, m, chunk, outputs):
    from .kernels.replayer import Replayer

    env_fastest = runtime.info()["arch"] not in ("x64", "arm64")
    key = (ctrl.kernel_key(), E, n, m, chunk, tuple(outputs), env_fastest)
    r = _POOL.get(key)
    if r is None:
        r = _POOL[key] = Replayer(ctrl.make_kernel(n, m), E, n, m, chunk, list(outputs), env_fastest)
    return r


def replay(controller, sensors, params=None, rewards=None, m=None, mirror=None, outputs=None,
           chunk=None) -> dict:
    """Run `controller` (a name or a Controller) on sensors (T, E, n) with m motors (default n)
    and return the state after every call as numpy arrays (T, E, ...). `outputs` picks the
    arrays (default: y and every one of C, h, A, S, b, xbar, rbar the controller has);
    `chunk` sets the calls per kernel launch (default: sized to the output memory)."""
    runtime.ensure_init()
    ctrl = ctl.make(controller)
    x = np.asarray(sensors, dtype=np.float64)
    if x.ndim != 3 or x.shape[0] < 1 or x.shape[1] < 1 or x.shape[2] < 1:
        raise ParamError(f"replay: sensors must have shape (T, E, n) with T, E, n >= 1, got {x.shape}")
    T, E, n = x.shape
    m = n if m is None else int(m)
    if m < 1:
        raise ParamError(f"replay: m must be a positive integer, got {m}")
    r = reward_stream(rewards, T, E, "replay")
    sched = _schedules(ctrl, params, T, E)

    shapes = dict(y=(m,), **ctrl.output_shapes(n, m))
    if outputs is None:
        outputs = list(shapes)
    outputs = [outputs] if isinstance(outputs, str) else list(outputs)
    for name in outputs:
        if name not in shapes:
            raise ParamError(f"replay: controller '{ctrl.name}' has no output '{name}'; allowed: {', '.join(shapes)}")
    state_outputs = [k for k in outputs if k != "y"]
    per_call = n + 1 + sum(int(np.prod(shapes[k])) for k in outputs)
    c = int(chunk) if chunk is not None else _chunk(T, E, per_call)
    if c < 1:
        raise ParamError(f"replay: chunk must be a positive integer, got {chunk}")
    rep = _replayer(ctrl, E, n, m, c, state_outputs)
    k = rep.ctrl

    ctrl.bind(SimpleNamespace(mirrors={} if mirror is None else {"y": mirror}))
    row = lambda t: {name: a[t] for name, a in sched.items()}  # noqa: E731
    ctrl.init_state(k, row(0), E)

    init = set(getattr(ctrl, "INIT_PARAMS", ()))
    live = [a for name, a in sched.items() if name not in init]
    change = [t for t in range(1, T) if any(np.any(a[t] != a[t - 1]) for a in live)] if T > 1 else []
    bounds = [0] + change + [T]

    out = {name: np.zeros((T, E) + tuple(rep.output(name).shape[2:])) for name in outputs}
    xin = np.zeros((E, c, max(n, 1)))
    rin = np.zeros((E, c))
    for s0, s1 in zip(bounds[:-1], bounds[1:]):
        if s0 > 0:
            ctrl.set_params(k, row(s0))
        t0 = s0
        while t0 < s1:
            nt = min(c, s1 - t0)
            xin[:, :nt] = np.swapaxes(x[t0:t0 + nt], 0, 1)
            rin[:, :nt] = r[t0:t0 + nt].T
            rep.x_in.from_numpy(xin)
            rep.r_in.from_numpy(rin)
            rep.run(nt)
            for name in outputs:
                out[name][t0:t0 + nt] = np.swapaxes(rep.output(name).to_numpy()[:, :nt], 0, 1)
            t0 += nt
    if "y" in out:
        out["y"] = out["y"][..., :m]
    return out
