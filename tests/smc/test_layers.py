"""ihmkit.smc is pure math: it imports no device, simulation, servo or experiment code."""

import ast
from pathlib import Path

import ihmkit.smc

ALLOWED = {"ihmkit.state", "ihmkit.errors", "ihmkit._validation", "ihmkit._optional"}
THIRD_PARTY = {"numpy", "control", "filterpy", "scipy"}


def imports_of(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            out.add(node.module)
        elif isinstance(node, ast.Call) and getattr(node.func, "id", None) == "require":
            out.add(node.args[0].value)  # lazy optional imports: require("filterpy.kalman")
    return out


def test_smc_imports_only_the_layers_below_it():
    package = Path(ihmkit.smc.__file__).parent
    files = sorted(package.glob("*.py"))
    assert len(files) >= 5
    for path in files:
        for name in imports_of(path):
            top = name.split(".")[0]
            if top == "ihmkit":
                assert name in ALLOWED or name.startswith("ihmkit.smc"), (path.name, name)
            else:
                import sys

                assert top in sys.stdlib_module_names or top in THIRD_PARTY, (path.name, name)


def test_import_smc_loads_neither_control_nor_filterpy():
    import subprocess
    import sys

    code = (
        "import sys, ihmkit.smc; "
        "print([m for m in ('control', 'filterpy', 'scipy') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
