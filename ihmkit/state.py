"""The state vocabulary shared by every method in ihmkit.

Frozen, slotted dataclasses validated on construction; change them with
:func:`dataclasses.replace`. Units are SI: metres, radians, seconds.

* :class:`Pose2D` - a planar object pose in the hand frame.
* :class:`Finger`, :class:`Friction`, :class:`FrictionMode` - the variable-friction
  hand's surfaces; the three useful modes of the VF paper are class constants.
* :class:`FingerSpaceState` - a VF grasp in finger space ``(d_L, d_R, face)``,
  the planner's state ``s = (d_L, d_R, alpha)`` of the VF paper.
* :class:`HandState` - what a controller sees each tick, for any of the three hands
  (VF hand, T42, parallel gripper pivoting a tool).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from ihmkit._validation import check_array, check_scalar
from ihmkit.errors import ConfigurationError

__all__ = [
    "Pose2D",
    "Finger",
    "Friction",
    "FrictionMode",
    "FingerSpaceState",
    "HandState",
    "wrap_angle",
]


def wrap_angle(angle: float) -> float:
    """Wrap an angle in radians to ``(-pi, pi]``."""
    out = math.remainder(angle, 2.0 * math.pi)
    return math.pi if out == -math.pi else out


@dataclass(frozen=True, slots=True)
class Pose2D:
    """Planar pose of an object in the hand frame.

    Parameters
    ----------
    x, y : float
        Position of the object's reference point (its centroid), m. The hand frame has
        its origin at the left finger joint, +x towards the right joint, +y along the
        fingers.
    theta : float
        Orientation of the object's body frame, rad, counter-clockwise from +x.
    """

    x: float
    y: float
    theta: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta"):
            object.__setattr__(self, name, check_scalar(f"Pose2D.{name}", getattr(self, name)))

    def as_array(self) -> np.ndarray:
        """Return ``[x, y, theta]`` as a float64 array, shape (3,)."""
        return np.array([self.x, self.y, self.theta])

    @classmethod
    def from_array(cls, xyt) -> Pose2D:
        """Build a pose from an array-like ``[x, y, theta]``, shape (3,)."""
        arr = check_array("pose", xyt, (3,))
        return cls(float(arr[0]), float(arr[1]), float(arr[2]))

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance between the two positions, m."""
        return math.hypot(self.x - other.x, self.y - other.y)


class Finger(enum.Enum):
    """One of the two fingers of a two-finger hand."""

    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> Finger:
        return Finger.RIGHT if self is Finger.LEFT else Finger.LEFT


class Friction(enum.Enum):
    """Surface state of a variable-friction finger."""

    HIGH = "high"
    LOW = "low"


@dataclass(frozen=True, slots=True)
class FrictionMode:
    """The friction surfaces of both fingers, ``{left, right}`` in the VF paper.

    The useful modes are the class constants (VF paper, Sec. 2):

    * ``SLIDE_ON_RIGHT`` = {high, low}: the object sticks to the left finger and
      slides along the right one (only ``d_R`` changes).
    * ``SLIDE_ON_LEFT`` = {low, high}: sticks to the right finger, slides along the
      left (only ``d_L`` changes).
    * ``ROTATE`` = {high, high}: the object pivots between the fingers.

    {low, low} can be constructed (it is a surface setting a board may report) but
    holds nothing; :attr:`is_useful` is False for it.
    """

    left: Friction
    right: Friction

    def __post_init__(self) -> None:
        for name in ("left", "right"):
            value = getattr(self, name)
            if not isinstance(value, Friction):
                try:
                    value = Friction(value)
                except ValueError as err:
                    raise ConfigurationError(
                        f"FrictionMode.{name} must be 'high' or 'low', got {value!r}"
                    ) from err
                object.__setattr__(self, name, value)

    @property
    def is_useful(self) -> bool:
        return not (self.left is Friction.LOW and self.right is Friction.LOW)

    @property
    def sliding_finger(self) -> Finger | None:
        """The finger the object slides along, or None when it does not slide."""
        if self.left is Friction.HIGH and self.right is Friction.LOW:
            return Finger.RIGHT
        if self.left is Friction.LOW and self.right is Friction.HIGH:
            return Finger.LEFT
        return None

    @property
    def holding_finger(self) -> Finger | None:
        """The finger the object sticks to (is flat on) while sliding, else None."""
        sliding = self.sliding_finger
        return None if sliding is None else sliding.other

    def __str__(self) -> str:
        return f"{{{self.left.value}, {self.right.value}}}"


FrictionMode.SLIDE_ON_RIGHT = FrictionMode(Friction.HIGH, Friction.LOW)  # type: ignore[attr-defined]
FrictionMode.SLIDE_ON_LEFT = FrictionMode(Friction.LOW, Friction.HIGH)  # type: ignore[attr-defined]
FrictionMode.ROTATE = FrictionMode(Friction.HIGH, Friction.HIGH)  # type: ignore[attr-defined]


@dataclass(frozen=True, slots=True)
class FingerSpaceState:
    """A VF grasp in finger space: the planner's state ``s = (d_L, d_R, alpha)``.

    Parameters
    ----------
    d_left : float
        Distance along the left finger from its joint to the object's contact
        corner on that finger, m.
    d_right : float
        The same on the right finger, m.
    face : int
        Index of the object face that lies against the left finger (see
        :class:`ihmkit.kinematics.Polygon`); together with the shape it fixes the
        object's orientation relative to the fingers (``alpha`` in the VF paper).
    """

    d_left: float
    d_right: float
    face: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "d_left", check_scalar("d_left", self.d_left, positive=True))
        object.__setattr__(self, "d_right", check_scalar("d_right", self.d_right, positive=True))
        if isinstance(self.face, bool) or not isinstance(self.face, int | np.integer):
            raise ConfigurationError(f"face must be an int, got {self.face!r}")
        if self.face < 0:
            raise ConfigurationError(f"face must be >= 0, got {self.face}")
        object.__setattr__(self, "face", int(self.face))


def _frozen_vector(name: str, value, length: int | None = None) -> np.ndarray:
    arr = check_array(name, value, (length,))
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True)
class HandState:
    """What a controller sees at one tick, for any two-finger hand.

    Parameters
    ----------
    time : float
        Time stamp, s (from the injected clock).
    positions : array_like, shape (n,)
        Actuator positions in SI units (rad for servos, m for a gripper's separation).
    velocities : array_like, shape (n,)
        Actuator velocities (rad/s or m/s); zeros when unknown.
    object_pose : Pose2D or None
        Latest object pose, when a pose source saw it.
    object_twist : array_like, shape (3,), optional
        Object velocity ``[xdot, ydot, thetadot]`` (m/s, rad/s) where it is known.
    friction : FrictionMode or None
        Surface state of a VF hand; None for hands without variable friction.
    """

    time: float
    positions: np.ndarray
    velocities: np.ndarray
    object_pose: Pose2D | None = None
    object_twist: np.ndarray | None = None
    friction: FrictionMode | None = None
    names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", check_scalar("HandState.time", self.time))
        pos = _frozen_vector("HandState.positions", self.positions)
        vel = _frozen_vector("HandState.velocities", self.velocities)
        if pos.shape != vel.shape:
            raise ConfigurationError(
                f"HandState.velocities must match positions' shape {pos.shape}, got {vel.shape}"
            )
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "velocities", vel)
        if self.object_pose is not None and not isinstance(self.object_pose, Pose2D):
            raise ConfigurationError(
                f"HandState.object_pose must be a Pose2D or None, got {self.object_pose!r}"
            )
        if self.object_twist is not None:
            object.__setattr__(
                self, "object_twist", _frozen_vector("HandState.object_twist", self.object_twist, 3)
            )
        if self.friction is not None and not isinstance(self.friction, FrictionMode):
            raise ConfigurationError(
                f"HandState.friction must be a FrictionMode or None, got {self.friction!r}"
            )
        names = tuple(self.names)
        if names and len(names) != pos.shape[0]:
            raise ConfigurationError(
                f"HandState.names must name each of the {pos.shape[0]} actuators, got {names!r}"
            )
        object.__setattr__(self, "names", names)
