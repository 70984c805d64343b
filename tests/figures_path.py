"""Makes the figure scripts importable from the tests (figures/ is not a package)."""
import importlib.util
import os

_HERE = os.path.dirname(os.path.abspath(__file__))
FIGURES = os.path.join(os.path.dirname(_HERE), "figures")


def load(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(FIGURES, name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


autistic = load("autistic_vehicle")
