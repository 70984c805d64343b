"""Body descriptions. Each module holds NAME, DOC, PARAMS (the parameter table) and
build(p, b): the description of one robot for the parameter values p, given to the
BodyBuilder b; optionally RUN_DEFAULTS, the run parameters the body needs (e.g. a finer
physics step for light legs), which the user's params override. `get(name)` finds a body; any object with the same three attributes
(NAME, PARAMS, build) is a body too, so users can plug in their own. A name that is a path to
an MJCF file (ending in .xml, optionally ?key=value&... load options, as taichi_so.mjcf.load
names its bodies) is loaded with taichi_so.mjcf.load (docs/mjcf.md).
"""
import os

from importlib import import_module

from taichi_so.errors import ParamError

_MODULES = {
    "twowheeled": "twowheeled", "autistic": "autistic", "rail_wheel": "rail_wheel", "chain": "chain",
    "hexapod": "hexapod", "humanoid": "humanoid", "humanoid_fixed": "humanoid", "humanoid_rot": "humanoid",
    "pendulum": "testing", "double_pendulum": "testing", "top": "testing", "sphere": "testing", "box": "testing",
    "servo": "testing", "stop": "testing", "tree": "testing", "tree21": "testing",
}


def names():
    return sorted(_MODULES)


_LOADED = {}      # MJCF name -> ((mtime, size), body): a file is compiled once while it is unchanged


def is_mjcf(name):
    return isinstance(name, str) and name.partition("?")[0].lower().endswith(".xml")


def _mjcf(name):
    from taichi_so import mjcf

    path = name.partition("?")[0]
    try:
        st = os.stat(path)
        stamp = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = None
    hit = _LOADED.get(name)
    if stamp is not None and hit is not None and hit[0] == stamp:
        return hit[1]
    body = mjcf.load_name(name)
    if stamp is not None:
        _LOADED[name] = (stamp, body)
    return body


def get(name):
    if is_mjcf(name):
        return _mjcf(name)
    if not isinstance(name, str):
        for attr in ("NAME", "PARAMS", "build"):
            if not hasattr(name, attr):
                raise ParamError(f"body: a body object needs NAME, PARAMS and build(p, b); '{name!r}' lacks {attr}")
        return name
    if name not in _MODULES:
        raise ParamError(f"body: unknown body '{name}'; allowed: {', '.join(names())}, or a path to an MJCF "
                         f"file (.xml)")
    mod = import_module(f"{__name__}.{_MODULES[name]}")
    return getattr(mod, "BODIES", {}).get(name, mod)
