"""VF visual servoing math: measurement in finger space, both sliding Jacobians."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.kinematics import Polygon, VFGrasp, VFHand, sliding_jacobian
from ihmkit.servo import (
    choose_slide,
    face_tilt,
    measured_state,
    nearest_state,
    pad_contact,
    split_slides,
    track_slide,
)
from ihmkit.state import Finger, FingerSpaceState, Pose2D

SHAPES = {
    "square": Polygon.square(0.025),
    "rectangle": Polygon.rectangle(0.02, 0.03),
    "hexagon": Polygon.hexagon(0.015),
}


@pytest.fixture(params=sorted(SHAPES), ids=sorted(SHAPES))
def grasp(request):
    return VFGrasp(VFHand(), SHAPES[request.param])


def _feasible_states(grasp, rng, side, n=20):
    out = []
    while len(out) < n:
        s = FingerSpaceState(*rng.uniform(0.07, 0.125, 2), int(rng.integers(grasp.n_faces)))
        if grasp.is_feasible(s, side):
            out.append(s)
    return out


@pytest.mark.parametrize("side", [Finger.LEFT, Finger.RIGHT], ids=["flat_left", "flat_right"])
def test_measured_state_inverts_eq1_at_the_closure(grasp, rng, side):
    for s in _feasible_states(grasp, rng, side):
        tl, tr = grasp.finger_angles(s, side)
        got = measured_state(grasp, grasp.pose(s, side), tl, tr, side)
        assert got.face == s.face
        assert got.d_left == pytest.approx(s.d_left, abs=1e-9)
        assert got.d_right == pytest.approx(s.d_right, abs=1e-9)
        assert abs(face_tilt(grasp, grasp.pose(s, side), tl, tr, side)) < 1e-9


def test_measured_state_follows_the_pose_not_the_model(grasp):
    """A pose shifted along the holding finger moves d_L by the shift (projection)."""
    s = FingerSpaceState(0.09, 0.1, 0)
    tl, tr = grasp.finger_angles(s)
    p = grasp.pose(s)
    shift = 0.004
    moved = Pose2D(p.x + shift * math.cos(tl), p.y + shift * math.sin(tl), p.theta)
    got = measured_state(grasp, moved, tl, tr)
    assert got.d_left == pytest.approx(s.d_left + shift, abs=1e-9)


def test_measured_state_rejects_bad_input(grasp):
    with pytest.raises(InfeasibleStateError):
        measured_state(grasp, (0.0, 0.1, 0.0), 1.0, 1.0)
    with pytest.raises(InfeasibleStateError):
        measured_state(grasp, Pose2D(0.0, 0.1, 0.0), math.nan, 1.0)


def test_track_slide_is_the_least_squares_rate_of_eq2(rng):
    w = 0.05
    for _ in range(20):
        pose = Pose2D(*rng.uniform([-0.02, 0.07], [0.07, 0.12]), 0.3)
        target = np.array([pose.x, pose.y]) + rng.normal(0, 0.01, 2)
        for finger in Finger:
            st = track_slide(pose, target, finger, w, gain=0.5, max_rate=10.0)
            jac = sliding_jacobian(pose, finger, w)[:2]
            want = 0.5 * (target - [pose.x, pose.y])
            assert st.rate == pytest.approx(jac @ want / (jac @ jac))
            # the residual is orthogonal to J: no other rate gets closer to v*
            assert (want - st.velocity) @ jac == pytest.approx(0.0, abs=1e-12)
            fast = track_slide(pose, target, finger, w, gain=0.5, max_rate=1e-3)
            assert abs(fast.rate) <= 1e-3 + 1e-15
            slow = track_slide(pose, target, finger, w, gain=0.5, max_rate=1.0, min_rate=0.5)
            assert abs(slow.rate) >= 0.5


def test_choose_slide_takes_the_mode_closest_to_the_straight_line():
    pose = Pose2D(0.02, 0.1, 0.0)
    w = 0.05
    for finger in Finger:
        jac = sliding_jacobian(pose, finger, w)[:2]
        target = np.array([pose.x, pose.y]) + 0.01 * jac / np.hypot(*jac)
        st = choose_slide(pose, target, w, gain=0.5, max_rate=1.0)
        assert st.sliding_on is finger and st.alignment == pytest.approx(1.0)
    # hysteresis keeps the present mode when the other is only slightly better
    jr = sliding_jacobian(pose, Finger.RIGHT, w)[:2]
    jl = sliding_jacobian(pose, Finger.LEFT, w)[:2]
    mid = (0.55 * jr / np.hypot(*jr) + 0.45 * jl / np.hypot(*jl)) * 0.01 + [pose.x, pose.y]
    assert choose_slide(pose, mid, w, gain=0.5, max_rate=1.0).sliding_on is Finger.RIGHT
    kept = choose_slide(pose, mid, w, gain=0.5, max_rate=1.0, current=Finger.LEFT, hysteresis=0.2)
    assert kept.sliding_on is Finger.LEFT
    with pytest.raises(ConfigurationError):
        choose_slide(pose, mid, w, gain=0.5, max_rate=1.0, allowed=())


def test_split_slides_sums_to_the_error(rng):
    w = 0.05
    for _ in range(20):
        pose = Pose2D(*rng.uniform([-0.02, 0.07], [0.07, 0.12]), 0.0)
        target = np.array([pose.x, pose.y]) + rng.normal(0, 0.01, 2)
        shares = split_slides(pose, target, w)
        total = sum(sliding_jacobian(pose, f, w)[:2] * shares[f] for f in Finger)
        assert np.allclose(total, target - [pose.x, pose.y], atol=1e-12)


def test_split_choice_keeps_a_mode_until_its_share_is_done():
    pose, w = Pose2D(0.07, 0.09, 0.0), 0.05
    target = np.array([0.078, 0.097])  # radially outwards: both modes needed, nearly parallel
    shares = split_slides(pose, target, w)
    first = choose_slide(pose, target, w, gain=0.5, max_rate=1.0, split=True, keep_distance=1e-3)
    other = first.sliding_on.other
    jo = sliding_jacobian(pose, other, w)[:2]
    assert first.along == pytest.approx(
        abs(shares[first.sliding_on]) * np.hypot(*sliding_jacobian(pose, first.sliding_on, w)[:2])
    )
    kept = choose_slide(
        pose, target, w, gain=0.5, max_rate=1.0, split=True, keep_distance=1e-3, current=other
    )
    assert kept.sliding_on is other and kept.along == pytest.approx(
        abs(shares[other]) * np.hypot(*jo)
    )


def test_nearest_state_finds_the_grasp_of_a_pose(grasp):
    s = FingerSpaceState(0.095, 0.105, 1)
    if not grasp.is_feasible(s):
        pytest.skip("state infeasible for this shape")
    got, dist = nearest_state(grasp, grasp.pose(s))
    assert got.face == s.face and dist == pytest.approx(0.0, abs=1e-9)
    assert (got.d_left, got.d_right) == pytest.approx((s.d_left, s.d_right), abs=1e-12)
    bigger = VFGrasp(VFHand(), Polygon(grasp.polygon.vertices * 1.2))
    near, d2 = nearest_state(bigger, grasp.pose(s))
    assert near.face == s.face and d2 < 0.01


def test_pad_contact_is_the_far_corner_where_the_fingers_converge():
    """Where the fingers converge the model's closure puts the far upper corner inside the
    right pad (REFERENCE.md section 1): that corner touches, a face length above V."""
    grasp = VFGrasp(VFHand(), Polygon.square(0.02))
    s = FingerSpaceState(0.1, 0.1, 0)
    tl, tr = grasp.finger_angles(s)
    assert tr > tl  # converging
    got = pad_contact(grasp, grasp.pose(s), tr, Finger.RIGHT)
    assert 0.015 < got - s.d_right <= 0.02 + 1e-3
