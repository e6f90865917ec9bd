"""The VF hand plant: the kinematics' model under VFImperfections.none(), the
imperfections one by one, lost grasps, and the seam."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.kinematics import (
    Polygon,
    VFGrasp,
    VFHand,
    rotate,
    rotation_feasible,
    sweep_angles,
)
from ihmkit.sim import ActuatorState, Plant, VFImperfections, VFPlant, vf_sim_hand
from ihmkit.state import Finger, FingerSpaceState, Friction, FrictionMode, Pose2D

SQUARE = VFGrasp(VFHand(), Polygon.square(0.02))
START = FingerSpaceState(0.09, 0.09, 0)
NONE = VFImperfections.none()


def _turnable(grasp, direction):
    """A state in the middle of those from which the turn is feasible."""
    d = np.arange(0.066, 0.13, 0.004)
    cands = [
        FingerSpaceState(float(a), float(b), 0)
        for a in d
        for b in d
        if rotation_feasible(grasp, FingerSpaceState(float(a), float(b), 0), direction)
    ]
    assert cands
    return cands[len(cands) // 2]


def _same_state(got, want, tol=1e-12):
    assert got.face == want.face
    assert (got.d_left, got.d_right) == pytest.approx((want.d_left, want.d_right), abs=tol)


def _slide_hand(grasp=SQUARE, start=START, *, flat_on=Finger.LEFT, driver=None, imp=NONE, seed=0):
    """A hand ready to slide: ``driver`` (default the holding finger) in position mode,
    the other pushing in current mode."""
    hand = vf_sim_hand(grasp, start, imperfections=imp, seed=seed, flat_on=flat_on)
    flat_on = Finger(flat_on)
    driver = flat_on if driver is None else Finger(driver)
    pusher = driver.other.value
    hand.bus.set_operating_mode(pusher, OperatingMode.CURRENT)
    hand.bus.write_goal_currents({pusher: 0.48})
    hand.bus.set_torque(True)
    return hand


def _drive(hand, finger, target, seconds=1.0):
    hand.bus.write_goal_positions({Finger(finger).value: target})
    hand.step(seconds)


def test_plant_implements_the_seam():
    plant = VFPlant(SQUARE, START, imperfections=NONE)
    assert isinstance(plant, Plant)
    assert plant.lost is None
    assert plant.state == START


@pytest.mark.parametrize("flat_on", [Finger.LEFT, Finger.RIGHT], ids=["left", "right"])
def test_none_starts_where_the_model_puts_it(flat_on):
    plant = VFPlant(SQUARE, START, flat_on=flat_on, imperfections=NONE)
    np.testing.assert_allclose(plant.finger_angles, SQUARE.finger_angles(START, flat_on))
    want = SQUARE.pose(START, flat_on)
    assert plant.object_pose.distance_to(want) < 1e-12
    assert plant.object_pose.theta == pytest.approx(want.theta)


def test_slide_on_right_is_eq1_and_eq2():
    hand = _slide_hand()
    plant = hand.plant
    pose0, (tl0, _) = plant.object_pose, plant.finger_angles
    _drive(hand, "left", tl0 - 0.05)
    state = plant.state
    tl, tr = plant.finger_angles
    assert tl == pytest.approx(tl0 - 0.05, abs=1e-6)
    assert state.d_left == START.d_left  # sticks to the high-friction finger
    assert state.d_right < START.d_right - 1e-3  # slides down the right one
    # closure on the true grasp and Eq. (1)
    np.testing.assert_allclose((tl, tr), SQUARE.finger_angles(state), atol=1e-12)
    assert plant.object_pose.distance_to(SQUARE.pose(state)) < 1e-12
    # Eq. (2): the object turned rigidly with the left finger about its joint
    dth = tl - tl0
    c, s = math.cos(dth), math.sin(dth)
    want = (c * pose0.x - s * pose0.y, s * pose0.x + c * pose0.y)
    np.testing.assert_allclose((plant.object_pose.x, plant.object_pose.y), want, atol=1e-12)
    assert plant.object_pose.theta == pytest.approx(pose0.theta + dth)
    # the servos read the truth (no offsets in none()), the follower imposed
    read = hand.bus.read_positions()
    assert (read["left"], read["right"]) == pytest.approx((tl, tr), abs=1e-12)


def test_slide_on_left_is_the_mirror_about_the_right_joint():
    hand = _slide_hand(flat_on=Finger.RIGHT)
    hand.friction_board.set_friction(Finger.LEFT, Friction.LOW)
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)
    plant = hand.plant
    pose0, (_, tr0) = plant.object_pose, plant.finger_angles
    _drive(hand, "right", tr0 + 0.04)
    state = plant.state
    assert state.d_right == START.d_right
    assert abs(state.d_left - START.d_left) > 1e-3  # slides along the left one
    np.testing.assert_allclose(plant.finger_angles, SQUARE.finger_angles(state, "right"))
    assert plant.object_pose.distance_to(SQUARE.pose(state, "right")) < 1e-12
    dth = plant.finger_angles[1] - tr0
    c, s = math.cos(dth), math.sin(dth)
    w = SQUARE.hand.palm_width
    want = (w + c * (pose0.x - w) - s * pose0.y, s * (pose0.x - w) + c * pose0.y)
    np.testing.assert_allclose((plant.object_pose.x, plant.object_pose.y), want, atol=1e-12)


def test_sliding_finger_may_drive_and_the_holding_one_follows():
    hand = _slide_hand(driver=Finger.RIGHT)  # flat on left, right position-controlled
    plant = hand.plant
    tl0, tr0 = plant.finger_angles
    _drive(hand, "right", tr0 - 0.03)
    state = plant.state
    assert plant.finger_angles[1] == pytest.approx(tr0 - 0.03, abs=1e-6)
    assert state.d_left == START.d_left
    np.testing.assert_allclose(plant.finger_angles, SQUARE.finger_angles(state), atol=1e-12)
    assert hand.bus.read_positions()["left"] == pytest.approx(plant.finger_angles[0])


def test_switching_the_holding_finger_keeps_its_contact():
    hand = _slide_hand()
    plant = hand.plant
    _drive(hand, "left", plant.finger_angles[0] - 0.04)
    before = plant.state
    board = hand.friction_board
    board.set_friction(Finger.RIGHT, Friction.HIGH)
    board.set_friction(Finger.LEFT, Friction.LOW)
    hand.bus.set_operating_mode("left", OperatingMode.CURRENT)
    hand.bus.set_operating_mode("right", OperatingMode.CURRENT_BASED_POSITION)
    hand.step(0.01)
    assert plant.flat_on is Finger.RIGHT
    assert plant.state.d_right == pytest.approx(before.d_right, abs=1e-12)
    _drive(hand, "right", plant.finger_angles[1] + 0.04)
    after = plant.state
    assert after.d_right == pytest.approx(before.d_right, abs=1e-12)
    np.testing.assert_allclose(plant.finger_angles, SQUARE.finger_angles(after, "right"))


def _turn_hand(start, imp=NONE):
    hand = _slide_hand(start=start, imp=imp)
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)
    return hand


def test_clockwise_turn_is_the_four_bar_and_ends_where_rotate_says():
    start = _turnable(SQUARE, "cw")
    end = rotate(SQUARE, start, "cw")
    hand = _turn_hand(start)
    plant = hand.plant
    th_end = SQUARE.finger_angles(end)
    tl0 = plant.finger_angles[0]
    seen = []
    for frac in np.linspace(0.0, 1.0, 41)[1:]:
        _drive(hand, "left", tl0 + frac * (th_end[0] - tl0), 0.05)
        if plant.turning is not None:
            seen.append((plant.turning, *plant.finger_angles))
    assert len(seen) > 20  # continuous motion through the turn
    ext = SQUARE.faces.exterior_at_p1[start.face]
    prog = np.array([s[0] for s in seen])
    assert np.all(np.diff(prog) > 0.0) and 0.0 < prog[0] < prog[-1] < ext
    tl, tr, _ = sweep_angles(SQUARE, start.d_left, start.d_right, start.face, prog / ext)
    np.testing.assert_allclose(tl, [s[1] for s in seen], atol=1e-9)
    np.testing.assert_allclose(tr, [s[2] for s in seen], atol=1e-9)
    hand.step(1.0)
    assert plant.turning is None
    _same_state(plant.state, end)
    np.testing.assert_allclose(plant.finger_angles, th_end, atol=1e-12)
    assert plant.object_pose.distance_to(SQUARE.pose(end)) < 1e-12
    read = hand.bus.read_positions()
    assert (read["left"], read["right"]) == pytest.approx(th_end, abs=1e-6)


def test_counter_clockwise_turn_ends_where_rotate_says():
    start = _turnable(SQUARE, "ccw")
    end = rotate(SQUARE, start, "ccw")
    hand = _turn_hand(start)
    plant = hand.plant
    th_end = SQUARE.finger_angles(end)
    tl0 = plant.finger_angles[0]
    progress = []
    for frac in np.linspace(0.0, 1.0, 41)[1:]:
        _drive(hand, "left", tl0 + frac * (th_end[0] - tl0), 0.05)
        progress.append(plant.turning)
    hand.step(1.0)
    inside = [p for p in progress if p is not None]
    assert len(inside) > 20 and all(p < 0.0 for p in inside)
    assert plant.turning is None
    _same_state(plant.state, end)
    np.testing.assert_allclose(plant.finger_angles, th_end, atol=1e-12)


def test_lost_grasp_raises_with_a_reason_and_the_plant_stops():
    hand = _slide_hand()
    plant = hand.plant
    with pytest.raises(GraspLostError, match="leave the right pad"):
        _drive(hand, "left", plant.finger_angles[0] - 0.6, 2.0)
    assert "right pad" in plant.lost
    state, angles = plant.state, plant.finger_angles
    lo, hi = SQUARE.hand.contact_range
    assert lo <= state.d_right <= hi  # the last possible state, never an impossible one
    with pytest.raises(GraspLostError, match="cannot go on"):
        hand.step(0.01)
    assert plant.finger_angles == angles


def test_grasp_lost_past_a_finger_limit():
    hand = _slide_hand(driver=Finger.RIGHT)  # the left (holding) finger must follow
    plant = hand.plant
    with pytest.raises(GraspLostError) as info:
        _drive(hand, "right", plant.finger_angles[1] + 0.8, 2.0)
    assert "limit" in str(info.value) or "reach" in str(info.value) or "pad" in str(info.value)
    assert plant.lost is not None


def test_a_blocked_finger_reads_zero_velocity():
    hand = vf_sim_hand(SQUARE, START, imperfections=NONE)
    bus = hand.bus
    bus.set_operating_mode("right", OperatingMode.CURRENT)
    bus.write_goal_currents({"right": 1.0})  # pushes into the object, nothing drives
    bus.set_torque(True, ["right"])
    before = bus.read_positions()
    hand.step(0.2)
    assert bus.true_state("right")["velocity"] == 0.0
    assert bus.read_velocities()["right"] == 0.0
    assert bus.read_positions() == before


def test_plant_checks_what_it_is_given():
    with pytest.raises(ConfigurationError):
        VFPlant("square", START)
    with pytest.raises(ConfigurationError, match="cannot start"):
        VFPlant(SQUARE, FingerSpaceState(0.2, 0.2, 0))
    plant = VFPlant(SQUARE, START, imperfections=NONE)
    act = ActuatorState(0.0, {"a": 0.0}, {}, {}, {}, friction=FrictionMode.ROTATE)
    with pytest.raises(ConfigurationError, match="servo"):
        plant.step(0.01, act)
    act = ActuatorState(0.0, plant.initial_positions, {}, {}, {})
    with pytest.raises(ConfigurationError, match="friction"):
        plant.step(0.01, act)


def test_vf_sim_hand_servos_read_angles_plus_offsets_and_stop_at_the_limits():
    imp = VFImperfections(calibration_offsets=(0.01, -0.02))
    hand = vf_sim_hand(SQUARE, START, imperfections=imp, seed=3)
    plant = hand.plant
    read = hand.bus.read_positions()
    tl, tr = plant.finger_angles
    assert read["left"] == pytest.approx(tl + 0.01)
    assert read["right"] == pytest.approx(tr - 0.02)
    lim_l, lim_r = SQUARE.hand.theta_left_limits, SQUARE.hand.theta_right_limits
    assert hand.bus.motor("left").max_position == pytest.approx(lim_l[1] + 0.01)
    assert hand.bus.motor("right").min_position == pytest.approx(lim_r[0] - 0.02)
    assert hand.hand_state(require_pose=False).friction == FrictionMode.SLIDE_ON_RIGHT
    assert isinstance(hand.true_pose, Pose2D)
