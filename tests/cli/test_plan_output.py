"""``ihmkit plan`` as people read it: frames, units, cost, switching jumps, no -0."""

import math
import re

import numpy as np
import pytest

from ihmkit.kinematics import Polygon, VFGrasp, VFHand, rotate, rotation_feasible
from ihmkit.state import FingerSpaceState

LAB = "plan --object square:0.02 --start 0.075,0.075,-90 --goal 0.107,0.115,90"
SQUARE = VFGrasp(VFHand(), Polygon.square(0.02))


def _via_rows(out: str) -> list[list[str]]:
    lines = out.splitlines()
    head = next(i for i, line in enumerate(lines) if line.strip().startswith("action"))
    rows = []
    for line in lines[head + 1 :]:
        if not re.match(r"^\s+(slide|rotate)_", line):
            break
        rows.append(line.split())
    return rows


def test_via_points_give_both_frames_each_named(run):
    """The last via point of the lab's query: +90 relative to the left finger, as typed,
    beside the hand-frame angle (-172 deg), each computed here from the kinematics."""
    code, out, _ = run(LAB)
    assert code == 0
    assert "orientation relative to the left finger" in out
    assert "object pose in the hand frame, counter-clockwise positive" in out
    last = _via_rows(out)[-1]
    # action steps mode(2 tokens) d_L d_R orientation (face k) x y angle
    assert last[0] == "rotate_ccw"
    assert last[6:9] == ["+90", "(face", "1)"]
    state = FingerSpaceState(0.107, 0.115, SQUARE.face_for_orientation(math.radians(90)))
    pose = SQUARE.pose(state, "left")  # a turn ends flat on the left finger
    assert float(last[9]) == pytest.approx(pose.x * 1e3, abs=0.06)
    assert float(last[10]) == pytest.approx(pose.y * 1e3, abs=0.06)
    assert float(last[11]) == pytest.approx(math.degrees(pose.theta), abs=0.06)
    assert float(last[11]) == pytest.approx(-172.2, abs=0.1)  # the figure


def test_one_length_unit_in_the_text_output(run):
    """mm everywhere (header, cost, path, via points), and the unit printed."""
    code, out, _ = run(LAB)
    assert code == 0
    assert not re.search(r"\b(cm|m)\b", out.replace("cost (mm)", ""))
    assert "d_L 75.0, d_R 75.0" in out and "d_L 107.0, d_R 115.0" in out
    assert "cost 152.0 mm" in out
    assert "lengths in mm" in out
    first = _via_rows(out)[0]
    assert first[0] == "slide_left_up" and first[4:6] == ["112.0", "75.0"]  # d_L, d_R in mm


@pytest.mark.parametrize("side, turn_mm", [(0.02, "40.0"), (0.025, "50.0")])
def test_cost_is_explained_as_contact_travel(run, side, turn_mm):
    """A turn of a square of side s moves each contact by s: 2 s of contact travel."""
    start, goal = "0.08,0.1,-90", "0.1,0.1,0"
    code, out, _ = run(f"plan --object square:{side} --start {start} --goal {goal}")
    assert code == 0
    flat = " ".join(out.split())
    assert "mm of contact travel" in flat
    assert f"a turn both contacts' travel: {turn_mm} mm for this object" in flat
    assert float(turn_mm) == pytest.approx(2 * side * 1e3)


def test_no_negative_zero(run, run_json):
    """Face 2 of a square is at 0 deg relative to the left finger (atan2 gives -0.0)."""
    code, out, _ = run("plan --start 0.08,0.1,0 --goal 0.1,0.1,0")
    assert code == 0
    assert not re.search(r"(?<![\w.])-0(\.0+)?(?![\d.])", out)
    assert "0 (face 2)" in out
    code, d, _ = run_json("plan --start 0.08,0.1,0 --goal 0.1,0.1,0")
    for s in d["states"]:
        assert math.copysign(1.0, s["orientation_rad"]) == 1.0
    code, _, err = run("plan --goal 0.1,0.1,45")
    assert "its faces have -180, 90, 0, -90 deg" in err


def test_rotation_names_are_explained_and_true(run, plan_help):
    """--help and a plan with turns say what rotate_cw means; and it is what the model
    does: the orientation relative to the finger rises, the hand-frame angle too."""
    help_text = plan_help
    assert "rotate_cw puts the next face down on the left finger" in " ".join(help_text.split())
    code, out, _ = run(LAB)
    assert "rotations: rotate_cw and rotate_ccw are the lab's names" in out
    checked = 0
    d = np.round(np.arange(0.065, 0.1301, 0.004), 6)
    for face in range(4):
        for dl in d:
            for dr in d:
                s = FingerSpaceState(float(dl), float(dr), face)
                if not rotation_feasible(SQUARE, s, "cw"):
                    continue
                t = rotate(SQUARE, s, "cw")
                rise = SQUARE.orientation(t.face) - SQUARE.orientation(s.face)
                assert math.remainder(rise, 2 * math.pi) == pytest.approx(math.pi / 2)
                turn = SQUARE.pose(t, "left").theta - SQUARE.pose(s, "left").theta
                assert math.remainder(turn, 2 * math.pi) > 0  # counter-clockwise
                checked += 1
    assert checked > 50


def test_switching_offset_is_stated_per_object_and_per_plan(run, run_json, plan_help):
    """The text gives this object's largest offset and the plan's jumps; the JSON the
    same figures in m; --help no longer says 'a few mm'."""
    code, out, _ = run(LAB)
    flat = " ".join(out.split())
    m = re.search(
        r"leaves out (\d+) switching jumps of ([\d.]+) mm in all \(largest ([\d.]+)", flat
    )
    assert m, out
    cap = re.search(r"switching offset \(up to ([\d.]+) mm for this object\)", flat)
    assert 3.3 <= float(cap.group(1)) <= 3.7  # the issue measured 3.4 mm
    _, d, _ = run_json(LAB)
    jumps = [j["offset_m"] for j in d["switch_jumps"]]
    assert int(m.group(1)) == len(jumps)
    assert float(m.group(2)) == pytest.approx(sum(jumps) * 1e3, abs=0.051)
    assert float(m.group(3)) == pytest.approx(max(jumps) * 1e3, abs=0.051)
    for jump in d["switch_jumps"]:  # each jump is the two poses apart at that state
        s = d["states"][jump["state_index"]]
        state = FingerSpaceState(s["d_left_m"], s["d_right_m"], s["face"])
        left, right = SQUARE.pose(state, "left"), SQUARE.pose(state, "right")
        assert jump["offset_m"] == pytest.approx(math.hypot(left.x - right.x, left.y - right.y))
    assert d["max_switch_offset_m"] == pytest.approx(float(cap.group(1)) * 1e-3, abs=5e-5)
    assert "a few mm" not in plan_help and "switching offset" in plan_help
    for side, low, high in ((0.025, 6.8, 7.2), (0.033, 14.2, 14.6)):
        _, big, _ = run_json(f"plan --object square:{side} --start 0.08,0.1,-90 --goal 0.1,0.1,0")
        assert low * 1e-3 < big["max_switch_offset_m"] < high * 1e-3
