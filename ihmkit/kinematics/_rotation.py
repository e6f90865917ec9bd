"""The rotation transition of a VF grasp, both fingers high friction.

The object is pinned at two corners: ``P1`` (the upper corner of the face on the
left finger) and ``V`` (its contact corner on the right finger). As the fingers
move, palm, left finger, object and right finger form a four-bar linkage and the
object turns about both pins (the rotation of VF paper Sec. 2, mode {high, high}).
A **clockwise** turn, in the lab's naming (for a square of side ``s``: ``d_L += s``,
``d_R -= s``, orientation +90 deg, a positive turn in the hand frame), ends with the
face above ``P1`` on the left finger and the face below ``V`` on the right one::

    face k -> k - 1,   d_L += |P0 P1|,   d_R -= |V v[j-1]|,   alpha += exterior(P1)

The counter-clockwise turn is its exact inverse. A turn is feasible when the
polygon keeps the contact model (``v[j-1]`` becomes the new right contact; true for
rectangles and regular polygons), both end states are feasible with the object
flat on the left finger, and the four-bar linkage closes within the finger limits
all along the sweep (:func:`sweep_angles`; thin objects can leave the limits
mid-turn). The sweep starts exactly at the start state's closure; it ends with the
next face flat on the left finger and ``V`` still on the right pad, which is the
lab's end state up to its discrete jump (about 1 deg of finger angle for a square,
more for thin or irregular shapes): the model snaps the right contact to the face
below ``V`` at the end of the turn.
"""

from __future__ import annotations

import enum

import numpy as np

from ihmkit.errors import InfeasibleStateError, KinematicsArgumentError
from ihmkit.kinematics._closure import ARRAY, close
from ihmkit.kinematics._grasp import VFGrasp
from ihmkit.state import Finger, FingerSpaceState

__all__ = ["Turn", "rotate", "rotation_feasible", "sweep_angles", "sweep_feasible"]

_SWEEP_SAMPLES = 17


class Turn(enum.Enum):
    """Direction of a rotation, in the lab's naming."""

    CW = "cw"
    CCW = "ccw"


def _as_turn(value) -> Turn:
    if isinstance(value, Turn):
        return value
    try:
        return Turn(str(value).lower())
    except ValueError as err:
        raise KinematicsArgumentError(
            f"direction must be 'cw' or 'ccw' (or an ihmkit.kinematics.Turn), got {value!r}"
        ) from err


def rotate(grasp: VFGrasp, state: FingerSpaceState, direction) -> FingerSpaceState:
    """The state after one rotation, both fingers high friction (module docstring).

    Parameters
    ----------
    grasp : VFGrasp
        The hand-object pair.
    state : FingerSpaceState
        The start state, object flat on the left finger.
    direction : Turn or str
        ``"cw"`` (face ``k -> k - 1``) or ``"ccw"`` (its inverse).

    Returns
    -------
    FingerSpaceState
        The end state: contact distances moved by the face lengths at the pins, m.

    Raises :class:`InfeasibleStateError` naming why the turn is infeasible (the
    object's corners, either end state, or the linkage mid-sweep), and
    :class:`ihmkit.errors.KinematicsArgumentError` for a bad ``direction`` or state.
    """
    turn = _as_turn(direction)
    new = _rotated(grasp, state, turn)
    reason = _rotation_violation(grasp, state, new, turn)
    if reason is not None:
        raise InfeasibleStateError(f"cannot rotate {turn.value} from {state}: {reason}")
    return new


def rotation_feasible(grasp: VFGrasp, state: FingerSpaceState, direction) -> bool:
    """True when :func:`rotate` would succeed from ``state`` (same arguments)."""
    turn = _as_turn(direction)
    new = _rotated(grasp, state, turn)
    return _rotation_violation(grasp, state, new, turn) is None


def _rotated(grasp: VFGrasp, state: FingerSpaceState, turn: Turn) -> FingerSpaceState | None:
    grasp._check_state(state)
    f, n, k = grasp.faces, grasp.n_faces, state.face
    if turn is Turn.CW:
        dl, dr, face = state.d_left + f.length[k], state.d_right - f.below_v[k], (k - 1) % n
    else:
        face = (k + 1) % n
        dl, dr = state.d_left - f.length[face], state.d_right + f.above_v[k]
    if dl <= 0.0 or dr <= 0.0:
        return None
    return FingerSpaceState(dl, dr, face)


def _rotation_violation(grasp, state, new, turn) -> str | None:
    f = grasp.faces
    start_face = state.face if turn is Turn.CW else (state.face + 1) % grasp.n_faces
    if not f.cw_consistent[start_face]:
        return f"{grasp.polygon.name} does not keep its contact corners through this turn"
    if new is None:
        return "the turn moves a contact behind a finger joint"
    for label, s in (("start", state), ("end", new)):
        if not grasp.is_feasible(s, Finger.LEFT):
            return f"the {label} state {s} is infeasible"
    before = state if turn is Turn.CW else new
    if not bool(sweep_feasible(grasp, before.d_left, before.d_right, before.face)):
        return "the four-bar linkage leaves the finger limits during the sweep"
    return None


def sweep_angles(grasp: VFGrasp, d_left, d_right, face, fractions) -> tuple[np.ndarray, ...]:
    """Finger angles of the four-bar linkage along a clockwise sweep.

    The object turns about ``P1`` on the left pad by a fraction of the exterior
    angle at ``P1``; the moved corner ``V`` must stay on the right pad at ``d_R``,
    which is the closure's triangle (:func:`ihmkit.kinematics._closure.close`) with
    that corner.

    Parameters
    ----------
    d_left, d_right, face : array_like
        Start states (broadcast together), m.
    fractions : array_like, shape (m,)
        Fractions of the turn, 0 (start) to 1 (the next face flat on the left finger).

    Returns
    -------
    theta_left, theta_right, closes : ndarray, shape (m, ...)
        Angles in rad (NaN where the linkage does not close) and where it closes.
    """
    f, h = grasp.faces, grasp.hand
    dl, dr, k = grasp._broadcast(d_left, d_right, face)
    w, fw = h.palm_width, h.pad_thickness
    frac = np.asarray(fractions, float)
    if frac.ndim != 1 or not np.all((frac >= 0.0) & (frac <= 1.0)):
        raise KinematicsArgumentError(f"fractions must be a 1-D array in [0, 1], got {fractions!r}")
    # Pins in the left finger's frame (x along the finger, y across it towards the right
    # finger): A = P1 on the left pad, and B = V, which the closure keeps on the right pad
    # at d_R. Turning the object about A by ``ang`` moves B; the triangle is the closure's.
    ax, ay = dl + f.length[k], fw
    bx0, by0 = dl + f.t_v[k] - ax, fw + f.n_v[k] - ay
    ang = frac.reshape((-1,) + (1,) * dl.ndim) * f.exterior_at_p1[k]
    ca, sa = np.cos(ang), np.sin(ang)
    tri = close(ax + ca * bx0 + sa * by0, ay - sa * bx0 + ca * by0, dr, w, fw, ARRAY)
    return tri.theta_hold, tri.theta_other, tri.closes


def sweep_feasible(grasp: VFGrasp, d_left, d_right, face) -> np.ndarray:
    """Whether the clockwise sweep from each state closes within the finger limits.

    Vectorised over ``d_left``, ``d_right`` (and ``face``); the counter-clockwise
    turn sweeps the same linkage backwards, so it is checked from its end state.
    The linkage is sampled at 17 object angles between the two faces.
    """
    h = grasp.hand
    th_l, th_r, closes = sweep_angles(
        grasp, d_left, d_right, face, np.linspace(0.0, 1.0, _SWEEP_SAMPLES)
    )
    with np.errstate(invalid="ignore"):
        ok = (
            closes
            & (th_l >= h.theta_left_limits[0])
            & (th_l <= h.theta_left_limits[1])
            & (th_r >= h.theta_right_limits[0])
            & (th_r <= h.theta_right_limits[1])
        )
    return ok.all(axis=0)
