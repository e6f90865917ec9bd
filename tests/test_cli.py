import json
import subprocess
import sys

import pytest

from ihmkit.cli import build_parser, main


def _subcommands(parser):
    for action in parser._subparsers._group_actions:
        yield from action.choices.items()


def test_every_subcommand_has_help(capsys):
    parser = build_parser()
    names = []
    stack = list(_subcommands(parser))
    while stack:
        name, sub = stack.pop()
        names.append(name)
        assert sub.format_help().strip()
        if sub._subparsers is not None:
            stack.extend(_subcommands(sub))
    assert {"demo", "plan"} <= set(names)
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "demo" in capsys.readouterr().out


def test_console_script_runs_demo(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "ihmkit.cli", "demo"],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,  # the demo writes its plot here
    )
    assert "friction switches" in out.stdout and "via points" in out.stdout


def test_plan_json_has_the_documented_fields(capsys):
    rc = main(
        "plan --object square:0.02 --start 0.075,0.075,-90 --goal 0.107,0.115,90 "
        "--epsilon 2 --beta 0.1 --json".split()
    )
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for key in (
        "found",
        "error",
        "cost_m",
        "expansions",
        "actions",
        "states",
        "switches",
        "switch_jumps",
        "path_length_m",
        "plan_time_s",
        "conventions",
    ):
        assert key in d
    assert d["found"] is True and d["error"] is None
    first, last = d["states"][0], d["states"][-1]
    assert (first["d_left_m"], first["d_right_m"], first["face"]) == (0.075, 0.075, 3)
    assert (last["d_left_m"], last["d_right_m"], last["face"]) == (0.107, 0.115, 1)
    assert len(d["states"]) == len(d["actions"]) + 1
    assert set(d["actions"]) <= {
        "slide_left_up",
        "slide_left_down",
        "slide_right_up",
        "slide_right_down",
        "rotate_cw",
        "rotate_ccw",
    }


def test_plan_other_objects(capsys):
    assert (
        main("plan --object hexagon:0.012 --start 0.08,0.09,0 --goal 0.1,0.1,0 --json".split()) == 0
    )
    assert json.loads(capsys.readouterr().out)["found"]
    assert (
        main("plan --object rectangle:0.02x0.03 --start 0.08,0.09,0 --goal 0.1,0.1,0".split()) == 0
    )


@pytest.mark.parametrize(
    "argv, message",
    [
        ("plan --object circle:0.02", "object must be square:S"),
        ("plan --object square:-1", "side must be > 0"),
        ("plan --goal 0.2,0.1,90", "outside the workspace"),
        ("plan --goal 0.1,0.1,45", "no face of square:0.02 has orientation 45 deg"),
        ("plan --start 0.075,0.075", "must be d_left,d_right,orientation_deg"),
        ("plan --epsilon 0.5", "epsilon must be >= 1"),
        ("plan --object hexagon:0.0125", "not multiples of --resolution 0.001 m"),
        ("plan --plot x.png", "add --compare"),
        ("plan --compare --plot /nonexistent/dir/x.png", "cannot write the plot"),
        ("plan --anytime 0", "time_budget must be > 0"),
    ],
)
def test_bad_input_is_a_clear_error(argv, message, capsys):
    assert main(argv.split()) == 2
    assert message in capsys.readouterr().err


def test_no_path_as_json(capsys):
    assert main("plan --max-expansions 5 --json".split()) == 3
    d = json.loads(capsys.readouterr().out)
    assert d["found"] is False and d["error"]["reason"] == "max_expansions"
    assert "--max-expansions 5 reached" in d["error"]["message"]


def test_snap_rotations_flag(capsys):
    argv = "plan --object hexagon:0.0125 --start 0.08,0.09,0 --goal 0.1,0.1,0 --snap-rotations"
    assert main(argv.split()) == 0
    assert "via points" in capsys.readouterr().out


def test_anytime_json_is_one_object(capsys):
    assert main("plan --anytime 2 --beta 1 --json".split()) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["found"] and d["improvements"][-1]["bound"] == 1.0
    assert d["improvements"][-1]["cost_m"] == d["cost_m"]


def test_anytime_prints_improvements(capsys):
    assert main("plan --anytime 2 --beta 1".split()) == 0
    out = capsys.readouterr().out
    assert "bound 1" in out and out.count("  epsilon ") >= 1
