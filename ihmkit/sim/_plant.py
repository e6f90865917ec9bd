"""The plant seam: what a simulated hand asks of an object's physics."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol, runtime_checkable

from ihmkit.state import FrictionMode, Pose2D

__all__ = ["ActuatorState", "ImposedMotion", "Plant"]

_EMPTY: Mapping = MappingProxyType({})


def _empty() -> Mapping:
    return _EMPTY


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
    modes : mapping of str to OperatingMode
        Per servo, its operating mode (:class:`ihmkit.hw.interfaces.OperatingMode`), so
        that a plant can tell a position-controlled finger from one pushing in current
        mode; empty when the hand does not say.
    """

    time: float
    positions: Mapping[str, float]
    velocities: Mapping[str, float]
    currents: Mapping[str, float]
    torque: Mapping[str, bool]
    friction: FrictionMode | None = None
    separation: float | None = None
    modes: Mapping[str, object] = field(default_factory=_empty)


@dataclass(frozen=True, slots=True)
class ImposedMotion:
    """Finger motion a plant imposes through the seam (a contact that moves or blocks them).

    Parameters
    ----------
    positions : mapping of str to float
        Servo positions to impose, rad.
    velocities : mapping of str to float, optional
        Servo velocities to report with them, rad/s (0 for a blocked finger). Servos
        named in ``positions`` but not here keep the velocity their own dynamics gave.
    """

    positions: Mapping[str, float]
    velocities: Mapping[str, float] = field(default_factory=_empty)


@runtime_checkable
class Plant(Protocol):
    """An object's physics in a simulated hand.

    ``step(dt, actuators)`` advances the object by ``dt`` s (``dt`` may be 0: sync to
    the actuators without moving time). It may return what to impose on the fingers (a
    contact that moves or blocks them): a mapping of servo positions, rad, or an
    :class:`ImposedMotion` with positions and velocities (a blocked finger reads zero
    velocity); or None.
    """

    def step(
        self, dt: float, actuators: ActuatorState
    ) -> Mapping[str, float] | ImposedMotion | None: ...

    @property
    def object_pose(self) -> Pose2D: ...
