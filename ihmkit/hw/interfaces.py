"""The hardware interfaces every controller talks to, in SI units.

Real drivers (:mod:`ihmkit.hw.dynamixel`, :mod:`ihmkit.hw.board`,
:mod:`ihmkit.hw.camera`) and the fakes (:mod:`ihmkit.hw.fakes`) implement the same
protocols, so a controller cannot tell a simulated hand from a real one.
A failed read raises (see :mod:`ihmkit.errors`); it never returns a stand-in value.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from ihmkit.state import Finger, Friction, Pose2D

__all__ = [
    "Clock",
    "OperatingMode",
    "ServoBus",
    "FrictionBoard",
    "GripperBoard",
    "PoseSource",
    "StampedPose",
]

Clock = Callable[[], float]
"""A monotonic clock returning seconds (``time.monotonic`` or a simulated clock)."""


class OperatingMode(enum.Enum):
    """Servo control modes, named after the X-series Operating Mode values."""

    CURRENT = "current"
    VELOCITY = "velocity"
    POSITION = "position"
    EXTENDED_POSITION = "extended_position"
    CURRENT_BASED_POSITION = "current_based_position"
    PWM = "pwm"


@runtime_checkable
class ServoBus(Protocol):
    """A bus of named servos. Positions in rad, velocities in rad/s, currents in A."""

    @property
    def motor_names(self) -> tuple[str, ...]: ...

    def read_positions(self, names: Sequence[str] | None = None) -> dict[str, float]: ...

    def read_velocities(self, names: Sequence[str] | None = None) -> dict[str, float]: ...

    def read_currents(self, names: Sequence[str] | None = None) -> dict[str, float]: ...

    def write_goal_positions(self, goals: Mapping[str, float]) -> None: ...

    def write_goal_velocities(self, goals: Mapping[str, float]) -> None: ...

    def write_goal_currents(self, goals: Mapping[str, float]) -> None: ...

    def set_operating_mode(self, name: str, mode: OperatingMode) -> None: ...

    def set_torque(self, enabled: bool, names: Sequence[str] | None = None) -> None: ...

    def close(self) -> None: ...


@runtime_checkable
class FrictionBoard(Protocol):
    """The microcontroller that moves a VF hand's friction surfaces."""

    def set_friction(self, finger: Finger, friction: Friction) -> None:
        """Command one finger's surface and return once the board confirms it."""
        ...

    def read_friction(self) -> dict[Finger, Friction]: ...

    def close(self) -> None: ...


@runtime_checkable
class GripperBoard(Protocol):
    """A parallel gripper's finger separation, m, and its rate, m/s."""

    def command_separation(self, separation: float) -> None: ...

    def read_separation(self) -> tuple[float, float]:
        """Return ``(separation, separation_rate)``."""
        ...

    def close(self) -> None: ...


@dataclass(frozen=True, slots=True)
class StampedPose:
    """An object pose with the clock time at which it was observed."""

    pose: Pose2D
    stamp: float


@runtime_checkable
class PoseSource(Protocol):
    """Latest object pose; raises :class:`ihmkit.errors.StaleFeedbackError` when none is fresh."""

    def latest(self, max_age: float | None = None) -> StampedPose: ...

    def close(self) -> None: ...
