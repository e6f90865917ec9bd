"""What a VF-hand episode settles before any motion (VF paper, Secs. 2-3).

* :func:`goal_of` - the goal in finger space and as a pose, on the controller's model
  (a goal pose near one of the model's grasps is that grasp).
* :func:`control_options` - the controllers' options from a
  :class:`~ihmkit.experiments._vf_options.VFControlOptions` and single keywords.
* :func:`planning_model_planner` - the planner on the model with the workspace shrunk.
* :func:`make_controller` - the method's controller, planned from the measured start;
  an unreachable goal raises here, before the hand moves.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import fields, replace

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.experiments._vf_control import (
    FeedforwardController,
    HybridController,
    ServoController,
    snap_to_lattice,
)
from ihmkit.experiments._vf_options import VFControlOptions
from ihmkit.kinematics import VFGrasp
from ihmkit.servo import nearest_state, turn_directions, turn_location
from ihmkit.state import Finger, FingerSpaceState, Pose2D

__all__ = ["control_options", "goal_of", "make_controller", "planning_model_planner"]

_GOAL_MATCH = 0.01  # m: a goal pose this close to one of the model's grasps is that grasp


def goal_of(model: VFGrasp, goal) -> tuple[FingerSpaceState, Pose2D]:
    """``goal`` (a Pose2D or a FingerSpaceState) as both, on ``model``; raises
    :class:`InfeasibleStateError` when it is no grasp of the model (a pose more than
    1 cm from any)."""
    if isinstance(goal, FingerSpaceState):
        for side in Finger:
            if model.is_feasible(goal, side):
                return goal, model.pose(goal, side)
        reasons = "; ".join(f"{s.value}: {model.violation(goal, s)}" for s in Finger)
        raise InfeasibleStateError(f"goal {goal} is outside the model's workspace ({reasons})")
    if isinstance(goal, Pose2D):
        for side in Finger:
            with contextlib.suppress(InfeasibleStateError):
                return model.finger_state(goal, side, tol=1e-4), goal
        # not exactly a grasp of the model (its object is not the real one): the model's
        # state nearest to it, if it is near
        state, dist = nearest_state(model, goal)
        if dist > _GOAL_MATCH:
            raise InfeasibleStateError(
                f"goal {goal} is {dist * 100:.1f} cm from any grasp of the model "
                f"{model.polygon.name} (at most {_GOAL_MATCH * 100:g} cm)"
            )
        return state, goal
    raise ConfigurationError(f"goal must be a Pose2D or a FingerSpaceState, got {goal!r}")


def control_options(options, control: dict) -> VFControlOptions:
    """``options`` (None: the defaults) with the single ``control`` keywords replaced;
    raises :class:`ConfigurationError` on anything else or an unknown keyword."""
    if options is not None and not isinstance(options, VFControlOptions):
        raise ConfigurationError(
            f"options must be a VFControlOptions (single ones may be keywords), got {options!r}"
        )
    opts = options if options is not None else VFControlOptions()
    if control:
        unknown = sorted(set(control) - {f.name for f in fields(VFControlOptions)})
        if unknown:
            raise ConfigurationError(f"unknown options {unknown}")
        opts = replace(opts, **control)
    return opts


def planning_model_planner(model: VFGrasp, margin: float = 0.003):
    """A :class:`~ihmkit.search.VFPlanner` on the model with the workspace shrunk by
    ``margin``: contacts ``margin`` m inside the contact range and the finger limits
    ``margin / 0.1 m`` rad (at least 3 deg) inside theirs, so that a plan never runs
    along the very edge where a hand that is not the model loses the object."""
    from ihmkit.search import VFPlanner

    margin = check_scalar("plan_margin", margin, nonnegative=True)
    h = model.hand
    lo, hi = h.contact_range
    dth = max(margin / 0.1, math.radians(3.0))
    inner = replace(
        h,
        contact_range=(lo + margin, hi - margin),
        theta_left_limits=(h.theta_left_limits[0], h.theta_left_limits[1] - dth),
        theta_right_limits=(h.theta_right_limits[0] + dth, h.theta_right_limits[1]),
    )
    return VFPlanner(VFGrasp(inner, model.polygon), snap_rotations=True)


def make_controller(method, model, goal_state, goal_pose, opts, dt, start, planner, eps, beta,
                    plan_margin):  # fmt: skip
    """Build the method's controller; raises NoPathError/InfeasibleStateError if the goal
    is unreachable from the measured start.

    ``"servo"`` checks that every turn on the way is feasible somewhere on its face;
    ``"planner"`` and ``"hybrid"`` plan from the start snapped to the planner's lattice
    (``planner``, or :func:`planning_model_planner` with ``plan_margin``) with the
    weights ``eps`` and ``beta`` (Eqs. 4-6 of the VF paper)."""
    if method == "servo":
        face = start.face
        for turn in turn_directions(model.n_faces, face, goal_state.face):
            # one location per face on the way, for its check: raises when a turn is
            # nowhere feasible
            turn_location(
                model, FingerSpaceState(start.d_left, start.d_right, face), turn, margin=0.0
            )
            face = (face - 1) % model.n_faces if turn.value == "cw" else (face + 1) % model.n_faces
        return ServoController(model, goal_state, goal_pose, opts, dt)
    if planner is None:
        planner = planning_model_planner(model, plan_margin)
    snapped_goal = snap_to_lattice(planner, goal_state)
    plan = planner.plan(snap_to_lattice(planner, start), snapped_goal, epsilon=eps, beta=beta)
    if method == "planner":
        return FeedforwardController(model, goal_state, goal_pose, opts, dt, plan)
    return HybridController(model, goal_state, goal_pose, opts, dt, plan, planner)
