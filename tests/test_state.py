import dataclasses
import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.state import (
    Finger,
    FingerSpaceState,
    Friction,
    FrictionMode,
    HandState,
    Pose2D,
    wrap_angle,
)


def test_pose_is_frozen_and_validated():
    p = Pose2D(0.01, 0.08, 0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.x = 1.0
    assert dataclasses.replace(p, x=0.02).x == 0.02
    np.testing.assert_array_equal(Pose2D.from_array(p.as_array()).as_array(), p.as_array())
    with pytest.raises(ConfigurationError, match="Pose2D.y must be finite"):
        Pose2D(0.0, float("nan"), 0.0)
    with pytest.raises(ConfigurationError, match=r"pose must have shape \(3\)"):
        Pose2D.from_array([1.0, 2.0])


def test_friction_modes_of_the_paper():
    assert FrictionMode.SLIDE_ON_RIGHT == FrictionMode(Friction.HIGH, Friction.LOW)
    assert FrictionMode.SLIDE_ON_RIGHT.sliding_finger is Finger.RIGHT
    assert FrictionMode.SLIDE_ON_RIGHT.holding_finger is Finger.LEFT
    assert FrictionMode.SLIDE_ON_LEFT.sliding_finger is Finger.LEFT
    assert FrictionMode.ROTATE.sliding_finger is None
    assert not FrictionMode("low", "low").is_useful
    assert str(FrictionMode.ROTATE) == "{high, high}"
    with pytest.raises(ConfigurationError, match="'high' or 'low'"):
        FrictionMode("sticky", "low")


def test_finger_space_state_validation():
    s = FingerSpaceState(0.08, 0.09, 2)
    assert dataclasses.replace(s, face=3).face == 3
    with pytest.raises(ConfigurationError, match="face must be an int"):
        FingerSpaceState(0.08, 0.09, 1.5)
    with pytest.raises(ConfigurationError, match="face must be >= 0"):
        FingerSpaceState(0.08, 0.09, -1)
    with pytest.raises(ConfigurationError, match="d_left must be > 0"):
        FingerSpaceState(-0.08, 0.09, 0)


def test_hand_state_for_each_hand():
    vf = HandState(
        0.1,
        [1.5, 1.6],
        [0.0, 0.1],
        Pose2D(0.02, 0.08, 0.0),
        friction=FrictionMode.SLIDE_ON_LEFT,
        names=("left", "right"),
    )
    assert vf.positions.dtype == np.float64 and not vf.positions.flags.writeable
    t42 = HandState(0.1, [0.3, 0.4], [0.0, 0.0], Pose2D(0.0, 0.1, 0.2), object_twist=[0, 0, 0.1])
    assert t42.friction is None and t42.object_twist.shape == (3,)
    pivot = HandState(2.0, [0.004], [0.0], Pose2D(0.0, 0.0, math.radians(30)))
    assert pivot.positions.shape == (1,)
    with pytest.raises(ConfigurationError, match="must match positions' shape"):
        HandState(0.0, [1.0, 2.0], [0.0])
    with pytest.raises(ConfigurationError, match="object_twist must have shape"):
        HandState(0.0, [1.0], [0.0], object_twist=[0.0, 1.0])
    with pytest.raises(ConfigurationError, match="names must name each"):
        HandState(0.0, [1.0], [0.0], names=("a", "b"))
    with pytest.raises(ConfigurationError, match="must be finite"):
        HandState(0.0, [float("inf")], [0.0])


def test_wrap_angle():
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(0.5) == 0.5
