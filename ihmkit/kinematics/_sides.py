"""The geometry of a grasp flat on one finger, chosen once per side.

The object flat on the right finger (mode {low, high}: it sticks to the right
finger and slides along the left) is the object flat on the left finger seen in a
mirror through the palm's midline ``x = w_p / 2``. The mirror swaps the two joints,
maps a point ``(x, y)`` to ``(w_p - x, y)`` and a finger angle ``th`` to ``pi - th``;
written in the right face's frame (:class:`ihmkit.kinematics.FaceTable`: origin
``V``, ``t`` up the right face, ``n`` into the object) the closure, the pose map
(Eq. 1 of the VF paper) and the pad clearance are those of the left side, and the
object's orientation maps like a finger angle, ``theta`` to ``pi - theta``. So every
formula is written once, for the holding finger and the other finger, and a
:class:`SideGeometry` carries what differs: which face-frame columns to use, which
contact distance is held, and whether to mirror.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit.errors import KinematicsArgumentError
from ihmkit.kinematics._faces import FaceTable
from ihmkit.kinematics._hand import VFHand
from ihmkit.state import Finger, FingerSpaceState

__all__ = ["SideGeometry", "as_finger", "side_geometries"]


_FINGERS = {f: f for f in Finger} | {f.value: f for f in Finger}


def as_finger(value) -> Finger:
    """Accept a :class:`Finger` or ``"left"``/``"right"`` (any case)."""
    try:
        return _FINGERS[value]
    except (KeyError, TypeError):
        pass
    try:
        return Finger(str(value).lower())
    except ValueError as err:
        raise KinematicsArgumentError(
            f"the finger must be 'left' or 'right' (or an ihmkit.state.Finger), got {value!r}"
        ) from err


@dataclass(frozen=True, slots=True, eq=False)
class SideGeometry:
    """Closure geometry of a hand-object pair with the object flat on ``flat_on``.

    Per-face arrays have shape (n_faces,), the vertex arrays (n_faces, n_vertices);
    all are in the holding face's frame (``t`` up the face from the corner whose
    contact distance is held, ``n`` into the object), m and rad.
    """

    flat_on: Finger
    mirrored: bool  # True flat on the right: formulas run in the mirror image
    palm_width: float  # w_p, m
    pad_thickness: float  # f_w, m
    corner_t: np.ndarray  # the contact corner on the other finger (V, or P0 on the right)
    corner_n: np.ndarray
    centroid_t: np.ndarray  # the object's reference point (Eq. 1's b and a)
    centroid_n: np.ndarray
    offset: np.ndarray  # object orientation minus holding finger angle (mirror frame), rad
    vertices_t: np.ndarray  # every vertex
    vertices_n: np.ndarray

    @property
    def angle_sign(self) -> float:
        """``d(hand angle) / d(mirror-frame angle)``: +1, or -1 when mirrored."""
        return -1.0 if self.mirrored else 1.0

    def hold_other(self, d_left, d_right):
        """``(d_hold, d_other)``: the held contact distance first."""
        return (d_right, d_left) if self.mirrored else (d_left, d_right)

    def state(self, d_hold: float, d_other: float, face: int) -> FingerSpaceState:
        """The :class:`FingerSpaceState` with these contact distances."""
        if self.mirrored:
            return FingerSpaceState(d_other, d_hold, face)
        return FingerSpaceState(d_hold, d_other, face)

    def angle(self, theta):
        """A finger or object angle between the hand frame and this side's frame, rad.

        The mirror is an involution, so this maps both ways.
        """
        return math.pi - theta if self.mirrored else theta

    def x(self, x):
        """An x coordinate between the hand frame and this side's frame, m (both ways)."""
        return self.palm_width - x if self.mirrored else x

    def hand_angles(self, theta_hold, theta_other):
        """``(theta_left, theta_right)`` in the hand frame from this side's triangle."""
        if self.mirrored:
            return math.pi - theta_other, math.pi - theta_hold
        return theta_hold, theta_other

    def side_angles(self, theta_left, theta_right):
        """``(theta_hold, theta_other)`` in this side's frame: :meth:`hand_angles` inverted."""
        if self.mirrored:
            return math.pi - theta_right, math.pi - theta_left
        return theta_left, theta_right


def side_geometries(hand: VFHand, faces: FaceTable) -> dict[Finger, SideGeometry]:
    """The :class:`SideGeometry` of both sides, keyed by the finger the object is flat on."""
    w, fw = hand.palm_width, hand.pad_thickness
    return {
        Finger.LEFT: SideGeometry(
            Finger.LEFT,
            False,
            w,
            fw,
            faces.t_v,
            faces.n_v,
            faces.b_left,
            faces.a_left,
            faces.alpha,
            faces.t_all,
            faces.n_all,
        ),
        Finger.RIGHT: SideGeometry(
            Finger.RIGHT,
            True,
            w,
            fw,
            faces.t_p,
            faces.n_p,
            faces.b_right,
            faces.a_right,
            faces.right_angle,
            faces.t_all_right,
            faces.n_all_right,
        ),
    }
