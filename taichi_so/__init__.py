"""taichi-so: self-organizing robots with articulated-body physics and learning fused in Taichi kernels.

Public API: init, Simulation, replay, body_names, controller_names; errors in taichi_so.errors.
"""
__version__ = "0.1.0"

from .runtime import init, info  # noqa: E402
from .simulation import Simulation, env_seeds  # noqa: E402
from .errors import TaichiSOError, BodyError, ParamError, SnapshotError  # noqa: E402
from .replay import replay  # noqa: E402


def body_names():
    from . import bodies
    return bodies.names()


def controller_names():
    from .controllers import CONTROLLERS
    return sorted(CONTROLLERS)


__all__ = ["init", "info", "Simulation", "env_seeds", "replay", "body_names", "controller_names",
           "TaichiSOError", "BodyError", "ParamError", "SnapshotError"]
