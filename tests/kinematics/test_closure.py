import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from ihmkit.errors import InfeasibleStateError
from ihmkit.kinematics import VFGrasp, VFHand
from ihmkit.state import FingerSpaceState, Pose2D

from .conftest import SHAPES, random_feasible

SIDES = ["left", "right"]


def _contact_corners(polygon, k):
    """Independent of ihmkit's face table: lower corner of face k and the far corner."""
    v = polygon.vertices
    n = len(v)
    p0, p1 = v[(k + 1) % n], v[k]
    ex = (p1 - p0) / np.linalg.norm(p1 - p0)
    inward = np.array([ex[1], -ex[0]])
    dist = (v - p0) @ inward
    along = (v - p0) @ ex
    cand = np.flatnonzero(dist > dist.max() - 1e-12)
    return p0, p1, v[cand[np.argmin(along[cand])]], ex


def _equations(grasp, dl, dr, k, flat_on):
    """The vector closure written out in world coordinates."""
    h = grasp.hand
    p0, _, vc, ex = _contact_corners(grasp.polygon, k)
    inward = np.array([ex[1], -ex[0]])
    t_v, n_v = (vc - p0) @ ex, (vc - p0) @ inward
    fw, w = h.pad_thickness, h.palm_width

    def eq(th):
        tl, tr = th
        ul, nl = np.array([math.cos(tl), math.sin(tl)]), np.array([math.sin(tl), -math.cos(tl)])
        ur, mr = np.array([math.cos(tr), math.sin(tr)]), np.array([-math.sin(tr), math.cos(tr)])
        if flat_on == "left":
            return (dl + t_v) * ul + (fw + n_v) * nl - (np.array([w, 0]) + dr * ur + fw * mr)
        # flat on the right: the far corner's face lies on the right pad, P0 on the left pad
        n = grasp.polygon.n_faces
        j = int(np.flatnonzero(np.all(grasp.polygon.vertices == vc, axis=1))[0])
        fx = grasp.polygon.vertices[(j + 1) % n] - vc
        fx /= np.linalg.norm(fx)
        fy = np.array([-fx[1], fx[0]])
        t_p, n_p = (p0 - vc) @ fx, (p0 - vc) @ fy
        return (np.array([w, 0]) + (dr + t_p) * ur + (fw + n_p) * mr) - (dl * ul + fw * nl)

    return eq


@pytest.mark.parametrize("flat_on", SIDES)
def test_closure_residual_on_10000_random_states(grasp, rng, flat_on):
    dl, dr, k = random_feasible(grasp, rng, 10_000, flat_on)
    assert len(dl) == 10_000
    c = grasp.solve(dl, dr, k, flat_on)
    assert c.feasible.all()
    res = grasp.residual(dl, dr, k, c.theta_left, c.theta_right, flat_on)
    assert res.max() < 1e-9


@pytest.mark.parametrize("flat_on", SIDES)
def test_closure_agrees_with_numeric_solve(grasp, rng, flat_on):
    dl, dr, k = random_feasible(grasp, rng, 300, flat_on)
    c = grasp.solve(dl, dr, k, flat_on)
    for i in range(len(dl)):
        eq = _equations(grasp, dl[i], dr[i], int(k[i]), flat_on)
        guess = [c.theta_left[i] + 0.05, c.theta_right[i] - 0.05]
        sol, info, ier, msg = fsolve(eq, guess, full_output=True, xtol=1e-13)
        assert ier == 1, msg
        np.testing.assert_allclose(sol, [c.theta_left[i], c.theta_right[i]], atol=1e-9)


@pytest.mark.parametrize("flat_on", SIDES)
def test_pose_puts_the_object_on_both_pads(grasp, rng, flat_on):
    """Independent geometry: place the body's vertices by the pose and measure."""
    dl, dr, k = random_feasible(grasp, rng, 200, flat_on)
    h = grasp.hand
    for i in range(len(dl)):
        s = FingerSpaceState(dl[i], dr[i], int(k[i]))
        tl, tr = grasp.finger_angles(s, flat_on)
        pose = grasp.pose(s, flat_on)
        rot = np.array(
            [
                [math.cos(pose.theta), -math.sin(pose.theta)],
                [math.sin(pose.theta), math.cos(pose.theta)],
            ]
        )
        p0, p1, vc, _ = _contact_corners(grasp.polygon, s.face)
        offset = np.array([pose.x, pose.y])

        def world(q, rot=rot, offset=offset):
            return rot @ q + offset

        ul, nl = np.array([math.cos(tl), math.sin(tl)]), np.array([math.sin(tl), -math.cos(tl)])
        ur, mr = np.array([math.cos(tr), math.sin(tr)]), np.array([-math.sin(tr), math.cos(tr)])
        jr = np.array([h.palm_width, 0.0])
        # left contact corner P0 at d_L on the left pad, right contact at d_R on the right pad
        np.testing.assert_allclose(world(p0), s.d_left * ul + h.pad_thickness * nl, atol=1e-12)
        np.testing.assert_allclose(
            world(vc), jr + s.d_right * ur + h.pad_thickness * mr, atol=1e-12
        )
        # no vertex inside either pad
        verts = np.array([world(q) for q in grasp.polygon.vertices])
        if flat_on == "left":
            np.testing.assert_allclose(world(p1) @ nl, h.pad_thickness, atol=1e-12)
            assert np.all(verts @ nl >= h.pad_thickness - 1e-12)
        else:
            assert np.all((verts - jr) @ mr >= h.pad_thickness - 1e-12)


def test_lab_model_lets_a_corner_into_the_other_pad_unless_asked(square_grasp):
    """The lab's start state: fingers close towards their tips, so the square's upper
    far corner lies inside the right pad; max_penetration=0 rejects it."""
    lab = FingerSpaceState(0.075, 0.075, 3)
    assert square_grasp.is_feasible(lab)
    assert square_grasp.clearance(0.075, 0.075, 3) < -1e-3
    strict = VFGrasp(VFHand(max_penetration=0.0), SHAPES["square"])
    with pytest.raises(InfeasibleStateError, match="inside the right pad"):
        strict.pose(lab)


@pytest.mark.parametrize("flat_on", SIDES)
def test_max_penetration_keeps_every_vertex_outside_both_pads(flat_on, rng):
    """Independent geometry: place each vertex by the pose and measure both pads."""
    for name in ("square", "hexagon", "pentagon-vertices"):
        g = VFGrasp(VFHand(max_penetration=0.0), SHAPES[name])
        h = g.hand
        dl, dr, k = random_feasible(g, rng, 200, flat_on)
        for i in range(len(dl)):
            s = FingerSpaceState(dl[i], dr[i], int(k[i]))
            tl, tr = g.finger_angles(s, flat_on)
            pose = g.pose(s, flat_on)
            c, si = math.cos(pose.theta), math.sin(pose.theta)
            verts = g.polygon.vertices @ np.array([[c, si], [-si, c]]) + [pose.x, pose.y]
            nl = np.array([math.sin(tl), -math.cos(tl)])
            mr = np.array([-math.sin(tr), math.cos(tr)])
            assert np.all(verts @ nl >= h.pad_thickness - 1e-9)
            assert np.all((verts - [h.palm_width, 0.0]) @ mr >= h.pad_thickness - 1e-9)


def test_pose_on_the_other_closure_branch_is_not_a_grasp(square_grasp):
    """The closure's second solution puts the contact corner below the palm line: the
    object sits on the left pad at the right distance, but the left finger angle is not
    the one the closure gives for that state."""
    s = FingerSpaceState(0.09, 0.1, 3)
    f, fw = square_grasp.faces, square_grasp.hand.pad_thickness
    tl, _ = square_grasp.finger_angles(s)
    offset = math.atan2(fw + f.n_v[3], s.d_left + f.t_v[3])
    th = -(tl - offset) + offset  # the law of cosines' other sign
    b, a = s.d_left + f.b_left[3], fw + f.a_left[3]
    pose = Pose2D(
        b * math.cos(th) + a * math.sin(th), b * math.sin(th) - a * math.cos(th), th + f.alpha[3]
    )
    with pytest.raises(InfeasibleStateError, match="not a grasp .* closure puts it at"):
        square_grasp.finger_state(pose)


@pytest.mark.parametrize("flat_on", SIDES)
def test_finger_space_pose_round_trip(grasp, rng, flat_on):
    dl, dr, k = random_feasible(grasp, rng, 500, flat_on)
    for i in range(len(dl)):
        s = FingerSpaceState(dl[i], dr[i], int(k[i]))
        pose = grasp.pose(s, flat_on)
        back = grasp.finger_state(pose, flat_on)
        assert back.face == s.face
        np.testing.assert_allclose([back.d_left, back.d_right], [s.d_left, s.d_right], atol=1e-12)
        again = grasp.pose(back, flat_on)
        np.testing.assert_allclose(again.as_array(), pose.as_array(), atol=1e-12)


@pytest.mark.parametrize("flat_on", SIDES)
def test_vectorised_and_scalar_solvers_agree(grasp, rng, flat_on):
    lo, hi = grasp.hand.contact_range
    dl, dr = rng.uniform(lo, hi, 2000), rng.uniform(lo, hi, 2000)
    k = rng.integers(0, grasp.n_faces, 2000)
    c = grasp.solve(dl, dr, k, flat_on)
    for i in range(2000):
        s = FingerSpaceState(dl[i], dr[i], int(k[i]))
        if c.solvable[i]:
            np.testing.assert_allclose(
                grasp.finger_angles(s, flat_on), [c.theta_left[i], c.theta_right[i]], atol=1e-13
            )
        else:
            with pytest.raises(InfeasibleStateError):
                grasp.finger_angles(s, flat_on)
        assert grasp.is_feasible(s, flat_on) == bool(c.feasible[i])


def test_a_131_by_131_lattice_is_one_call(square_grasp):
    lo, hi = square_grasp.hand.contact_range
    d = np.linspace(lo, hi, 131)
    dl, dr = np.meshgrid(d, d, indexing="ij")
    faces = np.arange(4)[:, None, None]
    c = square_grasp.solve(dl[None], dr[None], faces)
    assert c.theta_left.shape == (4, 131, 131)
    assert 0 < c.feasible.sum() < c.feasible.size
    th = square_grasp.finger_angles(FingerSpaceState(d[40], d[70], 2))
    np.testing.assert_allclose(th, [c.theta_left[2, 40, 70], c.theta_right[2, 40, 70]], atol=1e-14)


def test_square_angles_match_the_lab_geometry(square_grasp):
    """Hand-worked numbers: w_p=5, f_w=1, s=2 cm at d_L=d_R=7.5 cm."""
    r1, r2, w = math.hypot(7.5, 3.0), math.hypot(7.5, 1.0), 5.0
    phi = math.acos((r1**2 + w**2 - r2**2) / (2 * r1 * w))
    want_l = phi + math.atan2(3.0, 7.5)
    vx, vy = r1 * math.cos(phi), r1 * math.sin(phi)
    want_r = math.atan2(vy, vx - w) - math.atan2(1.0, 7.5)
    got = square_grasp.finger_angles(FingerSpaceState(0.075, 0.075, 3))
    np.testing.assert_allclose(got, [want_l, want_r], atol=1e-12)


def test_flat_on_right_mirrors_flat_on_left_for_a_square(square_grasp):
    s = FingerSpaceState(0.08, 0.095, 3)
    mirrored = FingerSpaceState(0.095, 0.08, 3)
    tl, tr = square_grasp.finger_angles(s, "left")
    ml, mr = square_grasp.finger_angles(mirrored, "right")
    np.testing.assert_allclose([ml, mr], [math.pi - tr, math.pi - tl], atol=1e-12)
    p, q = square_grasp.pose(s, "left"), square_grasp.pose(mirrored, "right")
    np.testing.assert_allclose([q.x, q.y], [0.05 - p.x, p.y], atol=1e-12)


@pytest.mark.parametrize(
    "state, match",
    [
        (FingerSpaceState(0.05, 0.08, 0), "d_left=0.05 m outside the contact range"),
        (FingerSpaceState(0.08, 0.2, 0), "d_right=0.2 m outside the contact range"),
        (FingerSpaceState(0.07, 0.12, 3), "theta_left=.* deg outside its limits"),
        (FingerSpaceState(0.08, 0.08, 7), "face must be an int in \\[0, 3\\]"),
    ],
)
def test_infeasible_state_asked_for_its_pose(square_grasp, state, match):
    with pytest.raises(InfeasibleStateError, match=match):
        square_grasp.pose(state)


def test_unsolvable_closure_is_named(square_grasp):
    hand = VFHand(contact_range=(0.01, 0.3))
    g = VFGrasp(hand, SHAPES["square"])
    with pytest.raises(InfeasibleStateError, match="do not meet across a palm"):
        g.pose(FingerSpaceState(0.02, 0.25, 0))


def test_pose_that_is_not_a_grasp(square_grasp):
    pose = square_grasp.pose(FingerSpaceState(0.08, 0.09, 1))
    from dataclasses import replace

    with pytest.raises(InfeasibleStateError, match="not a grasp"):
        square_grasp.finger_state(replace(pose, x=pose.x + 0.003))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"palm_width": 0.0},
        {"palm_width": -0.05},
        {"palm_width": float("nan")},
        {"pad_thickness": -0.001},
        {"contact_range": (0.13, 0.065)},
        {"contact_range": (0.0, 0.1)},
        {"contact_range": 0.1},
        {"theta_left_limits": (0.0, 4.0)},
    ],
)
def test_bad_hand_geometry(kwargs):
    from ihmkit.errors import ConfigurationError

    with pytest.raises(ConfigurationError):
        VFHand(**kwargs)


def test_nan_state_is_rejected():
    from ihmkit.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="d_left must be finite"):
        FingerSpaceState(float("nan"), 0.08, 0)
    with pytest.raises(ConfigurationError, match="d_right must be > 0"):
        FingerSpaceState(0.08, 0.0, 0)
