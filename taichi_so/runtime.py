"""Taichi initialisation: one `ti.init` per process, always f64 and without fast math.

`init(arch, threads)` is called by the first Simulation if the user has not called it;
the thread count can also come from the environment variable TAICHI_SO_THREADS.
"""
from __future__ import annotations

import os
import platform

import numpy as np

_state: dict = {}


def init(arch: str = "cpu", threads: int | None = None, offline_cache: bool = True, optimize: bool | None = None):
    """Initialise Taichi for taichi-so. Calling it again with the same settings is a no-op;
    other settings raise, since Taichi cannot be re-initialised without losing all fields.

    optimize: Taichi's advanced IR optimisations. Off by default: they make the first compile
    of a batch shape about 10x slower (measured 39 s vs 4 s for TWOWHEELED) for a few percent
    of speed (9.5 vs 10.2 us per control step); turn on for long production runs (or
    TAICHI_SO_OPTIMIZE=1). Results are bit-exact within one setting."""
    import taichi as ti

    if optimize is None:
        optimize = os.environ.get("TAICHI_SO_OPTIMIZE", "0") not in ("", "0")

    if threads is None and os.environ.get("TAICHI_SO_THREADS"):
        try:
            threads = int(os.environ["TAICHI_SO_THREADS"])
        except ValueError:
            raise ValueError(f"TAICHI_SO_THREADS must be a positive integer, got "
                             f"'{os.environ['TAICHI_SO_THREADS']}'") from None
    if threads is not None and threads < 1:
        raise ValueError(f"threads must be a positive integer, got {threads}")
    archs = {"cpu": ti.cpu, "cuda": ti.cuda, "gpu": ti.gpu}
    if arch not in archs:
        raise ValueError(f"arch must be one of {sorted(archs)}, got '{arch}'")
    want = dict(arch=arch, threads=threads, optimize=bool(optimize))
    if _state:
        if _state["request"] != want:
            raise RuntimeError(f"taichi_so is already initialised with {_state['request']}; "
                               f"start a new process for {want}")
        return info()
    # cpu_block_dim_adaptive off: else the per-thread chunks (kernels/fields.py EnvLoop) share one task
    settings = dict(advanced_optimization=bool(optimize), cpu_block_dim_adaptive=False)
    kw = dict(arch=archs[arch], default_fp=ti.f64, default_ip=ti.i32, fast_math=False, log_level=ti.WARN,
              offline_cache=offline_cache, offline_cache_file_path=_cache_dir(settings), **settings)
    if threads is not None:
        kw["cpu_max_num_threads"] = threads
    ti.init(**kw)
    cfg = ti.lang.impl.current_cfg()
    _state.update(request=want, arch=str(cfg.arch).split(".")[-1],
                  threads=int(cfg.cpu_max_num_threads), optimize=bool(optimize))
    return info()


def _cache_dir(settings: dict) -> str:
    """Taichi 1.7.4's offline-cache key leaves out some settings (cpu_block_dim_adaptive among
    them): a kernel cached under other settings would be loaded unchanged (and, for that one,
    run on one thread). So the cache lives in a folder per taichi-so version and settings."""
    from . import __version__

    tag = "-".join(f"{k}={int(v)}" for k, v in sorted(settings.items()))
    base = os.environ.get("TAICHI_SO_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "taichi_so")
    return os.path.join(base, f"ticache-{__version__}-{tag}")


def is_initialised() -> bool:
    return bool(_state)


def ensure_init():
    if not _state:
        init()


def info() -> dict:
    """Arch, thread count and versions, as written into every log."""
    import taichi as ti
    from . import __version__

    return dict(arch=_state.get("arch"), threads=_state.get("threads"), taichi=".".join(map(str, ti.__version__)),
                numpy=np.__version__, python=platform.python_version(), taichi_so=__version__,
                machine=platform.machine(), fast_math=False, default_fp="f64", optimize=_state.get("optimize"))
