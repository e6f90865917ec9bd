""":class:`HandDevices`, the devices of one hand as one bundle, and :func:`wait_for_pose`,
the wait for a camera's first fresh pose (:data:`FIRST_POSE_TIMEOUT`)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, StaleFeedbackError
from ihmkit.hw.interfaces import (
    Clock,
    FrictionBoard,
    GripperBoard,
    PoseSource,
    ServoBus,
    StampedPose,
)

__all__ = ["DEVICE_KEYS", "FIRST_POSE_POLL", "FIRST_POSE_TIMEOUT", "HandDevices", "wait_for_pose"]

FIRST_POSE_TIMEOUT = 2.0
"""How long a script waits for a camera's first fresh pose after opening it, s.

A chosen bound, not a measured one: a USB camera delivers its first frame some time
after it is opened (the driver starts streaming, auto exposure settles: commonly well
under a second), the marker must then be found in it, and a simulated camera's first
frame comes after its latency (a frame or two). Two seconds covers these with room; a
camera that has shown no marker by then is taken as a setup fault (no marker in view,
the wrong marker id, a covered lens), not waited for longer."""

FIRST_POSE_POLL = 0.01
"""Period of the pose source's polls while waiting for the first pose, s."""

_DEVICES = (
    ("bus", ServoBus),
    ("friction_board", FrictionBoard),
    ("gripper", GripperBoard),
    ("pose_source", PoseSource),
)

DEVICE_KEYS = tuple(name for name, _ in _DEVICES)
"""The device fields of :class:`HandDevices`, in opening order: ``("bus",
"friction_board", "gripper", "pose_source")``; setup steps keyed by these feed
:meth:`HandDevices.from_opened`."""


def wait_for_pose(
    source: PoseSource,
    max_age: float,
    *,
    clock: Clock,
    sleep: Callable[[float], None],
    timeout: float = FIRST_POSE_TIMEOUT,
    poll: float = FIRST_POSE_POLL,
) -> StampedPose:
    """Wait for a pose at most ``max_age`` s old from ``source``, for ``timeout`` s.

    The source is asked at once, then every ``poll`` s of ``clock`` (slept with
    ``sleep``) until ``timeout`` s have passed, and once more at the deadline. Only
    :class:`~ihmkit.errors.StaleFeedbackError` (no pose yet, or too old) is waited out;
    any other error of the source propagates at once.

    Parameters
    ----------
    source : PoseSource
        The camera (or a simulated one).
    max_age : float
        Oldest pose accepted, s.
    clock, sleep : callable
        The hand's clock, s, and its sleep (a simulation's advances its clock).
    timeout : float
        Longest wait, s (default :data:`FIRST_POSE_TIMEOUT`).
    poll : float
        Time between tries, s.

    Returns
    -------
    StampedPose
        The first fresh pose.

    Raises
    ------
    StaleFeedbackError
        When no fresh pose came within ``timeout``; the message says how long it waited
        and why the last try failed (chained from that try's error).
    ConfigurationError
        A negative ``max_age`` or ``timeout``, a ``poll`` that is not positive.
    """
    max_age = check_scalar("max_age", max_age, nonnegative=True)
    timeout = check_scalar("timeout", timeout, nonnegative=True)
    poll = check_scalar("poll", poll, positive=True)
    deadline = float(clock()) + timeout
    while True:
        try:
            return source.latest(max_age)
        except StaleFeedbackError as err:
            left = deadline - float(clock())
            if left <= 0.0:
                raise StaleFeedbackError(
                    f"no object pose at most {max_age:g} s old within {timeout:g} s "
                    f"of waiting (last try: {err})"
                ) from err
        sleep(min(poll, left))


@dataclass(frozen=True, slots=True)
class HandDevices:
    """The devices of one hand, real or simulated, with the clock and sleep they run on.

    What the episode runners of :mod:`ihmkit.experiments` and a user's own loop take as
    ``hand``. Every device is optional: a VF hand has a ``bus``, a ``friction_board``
    and a ``pose_source``, a T42 a ``bus`` and a ``pose_source``, a pivoting gripper a
    ``gripper`` and a ``pose_source``; :meth:`require` says what a method needs.

    Parameters
    ----------
    bus : ServoBus, optional
        The fingers' servos.
    friction_board : FrictionBoard, optional
        The VF hand's friction surfaces.
    gripper : GripperBoard, optional
        A parallel gripper (may be the same board as ``friction_board``; closed once).
    pose_source : PoseSource, optional
        The object's pose (a camera).
    clock : callable
        Monotonic time, s (``time.monotonic``; a simulation's ``SimClock``).
    sleep : callable
        Sleeps ``dt`` s (``time.sleep``; a simulation's ``SimClock.sleep``).

    Notes
    -----
    :meth:`close` closes ``pose_source``, ``gripper``, ``friction_board`` and ``bus`` in
    that order (the reverse of the order a hand is opened in: servos first, camera
    last), each device once, and tries every one even when an earlier one fails.
    The bundle owns its devices: ``with HandDevices(...) as hand:`` closes them on exit.
    """

    bus: ServoBus | None = None
    friction_board: FrictionBoard | None = None
    gripper: GripperBoard | None = None
    pose_source: PoseSource | None = None
    clock: Clock = time.monotonic
    sleep: Callable[[float], None] = time.sleep

    def __post_init__(self) -> None:
        present = False
        for name, protocol in _DEVICES:
            device = getattr(self, name)
            if device is None:
                continue
            present = True
            if not isinstance(device, protocol):
                missing = [
                    m for m in vars(protocol) if not m.startswith("_") and not hasattr(device, m)
                ]
                raise ConfigurationError(
                    f"{name} must be a {protocol.__name__}, got {type(device).__name__}"
                    f" (it has no {', '.join(missing)})"
                )
        if not present:
            raise ConfigurationError("a hand needs at least one device")
        for name in ("clock", "sleep"):
            if not callable(getattr(self, name)):
                raise ConfigurationError(f"{name} must be callable, got {getattr(self, name)!r}")

    @classmethod
    def from_hand(cls, hand: Any) -> HandDevices:
        """The devices of any object that has them as attributes (a ``SimulatedHand``).

        ``bus``, ``friction_board``, ``gripper`` and ``pose_source`` are taken where
        present (missing or None: none), ``clock`` must be there, and ``sleep`` is the
        object's or else its clock's (a ``SimClock`` carries it).
        """
        clock = getattr(hand, "clock", None)
        sleep = getattr(hand, "sleep", None) or getattr(clock, "sleep", None)
        if not callable(clock) or not callable(sleep):
            raise ConfigurationError(
                f"{type(hand).__name__} needs a clock and a sleep (or a clock with sleep)"
            )
        devices = {name: getattr(hand, name, None) for name in DEVICE_KEYS}
        return cls(**devices, clock=clock, sleep=sleep)

    @classmethod
    def from_opened(
        cls,
        opened: Mapping[str, Any],
        *,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> HandDevices:
        """The devices among :func:`~ihmkit.hw.bundle.open_devices`' results: those under
        the keys of :data:`DEVICE_KEYS` (other keys, such as a calibration, are ignored).

        When they do not make a bundle (a device under the wrong key), every one of them
        is closed before the :class:`~ihmkit.errors.ConfigurationError` is raised: the
        setup handed them over open.
        """
        devices = {k: opened.get(k) for k in DEVICE_KEYS}
        try:
            return cls(**devices, clock=clock, sleep=sleep)
        except BaseException:
            for device in reversed([d for d in devices.values() if d is not None]):
                with contextlib.suppress(Exception):  # the bundle's error is the one to see
                    device.close()
            raise

    def parts(self) -> tuple[Any, ...]:
        """The four device fields in :data:`DEVICE_KEYS` order, None where absent (what a
        setup step keyed by :data:`DEVICE_KEYS` returns)."""
        return tuple(getattr(self, k) for k in DEVICE_KEYS)

    def require(self, *names: str, method: str = "this method") -> HandDevices:
        """Return self, or raise naming each device in ``names`` that the hand lacks.

        Raises
        ------
        ConfigurationError
            A name that is not a device field, or a device that is None.
        """
        unknown = [n for n in names if n not in DEVICE_KEYS]
        if unknown:
            raise ConfigurationError(f"no device fields {unknown}; the fields are {DEVICE_KEYS}")
        lacking = [n for n in names if getattr(self, n) is None]
        if lacking:
            raise ConfigurationError(
                f"{method} needs a {' and a '.join(lacking)}; the hand has none"
            )
        return self

    def wait_for_pose(self, max_age: float, *, timeout: float = FIRST_POSE_TIMEOUT) -> StampedPose:
        """The pose source's first fresh pose, waited for on the hand's clock
        (:func:`wait_for_pose`)."""
        self.require("pose_source", method="waiting for a pose")
        return wait_for_pose(
            self.pose_source, max_age, clock=self.clock, sleep=self.sleep, timeout=timeout
        )

    def devices(self) -> tuple[Any, ...]:
        """The distinct devices present, in opening order (``bus`` first)."""
        out: list[Any] = []
        for name in DEVICE_KEYS:
            device = getattr(self, name)
            if device is not None and all(device is not d for d in out):
                out.append(device)
        return tuple(out)

    def close(self) -> None:
        """Close every device, camera first, servos last; raise the first error after
        all were tried (the others as its notes)."""
        _close_all(reversed(self.devices()))

    def __enter__(self) -> HandDevices:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            self.close()
        except Exception as err:
            if exc is None:
                raise
            exc.add_note(f"closing the hand's devices also failed: {type(err).__name__}: {err}")
        return False


def _close_all(devices: Iterable[Any]) -> None:
    """Close each device; raise the first failure once all were tried."""
    failures: list[tuple[Any, Exception]] = []
    for device in devices:
        try:
            device.close()
        except Exception as err:  # noqa: BLE001 - every device is closed, errors kept
            failures.append((device, err))
    if failures:
        first = failures[0][1]
        for device, err in failures[1:]:
            first.add_note(f"closing {type(device).__name__} failed too: {err!r}")
        raise first
