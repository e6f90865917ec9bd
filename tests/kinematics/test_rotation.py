import math

import numpy as np
import pytest

from ihmkit.errors import InfeasibleStateError
from ihmkit.kinematics import (
    Polygon,
    VFGrasp,
    VFHand,
    rotate,
    rotation_feasible,
    sweep_angles,
    sweep_feasible,
)
from ihmkit.state import FingerSpaceState


def test_square_clockwise_turn_follows_the_lab_rule(square_grasp):
    s = FingerSpaceState(0.08, 0.1, 3)
    assert square_grasp.orientation(3) == pytest.approx(-math.pi / 2)
    new = rotate(square_grasp, s, "cw")
    assert new.face == 2
    assert new.d_left == pytest.approx(0.10)
    assert new.d_right == pytest.approx(0.08)
    assert square_grasp.orientation(new.face) - square_grasp.orientation(s.face) == pytest.approx(
        math.pi / 2
    )


def test_four_clockwise_quarter_turns_return_to_the_start_face(square_grasp):
    """Four turns, each followed by the two slides that restore the contact distances."""
    start = FingerSpaceState(0.08, 0.1, 3)
    s = start
    total = 0.0
    for _ in range(4):
        before = square_grasp.orientation(s.face)
        s = rotate(square_grasp, s, "cw")
        total += (square_grasp.orientation(s.face) - before) % (2 * math.pi)
        assert square_grasp.is_feasible(s, "left")
        s = FingerSpaceState(s.d_left - 0.02, s.d_right, s.face)  # slide down the left
        assert square_grasp.is_feasible(s, "right")
        s = FingerSpaceState(s.d_left, s.d_right + 0.02, s.face)  # slide up the right
        assert square_grasp.is_feasible(s, "left")
    assert s.face == start.face
    assert total == pytest.approx(2 * math.pi)
    np.testing.assert_allclose([s.d_left, s.d_right], [start.d_left, start.d_right], atol=1e-12)


@pytest.mark.parametrize("shape", ["square", "rectangle", "hexagon"])
def test_clockwise_then_counter_clockwise_returns_to_start(shape):
    from .conftest import SHAPES

    g = VFGrasp(VFHand(), SHAPES[shape])
    lo, hi = g.hand.contact_range
    turned = 0
    for dl in np.linspace(lo, hi, 27):
        for dr in np.linspace(lo, hi, 27):
            for k in range(g.n_faces):
                s = FingerSpaceState(dl, dr, k)
                if not rotation_feasible(g, s, "cw"):
                    continue
                new = rotate(g, s, "cw")
                assert rotation_feasible(g, new, "ccw")
                back = rotate(g, new, "ccw")
                turned += 1
                assert back.face == s.face
                np.testing.assert_allclose([back.d_left, back.d_right], [dl, dr], atol=1e-12)
    assert turned > 20


def test_hexagon_turns_by_sixty_degrees_and_one_side():
    g = VFGrasp(VFHand(), Polygon.hexagon(0.012))
    s = next(
        FingerSpaceState(dl, dr, 0)
        for dl in np.linspace(0.065, 0.13, 40)
        for dr in np.linspace(0.065, 0.13, 40)
        if rotation_feasible(g, FingerSpaceState(dl, dr, 0), "cw")
    )
    new = rotate(g, s, "cw")
    assert new.face == 5
    assert new.d_left - s.d_left == pytest.approx(0.012)
    assert s.d_right - new.d_right == pytest.approx(0.012)
    assert math.degrees((g.orientation(5) - g.orientation(0)) % (2 * math.pi)) == pytest.approx(60)


def test_rectangle_turn_uses_both_side_lengths():
    g = VFGrasp(VFHand(), Polygon.rectangle(0.02, 0.03))
    # face 3 is the left side (height 0.03); the right contact drops by the width 0.02
    s = FingerSpaceState(0.075, 0.1, 3)
    new = rotate(g, s, "cw")
    assert (new.d_left, new.d_right) == (pytest.approx(0.105), pytest.approx(0.08))


def test_infeasible_rotation_says_why(square_grasp):
    s = FingerSpaceState(0.075, 0.075, 3)  # d_R would drop to 0.055 m
    assert not rotation_feasible(square_grasp, s, "cw")
    with pytest.raises(InfeasibleStateError, match="end state .* is infeasible"):
        rotate(square_grasp, s, "cw")
    with pytest.raises(InfeasibleStateError, match="direction must be 'cw' or 'ccw'"):
        rotate(square_grasp, s, "left")


def test_sweep_starts_at_the_closure_and_stays_within_limits(grasp):
    lo, hi = grasp.hand.contact_range
    d = np.linspace(lo, hi, 40)
    dl, dr = np.meshgrid(d, d, indexing="ij")
    for k in range(grasp.n_faces):
        th_l, th_r, closes = sweep_angles(grasp, dl, dr, k, [0.0])
        c = grasp.solve(dl, dr, k)
        np.testing.assert_allclose(th_l[0][c.solvable], c.theta_left[c.solvable], atol=1e-12)
        np.testing.assert_allclose(th_r[0][c.solvable], c.theta_right[c.solvable], atol=1e-12)
        turnable = np.array(
            [[rotation_feasible(grasp, FingerSpaceState(a, b, k), "cw") for b in d] for a in d]
        )
        assert np.all(sweep_feasible(grasp, dl, dr, k)[turnable])


def test_thin_objects_can_leave_the_finger_limits_mid_turn():
    g = VFGrasp(VFHand(), Polygon.rectangle(0.004, 0.03))
    lo, hi = g.hand.contact_range
    blocked = 0
    for dl in np.linspace(lo, hi, 40):
        for dr in np.linspace(lo, hi, 40):
            for k in range(g.n_faces):
                s = FingerSpaceState(dl, dr, k)
                f = g.faces
                end = FingerSpaceState(dl + f.length[k], dr - f.below_v[k], (k - 1) % 4)
                if end.d_right <= 0 or not (g.is_feasible(s) and g.is_feasible(end)):
                    continue
                if not sweep_feasible(g, dl, dr, k):
                    blocked += 1
                    assert not rotation_feasible(g, s, "cw")
                    with pytest.raises(InfeasibleStateError, match="four-bar"):
                        rotate(g, s, "cw")
    assert blocked > 0


def test_sweep_ends_near_the_lab_end_state(square_grasp):
    """The lab's discrete jump: within about a degree for a square."""
    s = FingerSpaceState(0.09, 0.11, 3)
    tl, tr, closes = sweep_angles(square_grasp, 0.09, 0.11, 3, np.linspace(0, 1, 11))
    assert closes.all()
    end = square_grasp.finger_angles(rotate(square_grasp, s, "cw"))
    assert abs(tl[-1] - end[0]) < math.radians(1.5) and abs(tr[-1] - end[1]) < math.radians(1.5)


def test_rotation_rejects_bad_input(square_grasp):
    with pytest.raises(InfeasibleStateError, match="state must be a FingerSpaceState"):
        rotate(square_grasp, (0.08, 0.1, 3), "cw")
    with pytest.raises(InfeasibleStateError, match="fractions must be a 1-D array"):
        sweep_angles(square_grasp, 0.08, 0.1, 3, [[0.0, 1.0]])
