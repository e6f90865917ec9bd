"""The simplest plant: an object rigidly tied to the actuators."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ihmkit.errors import ConfigurationError
from ihmkit.sim._plant import ActuatorState
from ihmkit.state import Pose2D, wrap_angle

__all__ = ["RigidObjectPlant"]


class RigidObjectPlant:
    """An object rigidly tied to the actuators: ``pose = pose_of(actuators)``.

    The simplest plant that exercises :class:`SimulatedHand` for real (a grasped object
    that goes where the fingers take it). The VF-hand, T42 and gravity-pivoting plants
    come with their issues.

    Parameters
    ----------
    pose_of : callable
        Maps an :class:`ActuatorState` to the object's :class:`~ihmkit.state.Pose2D`.
    initial : Pose2D, optional
        Pose before the first step.
    """

    def __init__(
        self, pose_of: Callable[[ActuatorState], Pose2D], initial: Pose2D | None = None
    ) -> None:
        if not callable(pose_of):
            raise ConfigurationError(f"pose_of must be callable, got {pose_of!r}")
        self.pose_of = pose_of
        self._pose = Pose2D(0.0, 0.0, 0.0) if initial is None else initial
        self._twist = np.zeros(3)

    @property
    def object_pose(self) -> Pose2D:
        return self._pose

    @property
    def object_twist(self) -> np.ndarray:
        """``[xdot, ydot, thetadot]`` over the last step, m/s and rad/s, shape (3,)."""
        return self._twist.copy()

    def step(self, dt: float, actuators: ActuatorState) -> None:
        new = self.pose_of(actuators)
        if not isinstance(new, Pose2D):
            raise ConfigurationError(f"pose_of must return a Pose2D, got {new!r}")
        if dt > 0.0:
            old = self._pose
            self._twist = (
                np.array([new.x - old.x, new.y - old.y, wrap_angle(new.theta - old.theta)]) / dt
            )
        self._pose = new
        return None
