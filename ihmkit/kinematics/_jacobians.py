"""Sliding Jacobians of the VF hand (VF paper, Eq. 2 and its mirror)."""

from __future__ import annotations

import math

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import InfeasibleStateError
from ihmkit.kinematics._closure import VFGrasp, as_finger, law_of_cosines
from ihmkit.state import Finger, FingerSpaceState, Pose2D

__all__ = ["sliding_jacobian", "finger_rate"]


def sliding_jacobian(pose: Pose2D, sliding_on: Finger | str, palm_width: float) -> np.ndarray:
    """Object velocity per unit holding-finger rate while sliding, shape (3,).

    Sliding on the right finger, the object sticks to the left finger and turns
    rigidly with it about the left joint (Eq. 2 of the VF paper)::

        [xdot, ydot, thetadot] = [-y, x, 1] * thetadot_L

    Sliding on the left finger is the mirror about the right joint ``(w_p, 0)``::

        [xdot, ydot, thetadot] = [-y, x - w_p, 1] * thetadot_R

    Independent of ``d_L``, ``d_R``, the finger angles and the object's size.

    Parameters
    ----------
    pose : Pose2D
        Current object pose (its reference point), m and rad.
    sliding_on : Finger or str
        The finger the object slides along.
    palm_width : float
        ``w_p``, m.
    """
    if not isinstance(pose, Pose2D):
        raise InfeasibleStateError(f"pose must be a Pose2D, got {pose!r}")
    finger = as_finger(sliding_on)
    w = check_scalar("palm_width", palm_width, positive=True)
    if finger is Finger.RIGHT:
        return np.array([-pose.y, pose.x, 1.0])
    return np.array([-pose.y, pose.x - w, 1.0])


def finger_rate(grasp: VFGrasp, state: FingerSpaceState, sliding_on: Finger | str) -> float:
    """Holding finger's angle rate per unit slide, rad/m, from the closure.

    Sliding on the right (object flat on the left): ``d theta_L / d d_R =
    d_R / (r1 w_p sin phi)``; sliding on the left (flat on the right):
    ``d theta_R / d d_L = -d_L / (r1 w_p sin psi)``, with ``r1`` and the angle at
    the holding joint from the law of cosines of :meth:`VFGrasp.solve`. Chain it
    with :func:`sliding_jacobian` for ``d pose / d d``.
    """
    finger = as_finger(sliding_on)
    flat_on = finger.other
    grasp.require_feasible(state, flat_on)
    f, h = grasp.faces, grasp.hand
    w, fw, k = h.palm_width, h.pad_thickness, state.face
    if flat_on is Finger.LEFT:
        r1 = math.hypot(state.d_left + f.t_v[k], fw + f.n_v[k])
        r2 = math.hypot(state.d_right, fw)
        sign, d = 1.0, state.d_right
    else:
        r1 = math.hypot(state.d_right + f.t_p[k], fw + f.n_p[k])
        r2 = math.hypot(state.d_left, fw)
        sign, d = -1.0, state.d_left
    s = math.sin(float(law_of_cosines(r1, r2, w)[0]))
    if not s > 0.0:
        raise InfeasibleStateError(f"{state} is singular: the contact lies on the palm line")
    return sign * d / (r1 * w * s)
