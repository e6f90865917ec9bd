"""The VF controllers' slide commands: the finger that opens drives, open loop and closed."""

import math
from dataclasses import replace

import pytest

from ihmkit.experiments import run_vf_episode, standard_goals, standard_start
from ihmkit.experiments._vf_sliding import slide_ratio
from ihmkit.hw.safety import read_run_log
from ihmkit.kinematics import Polygon, VFGrasp, VFHand
from ihmkit.sim import vf_sim_hand
from ihmkit.sim.plants import VFImperfections
from ihmkit.state import Finger

GRASP = VFGrasp(VFHand(), Polygon.square(0.025))


def _ticks(path):
    return [r for r in read_run_log(path, strict=True) if r["event"] == "tick"]


@pytest.mark.parametrize("holding", [Finger.LEFT, Finger.RIGHT])
def test_slide_ratio_is_the_closure_derivative(holding):
    start = standard_start(GRASP)
    ratio = slide_ratio(GRASP, start, holding)
    # an independent, one-sided difference of the closure over a 1 mm slide
    key = "d_right" if holding is Finger.LEFT else "d_left"
    a = GRASP.finger_angles(start, holding)
    b = GRASP.finger_angles(replace(start, **{key: getattr(start, key) + 1e-3}), holding)
    h = 0 if holding is Finger.LEFT else 1
    assert ratio == pytest.approx((b[1 - h] - a[1 - h]) / (b[h] - a[h]), rel=0.02)
    assert 0.5 < ratio < 2.0  # nearly parallel fingers turn by about the same angle


@pytest.mark.parametrize("method", ["planner", "servo"])
def test_down_slides_drive_the_sliding_finger(method, tmp_path):
    """goal-1 moves the object up the left finger and down the right one: in the down
    slide the right finger opens and is position-controlled, the left one pushes."""
    start = standard_start(GRASP)
    goal = GRASP.pose(standard_goals(GRASP, start)["goal-1"], Finger.LEFT)
    hand = vf_sim_hand(GRASP, start, imperfections=VFImperfections.none(), seed=0)
    result = run_vf_episode(hand, GRASP, goal, method, log=tmp_path / "run.jsonl")
    assert result.reason in ("reached", "completed") and result.error_m < 0.004
    ticks = _ticks(tmp_path / "run.jsonl")
    seen = {(t["mode"], t["driver"]) for t in ticks}
    assert ("{high, low}", "right") in seen  # sliding on the right, the right finger drives
    for t0, t1 in zip(ticks, ticks[1:], strict=False):
        if t0["mode"] == t1["mode"] == "{high, low}" and t0["driver"] == t1["driver"]:
            left = t1["fingers"][0] - t0["fingers"][0]
            right = t1["fingers"][1] - t0["fingers"][1]
            if abs(right) > math.radians(0.05):
                # the driver moves outward only: down-slides open the right finger
                # (angle falls), up-slides open the left one (angle grows)
                if t1["driver"] == "right":
                    assert right < 0.0 and left < 0.0
                else:
                    assert left > 0.0 and right > 0.0
