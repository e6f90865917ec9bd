"""The camera of the T42 visual servoing: pinhole features, Eqs. (7)-(8) and (11).

The camera looks down the normal of the manipulation plane from ``distance`` above the
object's top plane. Its image axes are ``u`` (right) and ``v`` (down the image); with
``yaw = 0`` the u axis is the hand's +x and the v axis the hand's -y (towards the palm),
so image angles turn clockwise where hand angles turn counter-clockwise - the image axes
in which the T42 paper's ``K``'s are positive.

Features (Sec. IV): the image point of the object's centre ``(u, v)``, px, and the image
angle ``alpha`` of its direction line, rad (``atan2`` of the line's image direction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_array, check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.state import Pose2D, wrap_angle

__all__ = ["PinholeCamera", "PAPER_CAMERA", "feature_error"]


@dataclass(frozen=True, slots=True)
class PinholeCamera:
    """A pinhole camera above the manipulation plane.

    Parameters
    ----------
    fx, fy : float
        Focal lengths, px.
    cx, cy : float
        Principal point, px.
    width, height : int
        Image size, px.
    distance : float
        Distance from the optical centre to the object's top plane, m (the depth ``Z``
        of every feature point).
    origin_x, origin_y : float
        Hand-frame point under the optical centre, m.
    yaw : float
        Angle of the image u axis from the hand's +x axis, rad (counter-clockwise).
    """

    fx: float = 600.0
    fy: float = 600.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480
    distance: float = 0.185
    origin_x: float = 0.0
    origin_y: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "distance"):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), positive=True))
        for name in ("cx", "cy", "origin_x", "origin_y", "yaw"):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name)))
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigurationError(f"{name} must be a positive int (px), got {value!r}")

    @property
    def metres_per_px(self) -> float:
        """Size of one pixel on the object plane along u, m."""
        return self.distance / self.fx

    def features(self, pose: Pose2D) -> np.ndarray:
        """Image features ``(u, v, alpha)`` of an object pose in the hand frame, shape (3,).

        ``u, v`` in px, ``alpha`` in rad (image angle of the object's direction line).
        """
        if not isinstance(pose, Pose2D):
            raise ConfigurationError(f"pose must be a Pose2D, got {pose!r}")
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = pose.x - self.origin_x, pose.y - self.origin_y
        xc = c * dx + s * dy
        yc = s * dx - c * dy
        u = self.cx + self.fx * xc / self.distance
        v = self.cy + self.fy * yc / self.distance
        tc = self.yaw - pose.theta  # direction angle in the camera's x-y plane
        alpha = math.atan2(self.fy * math.sin(tc), self.fx * math.cos(tc))
        return np.array([u, v, alpha])

    def pose(self, features) -> Pose2D:
        """The hand-frame pose whose features are ``(u, v, alpha)`` (inverts :meth:`features`)."""
        u, v, alpha = check_array("features", features, (3,))
        xc = (u - self.cx) * self.distance / self.fx
        yc = (v - self.cy) * self.distance / self.fy
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        tc = math.atan2(self.fx * math.sin(alpha), self.fy * math.cos(alpha))
        return Pose2D(
            self.origin_x + c * xc + s * yc,
            self.origin_y + s * xc - c * yc,
            wrap_angle(self.yaw - tc),
        )

    def interaction_matrix(self, features=None) -> np.ndarray:
        """``J_int`` of Eq. (7) of the T42 paper, shape (3, 3).

        Maps the object's velocity in the camera frame ``(V_x, V_y, omega_z)`` (m/s,
        m/s, rad/s; planar motion at the constant depth :attr:`distance`) to the
        feature velocity ``(udot, vdot, alphadot)`` (px/s, px/s, rad/s). For a point
        feature at depth ``Z`` moving parallel to the image plane, the classical point
        interaction matrix reduces to ``udot = f_x V_x / Z``, ``vdot = f_y V_y / Z``;
        the line angle turns with ``omega_z``, scaled by the pixel aspect at the line's
        present angle (1 for square pixels).

        Parameters
        ----------
        features : array_like, shape (3,), optional
            Present ``(u, v, alpha)``; only ``alpha`` matters (and only when
            ``fx != fy``). Default ``alpha = 0``.
        """
        alpha = 0.0 if features is None else float(check_array("features", features, (3,))[2])
        tc = math.atan2(self.fx * math.sin(alpha), self.fy * math.cos(alpha))
        c, s = math.cos(tc), math.sin(tc)
        dalpha = self.fx * self.fy / (self.fx**2 * c * c + self.fy**2 * s * s)
        return np.diag([self.fx / self.distance, self.fy / self.distance, dalpha])

    def camera_to_hand(self) -> np.ndarray:
        """``J_cam^hand`` of Eq. (8) of the T42 paper, shape (3, 3).

        Maps a planar velocity ``(V_x, V_y, omega_z)`` in the camera frame to the hand
        frame ``(V_x, V_y, omega_z)``: the camera's x and y axes are the hand's
        ``(cos yaw, sin yaw)`` and ``(sin yaw, -cos yaw)``, its optical axis the hand's
        -z, so rotations flip sign.
        """
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])

    def image_to_hand(self, features=None) -> np.ndarray:
        """``J_cam^hand J_int^+`` of Eq. (11), shape (3, 3): feature velocity to hand velocity.

        Maps ``(udot, vdot, alphadot)`` (px/s, px/s, rad/s) to the object's hand-frame
        velocity ``(V_x, V_y, V_theta)`` (m/s, m/s, rad/s). ``J_int`` is square and
        invertible here (diagonal), so its pseudo-inverse is its inverse.
        """
        j_int = self.interaction_matrix(features)
        return self.camera_to_hand() @ np.diag(1.0 / np.diag(j_int))

    def in_image(self, features, margin_px: float = 0.0) -> bool:
        """Whether the feature point ``(u, v)`` lies in the image, ``margin_px`` inside."""
        u, v = check_array("features", features, (3,))[:2]
        m = float(margin_px)
        return m <= u <= self.width - 1 - m and m <= v <= self.height - 1 - m


PAPER_CAMERA = PinholeCamera(origin_x=0.01778, origin_y=0.075)
"""The paper's camera: 640x480 px, 18.5 cm above the object (Sec. IV); a 600 px focal
length (about 56 deg horizontal field of view, a common USB camera: the paper gives none),
so one pixel is about 0.31 mm on the object plane. Its optical centre is over the T42's
pinch workspace: on the symmetry axis between the proximal joints (35.56 mm apart,
the left one at the hand frame's origin) and 75 mm out from the palm; u along +x."""


def feature_error(features, desired) -> np.ndarray:
    """``e = s - s*`` of Eq. (7), shape (3,), with the angle error wrapped to ``(-pi, pi]``."""
    s = check_array("features", features, (3,))
    d = check_array("desired", desired, (3,))
    e = s - d
    e[2] = wrap_angle(float(e[2]))
    return e
