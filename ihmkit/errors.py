"""One exception hierarchy for ihmkit.

Every class derives from :class:`IhmkitError` *and* from the builtin that fits
it, so callers may catch either ``ihmkit.errors.ConfigurationError`` or plain
``ValueError``. Hardware faults carry the motor ids (or the port) they concern.
"""

from __future__ import annotations

__all__ = [
    "IhmkitError",
    "ConfigurationError",
    "ShapeError",
    "InfeasibleStateError",
    "KinematicsArgumentError",
    "NoPathError",
    "CommunicationError",
    "CommTimeoutError",
    "ChecksumError",
    "PacketError",
    "DisconnectedError",
    "PortBusyError",
    "HardwareFault",
    "ServoHardwareError",
    "StaleFeedbackError",
    "GraspLostError",
    "SafetyLimitError",
    "SetupError",
    "MissingDependencyError",
]


class IhmkitError(Exception):
    """Base class of every error ihmkit raises on purpose."""


class ConfigurationError(IhmkitError, ValueError):
    """A value handed to ihmkit is malformed, out of range or inconsistent."""


class ShapeError(ConfigurationError):
    """An object shape is not a valid convex polygon (or does not fit the hand)."""


class InfeasibleStateError(IhmkitError, ValueError):
    """A grasp state violates the hand's kinematics (closure, limits, contact range)."""


class KinematicsArgumentError(ConfigurationError, InfeasibleStateError):
    """A malformed argument to :mod:`ihmkit.kinematics`, not an infeasible state.

    A face index the object does not have, a side or turn name that is neither
    of the two, a value that is not a state or a pose, a non-finite tolerance.
    It is a :class:`ConfigurationError`; ihmkit 0.1 raised
    :class:`InfeasibleStateError` for these, so it derives from that too for one
    release, and ``except InfeasibleStateError`` keeps catching them until 0.2.
    """


class NoPathError(IhmkitError, RuntimeError):
    """A planner found no plan: the goal is unreachable or a search limit was hit."""

    def __init__(self, message: str, *, reason: str = "exhausted", expansions: int = 0):
        super().__init__(message)
        self.reason = reason
        self.expansions = expansions


class CommunicationError(IhmkitError, ConnectionError):
    """A transaction with a device failed (after any retries)."""

    def __init__(self, message: str, *, ids: tuple[int, ...] = (), tries: int = 0):
        super().__init__(message)
        self.ids = tuple(ids)
        self.tries = tries


class CommTimeoutError(CommunicationError, TimeoutError):
    """A device did not answer within its deadline."""


class ChecksumError(CommunicationError):
    """A reply arrived with a bad checksum or CRC."""


class PacketError(CommunicationError):
    """A reply was short, malformed, or came from the wrong device."""


class DisconnectedError(CommunicationError):
    """The port or adapter vanished (unplugged, closed underneath us)."""


class PortBusyError(CommunicationError):
    """The port is owned by another process or another transaction."""


class HardwareFault(IhmkitError, RuntimeError):
    """A device reports a fault of its own (error byte, overload, overheating)."""

    def __init__(self, message: str, *, ids: tuple[int, ...] = (), code: int = 0):
        super().__init__(message)
        self.ids = tuple(ids)
        self.code = code


class ServoHardwareError(HardwareFault):
    """A servo's status packet or Hardware Error Status register flags an error."""


class StaleFeedbackError(HardwareFault):
    """Feedback (a pose, a position) is older than the watchdog allows."""


class GraspLostError(HardwareFault):
    """The object left the grasp (it would leave the fingers, drop, or pass a finger's
    limit). A simulated plant raises it from the step that would lose the object, so the
    simulation never continues from an impossible state; a controller raises it when its
    measurements show the loss on a real hand."""


class SafetyLimitError(ConfigurationError):
    """A command would exceed a configured position, current or velocity limit."""


class SetupError(IhmkitError, RuntimeError):
    """Setting a hand up failed at a named step (opening a port, loading a file, the first
    camera pose); what was opened before that step has been closed again.

    The error of the step itself is the ``__cause__`` (also :attr:`cause`), with its own
    type (a :class:`DisconnectedError` for a missing port, a :class:`ConfigurationError`
    for a calibration made for another hand, ...). The message is one line.

    Parameters
    ----------
    step : str
        The step that failed, as a user reads it (``"servo bus on /dev/u2d2"``).
    cause : Exception
        What the step raised.
    completed : sequence of str
        The steps done before it (their devices closed again).
    """

    def __init__(self, step: str, cause: BaseException, completed=()) -> None:
        detail = " ".join(str(cause).split()) or "(no message)"
        super().__init__(f"{step} failed: {type(cause).__name__}: {detail}")
        self.step = step
        self.completed = tuple(completed)
        self.__cause__ = cause

    @property
    def cause(self) -> BaseException | None:
        """What the failing step raised."""
        return self.__cause__


class MissingDependencyError(IhmkitError, ImportError):
    """An optional dependency (an ihmkit extra such as ``hw`` or ``vision``) is missing."""
