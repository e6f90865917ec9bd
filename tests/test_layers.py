"""The layers of ihmkit, enforced on its import graph.

``state``/``errors`` <- ``kinematics``, ``search``, ``servo``, ``smc`` (pure math, no
devices; ``servo`` and ``smc`` do not import each other) <- ``hw`` and ``sim`` <-
``experiments`` <- the CLI (``ihmkit.cli``, ``ihmkit._cli_*``, ``ihmkit.hw._cli``).
Nothing imports upwards, and a private module (``_name``) is imported only from its
own package and that package's subpackages (``ihmkit.sim.plants`` may use
``ihmkit.sim._plant``; ``ihmkit.hw.dynamixel`` may not use ``ihmkit.hw.safety._policy``).
``state``, ``errors`` and the shared helpers ``ihmkit._validation`` and
``ihmkit._optional`` are the bottom: they import nothing else of ihmkit, and the two
helpers may be imported from anywhere.
The CLI's three modules count as one component (``ihmkit.cli`` loads the private
``ihmkit.hw._cli``). ``ihmkit/hw/sim.py`` and ``ihmkit/hw/__init__.py`` may import
``ihmkit.sim``: the documented compatibility re-exports of the simulation.

The checker reads every ``ihmkit/**/*.py`` with :mod:`ast` (nothing is imported) and
counts every import wherever it stands (module level, inside functions, under
``if TYPE_CHECKING``): ``import``, ``from ... import`` (relative ones resolved, and
``from pkg import mod`` taken as an import of ``pkg.mod`` when that is a module),
``importlib.import_module("...")`` and ``__import__("...")`` with a constant name, and
string constants that name a module of the tree (lazy tables and registries such as
the CLI's list of subcommand modules; so a logger should be named ``__name__``, not
another layer's module). Packages that do not exist yet (``servo``,
``smc``, ``sim``, ``experiments``) simply have no modules to check.
"""

from __future__ import annotations

import ast
import textwrap
from dataclasses import dataclass
from pathlib import Path

import ihmkit

LIBRARY = Path(ihmkit.__file__).resolve().parent

PURE = {"state", "errors", "kinematics", "search", "servo", "smc"}
BOTTOM = {"state", "errors", "_validation", "_optional"}
SHARED_PRIVATE = {"ihmkit._validation", "ihmkit._optional"}  # helpers for every package

#: importer's component -> components it must not import.
FORBIDDEN: dict[str, set[str]] = {
    **{c: {"hw", "sim", "experiments", "cli"} for c in PURE},
    "servo": {"hw", "sim", "experiments", "cli", "smc"},
    "smc": {"hw", "sim", "experiments", "cli", "servo"},
    "hw": {"sim", "experiments", "cli"},
    "sim": {"experiments", "cli"},
    "experiments": {"cli"},
}

#: The documented compatibility re-exports: these modules may import ``ihmkit.sim``.
SIM_ALIASES = {"ihmkit.hw.sim", "ihmkit.hw"}


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    path: Path
    line: int
    target: str  # dotted module name, resolved
    how: str  # "import", "from", "dynamic" or "string"


@dataclass(frozen=True)
class Violation:
    imp: Import
    rule: str

    def __str__(self) -> str:
        i = self.imp
        return f"{i.path}:{i.line}: {i.importer} imports {i.target} ({i.how}): {self.rule}"


def module_names(library: Path) -> dict[str, Path]:
    """Every module of the package rooted at ``library``, by dotted name."""
    top = library.name
    out = {}
    for path in sorted(library.rglob("*.py")):
        parts = [top, *path.relative_to(library).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _package_of(module: str, path: Path) -> str:
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def _resolve_from(node: ast.ImportFrom, module: str, path: Path) -> str:
    if not node.level:
        return node.module or ""
    base = _package_of(module, path).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _is_docstring(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    parent = parents.get(node)
    grand = parents.get(parent)
    return (
        isinstance(parent, ast.Expr)
        and isinstance(grand, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
        and grand.body
        and grand.body[0] is parent
    )


def collect_imports(library: Path) -> list[Import]:
    """Every import of every module under ``library`` (see the module docstring)."""
    modules = module_names(library)
    top = library.name
    found = []
    for module, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        for node in ast.walk(tree):
            targets: list[tuple[str, str]] = []
            if isinstance(node, ast.Import):
                targets = [(a.name, "import") for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve_from(node, module, path)
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    targets.append((sub if sub in modules else base, "from"))
            elif isinstance(node, ast.Call):
                func = node.func
                name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
                arg = node.args[0] if node.args else None
                if name in ("import_module", "__import__") and isinstance(arg, ast.Constant):
                    if isinstance(arg.value, str):
                        targets = [(arg.value, "dynamic")]
            elif (
                isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and node.value in modules
                and not _is_docstring(node, parents)
            ):
                call = parents.get(node)
                if not (isinstance(call, ast.Call) and call.args and call.args[0] is node):
                    targets = [(node.value, "string")]
            for target, how in targets:
                if target == top or target.startswith(top + "."):
                    found.append(Import(module, path, node.lineno, target, how))
    return list(dict.fromkeys(found))  # one entry for ``from m import a, b``


def component(module: str) -> str:
    """The layer component of a module: ``cli``, ``root`` or its top-level subpackage."""
    parts = module.split(".")
    if (
        module in ("ihmkit.cli", "ihmkit.__main__", "ihmkit.hw._cli")
        or module.startswith("ihmkit.hw._cli.")
        or (len(parts) > 1 and parts[1].startswith("_cli"))
    ):
        return "cli"
    return parts[1] if len(parts) > 1 else "root"


def layer_violations(imports: list[Import]) -> list[Violation]:
    """Upward imports (the layers of the module docstring)."""
    out = []
    for imp in imports:
        src, dst = component(imp.importer), component(imp.target)
        if src == dst:
            continue
        if src in BOTTOM and dst not in BOTTOM:
            out.append(Violation(imp, f"{src} is the bottom layer: it imports only {BOTTOM}"))
        elif dst in FORBIDDEN.get(src, ()):
            if dst == "sim" and imp.importer in SIM_ALIASES:
                continue  # the documented compatibility re-exports of ihmkit.sim
            out.append(Violation(imp, f"{src} must not import {dst}"))
    return out


def _first_private(target: str) -> int | None:
    parts = target.split(".")
    for i, part in enumerate(parts[1:], start=1):
        if part.startswith("_") and not (part.startswith("__") and part.endswith("__")):
            return i
    return None


def private_violations(imports: list[Import], modules: dict[str, Path]) -> list[Violation]:
    """Private modules imported from outside their own package."""
    out = []
    for imp in imports:
        i = _first_private(imp.target)
        if i is None:
            continue
        parts = imp.target.split(".")
        owner, private = ".".join(parts[:i]), ".".join(parts[: i + 1])
        if private in SHARED_PRIVATE:
            continue
        if component(imp.importer) == component(imp.target) == "cli":
            continue  # the CLI is one component spread over three modules
        package = _package_of(imp.importer, modules[imp.importer])
        if package == owner or package.startswith(owner + ".") or package == private:
            continue  # private to its package, the package's own subpackages included
        out.append(Violation(imp, f"{private} is private to {owner}"))
    return out


def check(library: Path) -> list[Violation]:
    """Every layer and private-module violation under ``library``."""
    imports = collect_imports(library)
    return layer_violations(imports) + private_violations(imports, module_names(library))


def _listing(violations) -> str:
    return "\n".join(str(v) for v in violations)


# -- the rules hold in ihmkit ---------------------------------------------------------------


def test_the_checker_sees_the_library():
    imports = collect_imports(LIBRARY)
    importers = {i.importer for i in imports}
    assert {"ihmkit.kinematics", "ihmkit.search", "ihmkit.state", "ihmkit.cli"} <= importers
    targets = {(i.importer, i.target) for i in imports}
    assert ("ihmkit.search._vf_domain", "ihmkit.kinematics") in targets


def test_nothing_imports_upwards():
    found = layer_violations(collect_imports(LIBRARY))
    assert not found, "upward imports:\n" + _listing(found)


def test_private_modules_stay_in_their_package():
    found = private_violations(collect_imports(LIBRARY), module_names(LIBRARY))
    assert not found, "private modules imported across packages:\n" + _listing(found)


# -- the checker bites ------------------------------------------------------------------------


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "ihmkit"
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text), encoding="utf-8")
    for directory in [root, *(p for p in root.rglob("*") if p.is_dir())]:
        (directory / "__init__.py").touch()
    return root


def _found(violations) -> set[tuple[str, int, str]]:
    return {(v.imp.path.name, v.imp.line, v.imp.target) for v in violations}


def test_a_deliberate_upward_import_is_caught(tmp_path):
    root = _tree(
        tmp_path,
        {
            "kinematics/bad.py": "import numpy\nimport ihmkit.hw\nfrom ihmkit.hw import a, b\n",
            "hw/__init__.py": "",
        },
    )
    bad = root / "kinematics" / "bad.py"
    assert [str(v) for v in check(root)] == [
        f"{bad}:2: ihmkit.kinematics.bad imports ihmkit.hw (import): kinematics must not import hw",
        f"{bad}:3: ihmkit.kinematics.bad imports ihmkit.hw (from): kinematics must not import hw",
    ]


def test_every_violation_is_reported_with_file_and_line(tmp_path):
    root = _tree(
        tmp_path,
        {
            "state.py": "from ihmkit.kinematics import Polygon\n",
            "errors.py": "",
            "_validation.py": "",
            "cli.py": "",
            "_cli_plan.py": "",
            "kinematics/_closure.py": "from ihmkit import _validation, state\n",
            "kinematics/a.py": "from ..hw import loop\n",
            "kinematics/doc.py": '"""ihmkit.hw"""\n',  # a docstring is no import
            "search/b.py": """\
                from ihmkit.kinematics import _closure
                from ihmkit._validation import check_scalar

                def later():
                    import ihmkit.sim.clock
                """,
            "servo/pmp.py": "def f():\n    from ihmkit.smc import law\n",
            "smc/law.py": "if True:\n    import ihmkit.servo.pmp\n",
            "hw/__init__.py": "from ihmkit.sim import SimulatedHand\n",
            "hw/sim.py": "from ihmkit.sim import SimClock\nfrom ihmkit.experiments import run\n",
            "hw/loop.py": "import importlib\nimportlib.import_module('ihmkit.cli')\n",
            "hw/dynamixel/__init__.py": "from ihmkit.hw.dynamixel._bus import Bus\n",
            "hw/dynamixel/_bus.py": "from ihmkit.hw._port import Port\n",
            "hw/_port.py": "",
            "hw/fakes/servo.py": "from ihmkit.hw.dynamixel._bus import B\nimport ihmkit.sim\n",
            "hw/fakes/_port.py": "",
            "hw/board.py": "from ihmkit.hw.fakes._port import P\n",
            "sim/clock.py": "REGISTRY = ['ihmkit.experiments.run']\n",
            "experiments/run.py": "from ihmkit._cli_plan import main\n",
        },
    )
    found = _found(check(root))
    assert found == {
        ("state.py", 1, "ihmkit.kinematics"),  # the bottom layer imports upwards
        ("a.py", 1, "ihmkit.hw.loop"),  # relative import resolved
        ("b.py", 1, "ihmkit.kinematics._closure"),  # a private module from another package
        ("b.py", 5, "ihmkit.sim.clock"),  # a function-level import
        ("pmp.py", 2, "ihmkit.smc.law"),  # servo <-> smc
        ("law.py", 2, "ihmkit.servo.pmp"),
        ("sim.py", 2, "ihmkit.experiments.run"),  # the alias may re-export sim, nothing more
        ("loop.py", 2, "ihmkit.cli"),  # a dynamic import of the CLI from a driver
        ("servo.py", 1, "ihmkit.hw.dynamixel._bus"),  # private to ihmkit.hw.dynamixel
        ("board.py", 1, "ihmkit.hw.fakes._port"),  # a subpackage's private, from its parent
        ("servo.py", 2, "ihmkit.sim"),  # only the two documented aliases may import sim
        ("clock.py", 1, "ihmkit.experiments.run"),  # a module name in a registry string
        ("run.py", 1, "ihmkit._cli_plan"),  # experiments import the CLI (and its private)
    }


def test_the_missing_packages_are_no_error(tmp_path):
    root = _tree(tmp_path, {"state.py": "", "kinematics/_a.py": "", "kinematics/b.py": ""})
    (root / "kinematics" / "b.py").write_text("from ihmkit.kinematics._a import x\n")
    assert check(root) == []
    assert component("ihmkit.servo._pmp") == "servo" and component("ihmkit.hw._cli") == "cli"
