"""Bases shared by the fakes: fault-injection shortcuts and lazy time keeping."""

from __future__ import annotations

from ihmkit._validation import check_scalar
from ihmkit.errors import CommTimeoutError
from ihmkit.hw.fakes._faults import FaultInjector
from ihmkit.hw.interfaces import Clock

__all__: list[str] = []


class _Faulty:
    """Fault-injection shortcuts shared by every fake (each has a ``faults`` injector)."""

    faults: FaultInjector

    def fail_next(self, n: int = 1, exc=CommTimeoutError, *, on: str = "any", target=None):
        """Make the next ``n`` operations raise ``exc`` (default: a dropped reply).

        ``on`` is ``"any"``, ``"read"`` or ``"write"``; ``target`` limits the fault to
        operations involving that motor (or finger, ``"left"``/``"right"``).
        """
        self.faults.fail_next(n, exc, on=on, target=target)

    def corrupt_next(self, n: int = 1, *, on: str = "any", target=None) -> None:
        """Make the next ``n`` replies arrive corrupt (:class:`ChecksumError`)."""
        self.faults.corrupt_next(n, on=on, target=target)

    def disconnect(self) -> None:
        """Unplug: every call raises :class:`DisconnectedError` until :meth:`reconnect`."""
        self.faults.disconnected = True

    def reconnect(self) -> None:
        """Plug back in (state kept, as after a short USB glitch)."""
        self.faults.disconnected = False

    def close(self) -> None:
        """Close the device (idempotent); later calls raise :class:`DisconnectedError`."""
        self.faults.closed = True


class _Clocked(_Faulty):
    """Lazy time keeping: advance to ``clock()`` at each call when a clock is given."""

    def __init__(self, clock: Clock | None) -> None:
        self.clock = clock
        self._t = None if clock is None else float(clock())

    def _sync(self) -> None:
        if self.clock is None:
            return
        now = float(self.clock())
        if self._t is not None and now > self._t:
            self._advance(now - self._t)
        self._t = now

    def step(self, dt: float) -> None:
        """Advance the simulated device by ``dt`` seconds."""
        dt = check_scalar("dt", dt, nonnegative=True)
        if dt > 0.0:
            self._advance(dt)

    def _advance(self, dt: float) -> None:  # pragma: no cover - every fake overrides it
        raise NotImplementedError
