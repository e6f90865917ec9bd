"""The VF hand plant: the kinematics' model under VFImperfections.none(), the
imperfections one by one, lost grasps, and the seam."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, GraspLostError, StaleFeedbackError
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
    _same_state(plant.state, START)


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
    assert lo - 0.002 <= state.d_right <= hi + 0.002  # the last possible state (pads end 2 mm out)
    with pytest.raises(GraspLostError, match="cannot go on"):
        plant.step(0.01, hand.actuators())  # the plant refuses to go on
    assert plant.finger_angles == angles
    # the hand keeps its devices running without the object, so a controller can stop
    assert isinstance(hand.lost, GraspLostError) and plant.lost in str(hand.lost)
    hand.step(0.5)
    hand.bus.set_torque(False)
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest(max_age=0.2)  # the camera sees no object any more


@pytest.mark.parametrize("pad_end", [None, 0.135, 0.15])
def test_the_object_leaves_a_pad_at_its_end(pad_end):
    """Sliding up the right pad: lost 2 mm past the contact range by default, at
    ``pad_end`` when the hand gives one, and never before."""
    grasp = VFGrasp(VFHand(pad_end=pad_end), Polygon.square(0.02))
    end = SQUARE.hand.contact_range[1] + 0.002 if pad_end is None else pad_end
    hand = _slide_hand(grasp, FingerSpaceState(0.11, 0.11, 0))
    plant, highest = hand.plant, 0.0
    try:
        for _ in range(60):  # the left finger holds and opens: the object climbs the right pad
            _drive(hand, "left", min(plant.finger_angles[0] + 0.02, 2.48), 0.3)
            highest = max(highest, plant.state.d_right)
    except GraspLostError as e:
        assert pad_end != 0.15
        assert f"{end * 1000:.0f}] mm" in str(e) and "right pad" in str(e)
        assert end - 0.002 < highest <= end
    else:  # 15 cm pads: the left finger's limit comes first, the object still held
        assert pad_end == 0.15 and plant.lost is None
        assert 0.145 < highest <= 0.15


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
    assert hand.bus.motor("left").position_limits[1] == pytest.approx(lim_l[1] + 0.01)
    assert hand.bus.motor("right").position_limits[0] == pytest.approx(lim_r[0] - 0.02)
    assert hand.hand_state(require_pose=False).friction == FrictionMode.SLIDE_ON_RIGHT
    assert isinstance(hand.true_pose, Pose2D)


# ---- the hand-level imperfections ------------------------------------------------------
def test_surface_switch_takes_the_documented_time():
    hand = vf_sim_hand(SQUARE, START, imperfections=VFImperfections(), seed=0)
    t0 = hand.clock()
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)
    assert hand.clock() - t0 == pytest.approx(0.5)
    hand = vf_sim_hand(SQUARE, START, imperfections=NONE, seed=0)
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)
    assert hand.clock() == 0.0


def _camera_errors(imp, seed, n=300):
    hand = vf_sim_hand(SQUARE, START, imperfections=imp, seed=seed)
    hand.step(0.1)  # the first frame arrives after the latency
    errs, stamps = [], []
    for _ in range(n):
        hand.step(1.0 / imp.camera_fps)
        seen = hand.pose_source.latest()
        truth = hand.true_pose  # the object does not move: latency shows in stamps only
        errs.append((seen.pose.x - truth.x, seen.pose.y - truth.y, seen.pose.theta - truth.theta))
        stamps.append(hand.clock() - seen.stamp)
    return np.array(errs), np.array(stamps)


def test_camera_noise_has_the_documented_spread_and_is_seeded():
    imp = VFImperfections()
    errs, _ = _camera_errors(imp, seed=5)
    np.testing.assert_allclose(errs.std(axis=0), imp.camera_noise, rtol=0.15)
    again, _ = _camera_errors(imp, seed=5)
    np.testing.assert_array_equal(errs, again)
    other, _ = _camera_errors(imp, seed=6)
    assert not np.array_equal(errs, other)
    clean, _ = _camera_errors(NONE, seed=5)
    assert np.all(clean == 0.0)


def test_camera_latency_ages_every_frame_by_at_least_the_latency():
    imp = VFImperfections()
    _, ages = _camera_errors(imp, seed=1, n=60)
    period = 1.0 / imp.camera_fps
    assert np.all(ages >= imp.camera_latency - 1e-9)
    assert np.all(ages <= imp.camera_latency + period + 1e-9)
    _, ages = _camera_errors(NONE, seed=1, n=60)
    assert np.all(ages <= 1.0 / NONE.camera_fps + 1e-9)


def test_calibration_offsets_make_the_model_misplace_the_object():
    base = vf_sim_hand(SQUARE, START, imperfections=NONE, seed=0)
    imp = replace(NONE, calibration_offsets=(math.radians(0.1), 0.0))
    hand = vf_sim_hand(SQUARE, START, imperfections=imp, seed=0)
    assert hand.true_pose == base.true_pose  # the same object ...
    read = hand.bus.read_positions()
    assert read["left"] - hand.plant.finger_angles[0] == pytest.approx(math.radians(0.1))
    # ... which the model, told the readings, puts millimetres away (REFERENCE.md sec. 1:
    # 1.6-4.7 mm of position per 0.1 deg of finger angle)
    model = _model_pose_from_angles(SQUARE, read["left"], read["right"], START.face)
    assert 1e-3 < model.distance_to(hand.true_pose) < 8e-3
    exact = _model_pose_from_angles(SQUARE, *base.plant.finger_angles, START.face)
    assert exact.distance_to(base.true_pose) < 1e-9


def _model_pose_from_angles(grasp, th_l, th_r, face):
    """The kinematics' pose for finger angles (flat on the left): the closure is linear in
    ``d_L`` once both angles are known (corner ``V`` on the right pad)."""
    f, h = grasp.faces, grasp.hand
    w, fw = h.palm_width, h.pad_thickness
    ul = np.array([math.cos(th_l), math.sin(th_l)])
    nl = np.array([math.sin(th_l), -math.cos(th_l)])
    mr = np.array([-math.sin(th_r), math.cos(th_r)])
    j = np.array([w, 0.0])
    rest = f.t_v[face] * ul + (fw + f.n_v[face]) * nl - j
    d_left = (fw - rest @ mr) / (ul @ mr)
    s, a = d_left + f.b_left[face], fw + f.a_left[face]
    x = s * math.cos(th_l) + a * math.sin(th_l)
    y = s * math.sin(th_l) - a * math.cos(th_l)
    return Pose2D(x, y, th_l + f.alpha[face])


def test_servo_speed_limit_bounds_the_fingers():
    imp = replace(NONE, servo_max_speed=0.5)
    hand = _slide_hand(imp=imp)
    tl0 = hand.plant.finger_angles[0]
    hand.bus.write_goal_positions({"left": tl0 - 0.3})
    hand.step(0.2)
    moved = tl0 - hand.plant.finger_angles[0]
    assert moved == pytest.approx(0.5 * 0.2, rel=0.02)
    assert abs(hand.bus.read_velocities()["left"]) <= 0.5 + 1e-9


# ---- the plant's imperfections -----------------------------------------------------------
def _slide_left_by(imp, seed, dtheta=-0.06, start=START):
    hand = _slide_hand(start=start, imp=imp, seed=seed)
    plant = hand.plant
    before = plant.state
    _drive(hand, "left", plant.finger_angles[0] + dtheta)
    return before, plant.state, plant


def test_slip_creeps_the_sticking_contact_against_the_slide():
    imp = replace(NONE, slip_fraction=0.05)
    before, after, _ = _slide_left_by(imp, seed=0)
    slide = after.d_right - before.d_right
    assert abs(slide) > 2e-3
    # the creep is 5 % of the slide, against it (to first order: the creep itself
    # changes the slide a little)
    assert after.d_left - before.d_left == pytest.approx(-0.05 * slide, rel=0.1)
    _, clean, _ = _slide_left_by(NONE, seed=0)
    assert clean.d_left == before.d_left


def test_slip_noise_has_the_documented_spread_and_is_seeded():
    imp = replace(NONE, slip_noise=0.0004)
    creeps, slides = [], []
    for seed in range(40):
        before, after, _ = _slide_left_by(imp, seed=seed)
        creeps.append(after.d_left - before.d_left)
        slides.append(abs(after.d_right - before.d_right))
    want = 0.0004 * math.sqrt(np.mean(slides) / 0.01)  # std over the slide, random walk
    assert np.std(creeps) == pytest.approx(want, rel=0.35)
    assert abs(np.mean(creeps)) < 3 * want / math.sqrt(40)
    again = [_slide_left_by(imp, seed=s)[1].d_left for s in (3, 3)]
    assert again[0] == again[1] != _slide_left_by(imp, seed=4)[1].d_left


def test_tracking_error_deflects_the_driver_outward_unseen_by_its_servo():
    imp = replace(NONE, tracking_error=math.radians(0.1))
    hand = _slide_hand(imp=imp)  # the right finger pushes in current mode
    plant = hand.plant
    _drive(hand, "left", plant.finger_angles[0] - 0.02)
    read = hand.bus.read_positions()
    assert plant.finger_angles[0] - read["left"] == pytest.approx(math.radians(0.1))
    model = _model_pose_from_angles(SQUARE, read["left"], read["right"], 0)
    assert 1e-3 < model.distance_to(hand.true_pose) < 8e-3  # 1.6-4.7 mm per 0.1 deg
    # the right finger driving, the left pushing: the right is deflected to smaller angles
    hand = _slide_hand(imp=imp, driver=Finger.RIGHT)
    _drive(hand, "right", hand.plant.finger_angles[1] - 0.02)
    read = hand.bus.read_positions()
    assert read["right"] - hand.plant.finger_angles[1] == pytest.approx(math.radians(0.1))
    # no push, no deflection
    hand = vf_sim_hand(SQUARE, START, imperfections=imp)
    hand.bus.set_torque(True)
    _drive(hand, "left", hand.plant.finger_angles[0] - 0.02)
    assert hand.plant.finger_angles[0] == pytest.approx(hand.bus.read_positions()["left"])


def _clearances(plant):
    """Smallest distance of the true object's corners outside each pad, m."""
    g, pose = plant.grasp, plant.object_pose
    w, fw = g.hand.palm_width, g.hand.pad_thickness
    tl, tr = plant.finger_angles
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    v = g.polygon.vertices @ np.array([[c, s], [-s, c]]) + [pose.x, pose.y]
    left = v @ np.array([math.sin(tl), -math.cos(tl)]) - fw
    right = (v - [w, 0.0]) @ np.array([-math.sin(tr), math.cos(tr)]) - fw
    return left.min(), right.min()


def _corner_figures(grasp, step=0.002):
    """Over the workspace (face 0 flat on the left): how far the model, told the true
    finger angles, puts the object from where the physical contact holds it."""
    lo, hi = grasp.hand.contact_range
    imp = replace(NONE, corner_contact=True)
    rows = []
    for a in np.arange(lo, hi + 1e-9, step):
        for b in np.arange(lo, hi + 1e-9, step):
            start = FingerSpaceState(float(a), float(b), 0)
            if not grasp.is_feasible(start):
                continue
            plant = VFPlant(grasp, start, imperfections=imp)
            tl, tr = plant.finger_angles
            if abs(math.sin(tl - tr)) < 0.02:
                continue  # near-parallel fingers: the model's inverse is singular
            model = _model_pose_from_angles(grasp, tl, tr, 0)
            rows.append(
                (
                    a,
                    b,
                    model.distance_to(plant.object_pose),
                    min(_clearances(plant)),
                    -float(grasp.clearance(a, b, 0)),
                )
            )
    return np.array(rows)


@pytest.mark.parametrize("side", [0.02, 0.025], ids=["2cm", "2.5cm"])
def test_corner_contact_moves_the_object_about_a_face_length_from_the_model(side, capsys):
    grasp = VFGrasp(VFHand(), Polygon.square(side))
    r = _corner_figures(grasp)
    disp, clear, penetration = r[:, 2], r[:, 3], r[:, 4]
    moved = disp > 1e-6
    near = np.abs(r[:, 1] - r[:, 0]) < 0.03
    with capsys.disabled():
        print(
            f"\n[corner contact, {side * 100:g} cm square] {len(r)} states: the model, told the "
            f"finger angles, misplaces the object in {moved.mean():.0%} of them "
            f"({moved[near].mean():.0%} where |d_R - d_L| < 3 cm) by "
            f"{np.percentile(disp[moved], 5) * 1e3:.1f}-{np.percentile(disp[moved], 95) * 1e3:.1f}"
            f" mm (5-95 %), max {disp.max() * 1e3:.1f} mm [physics model of the lab's hand: "
            f"15-27 mm]; the model's far upper corner sits up to {penetration.max() * 1e3:.2f} mm "
            f"inside the pad [about 3 mm]"
        )
    assert np.all(clear > -1e-9)  # the physical contact: no corner inside a pad
    assert penetration.max() > 1e-3  # ... where the model has one up to millimetres deep
    assert moved.mean() > 0.5  # most of the workspace
    # "by up to about a face length" (15-27 mm for the 2 cm square, REFERENCE.md sec. 1)
    assert 0.7 * side < np.median(disp[moved]) < 1.4 * side
    assert np.all(disp[penetration > 1e-6] > 1e-3)  # wherever the model penetrates


def test_corner_contact_keeps_the_object_out_of_the_pads_while_it_slides(rng):
    imp = replace(NONE, corner_contact=True)
    hand = _slide_hand(imp=imp)
    plant = hand.plant
    for _ in range(12):
        _drive(hand, "left", plant.finger_angles[0] + rng.uniform(-0.03, 0.03), 0.3)
        assert min(_clearances(plant)) > -1e-9
    assert plant.state.d_left == START.d_left  # still sticking to the left finger


def test_corner_contact_turn_ends_flat_on_the_next_face():
    start = _turnable(SQUARE, "cw")
    end = rotate(SQUARE, start, "cw")
    hand = _turn_hand(start, imp=replace(NONE, corner_contact=True))
    plant = hand.plant
    tl0, tl_end = plant.finger_angles[0], SQUARE.finger_angles(end)[0]
    seen = []
    for frac in np.linspace(0.0, 1.2, 241)[1:]:  # on until the next face lies flat
        _drive(hand, "left", tl0 + frac * (tl_end - tl0), 0.02)
        seen.append(plant.turning)
        if plant.state.face != start.face:
            break
        assert min(_clearances(plant)) > -1e-6  # through the turn: no corner in a pad
    assert sum(p is not None for p in seen) > 20  # a continuous turn ...
    # ... onto the next face (the driver goes on: the next turn may have begun)
    assert plant.state.face == end.face
    assert plant.state.d_left == pytest.approx(end.d_left, abs=1e-9)  # the pinned corner


def _tip_rule(plant, slide_sign):
    """The sliding pad's force line (tilted by the friction angle against the slide) meets
    the left pad below P0 (-1), above P1 (+1) or on the face (0): vectors in the hand frame."""
    g = plant.grasp
    k = plant.state.face
    mu = plant.imperfections.low_friction
    tl, tr = plant.finger_angles
    pose = plant.object_pose
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    rot = np.array([[c, -s], [s, c]])
    verts = g.polygon.vertices @ rot.T + [pose.x, pose.y]
    contact = verts[plant.touching[0]]
    u_r, m_r = np.array([math.cos(tr), math.sin(tr)]), np.array([-math.sin(tr), math.cos(tr)])
    force = m_r - slide_sign * mu * u_r
    u_l, n_l = np.array([math.cos(tl), math.sin(tl)]), np.array([math.sin(tl), -math.cos(tl)])
    fw = g.hand.pad_thickness
    t = (fw - contact @ n_l) / (force @ n_l)
    hit = (contact + t * force) @ u_l
    p0, p1 = verts[(k + 1) % g.n_faces] @ u_l, verts[k] @ u_l
    return -1 if hit < p0 else (1 if hit > p1 else 0)


@pytest.mark.parametrize("corner", [False, True], ids=["model-contact", "corner-contact"])
@pytest.mark.parametrize(
    "start", [FingerSpaceState(0.09, 0.09, 0), FingerSpaceState(0.08, 0.11, 0)], ids=str
)
@pytest.mark.parametrize("dtheta", [-0.03, 0.03], ids=["cw", "ccw"])
def test_tipping_follows_the_force_rule(corner, start, dtheta):
    tip = math.radians(3.5)
    imp = replace(NONE, tip_angle=tip, corner_contact=corner)
    hand = _slide_hand(start=start, imp=imp)
    plant = hand.plant
    # the rule, on the flat object, for the slide the driver is about to make
    probe = _slide_hand(start=start, imp=replace(imp, tip_angle=0.0))
    _drive(probe, "left", probe.plant.finger_angles[0] + 0.1 * dtheta, 0.05)
    sign = 1 if probe.plant.state.d_right > start.d_right else -1
    rule = _tip_rule(probe.plant, sign)
    _drive(hand, "left", plant.finger_angles[0] + dtheta, 0.5)
    want = {-1: -tip, 0: 0.0, 1: tip}[rule]
    assert plant.tilt == pytest.approx(want)
    if rule != 0:  # tipped: the object lies a few degrees off the flat pose
        base = _slide_hand(start=start, imp=replace(imp, tip_angle=0.0))
        _drive(base, "left", base.plant.finger_angles[0] + dtheta, 0.5)
        dth = plant.object_pose.theta - base.plant.object_pose.theta
        assert abs(dth) == pytest.approx(tip, abs=1e-6)
        if corner:  # tipped onto a corner, still outside both pads
            assert min(_clearances(plant)) > -1e-9


def test_tipping_happens_somewhere_and_settles_back():
    imp = replace(NONE, tip_angle=math.radians(3.5))
    hand = _slide_hand(imp=imp)  # lab contact, converging fingers: V pushes below P0
    plant = hand.plant
    _drive(hand, "left", plant.finger_angles[0] - 0.03, 0.5)
    assert plant.tilt == pytest.approx(-math.radians(3.5))
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)  # both pads grip
    hand.bus.write_goal_positions({"left": plant.finger_angles[0] - 0.01})
    hand.step(0.3)
    assert plant.tilt == 0.0


def _random_session(seed, n=30):
    """Random slides, switches and turns under the default imperfections, through the
    hand's interfaces; returns the true poses (or the loss) and checks every step."""
    rng = np.random.default_rng(seed)
    hand = vf_sim_hand(SQUARE, START, seed=seed)
    bus, board, plant = hand.bus, hand.friction_board, hand.plant
    bus.set_torque(True)
    poses = []
    try:
        for _ in range(n):
            mode = [FrictionMode.SLIDE_ON_RIGHT, FrictionMode.SLIDE_ON_LEFT, FrictionMode.ROTATE][
                rng.integers(3)
            ]
            board.set_friction(Finger.LEFT, mode.left)
            board.set_friction(Finger.RIGHT, mode.right)
            driver = Finger.LEFT if rng.random() < 0.5 else Finger.RIGHT
            bus.set_operating_mode(driver.other.value, OperatingMode.CURRENT)
            bus.write_goal_currents({driver.other.value: 0.48})
            bus.set_operating_mode(driver.value, OperatingMode.CURRENT_BASED_POSITION)
            now = bus.read_positions()[driver.value]
            motor = bus.motor(driver.value)
            goal = float(np.clip(now + rng.uniform(-0.08, 0.08), *motor.position_limits))
            bus.write_goal_positions({driver.value: goal})
            hand.step(0.3)
            tl, tr = plant.finger_angles
            lim = SQUARE.hand
            assert lim.theta_left_limits[0] - 1e-9 <= tl <= lim.theta_left_limits[1] + 1e-9
            assert lim.theta_right_limits[0] - 1e-9 <= tr <= lim.theta_right_limits[1] + 1e-9
            assert min(_clearances(plant)) > -1e-6
            poses.append(plant.object_pose.as_array())
    except GraspLostError as err:
        assert plant.lost is not None and plant.lost in str(err)
        assert hand.lost is err
        with pytest.raises(GraspLostError):
            plant.step(0.01, hand.actuators())
        poses.append(str(err))
    return poses


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_sessions_stay_physical_and_are_reproducible(seed):
    first = _random_session(seed)
    again = _random_session(seed)
    assert len(first) == len(again)
    for a, b in zip(first, again, strict=True):
        if isinstance(a, str):
            assert a == b
        else:
            np.testing.assert_array_equal(a, b)


SHAPES = [
    Polygon.square(0.025),
    Polygon.rectangle(0.02, 0.03),
    Polygon.rectangle(0.03, 0.02),
    Polygon.hexagon(0.012),
    Polygon.regular(5, 0.014),
]


@pytest.mark.parametrize("poly", SHAPES, ids=lambda p: p.name)
@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_every_shape_turns_where_rotate_says_and_slides_on_the_closure(poly, direction):
    grasp = VFGrasp(VFHand(), poly)
    start = _turnable(grasp, direction)
    end = rotate(grasp, start, direction)
    hand = _slide_hand(grasp, start)
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)
    plant = hand.plant
    tl0, tl_end = plant.finger_angles[0], grasp.finger_angles(end)[0]
    for frac in np.linspace(0.0, 1.0, 21)[1:]:
        _drive(hand, "left", tl0 + frac * (tl_end - tl0), 0.05)
    hand.step(1.0)
    # the end state's closure may stop the linkage a fraction of a degree short of the
    # next face (the model's snap); switching to a slide lays the object flat on it
    assert plant.turning is None or abs(plant.turning) > 0.9 * abs(
        grasp.faces.exterior_at_p1[start.face if direction == "cw" else end.face]
    )
    hand.friction_board.set_friction(Finger.RIGHT, Friction.LOW)
    hand.step(0.01)
    assert plant.turning is None
    _same_state(plant.state, end, tol=1e-9)
    np.testing.assert_allclose(plant.finger_angles, grasp.finger_angles(end), atol=1e-9)
    # then a slide on the right finger, on the closure of the true grasp
    _drive(hand, "left", plant.finger_angles[0] + 0.02, 0.5)
    state = plant.state
    assert state.d_left == pytest.approx(end.d_left, abs=1e-12)
    np.testing.assert_allclose(plant.finger_angles, grasp.finger_angles(state), atol=1e-12)
    assert plant.object_pose.distance_to(grasp.pose(state)) < 1e-12


@pytest.mark.parametrize("poly", SHAPES, ids=lambda p: p.name)
def test_every_shape_keeps_its_corners_out_of_the_pads_under_the_defaults(poly, rng):
    grasp = VFGrasp(VFHand(), poly)
    start = _turnable(grasp, "cw")
    hand = _slide_hand(grasp, start, imp=VFImperfections(), seed=7)
    plant = hand.plant
    board = hand.friction_board
    for k in range(16):
        if k % 4 == 3:
            board.set_friction(Finger.RIGHT, Friction.HIGH)
        elif k % 4 == 0:
            board.set_friction(Finger.RIGHT, Friction.LOW)
        try:
            _drive(hand, "left", plant.finger_angles[0] + rng.uniform(-0.04, 0.04), 0.3)
        except GraspLostError:
            assert plant.lost
            break
        assert min(_clearances(plant)) > -1e-6


def _open_loop_slides(imp, seed, sliding_drives):
    """Two slides executed open loop from the model (the finger angles of the model's
    closure at each target), as a feedforward controller would; the final pose error, m."""
    t1, t2 = FingerSpaceState(0.09, 0.11, 0), FingerSpaceState(0.11, 0.11, 0)
    hand = vf_sim_hand(SQUARE, START, imperfections=imp, seed=seed)
    bus, board = hand.bus, hand.friction_board
    for target, flat_on, sliding in ((t1, "left", "right"), (t2, "right", "left")):
        if flat_on == "right":
            board.set_friction(Finger.RIGHT, Friction.HIGH)
            board.set_friction(Finger.LEFT, Friction.LOW)
        driver = sliding if sliding_drives else flat_on
        other = "left" if driver == "right" else "right"
        bus.set_operating_mode(other, OperatingMode.CURRENT)
        bus.write_goal_currents({other: 0.48})
        bus.set_operating_mode(driver, OperatingMode.CURRENT_BASED_POSITION)
        bus.set_torque(True)
        th = SQUARE.finger_angles(target, flat_on)
        bus.write_goal_positions({driver: th[0] if driver == "left" else th[1]})
        hand.step(2.0)
    return hand.true_pose.distance_to(SQUARE.pose(t2, "right"))


_DEFAULTS = VFImperfections()


@pytest.mark.parametrize(
    "field",
    [
        "calibration_offsets",
        "tracking_error",
        "slip_fraction",
        "slip_noise",
        "corner_contact",
        "tip_angle",
    ],
)
def test_each_default_imperfection_makes_open_loop_execution_drift(field, capsys):
    imp = replace(NONE, **{field: getattr(_DEFAULTS, field)})
    errs = [_open_loop_slides(imp, seed, drives) for seed in (0, 1) for drives in (False, True)]
    with capsys.disabled():
        print(
            f"\n[open loop, two 2 cm slides] {field} alone: {np.round(np.array(errs) * 1e3, 2)} mm"
        )
    assert max(errs) > 5e-5  # each moves the object measurably off the model's path
    assert max(_open_loop_slides(NONE, 0, d) for d in (False, True)) < 1e-9


def test_the_default_imperfections_drift_by_millimetres_per_pair_of_slides(capsys):
    errs = [_open_loop_slides(_DEFAULTS, seed, drives) for seed in range(4) for drives in (0, 1)]
    with capsys.disabled():
        print(f"\n[open loop, two 2 cm slides] defaults: {np.round(np.array(errs) * 1e3, 2)} mm")
    assert min(errs) > 3e-4 and max(errs) < 1e-2


def test_imperfections_are_validated_and_described():
    assert set(VFImperfections().describe()) >= {
        "switch_delay",
        "camera_noise",
        "camera_latency",
        "calibration_offsets",
        "tracking_error",
        "slip_fraction",
        "slip_noise",
        "corner_contact",
        "tip_angle",
    }
    for bad in (
        {"slip_fraction": -0.1},
        {"camera_noise": (0.1, 0.1)},
        {"corner_contact": 1},
        {"tip_angle": math.radians(45.0)},
        {"camera_fps": 0.0},
        {"calibration_offsets": (0.0, float("nan"))},
    ):
        with pytest.raises(ConfigurationError):
            VFImperfections(**bad)
    hand = vf_sim_hand(SQUARE, START, imperfections=NONE, pose_period=0.1, max_substep=0.001)
    assert hand.pose_period == 0.1 and hand.max_substep == 0.001


def test_a_turn_driven_by_the_right_finger_ends_where_rotate_says():
    start = _turnable(SQUARE, "cw")
    end = rotate(SQUARE, start, "cw")
    hand = _slide_hand(start=start, driver=Finger.RIGHT)
    hand.friction_board.set_friction(Finger.RIGHT, Friction.HIGH)
    plant = hand.plant
    tr0, tr_end = plant.finger_angles[1], SQUARE.finger_angles(end)[1]
    turned = []
    for frac in np.linspace(0.0, 1.0, 21)[1:]:
        _drive(hand, "right", tr0 + frac * (tr_end - tr0), 0.05)
        turned.append(plant.turning)
    hand.step(1.0)
    hand.friction_board.set_friction(Finger.RIGHT, Friction.LOW)
    hand.step(0.01)
    assert sum(t is not None for t in turned) > 10
    _same_state(plant.state, end, tol=1e-9)
    np.testing.assert_allclose(plant.finger_angles, SQUARE.finger_angles(end), atol=1e-9)


def test_geometry_error_is_the_true_grasp():
    """The plant follows its own true grasp: told a 20 % larger object, the model's
    commands leave it millimetres off, and the true grasp's closure holds."""
    true = VFGrasp(VFHand(), Polygon.square(0.024))
    target = FingerSpaceState(0.09, 0.11, 0)
    hand = _slide_hand(true, START)
    _drive(hand, "left", SQUARE.finger_angles(target)[0], 2.0)
    plant = hand.plant
    np.testing.assert_allclose(plant.finger_angles, true.finger_angles(plant.state), atol=1e-12)
    off = hand.true_pose.distance_to(SQUARE.pose(target))
    assert 1e-3 < off < 1e-2


def _corners_in_finger_frames(plant):
    """The true object's corners in the left and the right finger's frame, m."""
    g, pose = plant.grasp, plant.object_pose
    w = g.hand.palm_width
    tl, tr = plant.finger_angles
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    v = g.polygon.vertices @ np.array([[c, s], [-s, c]]) + [pose.x, pose.y]
    left = v @ np.array([[math.cos(tl), -math.sin(tl)], [math.sin(tl), math.cos(tl)]])
    right = (v - [w, 0.0]) @ np.array([[math.cos(tr), -math.sin(tr)], [math.sin(tr), math.cos(tr)]])
    return left, right


def _turn_from_a_slide_on_the_left(imp, start=START):
    """Flat on the right finger after a slide on the left one, then {high, high} as the
    controller enters it: both fingers held, the left surface raised, the left finger
    position-controlled and the right one pushing."""
    hand = _slide_hand(start=start, flat_on=Finger.RIGHT, imp=imp)
    _drive(hand, "right", hand.plant.finger_angles[1] + 0.01, 0.3)
    bus = hand.bus
    here = bus.read_positions()
    bus.set_operating_mode("left", OperatingMode.POSITION)
    bus.write_goal_positions({"left": here["left"]})
    bus.set_operating_mode("right", OperatingMode.CURRENT)
    bus.write_goal_currents({"right": 0.48})
    hand.friction_board.set_friction(Finger.LEFT, Friction.HIGH)
    return hand, here["left"]


@pytest.mark.parametrize("corner", [False, True], ids=["lab-contact", "physical-contact"])
@pytest.mark.parametrize("dtheta", [-0.01, 0.01], ids=["closing", "opening"])
def test_high_high_after_a_slide_on_the_left_pins_the_object_at_both_contacts(corner, dtheta):
    """The plant bug the controller had to re-seat around: entering {high, high} with
    the object flat on the right finger, the plant used to lay it flat on the left one
    (moving the right contact to where the left one put it). Both pads grip, so it stays
    where it is, and a driven left finger turns it about its two contacts until a face
    lies flat on the left finger."""
    imp = replace(NONE, corner_contact=corner)
    # fingers 8 deg from parallel: the face on the left pad is furthest from lying flat
    hand, left0 = _turn_from_a_slide_on_the_left(imp, FingerSpaceState(0.07, 0.07, 0))
    plant = hand.plant
    assert plant.flat_on is Finger.RIGHT
    pose, angles = plant.object_pose, plant.finger_angles
    left, right = _corners_in_finger_frames(plant)
    fw = SQUARE.hand.pad_thickness
    on_left = np.flatnonzero(np.abs(left[:, 1] + fw) < 1e-9)  # corners on the left pad
    on_right = np.flatnonzero(np.abs(right[:, 1] - fw) < 1e-9)  # the face on the right pad
    assert len(on_left) == 1 and len(on_right) == 2
    hand.step(1.0)  # the surface has switched; nothing is driven
    assert plant.object_pose.distance_to(pose) < 1e-12
    assert plant.object_pose.theta == pytest.approx(pose.theta, abs=1e-12)
    assert plant.finger_angles == pytest.approx(angles, abs=1e-12)
    pinned = []
    for k in range(1, 21):
        _drive(hand, "left", left0 + dtheta * k / 20, 0.05)
        if plant.flat_on is not Finger.RIGHT:
            break  # a face lies flat on the left finger: the turn goes on from there
        if corner:  # (the lab's contact leaves a corner inside the left pad)
            assert min(_clearances(plant)) > -1e-9  # no corner inside a pad
        now_left, now_right = _corners_in_finger_frames(plant)
        # pinned at its left contact and one corner of its face on the right pad
        np.testing.assert_allclose(now_left[on_left], left[on_left], atol=1e-9)
        assert min(np.abs(now_right[on_right] - right[on_right]).max(axis=1)) < 1e-9
        pinned.append(abs(plant.object_pose.theta - pose.theta))
    if not corner and dtheta < 0.0:
        # the lab's contact leaves the face on the left pad 8 deg into it; closing the
        # left finger presses it in further, so it lies flat at once (it used to swing
        # on through the pad)
        assert pinned == [] and plant.flat_on is Finger.LEFT
        assert plant.object_pose.distance_to(pose) < 3e-3
        return
    assert len(pinned) >= 2 and max(pinned) > 1e-3  # it turned about them
    assert abs(plant.finger_angles[0] - angles[0]) > 1e-3  # driven by the left finger


def test_a_turn_entered_from_a_slide_on_the_left_goes_on_as_a_turn():
    """Pinned at its contacts, then flat on the left finger, the object turns on
    continuously: no jam, no jump, no corner inside a pad."""
    hand, left0 = _turn_from_a_slide_on_the_left(replace(NONE, corner_contact=True))
    plant = hand.plant
    hand.step(1.0)
    theta0, pose, held = plant.object_pose.theta, plant.object_pose, []
    for k in range(1, 41):
        _drive(hand, "left", left0 + 0.6 * k / 40, 0.05)
        assert min(_clearances(plant)) > -1e-6
        assert plant.object_pose.distance_to(pose) < 2e-3  # continuous motion
        pose = plant.object_pose
        held.append(plant.flat_on)
    assert held[0] is Finger.RIGHT and held[-1] is Finger.LEFT
    assert plant.lost is None and plant.turning is not None
    assert abs(plant.object_pose.theta - theta0) > 0.3  # it turned on


def test_high_high_with_parallel_fingers_turns_from_the_face_flat_on_both():
    """Parallel fingers (a face flat on each pad): the object lies flat on the left one
    too, so a turn in {high, high} goes on from there without a jump."""
    start = FingerSpaceState(0.07, 0.10, 0)
    tl, tr = SQUARE.finger_angles(start, Finger.RIGHT)
    assert tl == pytest.approx(tr, abs=1e-9)
    hand, left0 = _turn_from_a_slide_on_the_left(replace(NONE, corner_contact=True), start)
    plant = hand.plant
    hand.step(1.0)
    pose = plant.object_pose
    _drive(hand, "left", left0 + 0.004, 0.1)
    assert plant.flat_on is Finger.LEFT and plant.turning is not None
    assert plant.object_pose.distance_to(pose) < 1e-3
    assert min(_clearances(plant)) > -1e-9


def test_lab_contact_pinned_turn_never_swings_a_corner_through_the_left_pad():
    """The lab's contact leaves the face on the left pad tilted a fraction of a
    millimetre into it (here the 2.5 cm square flat on the right, fingers 0.6 deg from
    parallel). Closing the left finger in {high, high} turns that face further into the
    pad: it lies flat there at once, as the physical contact has it. The plant used to
    let the object swing a whole face length through the pad, lay the next face flat
    and jump 35 mm and 180 deg (the perfect hand then turned the object the wrong way
    in a planned clockwise turn)."""
    grasp = VFGrasp(VFHand(), Polygon.square(0.025))
    hand = vf_sim_hand(grasp, FingerSpaceState(0.078, 0.098, 0), imperfections=NONE,
                       flat_on=Finger.RIGHT)  # fmt: skip
    for finger in (Finger.RIGHT, Finger.LEFT):
        hand.friction_board.set_friction(finger, Friction.HIGH)
    bus, plant = hand.bus, hand.plant
    bus.set_operating_mode("right", OperatingMode.CURRENT)
    bus.write_goal_currents({"right": 0.48})
    bus.set_torque(True)
    hand.step(0.2)
    left0 = plant.finger_angles[0]
    assert min(_clearances(plant)) > -3e-4  # the lab's contact: a fraction of a mm inside
    pose = plant.object_pose
    for k in range(1, 191):
        _drive(hand, "left", left0 - math.radians(0.2) * k, 0.02)
        now = plant.object_pose
        assert now.distance_to(pose) < 2e-3  # continuous motion
        assert abs(math.remainder(now.theta - pose.theta, 2 * math.pi)) < 0.05
        # no corner swings through a pad (the lab's closure itself leaves one up to
        # about 3 mm inside, REFERENCE.md section 1)
        assert min(_clearances(plant)) > -4e-3
        pose = now
    assert plant.lost is None
