import numpy as np
import pytest

from ihmkit.kinematics import finger_rate, sliding_jacobian
from ihmkit.state import FingerSpaceState

from .conftest import random_feasible

H = 1e-7


@pytest.mark.parametrize("sliding_on", ["right", "left"])
def test_sliding_jacobian_matches_finite_differences(grasp, rng, sliding_on):
    flat_on = "left" if sliding_on == "right" else "right"
    lo, hi = grasp.hand.contact_range
    dl, dr, k = random_feasible(grasp, rng, 400, flat_on)
    checked = 0
    for i in range(len(dl)):
        s = FingerSpaceState(dl[i], dr[i], int(k[i]))
        step = (0.0, H) if sliding_on == "right" else (H, 0.0)
        plus = FingerSpaceState(s.d_left + step[0], s.d_right + step[1], s.face)
        minus = FingerSpaceState(s.d_left - step[0], s.d_right - step[1], s.face)
        if not (grasp.is_feasible(plus, flat_on) and grasp.is_feasible(minus, flat_on)):
            continue
        checked += 1
        pose = grasp.pose(s, flat_on)
        p_plus, p_minus = grasp.pose(plus, flat_on), grasp.pose(minus, flat_on)
        fd = (p_plus.as_array() - p_minus.as_array()) / (2 * H)
        jac = sliding_jacobian(pose, sliding_on, grasp.hand.palm_width)
        analytic = jac * finger_rate(grasp, s, sliding_on)
        np.testing.assert_allclose(analytic, fd, atol=1e-6)
        # Eq. (2) itself: position change per unit change of the holding finger angle
        th = 0 if sliding_on == "right" else 1
        dth = grasp.finger_angles(plus, flat_on)[th] - grasp.finger_angles(minus, flat_on)[th]
        np.testing.assert_allclose(
            jac[:2], (p_plus.as_array() - p_minus.as_array())[:2] / dth, atol=1e-6
        )
    assert checked > 300


def test_sliding_along_right_keeps_d_left_and_moves_d_right_only(square_grasp):
    s = FingerSpaceState(0.09, 0.1, 1)
    pose = square_grasp.pose(s, "left")
    moved = square_grasp.pose(FingerSpaceState(0.09, 0.101, 1), "left")
    back = square_grasp.finger_state(moved, "left")
    assert back.d_left == pytest.approx(s.d_left, abs=1e-12)
    assert back.d_right == pytest.approx(0.101, abs=1e-12)
    # the object turned rigidly with the left finger about the left joint
    assert np.hypot(moved.x, moved.y) == pytest.approx(np.hypot(pose.x, pose.y), abs=1e-12)
