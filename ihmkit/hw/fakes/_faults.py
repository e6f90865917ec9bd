"""Fault injection shared by the in-memory fakes of :mod:`ihmkit.hw.fakes`.

A :class:`FaultInjector` holds pending faults (drop the next N replies, corrupt the
next reply, ...), a disconnect flag and a closed flag. Each fake calls
:meth:`FaultInjector.check` at the start of every operation, before it touches any
state, so a failed call never half-happens and a failed read never returns a value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    ConfigurationError,
    DisconnectedError,
    IhmkitError,
)

__all__ = ["FaultInjector"]

_KINDS = ("any", "read", "write")


@dataclass(slots=True)
class _Rule:
    remaining: int
    exc: type[BaseException] | BaseException
    on: str
    target: str | None


class FaultInjector:
    """Pending faults of one fake device.

    Parameters
    ----------
    device : str
        Name of the device, used in error messages.
    ids : mapping of str to int, optional
        Motor name to id, so that errors carry the ids they concern.
    """

    def __init__(self, device: str, ids: dict[str, int] | None = None) -> None:
        self.device = device
        self.ids = dict(ids or {})
        self._rules: list[_Rule] = []
        self.disconnected = False
        self.closed = False
        self.calls = 0
        self.failures = 0
        self.error_counts: dict[str, int] = {}

    def fail_next(
        self,
        n: int = 1,
        exc: type[BaseException] | BaseException = CommTimeoutError,
        *,
        on: str = "any",
        target: str | None = None,
    ) -> None:
        """Make the next ``n`` matching operations raise ``exc`` (a class or an instance).

        ``on`` is ``"any"``, ``"read"`` or ``"write"``; ``target`` restricts the fault to
        operations that involve that motor (or channel). Rules queue in order.
        """
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigurationError(f"n must be an int >= 1, got {n!r}")
        if on not in _KINDS:
            raise ConfigurationError(f"on must be one of {_KINDS}, got {on!r}")
        is_class = isinstance(exc, type) and issubclass(exc, BaseException)
        if not (is_class or isinstance(exc, BaseException)):
            raise ConfigurationError(f"exc must be an exception class or instance, got {exc!r}")
        self._rules.append(_Rule(n, exc, on, target))

    def corrupt_next(self, n: int = 1, *, on: str = "any", target: str | None = None) -> None:
        """Make the next ``n`` replies arrive corrupt (:class:`ChecksumError`)."""
        self.fail_next(n, ChecksumError, on=on, target=target)

    def clear(self) -> None:
        """Drop all pending faults and reconnect."""
        self._rules.clear()
        self.disconnected = False

    @property
    def pending(self) -> int:
        """Number of faulty operations still queued."""
        return sum(r.remaining for r in self._rules)

    def _ids_of(self, names: Sequence[str]) -> tuple[int, ...]:
        return tuple(self.ids[n] for n in names if n in self.ids)

    def count_failure(self, names: Sequence[str]) -> None:
        """Count one failed operation against each of ``names``."""
        self.failures += 1
        for n in names:
            self.error_counts[n] = self.error_counts.get(n, 0) + 1

    def check(self, op: str, kind: str, names: Sequence[str] = ()) -> None:
        """Raise the fault due for operation ``op`` of ``kind`` on ``names``, if any."""
        self.calls += 1
        ids = self._ids_of(names)
        if self.closed:
            self.count_failure(names)
            raise DisconnectedError(f"{self.device}: {op} after close()", ids=ids)
        if self.disconnected:
            self.count_failure(names)
            raise DisconnectedError(f"{self.device}: {op}: device disconnected", ids=ids)
        for i, rule in enumerate(self._rules):
            if rule.on != "any" and rule.on != kind:
                continue
            if rule.target is not None and rule.target not in names:
                continue
            rule.remaining -= 1
            if rule.remaining <= 0:
                del self._rules[i]
            self.count_failure(names)
            raise self._build(rule.exc, op, names, ids)

    def _build(
        self,
        exc: type[BaseException] | BaseException,
        op: str,
        names: Sequence[str],
        ids: tuple[int, ...],
    ) -> BaseException:
        if isinstance(exc, BaseException):
            return exc
        what = f"{self.device}: {op} {list(names)} (ids {list(ids)}): injected {exc.__name__}"
        if issubclass(exc, IhmkitError):
            try:
                return exc(what, ids=ids)  # type: ignore[call-arg]
            except TypeError:
                return exc(what)
        return exc(what)
