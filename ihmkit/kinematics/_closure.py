"""Closure, pose maps and feasibility of a VF grasp (VF paper, Eq. 1 and Fig. 2).

Closure with the object flat on the left finger (REFERENCE.md section 1)::

    (d_L + t_V) u_L + (f_w + n_V) n_L  ==  (w_p, 0) + d_R u_R + f_w m_R

The contact corner ``V`` turns rigidly with the left finger at radius
``r1 = |(d_L + t_V, f_w + n_V)|`` and must lie at ``r2 = |(d_R, f_w)|`` from the
right joint; the law of cosines in the triangle (left joint, right joint, ``V``)
gives both finger angles in closed form. The mirror form holds flat on the right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import InfeasibleStateError, ShapeError
from ihmkit.kinematics._faces import FaceTable, face_table
from ihmkit.kinematics._hand import VFHand
from ihmkit.kinematics._polygon import Polygon
from ihmkit.state import Finger, FingerSpaceState, Pose2D, wrap_angle

__all__ = ["Closure", "VFGrasp", "as_finger", "law_of_cosines"]

_TWO_PI = 2.0 * math.pi
_EPS = 1e-12


def as_finger(value) -> Finger:
    """Accept a :class:`Finger` or ``"left"``/``"right"``."""
    if isinstance(value, Finger):
        return value
    try:
        return Finger(str(value).lower())
    except ValueError as err:
        raise InfeasibleStateError(f"flat_on must be 'left' or 'right', got {value!r}") from err


def law_of_cosines(r1, r2, w):
    """Angle at the joint that holds ``r1`` in the triangle of sides ``r1``, ``r2``, ``w``.

    Returns ``(angle, closes)``: the angle in rad (NaN where the triangle does not
    close) and where ``|r1 - r2| <= w <= r1 + r2``. Vectorised.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        c = (r1 * r1 + w * w - r2 * r2) / (2.0 * r1 * w)
        closes = np.abs(c) <= 1.0
        return np.where(closes, np.arccos(np.clip(c, -1.0, 1.0)), np.nan), closes


def _wrap(theta):
    """Vectorised :func:`ihmkit.state.wrap_angle`: to ``(-pi, pi]``."""
    return math.pi - np.remainder(math.pi - theta, _TWO_PI)


@dataclass(frozen=True, slots=True, eq=False)
class Closure:
    """Solution of the closure over an array of states (all fields share one shape).

    ``theta_left`` / ``theta_right`` are NaN where ``solvable`` is False.
    ``feasible`` adds the contact range, the finger angle limits and, when the hand
    sets ``max_penetration``, the pad clearance.
    """

    theta_left: np.ndarray
    theta_right: np.ndarray
    solvable: np.ndarray
    feasible: np.ndarray


class VFGrasp:
    """A polygon held by a VF hand: closure, pose maps, feasibility.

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
        self._check_fits()

    @property
    def n_faces(self) -> int:
        return self.polygon.n_faces

    # -- closure --------------------------------------------------------------
    def solve(self, d_left, d_right, face, flat_on: Finger | str = Finger.LEFT) -> Closure:
        """Both finger angles for arrays of states, in one vectorised call.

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
        flat_on = as_finger(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        th_l, th_r, ok = self._angles(dl, dr, k, flat_on)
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
                clear = self._clearance(dl, dr, k, th_l, th_r, flat_on)
                feasible &= clear >= -h.max_penetration - _EPS
        return Closure(th_l, th_r, ok, feasible)

    def _angles(self, dl, dr, k, flat_on):
        f, h = self.faces, self.hand
        w, fw = h.palm_width, h.pad_thickness
        if flat_on is Finger.LEFT:
            x1, y1 = dl + f.t_v[k], fw + f.n_v[k]
            r1 = np.hypot(x1, y1)
            phi, ok = law_of_cosines(r1, np.hypot(dr, fw), w)
            th_l = phi + np.arctan2(y1, x1)
            th_r = np.arctan2(r1 * np.sin(phi), r1 * np.cos(phi) - w) - np.arctan2(fw, dr)
        else:
            x2, y2 = dr + f.t_p[k], fw + f.n_p[k]
            r1 = np.hypot(x2, y2)
            psi, ok = law_of_cosines(r1, np.hypot(dl, fw), w)
            th_r = math.pi - psi - np.arctan2(y2, x2)
            th_l = np.arctan2(r1 * np.sin(psi), w - r1 * np.cos(psi)) + np.arctan2(fw, dl)
        return th_l, th_r, ok

    def clearance(self, d_left, d_right, face, flat_on: Finger | str = Finger.LEFT) -> np.ndarray:
        """Smallest distance of any object vertex outside the other finger's pad, m.

        Negative where a vertex lies inside that pad (the lab's model allows it; see
        :mod:`ihmkit.kinematics`); NaN where the closure has no solution.
        """
        flat_on = as_finger(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        th_l, th_r, _ = self._angles(dl, dr, k, flat_on)
        return self._clearance(dl, dr, k, th_l, th_r, flat_on)

    def _clearance(self, dl, dr, k, th_l, th_r, flat_on):
        f, h = self.faces, self.hand
        w, fw = h.palm_width, h.pad_thickness
        cl, sl = np.cos(th_l)[..., None], np.sin(th_l)[..., None]
        cr, sr = np.cos(th_r)[..., None], np.sin(th_r)[..., None]
        if flat_on is Finger.LEFT:
            t, n = dl[..., None] + f.t_all[k], fw + f.n_all[k]
            x, y = t * cl + n * sl, t * sl - n * cl  # t u_L + n n_L
            dist = -(x - w) * sr + y * cr - fw  # (P - J) . m_R - f_w
        else:
            t, n = dr[..., None] + f.t_all_right[k], fw + f.n_all_right[k]
            x, y = w + t * cr - n * sr, t * sr + n * cr  # J + t u_R + n m_R
            dist = x * sl - y * cl - fw  # P . n_L - f_w
        return dist.min(axis=-1)

    def finger_angles(
        self, state: FingerSpaceState, flat_on: Finger | str = Finger.LEFT
    ) -> tuple[float, float]:
        """Scalar closure with the ``math`` module: ``(theta_left, theta_right)``, rad.

        Raises :class:`InfeasibleStateError` when the closure has no solution.
        """
        flat_on = as_finger(flat_on)
        self._check_state(state)
        k = state.face
        f, h = self.faces, self.hand
        w, fw = h.palm_width, h.pad_thickness
        dl, dr = state.d_left, state.d_right
        if flat_on is Finger.LEFT:
            x1, y1 = dl + f.t_v[k], fw + f.n_v[k]
            r2 = math.hypot(dr, fw)
        else:
            x1, y1 = dr + f.t_p[k], fw + f.n_p[k]
            r2 = math.hypot(dl, fw)
        r1 = math.hypot(x1, y1)
        c = (r1 * r1 + w * w - r2 * r2) / (2.0 * r1 * w)
        if not -1.0 <= c <= 1.0:
            raise InfeasibleStateError(
                f"closure has no solution for {state} flat on the {flat_on.value} finger: "
                f"the contact corner's circles (r1={r1:.4g} m, r2={r2:.4g} m) do not meet "
                f"across a palm of {w:.4g} m"
            )
        phi = math.acos(c)
        if flat_on is Finger.LEFT:
            th_l = phi + math.atan2(y1, x1)
            th_r = math.atan2(r1 * math.sin(phi), r1 * math.cos(phi) - w) - math.atan2(fw, dr)
        else:
            th_r = math.pi - phi - math.atan2(y1, x1)
            th_l = math.atan2(r1 * math.sin(phi), w - r1 * math.cos(phi)) + math.atan2(fw, dl)
        return th_l, th_r

    def residual(self, d_left, d_right, face, theta_left, theta_right, flat_on=Finger.LEFT):
        """Closure residual, m: distance between the object's contact corner and the
        other finger's pad point, for given finger angles (arrays broadcast)."""
        flat_on = as_finger(flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        tl, tr = np.broadcast_arrays(np.asarray(theta_left, float), np.asarray(theta_right, float))
        f, fw, w = self.faces, self.hand.pad_thickness, self.hand.palm_width
        ul = np.stack([np.cos(tl), np.sin(tl)], -1)
        nl = np.stack([np.sin(tl), -np.cos(tl)], -1)
        ur = np.stack([np.cos(tr), np.sin(tr)], -1)
        mr = np.stack([-np.sin(tr), np.cos(tr)], -1)
        jr = np.array([w, 0.0])
        if flat_on is Finger.LEFT:
            corner = (dl + f.t_v[k])[..., None] * ul + (fw + f.n_v[k])[..., None] * nl
            pad = jr + dr[..., None] * ur + fw * mr
        else:
            corner = jr + (dr + f.t_p[k])[..., None] * ur + (fw + f.n_p[k])[..., None] * mr
            pad = dl[..., None] * ul + fw * nl
        return np.linalg.norm(corner - pad, axis=-1)

    # -- pose maps -------------------------------------------------------------
    def pose(self, state: FingerSpaceState, flat_on: Finger | str = Finger.LEFT) -> Pose2D:
        """Object pose from finger space: Eq. (1) of the VF paper (flat on the left
        finger) and its mirror about the right joint (flat on the right).

        Raises :class:`InfeasibleStateError` for a state outside the hand's limits.
        """
        flat_on = as_finger(flat_on)
        self.require_feasible(state, flat_on)
        x, y, theta = self.pose_array(state.d_left, state.d_right, state.face, flat_on)
        return Pose2D(float(x), float(y), float(theta))

    def pose_array(self, d_left, d_right, face, flat_on: Finger | str = Finger.LEFT) -> np.ndarray:
        """Vectorised :meth:`pose`: ``[x, y, theta]`` of many states, shape (..., 3).

        Rows of infeasible states are NaN (no error is raised here).
        """
        flat_on = as_finger(flat_on)
        c = self.solve(d_left, d_right, face, flat_on)
        dl, dr, k = self._broadcast(d_left, d_right, face)
        f, fw = self.faces, self.hand.pad_thickness
        if flat_on is Finger.LEFT:
            s, a, th = dl + f.b_left[k], fw + f.a_left[k], c.theta_left
            x = s * np.cos(th) + a * np.sin(th)
            y = s * np.sin(th) - a * np.cos(th)
            theta = th + f.alpha[k]
        else:
            s, a, th = dr + f.b_right[k], fw + f.a_right[k], c.theta_right
            x = self.hand.palm_width + s * np.cos(th) - a * np.sin(th)
            y = s * np.sin(th) + a * np.cos(th)
            theta = th - f.right_angle[k]
        out = np.stack([x, y, _wrap(theta)], axis=-1)
        out[~c.feasible] = np.nan
        return out

    def finger_state(
        self, pose: Pose2D, flat_on: Finger | str = Finger.LEFT, tol: float = 1e-6
    ) -> FingerSpaceState:
        """Finger space from an object pose (the inverse of :meth:`pose`).

        The face against the holding finger is the one whose pad offset matches the
        pose within ``tol`` m, and the holding finger's angle must be the closure's.
        Raises :class:`InfeasibleStateError` when the pose is not a grasp of this
        object or violates the hand's limits.
        """
        if not isinstance(pose, Pose2D):
            raise InfeasibleStateError(f"pose must be a Pose2D, got {pose!r}")
        flat_on = as_finger(flat_on)
        tol = check_scalar("tol", tol, positive=True, error=InfeasibleStateError)
        f, fw, w = self.faces, self.hand.pad_thickness, self.hand.palm_width
        cx, cy = pose.x, pose.y
        best = None
        for k in range(self.n_faces):
            if flat_on is Finger.LEFT:
                th = pose.theta - f.alpha[k]
                u = (math.cos(th), math.sin(th))
                nrm = (math.sin(th), -math.cos(th))
                off = cx * nrm[0] + cy * nrm[1] - (fw + f.a_left[k])
                d_hold = cx * u[0] + cy * u[1] - f.b_left[k]
            else:
                th = pose.theta + f.right_angle[k]
                u = (math.cos(th), math.sin(th))
                nrm = (-math.sin(th), math.cos(th))
                rx, ry = cx - w, cy
                off = rx * nrm[0] + ry * nrm[1] - (fw + f.a_right[k])
                d_hold = rx * u[0] + ry * u[1] - f.b_right[k]
            if best is None or abs(off) < abs(best[0]):
                best = (off, k, th, u, nrm, d_hold)
        off, k, th, u, nrm, d_hold = best
        if abs(off) > tol:
            raise InfeasibleStateError(
                f"{pose} is not a grasp of {self.polygon.name} flat on the {flat_on.value} "
                f"finger: the closest face (#{k}) is {off:+.3g} m off the pad"
            )
        if flat_on is Finger.LEFT:
            corner_x = (d_hold + f.t_v[k]) * u[0] + (fw + f.n_v[k]) * nrm[0] - w
            corner_y = (d_hold + f.t_v[k]) * u[1] + (fw + f.n_v[k]) * nrm[1]
        else:
            corner_x = w + (d_hold + f.t_p[k]) * u[0] + (fw + f.n_p[k]) * nrm[0]
            corner_y = (d_hold + f.t_p[k]) * u[1] + (fw + f.n_p[k]) * nrm[1]
        reach2 = corner_x * corner_x + corner_y * corner_y - fw * fw
        if reach2 <= 0.0 or d_hold <= 0.0:
            raise InfeasibleStateError(f"{pose} puts a contact behind a finger joint")
        d_other = math.sqrt(reach2)
        if flat_on is Finger.LEFT:
            state = FingerSpaceState(d_hold, d_other, k)
        else:
            state = FingerSpaceState(d_other, d_hold, k)
        self.require_feasible(state, flat_on)
        hold = self.finger_angles(state, flat_on)[0 if flat_on is Finger.LEFT else 1]
        if abs(wrap_angle(hold - th)) * max(state.d_left, state.d_right) > tol:
            raise InfeasibleStateError(
                f"{pose} is not a grasp of {self.polygon.name} flat on the {flat_on.value} "
                f"finger: it needs that finger at {math.degrees(th):.3f} deg, the closure "
                f"puts it at {math.degrees(hold):.3f} deg"
            )
        return state

    # -- feasibility -------------------------------------------------------------
    def is_feasible(self, state: FingerSpaceState, flat_on: Finger | str = Finger.LEFT) -> bool:
        """True when ``state`` satisfies closure, contact range and angle limits."""
        return self._violation(state, as_finger(flat_on)) is None

    def require_feasible(self, state: FingerSpaceState, flat_on=Finger.LEFT) -> None:
        """Raise :class:`InfeasibleStateError` naming the violated limit, if any."""
        reason = self._violation(state, as_finger(flat_on))
        if reason is not None:
            raise InfeasibleStateError(f"{state} flat on the {as_finger(flat_on).value}: {reason}")

    def violation(self, state: FingerSpaceState, flat_on=Finger.LEFT) -> str | None:
        """Why ``state`` is infeasible flat on ``flat_on``, or None when it is feasible."""
        return self._violation(state, as_finger(flat_on))

    def orientation(self, face: int) -> float:
        """Object orientation relative to the left finger (``alpha``), rad."""
        return float(self.faces.alpha[self._face_index(face)])

    def face_for_orientation(self, alpha: float, tol: float = math.radians(1.0)) -> int:
        """The face whose orientation relative to the left finger is ``alpha`` (rad)."""
        alpha = check_scalar("orientation", alpha, error=InfeasibleStateError)
        tol = check_scalar("tol", tol, positive=True, error=InfeasibleStateError)
        diff = np.abs((self.faces.alpha - alpha + math.pi) % _TWO_PI - math.pi)
        k = int(np.argmin(diff))
        if diff[k] > tol:
            have = ", ".join(f"{math.degrees(a):g}" for a in self.faces.alpha)
            raise InfeasibleStateError(
                f"no face of {self.polygon.name} has orientation {math.degrees(alpha):g} deg; "
                f"its faces have {have} deg"
            )
        return k

    # -- internals ---------------------------------------------------------------
    def _check_state(self, state) -> None:
        if not isinstance(state, FingerSpaceState):
            raise InfeasibleStateError(f"state must be a FingerSpaceState, got {state!r}")
        self._face_index(state.face)

    def _violation(self, state: FingerSpaceState, flat_on: Finger) -> str | None:
        self._check_state(state)
        h = self.hand
        lo, hi = h.contact_range
        for name, d in (("d_left", state.d_left), ("d_right", state.d_right)):
            if not lo - _EPS <= d <= hi + _EPS:
                return f"{name}={d:.6g} m outside the contact range [{lo:g}, {hi:g}] m"
        try:
            th_l, th_r = self.finger_angles(state, flat_on)
        except InfeasibleStateError as err:
            return str(err)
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
            depth = -float(self.clearance(state.d_left, state.d_right, state.face, flat_on))
            if depth > h.max_penetration + _EPS:
                return (
                    f"a vertex lies {depth * 1e3:.3f} mm inside the "
                    f"{flat_on.other.value} pad (max_penetration {h.max_penetration * 1e3:g} mm)"
                )
        return None

    def _broadcast(self, d_left, d_right, face):
        try:
            dl, dr, k = np.broadcast_arrays(
                np.asarray(d_left, dtype=float), np.asarray(d_right, dtype=float), np.asarray(face)
            )
        except (TypeError, ValueError) as err:
            raise InfeasibleStateError(
                f"d_left, d_right and face must be numeric arrays of one broadcast shape: {err}"
            ) from err
        return dl, dr, self._face_index(k)

    def _face_index(self, face):
        if type(face) is int and 0 <= face < self.n_faces:
            return face
        arr = np.asarray(face)
        if arr.dtype.kind not in "iu" or np.any(arr < 0) or np.any(arr >= self.n_faces):
            raise InfeasibleStateError(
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
