"""Sliding Jacobians of the VF hand (VF paper, Eq. 2 and its mirror)."""

from __future__ import annotations

import math

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import InfeasibleStateError, KinematicsArgumentError
from ihmkit.kinematics._grasp import VFGrasp
from ihmkit.kinematics._sides import as_finger
from ihmkit.state import Finger, FingerSpaceState, Pose2D

__all__ = ["sliding_jacobian", "finger_rate"]


def sliding_jacobian(pose: Pose2D, sliding_on: Finger | str, palm_width: float) -> np.ndarray:
    """Object velocity per unit holding-finger rate while sliding, shape (3,).

    Sliding on the right finger, the object sticks to the left finger and turns
    rigidly with it about the left joint (Eq. 2 of the VF paper, the time derivative
    of Eq. 1)::

        [xdot, ydot, thetadot] = [-y, x, 1] * thetadot_L

    Sliding on the left finger is the same rigid turn about the right joint
    ``(w_p, 0)``::

        [xdot, ydot, thetadot] = [-y, x - w_p, 1] * thetadot_R

    Independent of ``d_L``, ``d_R``, the finger angles and the object's size, as the
    paper observes below Eq. (2).

    Parameters
    ----------
    pose : Pose2D
        Current object pose (its reference point), m and rad.
    sliding_on : Finger or str
        The finger the object slides along.
    palm_width : float
        ``w_p``, m.

    Returns
    -------
    ndarray, shape (3,)
        ``d(x, y, theta) / d theta_hold``: m/rad, m/rad, 1.
    """
    if not isinstance(pose, Pose2D):
        raise KinematicsArgumentError(f"pose must be a Pose2D, got {pose!r}")
    finger = as_finger(sliding_on)
    w = check_scalar("palm_width", palm_width, positive=True)
    if finger is Finger.RIGHT:
        return np.array([-pose.y, pose.x, 1.0])
    return np.array([-pose.y, pose.x - w, 1.0])


def finger_rate(grasp: VFGrasp, state: FingerSpaceState, sliding_on: Finger | str) -> float:
    """Holding finger's angle rate per unit slide, rad/m, from the closure.

    Differentiating the law of cosines of the closure (``r2**2 = r1**2 + w_p**2 -
    2 r1 w_p cos phi`` with ``r2**2 = d**2 + f_w**2``; ``r1`` is fixed while sliding)
    gives ``d phi / d d = d / (r1 w_p sin phi)``. Sliding on the right (object flat on
    the left), ``d theta_L / d d_R = d_R / (r1 w_p sin phi)``; sliding on the left,
    the mirror, ``d theta_R / d d_L = -d_L / (r1 w_p sin psi)``. Chain it with
    :func:`sliding_jacobian` for ``d pose / d d``.

    Parameters
    ----------
    grasp : VFGrasp
        The hand-object pair.
    state : FingerSpaceState
        A feasible state with the object flat on the finger it does not slide on.
    sliding_on : Finger or str
        The finger the object slides along.

    Raises :class:`InfeasibleStateError` for an infeasible state, or a singular one
    (the contact corner on the palm line, ``sin phi = 0``).
    """
    if not isinstance(grasp, VFGrasp):
        raise KinematicsArgumentError(f"grasp must be a VFGrasp, got {grasp!r}")
    side = grasp._side(as_finger(sliding_on).other)
    grasp.require_feasible(state, side.flat_on)
    tri = grasp._triangle_at(side, state)
    s = math.sin(tri.phi)
    if not s > 0.0:
        raise InfeasibleStateError(f"{state} is singular: the contact lies on the palm line")
    _, d_other = side.hold_other(state.d_left, state.d_right)
    return side.angle_sign * d_other / (tri.r1 * side.palm_width * s)
