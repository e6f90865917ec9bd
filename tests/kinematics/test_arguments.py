"""Bad arguments are ConfigurationErrors; infeasible states are InfeasibleStateErrors."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, InfeasibleStateError, KinematicsArgumentError
from ihmkit.kinematics import (
    VFGrasp,
    VFHand,
    finger_rate,
    rotate,
    rotation_feasible,
    sliding_jacobian,
    sweep_angles,
)
from ihmkit.state import FingerSpaceState, Pose2D

from .conftest import SHAPES

S = FingerSpaceState(0.09, 0.1, 1)
P = Pose2D(0.01, 0.1, 0.3)

BAD_ARGUMENTS = {
    "side name": (lambda g: g.solve(0.09, 0.1, 1, "middle"), "must be 'left' or 'right'"),
    "side type": (lambda g: g.finger_angles(S, 3), "must be 'left' or 'right'"),
    "face out of range": (lambda g: g.solve(0.09, 0.1, 4), r"face must be an int in \[0, 3\]"),
    "negative face": (lambda g: g.pose_array(0.09, 0.1, [0, -1]), "face must be an int"),
    "float face": (lambda g: g.solve(0.09, 0.1, 1.0), "face must be an int"),
    "face of a state": (lambda g: g.is_feasible(FingerSpaceState(0.09, 0.1, 9)), "face must"),
    "shapes": (lambda g: g.solve([0.09, 0.1], [0.1, 0.1, 0.1], 1), "one broadcast shape"),
    "not a state": (lambda g: g.violation((0.09, 0.1, 1)), "must be a FingerSpaceState"),
    "not a pose": (lambda g: g.finger_state((0.0, 0.1, 0.0)), "pose must be a Pose2D"),
    "tol": (lambda g: g.finger_state(P, tol=0.0), "tol must be > 0"),
    "orientation": (lambda g: g.face_for_orientation(math.nan), "orientation must be finite"),
    "no such face": (lambda g: g.face_for_orientation(0.3), "no face of square:0.02 has"),
    "direction": (lambda g: rotate(g, S, "up"), "direction must be 'cw' or 'ccw'"),
    "direction type": (lambda g: rotation_feasible(g, S, None), "direction must be"),
    "fractions shape": (lambda g: sweep_angles(g, 0.09, 0.1, 1, [[0.0]]), "1-D array in"),
    "fractions range": (lambda g: sweep_angles(g, 0.09, 0.1, 1, [1.5]), r"in \[0, 1\]"),
    "jacobian pose": (lambda g: sliding_jacobian((0, 0, 0), "left", 0.05), "must be a Pose2D"),
    "sliding side": (lambda g: sliding_jacobian(P, "up", 0.05), "must be 'left' or 'right'"),
    "rate grasp": (lambda g: finger_rate(None, S, "right"), "grasp must be a VFGrasp"),
    "rate side": (lambda g: finger_rate(g, S, "middle"), "must be 'left' or 'right'"),
}


@pytest.mark.parametrize("call, match", BAD_ARGUMENTS.values(), ids=BAD_ARGUMENTS)
def test_bad_argument_is_a_configuration_error(square_grasp, call, match):
    with pytest.raises(ConfigurationError, match=match) as info:
        call(square_grasp)
    # the 0.1 type stays catchable for one release (see KinematicsArgumentError)
    assert isinstance(info.value, KinematicsArgumentError)
    assert isinstance(info.value, InfeasibleStateError)


def test_bad_palm_width_is_a_configuration_error():
    with pytest.raises(ConfigurationError, match="palm_width must be > 0"):
        sliding_jacobian(P, "left", -0.05)


def test_pad_end_reaches_the_contact_range_and_is_finite():
    assert VFHand(pad_end=0.15).pad_end == 0.15
    assert VFHand().pad_end is None
    with pytest.raises(ConfigurationError, match="contact range's upper end"):
        VFHand(pad_end=0.12)  # inside the 6.5-13 cm contact range
    for bad in (float("nan"), -0.15, "long", True):
        with pytest.raises(ConfigurationError, match="pad_end"):
            VFHand(pad_end=bad)


def _unsolvable():
    g = VFGrasp(VFHand(contact_range=(0.01, 0.3)), SHAPES["square"])
    return g.finger_angles(FingerSpaceState(0.02, 0.25, 0))


INFEASIBLE = {
    "closure open": (lambda g: _unsolvable(), "do not meet across a palm"),
    "contact range": (lambda g: g.pose(FingerSpaceState(0.05, 0.08, 0)), "contact range"),
    "finger limit": (lambda g: g.pose(FingerSpaceState(0.07, 0.12, 3)), "theta_left="),
    "not a grasp": (lambda g: g.finger_state(Pose2D(0.0, 0.0, 0.0)), "not a grasp"),
    "turn": (lambda g: rotate(g, FingerSpaceState(0.075, 0.075, 3), "cw"), "end state"),
    "rate of an infeasible state": (
        lambda g: finger_rate(g, FingerSpaceState(0.05, 0.08, 0), "right"),
        "contact range",
    ),
}


@pytest.mark.parametrize("call, match", INFEASIBLE.values(), ids=INFEASIBLE)
def test_infeasible_state_is_not_a_configuration_error(square_grasp, call, match):
    with pytest.raises(InfeasibleStateError, match=match) as info:
        call(square_grasp)
    assert not isinstance(info.value, ConfigurationError)


def test_nan_distances_are_infeasible_not_errors(square_grasp):
    c = square_grasp.solve([np.nan, 0.09], [0.1, np.nan], 1)
    assert not c.solvable.any() and not c.feasible.any()
