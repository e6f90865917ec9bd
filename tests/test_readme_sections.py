"""The README: its architecture tree names every package, and its Python examples run."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tree() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Architecture", 1)[1]
    block = re.search(r"```\n(.*?)```", section, flags=re.S)
    assert block, "the architecture section has no tree"
    return block.group(1).splitlines()


def _named_packages(lines: list[str]) -> set[str]:
    """Package paths the tree names, from the indentation of its ``name/`` entries."""
    named, stack = set(), []
    for line in lines:
        m = re.match(r"( *)(\S+)/\s", line + " ")
        if not m:
            continue
        depth = len(m.group(1)) // 2
        stack[depth:] = [m.group(2)]
        named.add("/".join(stack))
    return named


def test_every_package_is_in_the_tree_and_every_entry_exists():
    named = _named_packages(_tree())
    packages = {
        str(p.parent.relative_to(ROOT))
        for p in (ROOT / "ihmkit").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert packages - named == set(), "packages missing from the README tree"
    for entry in named:
        assert (ROOT / entry).is_dir(), f"the README tree names {entry}/, which does not exist"


def test_the_modules_the_tree_names_exist():
    names = {name for line in _tree() for name in re.findall(r"\b([a-z_]+\.py)\b", line)}
    assert {"state.py", "loop.py", "test_layers.py"} <= names
    for name in names:
        assert list(ROOT.glob(f"*/**/{name}")), f"the README tree names {name}, not found"


def test_the_readme_python_examples_run(tmp_path, monkeypatch, capsys):
    """Every ```python block of the README runs as written (in a scratch directory)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    assert "reached" in out or "timeout" in out  # the VF episode printed its reason
    assert (tmp_path / "run.jsonl").exists()  # and wrote its run log
