"""Figure scripts, one per paper figure (installed as taichi_so.figures; `taichi-so figure NAME`).

Each module has a docstring whose first line says what it shows and a main(argv) that writes
its PNG and the JSON of the numbers behind it to figures/out/ (relative to the working
directory) and accepts --smoke (a few seconds, for the tests) and --out DIR.
"""
import importlib
import pkgutil


def names():
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def load(name):
    if name not in names():
        raise ValueError(f"unknown figure '{name}'; allowed: {', '.join(names())}")
    return importlib.import_module(f"{__name__}.{name}")


def summary(name, width=110):
    """The first paragraph of the script's docstring on one line, cut to `width` characters."""
    text = " ".join((load(name).__doc__ or "").strip().split("\n\n")[0].split())
    return text if len(text) <= width else text[: width - 3].rsplit(" ", 1)[0] + "..."
