"""A fixed-rate control-loop runner with a watchdog, a safe-state guard and a run log.

:func:`run_loop` ticks a controller at ``rate_hz`` for ``duration`` seconds of its
(injected) clock. Before each tick the watchdog is checked, so nothing is commanded on
stale feedback; the tick itself feeds the watchdog when it reads fresh feedback. Any
exception - a comm fault, stale feedback, a hardware error, ``KeyboardInterrupt`` -
ends the loop at once: a ``fault`` record is written with the time and the error, the
guard applies the safe state motor by motor, a ``loop_end`` record closes the run, and
the exception propagates unchanged. A fault raised by a tick therefore surfaces within
one period (10 ms at 100 Hz) of the tick that first sees it.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.hw.interfaces import Clock
from ihmkit.hw.safety import RunLog, SafeStateGuard, Watchdog

__all__ = ["LoopResult", "run_loop"]

TickFn = Callable[[float], Mapping[str, Any] | None]


@dataclass(frozen=True, slots=True)
class LoopResult:
    """Summary of a completed loop.

    Parameters
    ----------
    ticks : int
        Ticks run.
    start, end : float
        Clock times of the first tick and of the loop's end, s.
    overruns : int
        Times a tick started a whole period or more behind its schedule.
    skipped : int
        Ticks dropped to catch up after overruns (the loop never runs a burst of late
        ticks back to back; ``ticks + skipped`` is the scheduled number).
    max_lateness : float
        Largest delay of a tick behind its schedule, s.
    stopped : bool
        True when ``stop`` ended the loop before its duration.
    """

    ticks: int
    start: float
    end: float
    overruns: int
    skipped: int
    max_lateness: float
    stopped: bool = False


def run_loop(
    tick_fn: TickFn,
    *,
    rate_hz: float,
    duration: float,
    clock: Clock = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    watchdog: Watchdog | None = None,
    guard: SafeStateGuard | None = None,
    log: RunLog | None = None,
    log_ticks: bool = True,
    stop: Callable[[], bool] | None = None,
) -> LoopResult:
    """Run ``tick_fn(now)`` at ``rate_hz`` for ``duration`` s, failing safe.

    Parameters
    ----------
    tick_fn : callable
        One controller tick, given the clock time; returns a mapping to log with the
        tick (or None). It reads feedback, feeds ``watchdog`` and writes commands.
    rate_hz : float
        Tick rate, Hz.
    duration : float
        Run length, s of ``clock``; ticks run at ``start + k / rate_hz < start + duration``.
    clock, sleep : callable
        Time source and sleep (``SimClock`` and its ``sleep`` in simulation).
    watchdog : Watchdog, optional
        Checked before each tick; :class:`~ihmkit.errors.StaleFeedbackError` ends the run.
    guard : SafeStateGuard, optional
        Applied when the loop ends, normally or on any fault.
    log : RunLog, optional
        Receives ``tick`` records (when ``log_ticks``), a ``fault`` record on an error
        and a ``loop_end`` record; the guard's ``safe_state`` record comes between.
    log_ticks : bool
        Log every tick (True) or only faults and the end.
    stop : callable, optional
        Asked after each tick; when it returns True the loop ends there, normally
        (the guard applies its policy, ``loop_end`` says ``stopped``). A controller
        that reached its goal ends a run this way.

    Returns
    -------
    LoopResult
        When the loop ran its full duration.

    Raises
    ------
    Exception
        Whatever a tick, the watchdog or the guard raised, after the safe state.
    """
    rate_hz = check_scalar("rate_hz", rate_hz, positive=True)
    duration = check_scalar("duration", duration, nonnegative=True)
    period = 1.0 / rate_hz
    n_ticks = max(0, math.ceil(duration * rate_hz - 1e-9))
    start = float(clock())
    ticks = 0
    overruns = 0
    skipped = 0
    max_lateness = 0.0
    stopped = False

    def write(record: dict[str, Any]) -> None:
        if log is not None and not log.closed:
            log.write(record)

    error: BaseException | None = None
    try:
        with guard if guard is not None else contextlib.nullcontext():
            try:
                k = 0
                while k < n_ticks:
                    due = start + k * period
                    now = float(clock())
                    if now < due:
                        sleep(due - now)
                        now = float(clock())
                    lateness = now - due
                    max_lateness = max(max_lateness, lateness)
                    if lateness >= period:  # missed whole periods: skip them, never burst
                        missed = int(lateness // period)
                        overruns += 1
                        skipped += min(missed, n_ticks - k)
                        k += missed
                        if k >= n_ticks:
                            break
                        due = start + k * period
                    if watchdog is not None:
                        watchdog.check(now)
                    record = tick_fn(now)
                    ticks += 1
                    if log_ticks:
                        write({"event": "tick", "k": k, "time": now, **(record or {})})
                    k += 1
                    if stop is not None and stop():
                        stopped = True
                        break
                end = start + n_ticks * period
                now = float(clock())
                if now < end and not stopped:
                    sleep(end - now)
            except BaseException as err:
                with contextlib.suppress(Exception):
                    write(
                        {
                            "event": "fault",
                            "time": float(clock()),
                            "tick": ticks,
                            "error_type": type(err).__name__,
                            "message": str(err),
                        }
                    )
                raise
    except BaseException as err:
        error = err
        raise
    finally:
        end_record: dict[str, Any] = {
            "event": "loop_end",
            "ticks": ticks,
            "overruns": overruns,
            "skipped": skipped,
        }
        if error is None:
            end_record["outcome"] = "ok"
            end_record["stopped"] = stopped
        else:
            end_record.update(outcome="fault", error_type=type(error).__name__, message=str(error))
        with contextlib.suppress(Exception):
            write(end_record)
    return LoopResult(ticks, start, float(clock()), overruns, skipped, max_lateness, stopped)
