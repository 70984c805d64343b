"""The source tree as a newcomer meets it: it imports as checked out, and no two modules of the
package share a file name."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUBPACKAGES = ("taichi_so", "bodies", "kernels", "figures")   # bodies, kernels, figures: taichi_so.<name>


def test_the_checkout_imports_without_an_install():
    """With the repo first on sys.path and the editable install's finder hidden, the
    subpackages resolve to the files of this checkout."""
    code = ("import sys; sys.meta_path = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]; "
            f"sys.path.insert(0, {str(ROOT)!r}); "
            "import taichi_so.kernels.step as k, taichi_so.figures.videos as v, taichi_so.bodies.hexapod as b, taichi_so.enums as e; "
            "print(k.__file__); print(v.__file__); print(b.__file__); print(e.__file__)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    files = [Path(line) for line in proc.stdout.split() if line.endswith(".py")]
    assert files == [ROOT / "kernels" / "step.py", ROOT / "figures" / "videos.py", ROOT / "bodies" / "hexapod.py",
                     ROOT / "taichi_so" / "enums.py"]


def test_no_two_modules_share_a_file_name():
    seen = {}
    for pkg in SUBPACKAGES:
        for f in (ROOT / pkg).glob("*.py"):
            if f.name != "__init__.py":
                assert f.name not in seen, f"{pkg}/{f.name} and {seen[f.name]}/{f.name}"
                seen[f.name] = pkg


def test_the_declaration_table_catches_a_double_and_a_mismatched_model():
    """taichi_so/arrays.py: an array declared twice, and a compiled model with an undeclared or a
    missing array, are errors at start-up."""
    import numpy as np
    import pytest

    from taichi_so import arrays, bodies, builder as B
    from taichi_so.errors import BodyError
    from taichi_so.model import compile_model

    arrays.check_table()
    with pytest.raises(RuntimeError, match="'mass' is declared twice"):
        arrays.check_table(arrays.ARRAYS + (("model", "mass", "f64", ("nb",), "model"),))
    body = bodies.get("pendulum")
    b = B.BodyBuilder("pendulum")
    body.build({k: float(v.default) for k, v in body.PARAMS.items()}, b)
    ground = {k: np.array([1.0]) for k in ("hardness", "elasticity", "roughness", "slip")}
    model = compile_model("pendulum", [b.spec], "pendulum", ground)
    arrays.check_model(model, "pendulum")
    model.arrays["masss"] = model.arrays.pop("mass")
    with pytest.raises(BodyError, match=r"undeclared \['masss'\], missing \['mass'\]"):
        arrays.check_model(model, "pendulum")
