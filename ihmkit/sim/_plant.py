"""The plant seam: what a simulated hand asks of an object's physics."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from ihmkit.state import FrictionMode, Pose2D

__all__ = ["ActuatorState", "Plant"]


@dataclass(frozen=True, slots=True)
class ActuatorState:
    """What a plant sees of the hand at one substep (ground truth, no faults, no noise).

    Parameters
    ----------
    time : float
        Simulated time, s.
    positions, velocities, currents : mapping of str to float
        Per servo, rad, rad/s and A.
    torque : mapping of str to bool
        Whether each servo is powered.
    friction : FrictionMode or None
        The surfaces, when the hand has a friction board.
    separation : float or None
        A parallel gripper's finger separation, m, when the hand has one.
    """

    time: float
    positions: Mapping[str, float]
    velocities: Mapping[str, float]
    currents: Mapping[str, float]
    torque: Mapping[str, bool]
    friction: FrictionMode | None = None
    separation: float | None = None


@runtime_checkable
class Plant(Protocol):
    """An object's physics in a simulated hand.

    ``step(dt, actuators)`` advances the object by ``dt`` s (``dt`` may be 0: sync to
    the actuators without moving time). It may return a mapping of servo positions,
    rad, to impose on the fingers (a contact that blocks them), or None.
    """

    def step(self, dt: float, actuators: ActuatorState) -> Mapping[str, float] | None: ...

    @property
    def object_pose(self) -> Pose2D: ...
