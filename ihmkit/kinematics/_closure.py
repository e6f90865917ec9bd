"""The closure of a VF grasp in closed form: one triangle, solved by the law of cosines.

While the object slides on one finger it stays stationary against the other, the
high-friction one (VF paper, Sec. 2, "Kinematics Model"; variables of its Fig. 2).
The paper states that constraint in words and gives what follows from it, the
object's centre (Eq. 1) and velocity (Eq. 2). Written out: with the object flat on
the left finger, face ``k`` lies on the left pad with its lower corner ``P0`` at
``d_L`` from the left joint, and the corner ``V`` farthest from that face touches
the right pad at ``d_R`` from the right joint::

    (d_L + t_V) u_L + (f_w + n_V) n_L  ==  (w_p, 0) + d_R u_R + f_w m_R

with ``u_i = (cos th_i, sin th_i)`` along finger ``i``, ``n_L = (sin th_L, -cos th_L)``
and ``m_R = (-sin th_R, cos th_R)`` the two pads' inward normals, ``f_w`` the pad
thickness, ``w_p`` the palm width and ``(t_V, n_V)`` the corner ``V`` in the face's
frame (``t`` up the face from ``P0``, ``n`` into the object).

``V`` turns rigidly with the left finger at ``r1 = |(d_L + t_V, f_w + n_V)|`` from
the left joint and must lie at ``r2 = |(d_R, f_w)|`` from the right joint, which is
``w_p`` away. In that triangle the law of cosines gives the angle ``phi`` at the left
joint, and from it both finger angles::

    cos phi = (r1**2 + w_p**2 - r2**2) / (2 r1 w_p)
    th_L    = phi + atan2(f_w + n_V, d_L + t_V)
    th_R    = atan2(r1 sin phi, r1 cos phi - w_p) - atan2(f_w, d_R)

``phi`` in ``[0, pi]`` puts ``V`` above the palm line, the grasp; the triangle's
mirror root (``-phi``) puts it below and is never returned. There is no solution
where ``|r1 - r2| > w_p`` or ``r1 + r2 < w_p``. The object flat on the right finger
is the same triangle seen in a mirror (:mod:`ihmkit.kinematics._sides`), and the
rotation's four-bar linkage (:mod:`ihmkit.kinematics._rotation`) is the same triangle
with the corner moved by the object's turn; :func:`close` serves all three, over
numpy arrays or, for one state, with the ``math`` module (about 20 times faster
than numpy on one state: 0.8 against 17 us here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

__all__ = ["ARRAY", "SCALAR", "Closure", "Triangle", "close", "law_of_cosines"]


def law_of_cosines(r1, r2, w):
    """Angle at the joint that holds ``r1`` in the triangle of sides ``r1``, ``r2``, ``w``.

    Returns ``(angle, closes)``: the angle in rad (NaN where the triangle does not
    close) and where ``|r1 - r2| <= w <= r1 + r2``. Vectorised.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        c = (r1 * r1 + w * w - r2 * r2) / (2.0 * r1 * w)
        closes = np.abs(c) <= 1.0
        return np.where(closes, np.arccos(np.clip(c, -1.0, 1.0)), np.nan), closes


def _law_of_cosines_scalar(r1: float, r2: float, w: float) -> tuple[float, bool]:
    """:func:`law_of_cosines` for one triangle, with ``math``."""
    den = 2.0 * r1 * w
    if den == 0.0:
        return math.nan, False
    c = (r1 * r1 + w * w - r2 * r2) / den
    if -1.0 <= c <= 1.0:
        return math.acos(c), True
    return math.nan, False


class _Math(NamedTuple):
    hypot: Any
    atan2: Any
    sin: Any
    cos: Any
    law_of_cosines: Any  # (r1, r2, w) -> (angle at the r1 joint or NaN, closes)


#: :func:`close` over numpy arrays (any broadcastable shapes).
ARRAY = _Math(np.hypot, np.arctan2, np.sin, np.cos, law_of_cosines)
#: :func:`close` for one state, with the ``math`` module.
SCALAR = _Math(math.hypot, math.atan2, math.sin, math.cos, _law_of_cosines_scalar)


class Triangle(NamedTuple):
    """The solved triangle (holding joint, other joint, contact corner), rad and m.

    Angles are in the flat-on-the-left frame (holding joint at the origin, the other
    joint at ``(w_p, 0)``); the angles are NaN where the triangle does not close.
    """

    theta_hold: Any  # holding finger's angle
    theta_other: Any  # the other finger's angle
    r1: Any  # contact corner's distance from the holding joint, m
    phi: Any  # angle at the holding joint between the palm and the corner
    closes: Any  # bool: where the triangle closes (the closure has a solution)


def close(x, y, d_other, palm_width: float, pad_thickness: float, m: _Math = ARRAY) -> Triangle:
    """Solve the closure triangle (module docstring) for finger angles.

    Parameters
    ----------
    x, y : float or ndarray
        The contact corner in the holding finger's frame, m: ``x`` along the finger
        from its joint, ``y`` across it towards the other finger (``d_L + t_V`` and
        ``f_w + n_V`` flat on the left finger).
    d_other : float or ndarray
        The corner's contact distance along the other finger, m.
    palm_width, pad_thickness : float
        ``w_p`` and ``f_w``, m.
    m : ARRAY or SCALAR
        numpy for arrays, ``math`` for one state.

    Returns
    -------
    Triangle
        Both finger angles in the flat-on-the-left frame, NaN where it does not close.
    """
    w, fw = palm_width, pad_thickness
    r1 = m.hypot(x, y)
    phi, closes = m.law_of_cosines(r1, m.hypot(d_other, fw), w)
    theta_hold = phi + m.atan2(y, x)
    theta_other = m.atan2(r1 * m.sin(phi), r1 * m.cos(phi) - w) - m.atan2(fw, d_other)
    return Triangle(theta_hold, theta_other, r1, phi, closes)


@dataclass(frozen=True, slots=True, eq=False)
class Closure:
    """Solution of the closure over an array of states (all fields share one shape).

    ``theta_left`` / ``theta_right`` (rad, hand frame) are NaN where ``solvable`` is
    False. ``feasible`` adds the contact range, the finger angle limits and, when the
    hand sets ``max_penetration``, the pad clearance.
    """

    theta_left: np.ndarray
    theta_right: np.ndarray
    solvable: np.ndarray
    feasible: np.ndarray
