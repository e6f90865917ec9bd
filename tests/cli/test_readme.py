"""The README's ``ihmkit plan`` commands run, and its sample output is today's output."""

import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


def _blocks(kind: str) -> list[str]:
    return re.findall(rf"```{kind}\n(.*?)```", README.read_text(), flags=re.S)


def _commands() -> list[list[str]]:
    """Every ``ihmkit plan`` / ``python -m ihmkit plan`` line of the README's sh blocks
    (continuation lines joined, comments dropped) as an argv after ``ihmkit``."""
    out = []
    for block in _blocks("sh"):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words[:3] == ["python", "-m", "ihmkit"]:
                words = ["ihmkit", *words[3:]]
            if words[:2] == ["ihmkit", "plan"]:
                out.append(words[1:])
    return out


COMMANDS = _commands()


def test_the_readme_has_plan_commands():
    assert len(COMMANDS) >= 5
    assert any("--compare" in c for c in COMMANDS) and any("--json" in c for c in COMMANDS)


@pytest.mark.parametrize("argv", COMMANDS, ids=[" ".join(c) for c in COMMANDS])
def test_readme_plan_command_runs(argv, run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # --plot writes its file here
    if "--help" in argv:
        with pytest.raises(SystemExit) as info:
            run(argv)
        assert info.value.code == 0
        return
    code, out, err = run(argv)
    assert code == 0, err
    assert out.strip()


def _mask(text: str) -> list[str]:
    return [re.sub(r"\d+\.\d+ ms", "T ms", line.rstrip()) for line in text.strip().splitlines()]


def test_readme_sample_output_is_todays_output(run):
    samples = [b for b in _blocks("text") if b.startswith("$ ihmkit plan")]
    assert samples
    for sample in samples:
        command, _, expected = sample.partition("\n")
        code, out, _ = run(shlex.split(command[2:])[1:])
        assert code == 0
        assert _mask(out) == _mask(expected)


def test_readme_states_the_conventions():
    text = " ".join(README.read_text().split())
    assert "relative to the left finger" in text and "hand frame" in text
    assert "`rotate_cw` raises the orientation relative to the left finger" in text
    assert "Cost** is contact travel" in text
    assert "Exit codes" in text and "a few mm" not in text


def _offsets_mm(text: str) -> list[float]:
    m = re.search(
        r"up to about ([\d.]+) mm for a 2 cm square, ([\d.]+) mm for 2\.5 cm,? and "
        r"([\d.]+) mm for 3\.3 cm",
        " ".join(text.split()),
    )
    assert m, "the switching offsets are not stated"
    return [float(v) for v in m.groups()]


def test_stated_switching_offsets_are_the_models(plan_help):
    """The README's and --help's figures, against the model's on the 1 mm lattice."""
    from ihmkit.kinematics import Polygon, VFGrasp, VFHand
    from ihmkit.search import VFPlanner

    model = [
        round(
            VFPlanner(
                VFGrasp(VFHand(), Polygon.square(side)), snap_rotations=True
            ).lattice.max_switch_offset
            * 1e3,
            1,
        )
        for side in (0.02, 0.025, 0.033)
    ]
    assert _offsets_mm(README.read_text()) == model
    assert _offsets_mm(plan_help) == model
