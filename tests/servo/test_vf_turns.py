"""Where and how far a VF grasp turns, from the kinematics."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.kinematics import Polygon, Turn, VFGrasp, VFHand, rotate, rotation_feasible
from ihmkit.servo import turn_directions, turn_drive, turn_feasible_here, turn_location, turn_region
from ihmkit.state import FingerSpaceState


@pytest.fixture(params=["square", "hexagon"])
def grasp(request):
    shape = Polygon.square(0.025) if request.param == "square" else Polygon.hexagon(0.015)
    return VFGrasp(VFHand(), shape)


def test_turn_directions_take_the_shorter_way():
    assert turn_directions(4, 0, 0) == ()
    assert turn_directions(4, 0, 3) == (Turn.CW,)
    assert turn_directions(4, 0, 1) == (Turn.CCW,)
    assert turn_directions(4, 0, 2) == (Turn.CW, Turn.CW)  # a tie goes clockwise
    assert turn_directions(6, 1, 4) == (Turn.CW,) * 3
    with pytest.raises(ConfigurationError):
        turn_directions(4, 4, 0)


@pytest.mark.parametrize("turn", [Turn.CW, Turn.CCW])
def test_turn_region_is_where_rotate_succeeds(grasp, turn, rng):
    d, raw = turn_region(grasp, 0, turn, margin=0.0)
    _, eroded = turn_region(grasp, 0, turn, margin=0.003)
    assert raw.any() and eroded.any()
    assert not (eroded & ~raw).any()  # the margin only removes states
    ii, jj = np.nonzero(np.ones_like(raw))
    for k in rng.choice(ii.size, 60, replace=False):
        i, j = ii[k], jj[k]
        s = FingerSpaceState(float(d[i]), float(d[j]), 0)
        assert bool(raw[i, j]) == rotation_feasible(grasp, s, turn)


@pytest.mark.parametrize("turn", [Turn.CW, Turn.CCW])
def test_turn_location_is_the_nearest_feasible_state(grasp, turn):
    far = FingerSpaceState(0.125, 0.07, 0) if turn is Turn.CW else FingerSpaceState(0.07, 0.125, 0)
    loc = turn_location(grasp, far, turn, margin=0.003)
    assert turn_feasible_here(grasp, loc, turn, margin=0.002)
    d, region = turn_region(grasp, 0, turn, margin=0.003)
    ii, jj = np.nonzero(region)
    best = np.min(np.hypot(d[ii] - far.d_left, d[jj] - far.d_right))
    assert math.hypot(loc.d_left - far.d_left, loc.d_right - far.d_right) == pytest.approx(best)


def test_turn_location_raises_when_the_object_never_turns():
    thin = VFGrasp(VFHand(), Polygon.rectangle(0.01, 0.04))
    with pytest.raises(InfeasibleStateError, match="cannot turn"):
        turn_location(thin, FingerSpaceState(0.09, 0.09, 0), "cw", margin=0.05)


def test_turn_drive_is_the_closure_change_of_rotate(grasp):
    d, region = turn_region(grasp, 0, Turn.CW, margin=0.003)
    i, j = (int(v[0]) for v in np.nonzero(region))
    s = FingerSpaceState(float(d[i]), float(d[j]), 0)
    dl, dr, face = turn_drive(grasp, s, "cw")
    end = rotate(grasp, s, "cw")
    assert face == end.face
    assert dl == pytest.approx(grasp.finger_angles(end)[0] - grasp.finger_angles(s)[0])
    assert dr == pytest.approx(grasp.finger_angles(end)[1] - grasp.finger_angles(s)[1])
    assert dl < 0.0  # a clockwise turn lowers the left finger
