"""The simulated clock: one clock type for every simulation and test."""

from __future__ import annotations

from collections.abc import Callable

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = ["SimClock"]


class SimClock:
    """A simulated monotonic clock, s.

    Call it for the time; :meth:`advance` or :meth:`sleep` move it forward and tell each
    listener ``fn(t_before, t_after)`` (see :meth:`subscribe`).

    Parameters
    ----------
    start : float
        Initial time, s.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._t = check_scalar("start", start)
        self._listeners: list[Callable[[float, float], None]] = []
        self._advancing = False

    def __call__(self) -> float:
        return self._t

    @property
    def now(self) -> float:
        """The present simulated time, s."""
        return self._t

    def subscribe(self, listener: Callable[[float, float], None]) -> None:
        """Call ``listener(t_before, t_after)`` after every advance."""
        self._listeners.append(listener)

    def advance(self, dt: float) -> None:
        """Move time forward by ``dt >= 0`` seconds and notify the listeners."""
        dt = check_scalar("dt", dt, nonnegative=True)
        if self._advancing:
            raise ConfigurationError("SimClock.advance called from a clock listener")
        if dt == 0.0:
            return
        before = self._t
        self._t = before + dt
        self._advancing = True
        try:
            for listener in self._listeners:
                listener(before, self._t)
        finally:
            self._advancing = False

    def advance_to(self, time: float) -> None:
        """Move time forward to ``time`` (not before the present) and notify the listeners."""
        time = check_scalar("time", time)
        if time < self._t:
            raise ConfigurationError(
                f"SimClock.advance_to({time}) is before the present time {self._t}: "
                "simulated time never goes backwards"
            )
        self.advance(time - self._t)

    def sleep(self, dt: float) -> None:
        """Like ``time.sleep``: advance by ``dt`` (negative waits are no waits)."""
        dt = float(dt)
        if dt > 0.0:
            self.advance(dt)
