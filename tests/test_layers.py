"""The VF servoing layer stays pure: no devices, no simulation, no runners, no CLI."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "ihmkit"
FORBIDDEN = {
    "servo": ("ihmkit.hw", "ihmkit.sim", "ihmkit.experiments", "ihmkit.cli", "ihmkit._cli",
              "ihmkit.smc"),
    "experiments": ("ihmkit.cli", "ihmkit._cli"),
}  # fmt: skip


def _imports(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_layers_do_not_import_upwards():
    bad = []
    for package, forbidden in FORBIDDEN.items():
        for path in (PACKAGE / package).rglob("*.py"):
            for name in _imports(path):
                if name.startswith(forbidden):
                    bad.append(f"{path.relative_to(PACKAGE)} imports {name}")
    assert not bad, bad
