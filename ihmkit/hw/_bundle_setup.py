""":func:`open_devices`: a hand's setup as named :class:`SetupStep`\\ s, undone when one
fails, and recorded in the run log."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ihmkit.errors import ConfigurationError, SetupError
from ihmkit.hw.safety import RunLog

__all__ = ["SetupStep", "open_devices"]


@dataclass(frozen=True, slots=True)
class SetupStep:
    """One named step of setting a hand up, for :func:`open_devices`.

    Parameters
    ----------
    key : str, tuple of str, or None
        Where the step's result goes in the mapping :func:`open_devices` returns (and
        later steps see): one key, a tuple of keys for a step that returns as many
        values (``("pose_source", "camera_model")``), or None for a step whose result is
        not kept (a check; it must not return a device, since nothing would close it).
    name : str
        What the step opens, loads or checks, as a user reads it in a message and in the
        run log: ``"servo bus on /dev/u2d2"``, ``"camera 0"``.
    run : callable
        ``run(got)``, where ``got`` is a read-only mapping of the earlier steps' results
        by key. A result with a ``close()`` method is a device: it is closed again when
        a later step fails. A step that fails must not leave anything of its own open
        (the drivers' ``open`` methods close their port before they raise).
    """

    key: str | tuple[str, ...] | None
    name: str
    run: Callable[[Mapping[str, Any]], Any]

    def __post_init__(self) -> None:
        keys = self.key if isinstance(self.key, tuple) else (self.key,)
        if self.key is not None and not all(isinstance(k, str) and k for k in keys):
            raise ConfigurationError(
                f"step key must be a non-empty str, a tuple of them or None: {self.key!r}"
            )
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigurationError(f"step name must be a non-empty str, got {self.name!r}")
        if not callable(self.run):
            raise ConfigurationError(f"step {self.name!r}: run must be callable")


def open_devices(steps: Iterable[SetupStep], *, log: RunLog | None = None) -> dict[str, Any]:
    """Run setup steps in order; on a failure close what they opened and say which failed.

    Parameters
    ----------
    steps : iterable of SetupStep
        The steps, in order; keys must be unique.
    log : RunLog, optional
        Gets a ``setup`` record (``steps``: the names) when every step succeeded, or a
        ``setup_failed`` record (``step``, ``completed``, ``error``, and
        ``close_errors`` when closing the opened devices failed too) when one failed.

    Returns
    -------
    dict
        The kept results by key, in step order. The caller owns the devices among them
        (hand them to a :class:`HandDevices`, which closes them).

    Raises
    ------
    SetupError
        When a step raised an :class:`Exception`: naming the step, chained from its
        error, after every result of the earlier steps that has a ``close()`` was closed
        (last opened first).
    ConfigurationError
        A step that is not a :class:`SetupStep`, or a key used twice (before any step
        runs).

    Notes
    -----
    A ``KeyboardInterrupt`` (any :class:`BaseException` that is not an
    :class:`Exception`) during a step closes the devices and is logged the same way,
    then propagates unwrapped.
    """
    steps = list(steps)
    seen: set[str] = set()
    for step in steps:
        if not isinstance(step, SetupStep):
            raise ConfigurationError(f"steps must be SetupStep objects, got {step!r}")
        keys = () if step.key is None else step.key if isinstance(step.key, tuple) else (step.key,)
        for key in keys:
            if key in seen:
                raise ConfigurationError(f"setup step key {key!r} is used twice")
            seen.add(key)
    got: dict[str, Any] = {}
    opened: list[Any] = []
    done: list[str] = []
    for step in steps:
        try:
            result = step.run(MappingProxyType(got))
            for value in _kept(step, result):  # owned from here: closed if a step fails
                if callable(getattr(value, "close", None)) and all(value is not o for o in opened):
                    opened.append(value)
            values = _unpack(step, result)
        except BaseException as err:
            close_errors = _close_quietly(reversed(opened))
            if log is not None and not log.closed:
                record: dict[str, Any] = {"step": step.name, "completed": done, "error": err}
                if close_errors:
                    record["close_errors"] = close_errors
                log.event("setup_failed", **record)
            if not isinstance(err, Exception):
                raise
            failure = SetupError(step.name, err, done)
            for note in close_errors:
                failure.add_note(f"closing an opened device failed: {note}")
            raise failure from err
        got.update(values)
        done.append(step.name)
    if log is not None and not log.closed:
        log.event("setup", steps=done)
    return got


def _kept(step: SetupStep, result: Any) -> tuple[Any, ...]:
    """The values of a result that the setup keeps (and so owns)."""
    if step.key is None:
        return ()
    if isinstance(step.key, tuple) and isinstance(result, tuple | list):
        return tuple(result)
    return (result,)


def _unpack(step: SetupStep, result: Any) -> list[tuple[str, Any]]:
    if step.key is None:
        return []
    if not isinstance(step.key, tuple):
        return [(step.key, result)]
    values = tuple(result) if isinstance(result, tuple | list) else None
    if values is None or len(values) != len(step.key):
        raise ConfigurationError(
            f"step {step.name!r} must return {len(step.key)} values for keys {step.key}, "
            f"got {result!r}"
        )
    return list(zip(step.key, values, strict=True))


def _close_quietly(devices: Iterable[Any]) -> list[str]:
    """Close each device; the failures as text (the setup's own error is the one raised)."""
    errors = []
    for device in devices:
        try:
            device.close()
        except Exception as err:  # noqa: BLE001 - the step's error matters more
            errors.append(f"{type(device).__name__}: {type(err).__name__}: {err}")
    return errors
