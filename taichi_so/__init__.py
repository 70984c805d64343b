"""taichi-so: self-organizing robots with articulated-body physics and learning fused in Taichi kernels.

Public API: init, Simulation, replay, body_names, controller_names; errors in taichi_so.errors.
"""
__version__ = "0.1.0"


def _checkout_subpackages():
    """Run from a source checkout without installing (the repo on sys.path), the subpackages
    taichi_so.bodies, .kernels and .figures live beside this package, at the repo's top level
    (pyproject.toml maps them when it installs). Let them be found there too."""
    import os

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if os.path.exists(os.path.join(root, "pyproject.toml")) and os.path.exists(os.path.join(root, "kernels", "step.py")):
        __path__.append(root)     # noqa: F821 (the package's own __path__)


_checkout_subpackages()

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
