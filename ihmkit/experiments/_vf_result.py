"""The outcome of one VF-hand episode and its builders (VF paper, Sec. 3, Tables 1-4).

* :class:`VFEpisodeResult` - the paper's metrics of one episode (final error, switching
  actions, path length, time) with its trajectory, plan and run record.
* :func:`episode_result` - the result of an episode that ran, from its measured
  trajectory, the final camera poses and the hand I/O's counters.
* :func:`refused_result` - the result of an episode refused before any motion (an
  unreachable goal, a fault while measuring the start), written to the run log.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ihmkit.errors import InfeasibleStateError
from ihmkit.experiments._vf_io import VFHandIO, flat_on
from ihmkit.kinematics import VFGrasp
from ihmkit.servo import measured_state
from ihmkit.state import FingerSpaceState, Pose2D, wrap_angle

__all__ = ["VFEpisodeResult", "episode_result", "refused_result"]

_PATH_DEADBAND = 0.001  # m: camera noise is not path (see VFEpisodeResult.path_length_m)


@dataclass(frozen=True, slots=True, eq=False)
class VFEpisodeResult:
    """The outcome of one episode, with the VF paper's metrics (Tables 1-4).

    Parameters
    ----------
    method : str
        ``"planner"`` (feedforward), ``"servo"`` or ``"hybrid"``.
    reached : bool
        The measured position ended within the tolerance, on the goal's face.
    reason : str
        ``reached``; ``completed`` (the feedforward plan ran to its end, outside the
        tolerance); ``timeout``; ``lost_grasp``; ``unreachable`` (refused before any
        motion); ``fault`` (a device fault, stale camera, unconfirmed switch, ...).
    message : str
        What happened, for a reason other than ``reached``.
    error_m : float or None
        Final position error, m, from the mean of five camera poses taken after the
        hand has held still for ``settle`` s (as the paper measured it; the last ticks'
        poses when the camera no longer answers); None when no pose was measured.
    orientation_error_rad : float or None
        Final orientation error of the same poses, rad.
    face_reached : bool
        The object ended on the goal's face (the paper's discrete rotation reference).
    switches : int
        Friction-mode changes after the first mode (the paper's switching actions).
    path_length_m : float
        Length of the measured object path, m, accumulated in steps of at least 1 mm so
        that camera noise does not count as motion.
    time_s : float
        Episode time from the first command to the end, s of the hand's clock.
    replans : int
        Hybrid: times it planned again from the measured state.
    trajectory : ndarray, shape (n, 4)
        Measured ``[t, x, y, theta]`` at every tick (s, m, m, rad).
    planned : ndarray, shape (p, 3)
        The first plan's poses ``[x, y, theta]`` (empty for visual servoing).
    via_points : ndarray, shape (v, 3)
        The first plan's via-point poses.
    start, goal : Pose2D
        Measured start pose and goal pose.
    start_state, goal_state : FingerSpaceState or None
        Both in finger space, with the model.
    ticks : int
        Control ticks run.
    """

    method: str
    reached: bool
    reason: str
    message: str
    error_m: float | None
    orientation_error_rad: float | None
    face_reached: bool
    switches: int
    path_length_m: float
    time_s: float
    replans: int
    trajectory: np.ndarray
    planned: np.ndarray
    via_points: np.ndarray
    start: Pose2D | None
    goal: Pose2D | None
    start_state: FingerSpaceState | None
    goal_state: FingerSpaceState | None
    ticks: int
    extra: dict = field(default_factory=dict)

    def to_record(self) -> dict[str, Any]:
        """The JSON-ready run record of ``ihmkit experiment vf --json`` (no trajectory)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name in ("trajectory", "planned", "via_points", "extra"):
                continue
            v = getattr(self, f.name)
            if isinstance(v, Pose2D):
                v = [v.x, v.y, v.theta]
            elif isinstance(v, FingerSpaceState):
                v = [v.d_left, v.d_right, v.face]
            out[f.name] = v
        out.update(self.extra)
        return out


def _path_length(xy: np.ndarray) -> float:
    """Length of a measured path ``xy`` (shape (n, 2), m), in steps of at least
    1 mm so that camera noise does not count as motion, m."""
    total, anchor = 0.0, None
    for p in xy:
        if anchor is None:
            anchor = p
            continue
        d = float(np.hypot(*(p - anchor)))
        if d >= _PATH_DEADBAND:
            total += d
            anchor = p
    return total


def refused_result(method, message, write, goal_pose=None, start=None, start_state=None,
                   goal_state=None, reason="unreachable") -> VFEpisodeResult:  # fmt: skip
    """The result of an episode that ended before any motion with ``reason``; its
    record is written with ``write`` (the run log's writer)."""
    result = VFEpisodeResult(
        method=method, reached=False, reason=reason, message=message, error_m=None,
        orientation_error_rad=None, face_reached=False, switches=0, path_length_m=0.0,
        time_s=0.0, replans=0, trajectory=np.zeros((0, 4)), planned=np.zeros((0, 3)),
        via_points=np.zeros((0, 3)), start=start, goal=goal_pose, start_state=start_state,
        goal_state=goal_state, ticks=0,
    )  # fmt: skip
    write({"event": "result", **result.to_record()})
    return result


def episode_result(
    method, info, traj, model: VFGrasp, goal_pose, goal_state, start_pose, start_state,
    time_s, io: VFHandIO, ticks, final=(),
) -> VFEpisodeResult:  # fmt: skip
    """The result of an episode that ran.

    ``info`` holds the run's ``reason``, ``message``, ``plan`` and ``controller``;
    ``traj`` its measured ``(t, x, y, theta)`` per tick. The errors come from the mean
    of the ``final`` camera poses (``[t, x, y, theta]`` rows) or, without them, of the
    last five ticks' poses; the face from the last measurement, on ``model``.
    """
    arr = np.array(traj, dtype=float).reshape(-1, 4)
    error = orient = None
    face_ok = False
    if len(arr) and goal_pose is not None:
        tail = np.array(final, float) if len(final) else arr[-max(1, min(len(arr), 5)) :]
        x, y = float(tail[:, 1].mean()), float(tail[:, 2].mean())
        th = float(np.angle(np.exp(1j * tail[:, 3]).mean()))
        error = math.hypot(x - goal_pose.x, y - goal_pose.y)
        orient = abs(wrap_angle(th - goal_pose.theta))
        last = io.last
        if last is not None:
            with contextlib.suppress(InfeasibleStateError):
                flat = flat_on(io.mode)
                st = measured_state(model, last.pose, last.theta_left, last.theta_right, flat)
                face_ok = st.face == goal_state.face
    reason = info["reason"]
    reached = reason == "reached"
    plan = info["plan"]
    controller = info["controller"]
    planned = np.array([p.as_array() for p in plan.poses]) if plan is not None else np.zeros((0, 3))
    vias = (
        np.array([v.pose.as_array() for v in plan.via_points]).reshape(-1, 3)
        if plan is not None
        else np.zeros((0, 3))
    )
    extra = {"reseats": io.reseats}
    if plan is not None:
        extra["plan_steps"] = len(plan.actions)
        extra["plan_switches"] = plan.switches
        extra["plan_path_length_m"] = plan.path_length_m
    return VFEpisodeResult(
        method=method,
        reached=reached,
        reason=reason,
        message=info["message"],
        error_m=error,
        orientation_error_rad=orient,
        face_reached=face_ok,
        switches=io.switches,
        path_length_m=_path_length(arr[:, 1:3]) if len(arr) else 0.0,
        time_s=time_s,
        replans=getattr(controller, "replans", 0),
        trajectory=arr,
        planned=planned,
        via_points=vias,
        start=start_pose,
        goal=goal_pose,
        start_state=start_state,
        goal_state=goal_state,
        ticks=ticks,
        extra=extra,
    )
