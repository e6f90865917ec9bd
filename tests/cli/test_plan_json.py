"""``ihmkit plan --json``: one object per outcome, SI units, one meaning per key."""

import json
import math
import subprocess
import sys

import pytest

from ihmkit.cli import main

DETOUR = "--epsilon 1 --beta 1 --start 0.094,0.092,90 --goal 0.107,0.068,-90"
STATE_KEYS = {"d_left_m", "d_right_m", "face", "orientation_rad"}
POSE_KEYS = {"x_m", "y_m", "theta_rad"}


@pytest.mark.parametrize(
    "args, code, err_type",
    [
        ("plan", 0, None),
        ("plan --bogus", 2, "UsageError"),
        ("plan --epsilon x", 2, "UsageError"),
        ("plan --goal 0.1,0.1,45", 2, "InfeasibleStateError"),
        ("plan --object circle:0.02", 2, "ShapeError"),
        ("plan --epsilon 0.5", 2, "ConfigurationError"),
        ("plan --max-expansions 5", 3, "NoPathError"),
        (f"plan --time-budget 1e-9 {DETOUR}", 3, "NoPathError"),
        ("plan --object square:0.04", 1, "NoPathError"),
    ],
    ids=[
        "found",
        "usage",
        "bad-float",
        "no-face",
        "shape",
        "epsilon",
        "max-exp",
        "time",
        "unreach",
    ],
)
def test_every_outcome_is_one_json_object_and_the_exit_code_says_which(
    capsys, args, code, err_type
):
    assert main(f"{args} --json".split()) == code
    out = capsys.readouterr()
    assert out.err == ""
    d = json.loads(out.out)  # exactly one object: json.loads refuses trailing data
    assert isinstance(d, dict) and d["exit_code"] == code
    if err_type is None:
        assert d["found"] is True and d["error"] is None
    else:
        assert d["found"] is False
        assert d["error"]["type"] == err_type and d["error"]["message"]
    if err_type == "NoPathError":
        assert d["error"]["reason"] in ("exhausted", "max_expansions", "time_budget")
        assert d["expansions"] > 0


def test_exit_codes_are_documented(plan_help):
    text = " ".join(plan_help.split())
    for code in (0, 1, 2, 3):
        assert f"{code} " in text.split("exit codes:")[1][:400]
    assert "search limit" in text and "unreachable" in text and "bad input" in text


def test_text_errors_use_the_same_exit_codes(run):
    assert run("plan --goal 0.1,0.1,45")[0] == 2
    assert run("plan --max-expansions 5")[0] == 3
    assert run("plan --object square:0.04")[0] == 1


def _walk(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield path + (k,), v
            yield from _walk(v, path + (k,))
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk(v, path + ("[]",))


def test_one_meaning_per_key_in_si_units(run_json):
    """Every ``state`` (in ``states``, ``via_points``, the query) is the same object, with
    the orientation in rad; every pose a hand-frame pose; lengths in m."""
    code, d, _ = run_json("plan")
    assert code == 0
    states = [d["query"]["start"], d["query"]["goal"], *d["states"]]
    states += [v["state"] for v in d["via_points"]]
    for s in states:
        assert STATE_KEYS <= set(s)
        assert 0.065 <= s["d_left_m"] <= 0.13 and isinstance(s["face"], int)
        assert -math.pi <= s["orientation_rad"] <= math.pi
    for p in [*d["poses"], *(v["pose"] for v in d["via_points"])]:
        assert set(p) == POSE_KEYS
    kinds = {}
    for path, value in _walk(d):
        key = path[-1]
        kind = type(value).__name__ if not isinstance(value, dict) else tuple(sorted(value))
        if key in ("state", "states", "pose", "poses"):
            kinds.setdefault(key, set()).add(kind)
    assert all(len(v) == 1 for v in kinds.values()), kinds
    assert d["states"][-1]["orientation_rad"] == pytest.approx(math.pi / 2)
    assert d["cost_m"] == pytest.approx(0.152) and d["path_length_m"] < 1.0
    assert "cost" not in d  # the unit is in the key's name
    conv = d["conventions"]
    assert "counter-clockwise" in conv["theta_rad"] and "left finger" in conv["orientation_rad"]
    assert "rotate_cw puts the next face down" in conv["rotate_cw / rotate_ccw"]
    assert "contact travel" in conv["cost_m"]


def test_negative_values_in_comma_lists(run):
    """--goal -0.1,0.1,90 reaches the planner (argparse took it for an option)."""
    code, _, err = run(["plan", "--goal", "-0.1,0.1,90"])
    assert code == 2 and "expected one argument" not in err
    assert "--goal -0.1,0.1,90: d_left must be > 0" in err
    code, _, err = run(["plan", "--start", "-0.075,0.075,-90"])
    assert code == 2 and "--start -0.075,0.075,-90" in err


def test_echo_of_what_was_understood(run, run_json):
    code, out, _ = run("plan --goal 0.107,0.115,450")
    assert code == 0
    assert "goal  d_L 107.0, d_R 115.0, orientation +90 relative to the left finger" in out
    assert "450 typed, read as +90" in out
    _, d, _ = run_json("plan --goal 0.107,0.115,450")
    goal = d["query"]["goal"]
    assert goal["typed"] == "0.107,0.115,450" and goal["default"] is False
    assert goal["orientation_rad"] == pytest.approx(math.pi / 2) and goal["face"] == 1


def test_a_default_start_that_fails_says_it_was_a_default(run):
    code, _, err = run("plan --object hexagon:0.012")  # no face at -90 deg
    assert code == 2 and "--start was not given" in err and "square:0.02" in err
    code, _, err = run("plan --object square:0.04")  # unreachable
    assert code == 1 and "--start and --goal were not given" in err
    code, _, err = run("plan --object square:0.04 --start 0.08,0.1,-90 --goal 0.1,0.11,90")
    assert "not given" not in err


def test_advice_in_the_command_lines_words(run):
    code, _, err = run("plan --resolution 0.003")
    assert code == 2
    assert "--snap-rotations" in err and "snap_rotations=True" not in err
    assert "--resolution 0.001" in err  # a resolution that fits, said as an option
    code, _, err = run("plan --object hexagon:0.0125")
    assert "--snap-rotations" in err and "--resolution 0.0005" in err
    assert (
        run(
            "plan --object hexagon:0.0125 --resolution 0.0005 --start 0.08,0.09,0 --goal 0.1,0.1,0"
        )[0]
        == 0
    )


def test_time_budget_granularity_is_said(run, plan_help):
    text = " ".join(plan_help.split())
    assert "the clock is read every 256 expansions" in text
    code, _, err = run(f"plan --time-budget 1e-9 {DETOUR}")
    assert code == 3
    assert "--time-budget 1e-09 s spent (the clock is read every 256 expansions) after 256" in err


def test_anytime_uses_epsilon_and_says_so(run, run_json):
    code, out, _ = run("plan --anytime 5 --epsilon 2 --beta 1")
    assert code == 0
    assert "epsilon 2, 1.5, 1.2, 1 in turn (from --epsilon 2)" in out
    _, d, _ = run_json("plan --anytime 5 --epsilon 2 --beta 1")
    assert d["query"]["epsilons"] == [2.0, 1.5, 1.2, 1.0]
    assert d["improvements"][0]["epsilon"] == 2.0
    assert d["improvements"][-1]["bound"] == 1.0
    assert d["improvements"][-1]["cost_m"] == d["cost_m"]
    _, d, _ = run_json("plan --anytime 5 --beta 1")
    assert d["query"]["epsilons"][0] == 5.0
    code, _, err = run("plan --anytime 1 --time-budget 1")
    assert code == 2 and "drop --time-budget" in err


def test_python_dash_m_ihmkit_is_the_console_script():
    out = subprocess.run(
        [sys.executable, "-m", "ihmkit", "plan", "--json"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["found"] is True
    usage = subprocess.run([sys.executable, "-m", "ihmkit"], capture_output=True, text=True)
    assert "usage: ihmkit" in usage.stdout
