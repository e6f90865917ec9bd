"""Visual servoing of a VF grasp: measurement in finger space and the sliding choice.

The VF paper's position-based visual servoing (Sec. 2, "Visual Servoing for WIHM"):
each tick, compute both sliding Jacobians (Eq. (2) and its mirror, via
:func:`ihmkit.kinematics.sliding_jacobian`), the object velocity each would give for
the straight-line velocity towards the goal, and choose the one closest to that
straight line. The chosen mode's holding-finger rate is the command.

Also here: turning what a controller measures (the camera's object pose and the finger
angles) into finger space with the model (:func:`measured_state`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.kinematics import VFGrasp, sliding_jacobian
from ihmkit.state import Finger, FingerSpaceState, FrictionMode, Pose2D, wrap_angle

__all__ = [
    "SlideStep",
    "measured_state",
    "nearest_state",
    "pad_contact",
    "face_tilt",
    "choose_slide",
    "split_slides",
    "track_slide",
    "slide_mode",
]

_MIN_D = 1e-6  # m: a contact measured behind its joint is clamped here (FingerSpaceState > 0)


def slide_mode(sliding_on: Finger) -> FrictionMode:
    """The friction mode that slides the object along ``sliding_on``."""
    return FrictionMode.SLIDE_ON_RIGHT if sliding_on is Finger.RIGHT else FrictionMode.SLIDE_ON_LEFT


@dataclass(frozen=True, slots=True)
class SlideStep:
    """One visual-servoing choice.

    Parameters
    ----------
    sliding_on : Finger
        The finger the object slides along (the other, high-friction one holds it).
    rate : float
        Holding finger's angle rate, rad/s (``thetadot_L`` sliding on the right,
        ``thetadot_R`` sliding on the left).
    velocity : ndarray, shape (2,)
        Object velocity this rate gives by Eq. (2) (or its mirror), m/s.
    alignment : float
        Cosine between ``velocity`` and the straight line to the target (1 is on it).
    along : float
        How far this mode can still bring the object towards the target, m: the
        error's component along the mode's velocity direction ``J / |J|``.
    """

    sliding_on: Finger
    rate: float
    velocity: np.ndarray
    alignment: float
    along: float = 0.0

    @property
    def mode(self) -> FrictionMode:
        return slide_mode(self.sliding_on)

    @property
    def holding(self) -> Finger:
        return self.sliding_on.other


def _face_of(
    grasp: VFGrasp, theta: float, finger_angle: float, flat_on: Finger
) -> tuple[int, float]:
    f = grasp.faces
    if flat_on is Finger.LEFT:
        rel = theta - finger_angle  # alpha[k] = theta - theta_L
        diffs = [abs(wrap_angle(rel - a)) for a in f.alpha]
        k = int(np.argmin(diffs))
        return k, wrap_angle(rel - f.alpha[k])
    rel = theta - finger_angle  # theta = theta_R - right_angle[k]
    diffs = [abs(wrap_angle(rel + a)) for a in f.right_angle]
    k = int(np.argmin(diffs))
    return k, wrap_angle(rel + f.right_angle[k])


def face_tilt(
    grasp: VFGrasp, pose: Pose2D, theta_left: float, theta_right: float, flat_on=Finger.LEFT
) -> float:
    """How far the object is turned off its nearest face on the holding finger, rad.

    Zero in the model; a few degrees when the object tips onto a corner, and up to half
    an exterior angle in the middle of a rotation.
    """
    flat_on = Finger(flat_on)
    angle = theta_left if flat_on is Finger.LEFT else theta_right
    return _face_of(grasp, pose.theta, angle, flat_on)[1]


def measured_state(
    grasp: VFGrasp,
    pose: Pose2D,
    theta_left: float,
    theta_right: float,
    flat_on: Finger | str = Finger.LEFT,
) -> FingerSpaceState:
    """Finger space ``(d_L, d_R, face)`` from a measured pose and the finger angles.

    The model's inverse of Eq. (1) of the VF paper, taken from measurements instead of
    from the closure: the face against the holding finger is the one whose orientation
    relative to that finger (``theta - theta_hold``) is nearest; the holding contact is
    the projection of the object's centre on the holding finger less the centre's
    offset along the face; the other contact is the projection of the model's contact
    corner (``V`` on the right finger, ``P0`` on the left) on the other finger. The
    result need not satisfy the closure (the model is not the hand); a contact measured
    behind its joint is clamped to 1 um.

    Parameters
    ----------
    grasp : VFGrasp
        The controller's model of hand and object.
    pose : Pose2D
        Measured object pose in the hand frame (m, rad).
    theta_left, theta_right : float
        Measured finger angles, rad (VF paper, Fig. 2).
    flat_on : Finger or str
        The finger the object sticks to (the high-friction one while sliding; the left
        one when both are high).
    """
    if not isinstance(pose, Pose2D):
        raise InfeasibleStateError(f"pose must be a Pose2D, got {pose!r}")
    if not isinstance(grasp, VFGrasp):
        raise ConfigurationError(f"grasp must be a VFGrasp, got {grasp!r}")
    tl = check_scalar("theta_left", theta_left, error=InfeasibleStateError)
    tr = check_scalar("theta_right", theta_right, error=InfeasibleStateError)
    flat_on = Finger(flat_on) if not isinstance(flat_on, Finger) else flat_on
    f, w = grasp.faces, grasp.hand.palm_width
    ul = (math.cos(tl), math.sin(tl))
    ur = (math.cos(tr), math.sin(tr))
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    verts = grasp.polygon.vertices
    n = grasp.n_faces
    if flat_on is Finger.LEFT:
        k, _ = _face_of(grasp, pose.theta, tl, flat_on)
        d_left = pose.x * ul[0] + pose.y * ul[1] - f.b_left[k]
        vx, vy = verts[int(f.v_index[k])]
        cx, cy = pose.x + c * vx - s * vy, pose.y + s * vx + c * vy
        d_right = (cx - w) * ur[0] + cy * ur[1]
    else:
        k, _ = _face_of(grasp, pose.theta, tr, flat_on)
        d_right = (pose.x - w) * ur[0] + pose.y * ur[1] - f.b_right[k]
        px, py = verts[(k + 1) % n]  # P0, the left contact corner
        cx, cy = pose.x + c * px - s * py, pose.y + s * px + c * py
        d_left = cx * ul[0] + cy * ul[1]
    return FingerSpaceState(max(d_left, _MIN_D), max(d_right, _MIN_D), k)


def pad_contact(grasp: VFGrasp, pose: Pose2D, finger_angle: float, finger: Finger) -> float:
    """Where the object touches a finger's pad, from the measured pose: m along the finger.

    The object's vertex nearest to the pad surface (the finger's axis offset by the pad
    thickness ``f_w``) is the one that touches; its distance along the finger from the
    joint is returned. Unlike :func:`measured_state`, which takes the model's contact
    corner, this is the corner that touches on a real hand, where the fingers converge
    and the far upper corner meets the pad first (REFERENCE.md section 1), up to a face
    length from the model's.
    """
    finger = Finger(finger) if not isinstance(finger, Finger) else finger
    th = check_scalar("finger_angle", finger_angle, error=InfeasibleStateError)
    fw, w = grasp.hand.pad_thickness, grasp.hand.palm_width
    u = np.array([math.cos(th), math.sin(th)])
    if finger is Finger.LEFT:
        joint, inward = np.zeros(2), np.array([math.sin(th), -math.cos(th)])
    else:
        joint, inward = np.array([w, 0.0]), np.array([-math.sin(th), math.cos(th)])
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    rot = np.array([[c, -s], [s, c]])
    world = grasp.polygon.vertices @ rot.T + np.array([pose.x, pose.y]) - joint
    gap = world @ inward - fw
    k = int(np.argmin(gap))
    return float(world[k] @ u)


def nearest_state(
    grasp: VFGrasp,
    pose: Pose2D,
    *,
    flat_on: Finger | str = Finger.LEFT,
    resolution: float = 0.001,
    radius_per_rad: float = 0.02,
) -> tuple[FingerSpaceState, float]:
    """The model's feasible lattice state whose pose (Eq. (1)) is nearest to ``pose``.

    For a pose that is not exactly a grasp of the model (a goal seen on the real object
    when the model's object is the wrong size): the distance is the position's plus
    ``radius_per_rad`` m per rad of orientation. Returns ``(state, distance)``.
    """
    if not isinstance(pose, Pose2D):
        raise InfeasibleStateError(f"pose must be a Pose2D, got {pose!r}")
    flat_on = Finger(flat_on) if not isinstance(flat_on, Finger) else flat_on
    res = check_scalar("resolution", resolution, positive=True)
    w = check_scalar("radius_per_rad", radius_per_rad, nonnegative=True)
    lo, hi = grasp.hand.contact_range
    d = lo + res * np.arange(int(math.floor((hi - lo) / res + 1e-9)) + 1)
    dl, dr = np.meshgrid(d, d, indexing="ij")
    faces = np.arange(grasp.n_faces)[:, None, None]
    xyt = grasp.pose_array(dl[None], dr[None], faces, flat_on)
    dth = np.abs(np.remainder(xyt[..., 2] - pose.theta + math.pi, 2.0 * math.pi) - math.pi)
    dist = np.hypot(xyt[..., 0] - pose.x, xyt[..., 1] - pose.y) + w * dth
    dist = np.where(np.isnan(dist), np.inf, dist)
    k, i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
    if not np.isfinite(dist[k, i, j]):
        raise InfeasibleStateError(f"{grasp.polygon.name} has no feasible state at all")
    return FingerSpaceState(float(d[i]), float(d[j]), int(k)), float(dist[k, i, j])


def _xy(name: str, p) -> np.ndarray:
    if isinstance(p, Pose2D):
        return np.array([p.x, p.y])
    arr = np.asarray(p, dtype=float)
    if arr.shape not in ((2,), (3,)) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name} must be a Pose2D or a finite [x, y(, theta)]")
    return arr[:2]


def track_slide(
    pose: Pose2D,
    target,
    sliding_on: Finger,
    palm_width: float,
    *,
    gain: float,
    max_rate: float,
    min_rate: float = 0.0,
) -> SlideStep:
    """The holding-finger rate of one sliding mode that best moves towards ``target``.

    The least-squares rate of Eq. (2) (or its mirror) for the proportional velocity
    ``v* = gain * (target - position)``: ``rate = J . v* / |J|^2``, at least
    ``min_rate`` and at most ``max_rate`` in magnitude. Its velocity is ``J * rate``.

    Parameters
    ----------
    pose : Pose2D
        Measured object pose, m, rad.
    target : Pose2D or array_like, shape (2,) or (3,)
        Target position (the orientation is not servoed here), m.
    sliding_on : Finger
        The mode's sliding finger.
    palm_width : float
        ``w_p``, m.
    gain : float
        Proportional gain, 1/s.
    max_rate, min_rate : float
        Largest and smallest holding-finger rates, rad/s (a zero rate stays zero).
    """
    gain = check_scalar("gain", gain, positive=True)
    max_rate = check_scalar("max_rate", max_rate, positive=True)
    min_rate = check_scalar("min_rate", min_rate, nonnegative=True)
    error = _xy("target", target) - np.array([pose.x, pose.y])
    want = gain * error
    jac = sliding_jacobian(pose, sliding_on, palm_width)[:2]
    jj = float(jac @ jac)
    rate = float(jac @ want) / jj if jj > 0.0 else 0.0
    if min_rate and rate:
        rate = math.copysign(max(abs(rate), min_rate), rate)
    rate = max(-max_rate, min(max_rate, rate))
    vel = jac * rate
    norm_e = float(np.hypot(*error))
    along = float(jac @ error) / math.sqrt(jj) if jj > 0.0 else 0.0
    align = abs(along) / norm_e if norm_e > 0.0 else 0.0
    return SlideStep(Finger(sliding_on), rate, vel, align, abs(along))


def _jacobians(pose: Pose2D, palm_width: float) -> dict[Finger, tuple[float, float]]:
    """Both sliding Jacobians' position rows (Eq. (2) and its mirror) as float pairs."""
    return {
        f: tuple(sliding_jacobian(pose, f, palm_width)[:2].tolist())
        for f in (Finger.RIGHT, Finger.LEFT)
    }


def _split(jac, ex: float, ey: float) -> dict[Finger, float]:
    (rx, ry), (lx, ly) = jac[Finger.RIGHT], jac[Finger.LEFT]
    det = rx * ly - lx * ry
    scale = math.hypot(rx, ry) * math.hypot(lx, ly)
    if scale > 0.0 and abs(det) > 1e-6 * scale:  # Cramer's rule on [J_R J_L] a = e
        return {Finger.RIGHT: (ex * ly - lx * ey) / det, Finger.LEFT: (rx * ey - ex * ry) / det}
    return {
        Finger.RIGHT: (rx * ex + ry * ey) / max(rx * rx + ry * ry, 1e-300),
        Finger.LEFT: (lx * ex + ly * ey) / max(lx * lx + ly * ly, 1e-300),
    }


def split_slides(pose: Pose2D, target, palm_width: float) -> dict[Finger, float]:
    """Split the error to ``target`` over the two sliding modes, rad of holding finger.

    Solves ``J_R a_R + J_L a_L = target - position`` with the two sliding Jacobians of
    Eq. (2) and its mirror (``J_R`` sliding on the right finger, holding-finger angle
    ``a_R`` of the left finger; ``J_L`` the mirror). To first order, sliding on one
    finger by its share and then on the other ends at the target: two switches where
    a projection on one Jacobian at a time needs many when the two are nearly parallel
    (the object far up the fingers, where both move it almost the same way).
    Returns ``{Finger.RIGHT: a_R, Finger.LEFT: a_L}``; when the Jacobians are
    parallel (the object on the palm line) each gets its least-squares share.
    """
    ex, ey = (_xy("target", target) - np.array([pose.x, pose.y])).tolist()
    return _split(_jacobians(pose, palm_width), ex, ey)


def choose_slide(
    pose: Pose2D,
    target,
    palm_width: float,
    *,
    gain: float,
    max_rate: float,
    min_rate: float = 0.0,
    current: Finger | None = None,
    hysteresis: float = 0.0,
    keep_distance: float = 0.0,
    split: bool = False,
    allowed: tuple[Finger, ...] = (Finger.LEFT, Finger.RIGHT),
) -> SlideStep:
    """Both sliding Jacobians, and the mode whose velocity is closest to the straight line.

    The VF paper's visual servoing step: :func:`track_slide` for each allowed mode,
    choosing the one with the largest alignment with the line to ``target``.

    Options that trade a little straightness for fewer switches (each costs about 0.5 s
    on the hand); all off is the paper's rule:

    * ``hysteresis`` - keep the ``current`` mode unless the other beats its alignment by
      more than this (cosine);
    * ``split`` - rate each mode by its share of :func:`split_slides` (times ``gain``)
      instead of its projection, so that its ``along`` is the distance it must still
      move the object; ``keep_distance`` then keeps the ``current`` mode until its share
      is below that, m, and switches only to a mode with more than that to do.

    Raises :class:`ConfigurationError` when ``allowed`` is empty.
    """
    allowed = tuple(Finger(a) for a in allowed)
    if not allowed:
        raise ConfigurationError("choose_slide needs at least one allowed sliding finger")
    gain = check_scalar("gain", gain, positive=True)
    max_rate = check_scalar("max_rate", max_rate, positive=True)
    min_rate = check_scalar("min_rate", min_rate, nonnegative=True)
    hysteresis = check_scalar("hysteresis", hysteresis, nonnegative=True)
    keep_distance = check_scalar("keep_distance", keep_distance, nonnegative=True)
    if not split:
        steps = [
            track_slide(
                pose, target, finger, palm_width, gain=gain, max_rate=max_rate, min_rate=min_rate
            )
            for finger in allowed
        ]
        best = max(steps, key=lambda st: st.alignment)
        if current is not None and best.sliding_on is not current:
            for st in steps:
                if st.sliding_on is current and st.alignment + hysteresis >= best.alignment:
                    return st
        return best
    jac = _jacobians(pose, palm_width)
    ex, ey = (_xy("target", target) - np.array([pose.x, pose.y])).tolist()
    shares = _split(jac, ex, ey)
    norm_e = math.hypot(ex, ey)
    steps = []
    for finger in allowed:
        jx, jy = jac[finger]
        share = shares[finger]
        rate = gain * share
        if min_rate and rate:
            rate = math.copysign(max(abs(rate), min_rate), rate)
        rate = max(-max_rate, min(max_rate, rate))
        mx, my = jx * share, jy * share
        norm_m = math.hypot(mx, my)
        align = (mx * ex + my * ey) / (norm_m * norm_e) if norm_m > 0.0 and norm_e > 0.0 else 0.0
        steps.append(SlideStep(finger, rate, np.array([jx * rate, jy * rate]), align, norm_m))
    by_finger = {st.sliding_on: st for st in steps}
    if current in by_finger and by_finger[current].along > keep_distance:
        return by_finger[current]
    useful = [st for st in steps if st.along > keep_distance]
    if not useful:  # nothing left worth a switch
        return by_finger.get(current) or max(steps, key=lambda st: st.along)
    return max(useful, key=lambda st: st.alignment)
