"""Safety: the end-of-run policy, a guard that applies it, a feedback watchdog, a run log.

* :class:`EndPolicy` and :func:`apply_end_policy` - the explicit end state of a hand,
  applied motor by motor with bounded retries; one motor failing never skips the others.
* :func:`report_failures` - how a ``with`` block reports the motors a policy missed
  (shared by :class:`SafeStateGuard` and :class:`~ihmkit.hw.dynamixel.DynamixelBus`).
* :class:`SafeStateGuard` - a context manager that applies the policy on exit, on any
  exception and on ``KeyboardInterrupt``, logs what it did, and re-raises.
* :class:`Watchdog` - raises :class:`~ihmkit.errors.StaleFeedbackError` when the latest
  feedback is older than its timeout (injected clock).
* :class:`RunLog` and :func:`read_run_log` - a JSON-lines log flushed record by record, so
  a crash keeps everything written before it.

Typical use::

    with RunLog("run.jsonl") as log, SafeStateGuard(bus, EndPolicy.HOLD, log=log):
        ...  # the control loop
"""

from ihmkit.hw.safety._policy import EndPolicy, SafeStateGuard, apply_end_policy, report_failures
from ihmkit.hw.safety._runlog import RunLog, read_run_log
from ihmkit.hw.safety._watchdog import Watchdog

__all__ = [
    "EndPolicy",
    "apply_end_policy",
    "report_failures",
    "SafeStateGuard",
    "Watchdog",
    "RunLog",
    "read_run_log",
]
