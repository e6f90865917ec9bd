"""End-of-run policies: :class:`EndPolicy`, applied motor by motor with bounded retries
by :func:`apply_end_policy`, and :class:`SafeStateGuard`, which applies one on exit."""

from __future__ import annotations

import enum
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, HardwareFault
from ihmkit.hw.interfaces import Clock, OperatingMode, ServoBus
from ihmkit.hw.safety._runlog import RunLog

__all__ = ["EndPolicy", "apply_end_policy", "SafeStateGuard"]

_PARK_TOLERANCE = 0.02  # rad: a parked motor within this of its park position has arrived
_PARK_POLL = 0.01  # s between position reads while waiting for the park to finish


class EndPolicy(enum.Enum):
    """What the hand does when a run ends, normally or on a fault.

    * ``HOLD`` - current-limited hold at the present position (current-based position
      mode, goal current ``hold_current`` when given, goal position = present position,
      torque on). A motor whose hold fails is torqued off instead.
    * ``PARK_THEN_RELEASE`` - move to the park positions, wait until they are reached or
      a deadline passes, then torque off.
    * ``TORQUE_OFF`` - torque off at once.

    ``EndPolicy("hold")`` (a value, or a name in any case) builds one; anything else
    raises :class:`~ihmkit.errors.ConfigurationError`.
    """

    HOLD = "hold"
    PARK_THEN_RELEASE = "park_then_release"
    TORQUE_OFF = "torque_off"

    @classmethod
    def _missing_(cls, value: object) -> EndPolicy:
        if isinstance(value, str):
            for member in cls:
                if value.lower() in (member.value, member.name.lower()):
                    return member
        choices = ", ".join(repr(m.value) for m in cls)
        raise ConfigurationError(f"end policy must be one of {choices}, got {value!r}")


Report = Callable[[dict[str, Any]], None]


def _retry(action: Callable[[], Any], tries: int) -> Any:
    """Run ``action`` up to ``tries`` times; return its result or raise the last error.

    Only :class:`Exception` is retried; an interrupt propagates at once.
    """
    last: Exception | None = None
    for _ in range(tries):
        try:
            return action()
        except Exception as err:  # noqa: BLE001 - a safety write retries whatever failed
            last = err
    assert last is not None
    raise last


def _hold_one(bus: ServoBus, name: str, hold_current: float | None, tries: int) -> None:
    position = _retry(lambda: bus.read_positions([name])[name], tries)
    # The goal goes first: a real bus turns torque off and back on around the mode's
    # EEPROM write, and the servo must come back on towards here, not an old goal.
    # (Ignored by a servo in velocity or current mode until the mode changes.)
    _retry(lambda: bus.write_goal_positions({name: position}), tries)
    _retry(lambda: bus.set_operating_mode(name, OperatingMode.CURRENT_BASED_POSITION), tries)
    if hold_current is not None:
        _retry(lambda: bus.write_goal_currents({name: hold_current}), tries)
    _retry(lambda: bus.set_torque(True, [name]), tries)


def _park_one(
    bus: ServoBus, name: str, goal: float, hold_current: float | None, tries: int
) -> None:
    mode = OperatingMode.POSITION if hold_current is None else OperatingMode.CURRENT_BASED_POSITION
    # As in _hold_one, the goal precedes the mode change (torque may come back on inside
    # it); it is written again after, for a bus whose mode switch resets the goal.
    _retry(lambda: bus.write_goal_positions({name: goal}), tries)
    _retry(lambda: bus.set_operating_mode(name, mode), tries)
    if hold_current is not None:
        _retry(lambda: bus.write_goal_currents({name: hold_current}), tries)
    _retry(lambda: bus.write_goal_positions({name: goal}), tries)
    _retry(lambda: bus.set_torque(True, [name]), tries)


def _torque_off_one(bus: ServoBus, name: str, tries: int) -> None:
    _retry(lambda: bus.set_torque(False, [name]), tries)


def _wait_parked(
    bus: ServoBus,
    goals: Mapping[str, float],
    *,
    clock: Clock,
    sleep: Callable[[float], None],
    timeout: float,
) -> set[str]:
    """Poll positions until every motor in ``goals`` is parked or ``timeout`` passes.

    Returns the names that arrived. Read errors while waiting are tolerated: the
    deadline bounds the wait, and the motors are torqued off afterwards anyway.
    """
    arrived: set[str] = set()
    deadline = clock() + timeout
    while True:
        for name in goals:
            if name in arrived:
                continue
            try:
                position = bus.read_positions([name])[name]
            except Exception:  # noqa: BLE001 - keep waiting until the deadline
                continue
            if abs(position - goals[name]) <= _PARK_TOLERANCE:
                arrived.add(name)
        if len(arrived) == len(goals) or clock() >= deadline:
            return arrived
        sleep(_PARK_POLL)


def apply_end_policy(
    bus: ServoBus,
    policy: EndPolicy,
    *,
    park_positions: Mapping[str, float] | None = None,
    hold_current: float | None = None,
    tries: int = 5,
    clock: Clock = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    park_timeout: float = 2.0,
    names: Sequence[str] | None = None,
    report: Report | None = None,
) -> dict[str, BaseException]:
    """Put every motor of ``bus`` in the state ``policy`` defines, motor by motor.

    Per motor, each step below gets ``tries`` attempts:

    * ``HOLD``: read the present position, write the goal position = present position,
      set current-based position mode, write the goal current (when ``hold_current``
      is given), torque on. If any step fails: torque off instead.
    * ``PARK_THEN_RELEASE``: goal = park position, set position mode (current-based
      when ``hold_current`` is given), goal current, goal = park position again (a
      mode switch may reset it), torque on; then wait (polling
      positions) until every parked motor is within 0.02 rad of its goal or
      ``park_timeout`` passes; then torque off each. A motor that cannot be parked is
      torqued off at once.
    * ``TORQUE_OFF``: torque off.

    The ``HOLD`` sequence changes the operating mode with torque on; a driver whose
    servo needs torque off for that (an EEPROM field) turns it off and back on inside
    ``set_operating_mode``, which is why the hold goal is written before the mode: the
    servo never re-enables torque towards an old goal.

    Parameters
    ----------
    bus : ServoBus
        The servos to make safe.
    policy : EndPolicy or str
        The end state (or its value, ``"hold"``).
    park_positions : mapping of str to float, optional
        Park position of each motor, rad; required (for every motor) by
        ``PARK_THEN_RELEASE``.
    hold_current : float, optional
        Goal current while holding or parking, A (a current limit); None keeps the
        servo's present goal current.
    tries : int
        Attempts for each safety write of each motor (at least 1). A safety write
        never gets fewer tries than the reads that guard it: pass at least the
        bus's read retries.
    clock, sleep : callable
        Time source and sleep used while waiting for a park (injected in simulation).
    park_timeout : float
        Longest wait for the park positions, s, before releasing anyway.
    names : sequence of str, optional
        The motors to treat; default all of ``bus.motor_names``.
    report : callable, optional
        Called with one dict per motor and step (``motor``, ``action``, ``ok``,
        ``error``) so a caller can log exactly what happened.

    Returns
    -------
    dict of str to BaseException
        The motors that could not be made safe at all (their last error). An empty
        dict means every motor is in the policy's state or, after a failed hold, torqued
        off; a hold that fell back to torque off is reported but not a failure.

    Raises
    ------
    ConfigurationError
        Before touching any motor, when ``tries < 1``, ``policy`` is not an end policy
        or park positions are missing.
    KeyboardInterrupt
        Re-raised only after every motor has been treated, when one arrived meanwhile.
    """
    if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
        raise ConfigurationError(f"tries must be an int >= 1, got {tries!r}")
    policy = EndPolicy(policy)
    todo = tuple(bus.motor_names if names is None else names)
    if hold_current is not None:
        hold_current = check_scalar("hold_current", hold_current, nonnegative=True)
    park_timeout = check_scalar("park_timeout", park_timeout, nonnegative=True)
    goals: dict[str, float] = {}
    if policy is EndPolicy.PARK_THEN_RELEASE:
        missing = [n for n in todo if park_positions is None or n not in park_positions]
        if missing:
            raise ConfigurationError(f"PARK_THEN_RELEASE needs park positions for {missing}")
        assert park_positions is not None
        goals = {n: check_scalar(f"park_positions[{n!r}]", park_positions[n]) for n in todo}

    failures: dict[str, BaseException] = {}
    interrupt: BaseException | None = None

    def note(motor: str, action: str, error: BaseException | None) -> None:
        if report is not None:
            entry = {"motor": motor, "action": action, "ok": error is None}
            entry["error"] = None if error is None else f"{type(error).__name__}: {error}"
            try:
                report(entry)
            except Exception:  # noqa: BLE001 - a failing logger must not stop the safe state
                pass

    def attempt(motor: str, action: str, fn: Callable[[], None]) -> BaseException | None:
        nonlocal interrupt
        try:
            fn()
        except Exception as err:  # noqa: BLE001
            note(motor, action, err)
            return err
        except BaseException as err:  # KeyboardInterrupt, SystemExit: finish the others first
            interrupt = interrupt or err
            note(motor, action, err)
            return err
        note(motor, action, None)
        return None

    parked: list[str] = []
    for name in todo:
        if policy is EndPolicy.HOLD:
            err = attempt(name, "hold", lambda n=name: _hold_one(bus, n, hold_current, tries))
            if err is not None:
                err = attempt(name, "torque_off", lambda n=name: _torque_off_one(bus, n, tries))
        elif policy is EndPolicy.PARK_THEN_RELEASE:
            err = attempt(
                name, "park", lambda n=name: _park_one(bus, n, goals[n], hold_current, tries)
            )
            if err is None:
                parked.append(name)
            else:  # cannot park it: release it now rather than leave it driven
                err = attempt(name, "torque_off", lambda n=name: _torque_off_one(bus, n, tries))
        else:
            err = attempt(name, "torque_off", lambda n=name: _torque_off_one(bus, n, tries))
        if err is not None:
            failures[name] = err

    if parked:
        try:
            arrived = _wait_parked(
                bus, {n: goals[n] for n in parked}, clock=clock, sleep=sleep, timeout=park_timeout
            )
        except BaseException as err:  # an interrupt while waiting: release at once
            interrupt = interrupt or err
            arrived = set()
        for name in parked:
            if name not in arrived:
                note(name, "park_timeout", None)
            err = attempt(name, "torque_off", lambda n=name: _torque_off_one(bus, n, tries))
            if err is not None:
                failures[name] = err

    if interrupt is not None:
        raise interrupt
    return failures


class SafeStateGuard:
    """Apply an :class:`EndPolicy` when the ``with`` block ends, however it ends.

    On a normal exit, on any exception and on ``KeyboardInterrupt`` the policy is
    applied motor by motor (:func:`apply_end_policy`), a ``safe_state`` record is
    written to ``log``, and any exception in flight is re-raised unchanged (with a
    note naming the motors that could not be made safe). On a normal exit, motors that
    could not be made safe raise :class:`~ihmkit.errors.HardwareFault`.

    Parameters
    ----------
    bus : ServoBus
        The servos to protect.
    policy : EndPolicy or str
        The end state (or its value, ``"hold"``).
    log : RunLog, optional
        Where to record what was done.
    **kwargs
        Passed to :func:`apply_end_policy` (``park_positions``, ``hold_current``,
        ``tries``, ``clock``, ``sleep``, ``park_timeout``); checked here, up front.
    """

    def __init__(
        self,
        bus: ServoBus,
        policy: EndPolicy,
        *,
        log: RunLog | None = None,
        park_positions: Mapping[str, float] | None = None,
        hold_current: float | None = None,
        tries: int = 5,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        park_timeout: float = 2.0,
    ) -> None:
        policy = EndPolicy(policy)
        if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
            raise ConfigurationError(f"tries must be an int >= 1, got {tries!r}")
        if policy is EndPolicy.PARK_THEN_RELEASE:
            missing = [n for n in bus.motor_names if n not in (park_positions or {})]
            if missing:
                raise ConfigurationError(f"PARK_THEN_RELEASE needs park positions for {missing}")
        self.bus = bus
        self.policy = policy
        self.log = log
        self._kwargs = dict(
            park_positions=None if park_positions is None else dict(park_positions),
            hold_current=hold_current,
            tries=tries,
            clock=clock,
            sleep=sleep,
            park_timeout=park_timeout,
        )
        self.applied = False
        self.failures: dict[str, BaseException] = {}
        self.steps: list[dict[str, Any]] = []

    def __enter__(self) -> SafeStateGuard:
        return self

    def apply(self, reason: str = "requested") -> dict[str, BaseException]:
        """Apply the policy now (once; later calls return the first result)."""
        if self.applied:
            return self.failures
        self.applied = True
        self.steps = []
        try:
            self.failures = apply_end_policy(
                self.bus, self.policy, report=self.steps.append, **self._kwargs
            )
        finally:
            self._record(reason)
        return self.failures

    def _record(self, reason: str) -> None:
        if self.log is None or self.log.closed:
            return
        try:
            self.log.write(
                {
                    "event": "safe_state",
                    "policy": self.policy,
                    "reason": reason,
                    "steps": self.steps,
                    "failures": {n: f"{type(e).__name__}: {e}" for n, e in self.failures.items()},
                }
            )
        except Exception:  # noqa: BLE001 - never mask the fault that brought us here
            pass

    def __exit__(self, exc_type, exc, tb) -> bool:
        reason = "normal exit" if exc_type is None else f"{exc_type.__name__}: {exc}"
        try:
            failures = self.apply(reason)
        except BaseException as err:  # an interrupt while making safe
            if exc is not None:
                raise err from exc
            raise
        report_failures(failures, f"safe state ({self.policy.value}) not reached for motors", exc)
        return False


def report_failures(
    failures: Mapping[str, BaseException], what: str, exc: BaseException | None
) -> None:
    """Make an end policy's per-motor failures heard at the end of a ``with`` block.

    With no exception in flight, raise :class:`HardwareFault` naming each motor; with
    one, add the same text to it as a note so that the original error stays on top.
    """
    if not failures:
        return
    detail = ", ".join(f"{n} ({type(e).__name__}: {e})" for n, e in failures.items())
    message = f"{what}: {detail}"
    if exc is None:
        raise HardwareFault(message) from next(iter(failures.values()))
    exc.add_note(message)
