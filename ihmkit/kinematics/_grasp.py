"""A polygon held by a VF hand: closure, pose maps (VF paper, Eq. 1) and feasibility.

Every method picks the :class:`~ihmkit.kinematics._sides.SideGeometry` of the finger
the object is flat on once, then runs the one closure
(:func:`ihmkit.kinematics._closure.close`) and the one pose map in that side's frame.
"""

from __future__ import annotations

import math

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import InfeasibleStateError, KinematicsArgumentError, ShapeError
from ihmkit.kinematics._closure import ARRAY, SCALAR, Closure, Triangle, close
from ihmkit.kinematics._faces import FaceTable, face_table
from ihmkit.kinematics._hand import VFHand
from ihmkit.kinematics._polygon import Polygon
from ihmkit.kinematics._sides import SideGeometry, as_finger, side_geometries
from ihmkit.state import Finger, FingerSpaceState, Pose2D, wrap_angle

__all__ = ["VFGrasp"]

_TWO_PI = 2.0 * math.pi
_EPS = 1e-12


def _wrap(theta):
    """Vectorised :func:`ihmkit.state.wrap_angle`: to ``(-pi, pi]``."""
    return math.pi - np.remainder(math.pi - theta, _TWO_PI)


class VFGrasp:
    """A polygon held by a VF hand: closure, pose maps, feasibility.

    The contact model: with face ``k`` flat on the left finger, its lower corner
    ``P0`` touches the left pad at ``d_L`` and the corner ``V`` farthest from it
    touches the right pad at ``d_R``; flat on the right finger, the face from ``V`` up
    lies on the right pad and ``P0`` touches the left one
    (:class:`ihmkit.kinematics.FaceTable`). Only
    these two corners are checked against the pads unless the hand sets
    ``max_penetration``.

    Parameters
    ----------
    hand : VFHand
        The hand geometry.
    polygon : Polygon
        The object. Raises :class:`ihmkit.errors.ShapeError` when the object cannot
        be grasped anywhere in the hand's workspace (checked on a 2 mm lattice).
    """

    def __init__(self, hand: VFHand, polygon: Polygon):
        if not isinstance(hand, VFHand):
            raise ShapeError(f"hand must be a VFHand, got {hand!r}")
        if not isinstance(polygon, Polygon):
            raise ShapeError(f"polygon must be a Polygon, got {polygon!r}")
        self.hand = hand
        self.polygon = polygon
        self.faces: FaceTable = face_table(polygon)
        self._sides = side_geometries(hand, self.faces)
        self._check_fits()

    @property
    def n_faces(self) -> int:
        return self.polygon.n_faces

    # -- closure --------------------------------------------------------------
    def solve(self, d_left, d_right, face, flat_on: Finger | str = Finger.LEFT) -> Closure:
        """Both finger angles for arrays of states, in one vectorised call.

        The closed-form closure of :mod:`ihmkit.kinematics._closure` (law of cosines;
        no root finder), then the contact range and the finger limits.

        Parameters
        ----------
        d_left, d_right : array_like
            Contact distances, m (broadcast together with ``face``).
        face : int or array_like of int
            Face against the left finger.
        flat_on : Finger or str
            Which finger the object lies flat on (the finger it sticks to).

        Returns
        -------
        Closure
            Finger angles in rad, NaN where the closure has no solution.
        """
        side = self._side(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        tri = self._triangle(side, dl, dr, k)
        return self._closure(side, dl, dr, k, tri)

    def _triangle(self, side: SideGeometry, dl, dr, k) -> Triangle:
        d_hold, d_other = side.hold_other(dl, dr)
        fw = side.pad_thickness
        return close(
            d_hold + side.corner_t[k], fw + side.corner_n[k], d_other, side.palm_width, fw, ARRAY
        )

    def _closure(self, side, dl, dr, k, tri: Triangle) -> Closure:
        th_l, th_r = side.hand_angles(tri.theta_hold, tri.theta_other)
        ok = tri.closes
        h = self.hand
        lo, hi = h.contact_range
        with np.errstate(invalid="ignore"):
            feasible = (
                ok
                & (dl >= lo - _EPS)
                & (dl <= hi + _EPS)
                & (dr >= lo - _EPS)
                & (dr <= hi + _EPS)
                & (th_l >= h.theta_left_limits[0] - _EPS)
                & (th_l <= h.theta_left_limits[1] + _EPS)
                & (th_r >= h.theta_right_limits[0] - _EPS)
                & (th_r <= h.theta_right_limits[1] + _EPS)
            )
            if h.max_penetration is not None:
                clear = self._clearance(side, dl, dr, k, tri)
                feasible &= clear >= -h.max_penetration - _EPS
        return Closure(th_l, th_r, ok, feasible)

    def clearance(self, d_left, d_right, face, flat_on: Finger | str = Finger.LEFT) -> np.ndarray:
        """Smallest distance of any object vertex outside the other finger's pad, m.

        Negative where a vertex lies inside that pad, which the contact model allows
        (where the fingers close towards their tips, the far upper corner of a square
        lies a few mm inside the other pad); NaN where the closure has no solution.
        """
        side = self._side(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        return self._clearance(side, dl, dr, k, self._triangle(side, dl, dr, k))

    def _clearance(self, side: SideGeometry, dl, dr, k, tri: Triangle):
        w, fw = side.palm_width, side.pad_thickness
        d_hold, _ = side.hold_other(dl, dr)
        ch, sh = np.cos(tri.theta_hold)[..., None], np.sin(tri.theta_hold)[..., None]
        co, so = np.cos(tri.theta_other)[..., None], np.sin(tri.theta_other)[..., None]
        t, n = d_hold[..., None] + side.vertices_t[k], fw + side.vertices_n[k]
        x, y = t * ch + n * sh, t * sh - n * ch  # t u_hold + n n_hold
        return (-(x - w) * so + y * co - fw).min(axis=-1)  # (P - J_other) . m_other - f_w

    def finger_angles(
        self, state: FingerSpaceState, flat_on: Finger | str = Finger.LEFT
    ) -> tuple[float, float]:
        """Scalar closure with the ``math`` module: ``(theta_left, theta_right)``, rad.

        Raises :class:`InfeasibleStateError` when the closure has no solution.
        """
        side = self._side(flat_on)
        tri = self._triangle_at(side, state)
        return side.hand_angles(tri.theta_hold, tri.theta_other)

    def _triangle_at(self, side: SideGeometry, state: FingerSpaceState) -> Triangle:
        """The closure triangle of one state in ``side``'s frame, or InfeasibleStateError."""
        self._check_state(state)
        k, w, fw = state.face, side.palm_width, side.pad_thickness
        d_hold, d_other = side.hold_other(state.d_left, state.d_right)
        tri = close(d_hold + side.corner_t[k], fw + side.corner_n[k], d_other, w, fw, SCALAR)
        if not tri.closes:
            raise InfeasibleStateError(
                f"closure has no solution for {state} flat on the {side.flat_on.value} finger: "
                f"the contact corner's circles (r1={tri.r1:.4g} m, "
                f"r2={math.hypot(d_other, fw):.4g} m) do not meet across a palm of {w:.4g} m"
            )
        return tri

    def residual(self, d_left, d_right, face, theta_left, theta_right, flat_on=Finger.LEFT):
        """Closure residual, m: distance between the object's contact corner and the
        other finger's pad point, for given finger angles (arrays broadcast)."""
        side = self._side(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        tl, tr = np.broadcast_arrays(np.asarray(theta_left, float), np.asarray(theta_right, float))
        th_h, th_o = side.side_angles(tl, tr)
        d_hold, d_other = side.hold_other(dl, dr)
        w, fw = side.palm_width, side.pad_thickness
        ch, sh, co, so = np.cos(th_h), np.sin(th_h), np.cos(th_o), np.sin(th_o)
        t, n = d_hold + side.corner_t[k], fw + side.corner_n[k]
        corner = np.stack([t * ch + n * sh, t * sh - n * ch], -1)  # t u_hold + n n_hold
        pad = np.stack([w + d_other * co - fw * so, d_other * so + fw * co], -1)
        return np.linalg.norm(corner - pad, axis=-1)

    # -- pose maps -------------------------------------------------------------
    def pose(self, state: FingerSpaceState, flat_on: Finger | str = Finger.LEFT) -> Pose2D:
        """Object pose from finger space: Eq. (1) of the VF paper (flat on the left
        finger) and its mirror about the palm's midline (flat on the right).

        Raises :class:`InfeasibleStateError` for a state outside the hand's limits.
        """
        flat_on = as_finger(flat_on)
        self.require_feasible(state, flat_on)
        x, y, theta = self.pose_array(state.d_left, state.d_right, state.face, flat_on)
        return Pose2D(float(x), float(y), float(theta))

    def pose_array(self, d_left, d_right, face, flat_on: Finger | str = Finger.LEFT) -> np.ndarray:
        """Vectorised :meth:`pose`: ``[x, y, theta]`` of many states, shape (..., 3).

        Eq. (1) of the VF paper in the holding finger's frame, with ``(b, a)`` the
        reference point in the holding face's frame and ``th`` the holding angle::

            x = (d + b) cos th + (a + f_w) sin th
            y = (d + b) sin th - (a + f_w) cos th

        Rows of infeasible states are NaN (no error is raised here).
        """
        side = self._side(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        tri = self._triangle(side, dl, dr, k)
        feasible = self._closure(side, dl, dr, k, tri).feasible
        d_hold, _ = side.hold_other(dl, dr)
        s, a, th = (
            d_hold + side.centroid_t[k],
            side.pad_thickness + side.centroid_n[k],
            tri.theta_hold,
        )
        x = s * np.cos(th) + a * np.sin(th)
        y = s * np.sin(th) - a * np.cos(th)
        theta = side.angle(th + side.offset[k])
        out = np.stack([side.x(x), y, _wrap(theta)], axis=-1)
        out[~feasible] = np.nan
        return out

    def finger_state(
        self, pose: Pose2D, flat_on: Finger | str = Finger.LEFT, tol: float = 1e-6
    ) -> FingerSpaceState:
        """Finger space from an object pose (the inverse of :meth:`pose`).

        The face against the holding finger is the one whose pad offset matches the
        pose within ``tol`` m (Eq. (1) solved for ``d`` and the pad offset), and the
        holding finger's angle must be the closure's. Raises
        :class:`InfeasibleStateError` when the pose is not a grasp of this object or
        violates the hand's limits.
        """
        if not isinstance(pose, Pose2D):
            raise KinematicsArgumentError(f"pose must be a Pose2D, got {pose!r}")
        side = self._side(flat_on)
        tol = check_scalar("tol", tol, positive=True, error=KinematicsArgumentError)
        w, fw = side.palm_width, side.pad_thickness
        cx, cy, theta = side.x(pose.x), pose.y, side.angle(pose.theta)
        best = None
        for k in range(self.n_faces):
            th = theta - side.offset[k]
            c, s = math.cos(th), math.sin(th)
            off = cx * s - cy * c - (fw + side.centroid_n[k])  # along n_hold
            d_hold = cx * c + cy * s - side.centroid_t[k]  # along u_hold
            if best is None or abs(off) < abs(best[0]):
                best = (off, k, th, c, s, d_hold)
        off, k, th, c, s, d_hold = best
        if abs(off) > tol:
            raise InfeasibleStateError(
                f"{pose} is not a grasp of {self.polygon.name} flat on the "
                f"{side.flat_on.value} finger: the closest face (#{k}) is {off:+.3g} m off the pad"
            )
        t, n = d_hold + side.corner_t[k], fw + side.corner_n[k]
        corner_x, corner_y = t * c + n * s - w, t * s - n * c  # from the other joint
        reach2 = corner_x * corner_x + corner_y * corner_y - fw * fw
        if reach2 <= 0.0 or d_hold <= 0.0:
            raise InfeasibleStateError(f"{pose} puts a contact behind a finger joint")
        state = side.state(d_hold, math.sqrt(reach2), k)
        self.require_feasible(state, side.flat_on)
        hold = self._triangle_at(side, state).theta_hold
        if abs(wrap_angle(hold - th)) * max(state.d_left, state.d_right) > tol:
            raise InfeasibleStateError(
                f"{pose} is not a grasp of {self.polygon.name} flat on the "
                f"{side.flat_on.value} finger: it needs that finger at "
                f"{math.degrees(side.angle(th)):.3f} deg, the closure puts it at "
                f"{math.degrees(side.angle(hold)):.3f} deg"
            )
        return state

    # -- feasibility -------------------------------------------------------------
    def is_feasible(self, state: FingerSpaceState, flat_on: Finger | str = Finger.LEFT) -> bool:
        """True when ``state`` satisfies closure, contact range and angle limits."""
        return self._violation(state, self._side(flat_on)) is None

    def require_feasible(self, state: FingerSpaceState, flat_on=Finger.LEFT) -> None:
        """Raise :class:`InfeasibleStateError` naming the violated limit, if any."""
        side = self._side(flat_on)
        reason = self._violation(state, side)
        if reason is not None:
            raise InfeasibleStateError(f"{state} flat on the {side.flat_on.value}: {reason}")

    def violation(self, state: FingerSpaceState, flat_on=Finger.LEFT) -> str | None:
        """Why ``state`` is infeasible flat on ``flat_on``, or None when it is feasible."""
        return self._violation(state, self._side(flat_on))

    def orientation(self, face: int) -> float:
        """Object orientation relative to the left finger (``alpha``), rad."""
        return float(self.faces.alpha[self._face_index(face)])

    def face_for_orientation(self, alpha: float, tol: float = math.radians(1.0)) -> int:
        """The face whose orientation relative to the left finger is ``alpha`` (rad).

        Raises :class:`ihmkit.errors.KinematicsArgumentError` when no face is within
        ``tol`` rad of it.
        """
        alpha = check_scalar("orientation", alpha, error=KinematicsArgumentError)
        tol = check_scalar("tol", tol, positive=True, error=KinematicsArgumentError)
        diff = np.abs((self.faces.alpha - alpha + math.pi) % _TWO_PI - math.pi)
        k = int(np.argmin(diff))
        if diff[k] > tol:
            have = ", ".join(f"{math.degrees(a):g}" for a in self.faces.alpha)
            raise KinematicsArgumentError(
                f"no face of {self.polygon.name} has orientation {math.degrees(alpha):g} deg; "
                f"its faces have {have} deg"
            )
        return k

    # -- internals ---------------------------------------------------------------
    def _side(self, flat_on) -> SideGeometry:
        return self._sides[as_finger(flat_on)]

    def _check_state(self, state) -> None:
        if not isinstance(state, FingerSpaceState):
            raise KinematicsArgumentError(f"state must be a FingerSpaceState, got {state!r}")
        self._face_index(state.face)

    def _violation(self, state: FingerSpaceState, side: SideGeometry) -> str | None:
        self._check_state(state)
        h = self.hand
        lo, hi = h.contact_range
        for name, d in (("d_left", state.d_left), ("d_right", state.d_right)):
            if not lo - _EPS <= d <= hi + _EPS:
                return f"{name}={d:.6g} m outside the contact range [{lo:g}, {hi:g}] m"
        try:
            tri = self._triangle_at(side, state)
        except InfeasibleStateError as err:
            return str(err)
        th_l, th_r = side.hand_angles(tri.theta_hold, tri.theta_other)
        for name, th, (a, b) in (
            ("theta_left", th_l, h.theta_left_limits),
            ("theta_right", th_r, h.theta_right_limits),
        ):
            if not a - _EPS <= th <= b + _EPS:
                return (
                    f"{name}={math.degrees(th):.3f} deg outside its limits "
                    f"[{math.degrees(a):g}, {math.degrees(b):g}] deg"
                )
        if h.max_penetration is not None:
            depth = -float(self.clearance(state.d_left, state.d_right, state.face, side.flat_on))
            if depth > h.max_penetration + _EPS:
                return (
                    f"a vertex lies {depth * 1e3:.3f} mm inside the "
                    f"{side.flat_on.other.value} pad (max_penetration "
                    f"{h.max_penetration * 1e3:g} mm)"
                )
        return None

    def _broadcast(self, d_left, d_right, face):
        try:
            dl, dr, k = np.broadcast_arrays(
                np.asarray(d_left, dtype=float), np.asarray(d_right, dtype=float), np.asarray(face)
            )
        except (TypeError, ValueError) as err:
            raise KinematicsArgumentError(
                f"d_left, d_right and face must be numeric arrays of one broadcast shape: {err}"
            ) from err
        return dl, dr, self._face_index(k)

    def _face_index(self, face):
        if type(face) is int and 0 <= face < self.n_faces:
            return face
        arr = np.asarray(face)
        if arr.dtype.kind not in "iu" or np.any(arr < 0) or np.any(arr >= self.n_faces):
            raise KinematicsArgumentError(
                f"face must be an int in [0, {self.n_faces - 1}] for {self.polygon.name}, "
                f"got {face!r}"
            )
        return arr if arr.ndim else int(arr)

    def _check_fits(self) -> None:
        lo, hi = self.hand.contact_range
        d = np.linspace(lo, hi, max(2, int(round((hi - lo) / 0.002)) + 1))
        dl, dr = np.meshgrid(d, d, indexing="ij")
        for k in range(self.n_faces):
            for side in Finger:
                if self.solve(dl, dr, k, side).feasible.any():
                    return
        widths = self.faces.n_v + 2.0 * self.hand.pad_thickness
        raise ShapeError(
            f"{self.polygon.name} cannot be grasped by this hand: no state within the contact "
            f"range {self.hand.contact_range} m and the finger limits closes on any face "
            f"(object plus pads is {widths.min():.4g} to {widths.max():.4g} m across, "
            f"palm {self.hand.palm_width:g} m)"
        )
