"""Feedback watchdog: raises when the latest feedback is older than a timeout."""

from __future__ import annotations

import time

from ihmkit._validation import check_scalar
from ihmkit.errors import StaleFeedbackError
from ihmkit.hw.interfaces import Clock

__all__ = ["Watchdog"]


class Watchdog:
    """Raise when feedback goes stale.

    Parameters
    ----------
    timeout : float
        Largest allowed age of the latest feedback, s.
    clock : callable
        Time source, s; the watchdog is armed at ``clock()`` on construction and on
        :meth:`reset`, so it also trips when no feedback ever arrives.
    name : str
        What is being watched, for the error message.
    """

    def __init__(self, timeout: float, *, clock: Clock = time.monotonic, name: str = "feedback"):
        self.timeout = check_scalar("timeout", timeout, positive=True)
        self.clock = clock
        self.name = name
        self.reset()

    def reset(self) -> None:
        """Forget past feedback and re-arm at the present time."""
        self.last_stamp: float | None = None
        self._armed_at = float(self.clock())

    def feed(self, stamp: float | None = None) -> None:
        """Record feedback observed at ``stamp`` (default: now). Older stamps are ignored."""
        stamp = float(self.clock()) if stamp is None else check_scalar("stamp", stamp)
        if self.last_stamp is None or stamp > self.last_stamp:
            self.last_stamp = stamp

    def age(self, now: float | None = None) -> float:
        """Age of the latest feedback (or time since arming, when none came), s."""
        now = float(self.clock()) if now is None else check_scalar("now", now)
        ref = self._armed_at if self.last_stamp is None else self.last_stamp
        return now - ref

    def check(self, now: float | None = None) -> None:
        """Raise :class:`~ihmkit.errors.StaleFeedbackError` when the feedback is too old."""
        age = self.age(now)
        if age > self.timeout:
            what = "no feedback yet" if self.last_stamp is None else "latest feedback"
            raise StaleFeedbackError(
                f"{self.name} stale: {what} {age:.3f} s old, limit {self.timeout:.3f} s"
            )
