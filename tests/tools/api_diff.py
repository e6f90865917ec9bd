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

def describe(obj):
    d = {"kind": type(obj).__name__}
    if inspect.isclass(obj):
        d["kind"] = "class"
        d["signature"] = sig(obj)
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
                members[name] = {"kind": type(attr).__name__, "signature": sig(getattr(obj, name))}
            elif inspect.isfunction(attr):
                members[name] = {"kind": "method", "signature": sig(attr)}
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
            if od.get("signature") != nd.get("signature"):
                print(
                    f"[signature] {mod}.{name}\n    old {od.get('signature')}\n"
                    f"    new {nd.get('signature')}"
                )
                problems += 1
            if od.get("frozen") is not None and od.get("frozen") != nd.get("frozen"):
                print(f"[frozen] {mod}.{name}: {od.get('frozen')} -> {nd.get('frozen')}")
            for mname, om in od.get("members", {}).items():
                nm = nd.get("members", {}).get(mname)
                if nm is None:
                    print(f"[missing-member] {mod}.{name}.{mname} ({om['kind']})")
                    problems += 1
                elif om.get("signature") != nm.get("signature"):
                    print(
                        f"[member-signature] {mod}.{name}.{mname}\n"
                        f"    old {om.get('signature')}\n    new {nm.get('signature')}"
                    )
                    problems += 1
                elif om["kind"] != nm["kind"] or om.get("settable") != nm.get("settable"):
                    print(f"[member-kind] {mod}.{name}.{mname}: {om} -> {nm}")
                    problems += 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dep = _deprecations(modules)
    for mod, msgs in dep.items():
        print(f"[deprecated-path] {mod}: {msgs[0]}")
    print(f"{len(modules)} modules, {problems} differences")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
