"""Compare the public API of an old ihmkit commit with the working tree.

Not a test: run it by hand after a restructuring to see what an old user would lose::

    PYTHONPATH=$PWD python tests/tools/api_diff.py e624c71

It checks out ``ihmkit/`` of the commit into a temporary directory, imports every public
module there (a module whose dotted path has no ``_``-prefixed part) in a subprocess and
records, for every name in its ``__all__``, what kind of object it is and the
``inspect.signature`` of callables (for classes also their public methods and
properties). It then imports the same module paths against the current tree and reports
missing modules, missing names, missing class members and changed signatures. Deprecation
warnings raised by the current tree's aliases are counted, not treated as errors.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
import warnings

_DUMP = r"""
import importlib, inspect, json, sys, warnings
warnings.simplefilter("ignore")
modules = json.loads(sys.argv[1])
out = {}

import re
def _sorted_set(m):
    return "frozenset({" + ", ".join(sorted(m.group(1).split(", "))) + "})"

def sig(obj):
    try:
        text = str(inspect.signature(obj))
    except (TypeError, ValueError):
        return None
    text = re.sub(r" at 0x[0-9a-f]+>", ">", text)
    return re.sub(r"frozenset\(\{([^}]*)\}\)", _sorted_set, text)

def params(obj):
    try:
        ps = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        return None
    return [[p.name, p.kind.name, p.default is not inspect.Parameter.empty] for p in ps]

def instance_attributes(cls):
    # public names assigned as self.name = ... in the ihmkit classes of its MRO
    import ast, textwrap
    names = set()
    for klass in cls.__mro__:
        if not klass.__module__.startswith("ihmkit"):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
                targets = [node.target]
            for t in targets:
                if (isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name)
                        and t.value.id == "self" and not t.attr.startswith("_")):
                    names.add(t.attr)
    return sorted(names)

def describe(obj):
    d = {"kind": type(obj).__name__}
    if inspect.isclass(obj):
        d["kind"] = "class"
        d["signature"] = sig(obj)
        d["params"] = params(obj)
        d["instance_attributes"] = instance_attributes(obj)
        members = {}
        for name in dir(obj):
            if name.startswith("_"):
                continue
            try:
                attr = inspect.getattr_static(obj, name)
            except AttributeError:
                continue
            if isinstance(attr, property):
                members[name] = {"kind": "property", "settable": attr.fset is not None}
            elif isinstance(attr, (staticmethod, classmethod)):
                members[name] = {"kind": type(attr).__name__, "signature": sig(getattr(obj, name)),
                                 "params": params(getattr(obj, name))}
            elif inspect.isfunction(attr):
                members[name] = {"kind": "method", "signature": sig(attr), "params": params(attr)}
            else:
                members[name] = {"kind": "attribute"}
        fields = getattr(obj, "__dataclass_fields__", None)
        if fields:
            for name in fields:
                if not name.startswith("_"):
                    members.setdefault(name, {"kind": "attribute"})
            d["frozen"] = bool(obj.__dataclass_params__.frozen)
        d["members"] = members
    elif callable(obj):
        d["kind"] = "function"
        d["signature"] = sig(obj)
        d["params"] = params(obj)
    return d

for modname in modules:
    try:
        mod = importlib.import_module(modname)
    except Exception as err:
        out[modname] = {"error": f"{type(err).__name__}: {err}"}
        continue
    names = getattr(mod, "__all__", None)
    if names is None:
        names = [n for n in vars(mod) if not n.startswith("_")]
    entry = {}
    for name in names:
        try:
            entry[name] = describe(getattr(mod, name))
        except AttributeError as err:
            entry[name] = {"error": f"AttributeError: {err}"}
    out[modname] = {"names": entry}
print(json.dumps(out))
"""


def _public_modules(root: str) -> list[str]:
    mods = []
    for dirpath, _dirs, files in os.walk(os.path.join(root, "ihmkit")):
        for f in files:
            if not f.endswith(".py"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, f), root)[:-3].split(os.sep)
            if rel[-1] == "__init__":
                rel = rel[:-1]
            if any(part.startswith("_") for part in rel):
                continue
            mods.append(".".join(rel))
    return sorted(mods)


def _dump(pythonpath: str, modules: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=pythonpath)
    res = subprocess.run(
        [sys.executable, "-c", _DUMP, json.dumps(modules)],
        env=env,
        cwd=pythonpath,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout)


def _deprecations(modules: list[str]) -> dict[str, list[str]]:
    """Which old module paths warn on import in the current tree (fresh interpreter each)."""
    code = (
        "import importlib, sys, warnings\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    importlib.import_module(sys.argv[1])\n"
        "for x in w:\n"
        "    if issubclass(x.category, DeprecationWarning): print(str(x.message))\n"
    )
    out = {}
    for m in modules:
        res = subprocess.run([sys.executable, "-c", code, m], capture_output=True, text=True)
        msgs = [line for line in res.stdout.splitlines() if line.strip()]
        if msgs:
            out[m] = msgs
    return out


_POSITIONAL = ("POSITIONAL_ONLY", "POSITIONAL_OR_KEYWORD")


def _call_compatibility(old: list | None, new: list | None) -> str:
    """``"extended"`` when every call valid on ``old`` binds alike on ``new``, else why not.

    Parameters are ``[name, kind, has_default]``. An old keyword that the new signature
    does not name but takes through ``**kwargs`` is reported (``"kwargs: ..."``), as
    only a call can tell whether it is still understood.
    """
    if old is None or new is None:
        return "unknown"
    new_by_name = {p[0]: p for p in new}
    old_pos = [p[0] for p in old if p[1] in _POSITIONAL]
    new_pos = [p[0] for p in new if p[1] in _POSITIONAL]
    new_var_pos = any(p[1] == "VAR_POSITIONAL" for p in new)
    new_var_kw = any(p[1] == "VAR_KEYWORD" for p in new)
    problems, absorbed = [], []
    if new_pos[: len(old_pos)] != old_pos and not new_var_pos:
        problems.append(f"positional order {old_pos} -> {new_pos}")
    for name, kind, has_default in old:
        if kind.startswith("VAR_"):
            if not any(p[1] == kind for p in new):
                problems.append(f"lost {kind}")
            continue
        if name not in new_by_name:
            if kind != "POSITIONAL_ONLY" and new_var_kw:
                absorbed.append(name)
            elif not (kind in _POSITIONAL and new_var_pos and new_var_kw):
                problems.append(f"lost {name!r}")
            continue
        _, nkind, ndefault = new_by_name[name]
        if kind == "POSITIONAL_OR_KEYWORD" and nkind == "KEYWORD_ONLY" and not new_var_pos:
            problems.append(f"{name!r} became keyword-only")
        if has_default and not ndefault:
            problems.append(f"{name!r} lost its default")
    old_names = {p[0] for p in old}
    for name, kind, has_default in new:
        if name not in old_names and not kind.startswith("VAR_") and not has_default:
            problems.append(f"new required {name!r}")
    if problems:
        return "; ".join(problems)
    return f"kwargs: {absorbed}" if absorbed else "extended"


def _report_signature(label: str, od: dict, nd: dict) -> bool:
    """Print a changed signature; True when an old call may break.

    ``[extended]``: every old call binds alike. ``[kwargs]``: old keywords now go through
    ``**kwargs`` (a test must show they are still understood). ``[signature]``: old calls
    may fail.
    """
    if od.get("signature") == nd.get("signature"):
        return False
    verdict = _call_compatibility(od.get("params"), nd.get("params"))
    tag = verdict.split(":")[0] if verdict.startswith(("extended", "kwargs")) else "signature"
    print(
        f"[{tag}] {label}: {verdict}\n    old {od.get('signature')}\n    new {nd.get('signature')}"
    )
    return tag == "signature"


def main(argv: list[str]) -> int:
    commit = argv[1] if len(argv) > 1 else "e624c71"
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        tar = os.path.join(tmp, "old.tar")
        subprocess.run(["git", "archive", "-o", tar, commit, "ihmkit"], check=True)
        with tarfile.open(tar) as tf:
            tf.extractall(tmp, filter="data")
        modules = _public_modules(tmp)
        old = _dump(tmp, modules)
    new = _dump(here, modules)
    problems = 0
    for mod in modules:
        o, n = old[mod], new[mod]
        if "error" in o:
            print(f"[old-broken] {mod}: {o['error']}")
            continue
        if "error" in n:
            print(f"[missing-module] {mod}: {n['error']}")
            problems += 1
            continue
        for name, od in o["names"].items():
            nd = n["names"].get(name)
            if nd is None or "error" in nd:
                print(f"[missing-name] {mod}.{name}")
                problems += 1
                continue
            problems += _report_signature(f"{mod}.{name}", od, nd)
            if od.get("frozen") is not None and od.get("frozen") != nd.get("frozen"):
                print(f"[frozen] {mod}.{name}: {od.get('frozen')} -> {nd.get('frozen')}")
            for mname, om in od.get("members", {}).items():
                nm = nd.get("members", {}).get(mname)
                if nm is None:
                    print(f"[missing-member] {mod}.{name}.{mname} ({om['kind']})")
                    problems += 1
                elif om.get("signature") != nm.get("signature"):
                    problems += _report_signature(f"{mod}.{name}.{mname}", om, nm)
                elif om["kind"] != nm["kind"] or om.get("settable") != nm.get("settable"):
                    # a frozen dataclass's field read through a property reads alike
                    alike = od.get("frozen") and om["kind"] == "attribute"
                    alike = alike and nm["kind"] == "property"
                    tag = "property" if alike else "member-kind"
                    print(f"[{tag}] {mod}.{name}.{mname}: {om['kind']} -> {nm['kind']}")
                    problems += not alike
            new_members = nd.get("members", {})
            for attr in od.get("instance_attributes", []):
                if attr in nd.get("instance_attributes", []):
                    continue
                member = new_members.get(attr)
                if member is None:
                    print(f"[missing-attribute] {mod}.{name}.{attr} (was set on instances)")
                    problems += 1
                elif member["kind"] == "property" and not member["settable"]:
                    print(f"[read-only] {mod}.{name}.{attr} (was a mutable attribute)")
                elif nd.get("frozen"):
                    print(f"[read-only] {mod}.{name}.{attr} (frozen dataclass field)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dep = _deprecations(modules)
    for mod, msgs in dep.items():
        print(f"[deprecated-path] {mod}: {msgs[0]}")
    print(f"{len(modules)} modules, {problems} differences")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
