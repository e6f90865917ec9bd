"""The adaptive unit-vector correction of the T42 paper (Eqs. 17-20).

``H`` maps the unit vector of the object's present hand-frame velocity onto that of the
desired one (Eq. 17), both obtained from image velocities through ``J_cam^hand J_int^+``
(Eqs. 18-19), and corrects the command (Eq. 20). The present velocity is estimated from
recent image motion (:func:`image_velocity`); when the object barely moves, or the
desired motion is nearly zero (at a set point), its direction is noise and the
correction is left as it is (:class:`AdaptiveCorrection`).
"""

from __future__ import annotations

import math

import numpy as np

from ihmkit._validation import check_array, check_scalar
from ihmkit.errors import ConfigurationError

__all__ = [
    "adaptive_correction",
    "unit_hand_velocity",
    "image_velocity",
    "AdaptiveCorrection",
]


def _unit(name: str, vec) -> np.ndarray:
    v = check_array(name, vec, (None,))
    n = float(np.linalg.norm(v))
    if v.size < 2 or n == 0.0:
        raise ConfigurationError(f"{name} must be a non-zero vector of length >= 2, got {v!r}")
    return v / n


def adaptive_correction(desired, current, fraction: float = 1.0) -> np.ndarray:
    """``H`` of Eq. (17) of the T42 paper: the rotation taking ``current`` onto ``desired``.

    .. math:: \\bar V^{*} = H \\bar V^{cur}

    The smallest rotation in the plane of the two unit vectors (identity on its
    orthogonal complement), ``H = I + K + K^2 / (1 + c.d)`` with ``K = d c^T - c d^T``;
    exactly the identity when they agree. Opposite vectors in 2-D give the half turn
    ``-I``; in n-D a half turn in a plane through ``current`` and a fixed orthogonal axis.

    Parameters
    ----------
    desired, current : array_like, shape (n,)
        Non-zero vectors (normalised here).
    fraction : float
        Rotate by this fraction of the angle between them (1: all of it), in [0, 1].

    Returns
    -------
    ndarray, shape (n, n)
        An orthogonal matrix with determinant +1.
    """
    d = _unit("desired", desired)
    c = _unit("current", current)
    if d.shape != c.shape:
        raise ConfigurationError(f"desired and current differ in length: {d.size} vs {c.size}")
    frac = check_scalar("fraction", fraction, nonnegative=True)
    if frac > 1.0:
        raise ConfigurationError(f"fraction must be in [0, 1], got {frac}")
    n = d.size
    cos = float(np.clip(c @ d, -1.0, 1.0))
    # an orthonormal pair (c, w) spanning the rotation plane, w towards d
    w = d - cos * c
    sin = float(np.linalg.norm(w))
    if sin < 1e-12:
        if cos > 0.0:
            return np.eye(n)
        w = np.zeros(n)
        w[int(np.argmin(np.abs(c)))] = 1.0  # any axis orthogonal to c: a half turn
        w -= (w @ c) * c
        angle = frac * math.pi
    else:
        angle = frac * math.atan2(sin, cos)
    w /= float(np.linalg.norm(w))
    ca, sa = math.cos(angle), math.sin(angle)
    return (
        np.eye(n)
        + (ca - 1.0) * (np.outer(c, c) + np.outer(w, w))
        + sa * (np.outer(w, c) - np.outer(c, w))
    )


def unit_hand_velocity(image_to_hand, feature_velocity, components, *, min_norm: float):
    """``V_bar`` of Eqs. (18)-(19): the unit hand-frame velocity of a feature velocity.

    Parameters
    ----------
    image_to_hand : array_like, shape (3, 3)
        ``J_cam^hand J_int^+``.
    feature_velocity : array_like, shape (3,)
        ``v_f`` (present) or ``v_fd`` (desired), px/s, px/s, rad/s.
    components : tuple of int
        The projection's two hand-frame components (``Projection.components``).
    min_norm : float
        Hand-frame speed (norm of the two components, SI) below which the direction is
        not defined; then None is returned (the near-zero-motion safeguard).

    Returns
    -------
    ndarray, shape (2,), or None
    """
    m = check_array("image_to_hand", image_to_hand, (3, 3))
    vf = check_array("feature_velocity", feature_velocity, (3,))
    floor = check_scalar("min_norm", min_norm, nonnegative=True)
    v = (m @ vf)[list(components)]
    n = float(np.linalg.norm(v))
    if n <= floor or n == 0.0:
        return None
    return v / n


def image_velocity(times, features) -> np.ndarray:
    """Feature velocity from recent image motion: the least-squares slope, shape (3,).

    Parameters
    ----------
    times : array_like, shape (n,)
        Capture times of the frames, s (n >= 2, not all equal).
    features : array_like, shape (n, 3)
        Their features ``(u, v, alpha)``; the angle is unwrapped first.

    Returns
    -------
    ndarray, shape (3,)
        px/s, px/s, rad/s.
    """
    t = check_array("times", times, (None,))
    f = check_array("features", features, (None, 3)).copy()
    if t.size != f.shape[0] or t.size < 2:
        raise ConfigurationError(f"need >= 2 frames with one time each, got {t.size}/{f.shape[0]}")
    tc = t - t.mean()
    denom = float(tc @ tc)
    if denom <= 0.0:
        raise ConfigurationError("the frames' times are all equal")
    f[:, 2] = np.unwrap(f[:, 2])
    fc = f - f.mean(axis=0)
    return (tc @ fc) / denom


class AdaptiveCorrection:
    """The ``H`` of Eq. (20) kept over the ticks of a 2-D projection.

    The measured velocity already carries the correction in force, so each tick's
    Eq. (17) rotation is composed onto it, by ``rate`` of its angle (an integral
    adaptation; ``rate = 1`` applies each measured mismatch at once), and the total
    angle is bounded by ``max_angle``. :meth:`update` skips ticks whose present or
    desired direction is undefined (None from :func:`unit_hand_velocity`).

    Parameters
    ----------
    rate : float
        Fraction of each tick's measured mismatch applied, in (0, 1].
    max_angle : float
        Largest total correction, rad.
    """

    def __init__(self, rate: float = 0.2, max_angle: float = math.radians(60.0)) -> None:
        self.rate = check_scalar("rate", rate, positive=True)
        if self.rate > 1.0:
            raise ConfigurationError(f"rate must be in (0, 1], got {rate}")
        self.max_angle = check_scalar("max_angle", max_angle, positive=True)
        self.angle = 0.0
        self.updates = 0

    @property
    def matrix(self) -> np.ndarray:
        """The present ``H``, shape (2, 2)."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def update(self, desired, current) -> bool:
        """Compose the mismatch between unit vectors ``desired`` and ``current``.

        Returns whether ``H`` changed (False when either is None).
        """
        if desired is None or current is None:
            return False
        h = adaptive_correction(desired, current, self.rate)
        step = math.atan2(h[1, 0], h[0, 0])
        self.angle = max(-self.max_angle, min(self.max_angle, self.angle + step))
        self.updates += 1
        return True

    def reset(self) -> None:
        """Back to ``H = I``."""
        self.angle = 0.0
        self.updates = 0
