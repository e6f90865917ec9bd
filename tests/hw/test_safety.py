"""End policies, the safe-state guard, the watchdog and the run log."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ihmkit.errors import (
    CommTimeoutError,
    ConfigurationError,
    DisconnectedError,
    HardwareFault,
    StaleFeedbackError,
)
from ihmkit.hw.fakes import FakeMotor, FakeServoBus
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.safety import (
    EndPolicy,
    RunLog,
    SafeStateGuard,
    Watchdog,
    apply_end_policy,
    read_run_log,
)
from ihmkit.sim import SimClock
from ihmkit.state import FrictionMode, Pose2D


def stepping_clock(bus):
    """A simulated clock that moves the fake bus with it."""
    clock = SimClock()
    clock.subscribe(lambda before, after: bus.step(after - before))
    return clock


@pytest.fixture
def bus():
    b = FakeServoBus([FakeMotor("left", 20), FakeMotor("right", 21)])
    b.set_torque(True)
    b.set_operating_mode("left", OperatingMode.CURRENT)
    b.write_goal_currents({"left": 0.5})
    b.step(0.1)
    return b


def torque(bus, name):
    return bus.true_state(name)["torque"]


def test_torque_off_all_motors(bus):
    assert apply_end_policy(bus, EndPolicy.TORQUE_OFF) == {}
    assert not torque(bus, "left") and not torque(bus, "right")


def test_hold_is_current_limited_at_present_position(bus):
    where = bus.true_state("left")["position"]
    assert where != 0.0
    assert apply_end_policy(bus, EndPolicy.HOLD, hold_current=0.4) == {}
    for name in bus.motor_names:
        state = bus.true_state(name)
        assert state["torque"]
        assert state["mode"] is OperatingMode.CURRENT_BASED_POSITION
        assert state["goal_current"] == pytest.approx(0.4)
    assert bus.true_state("left")["goal_position"] == pytest.approx(where)
    bus.step(1.0)
    assert bus.true_state("left")["position"] == pytest.approx(where)  # it holds


def test_one_failing_motor_never_skips_the_others(bus):
    bus.fail_next(100, target="left")  # left never answers
    failures = apply_end_policy(bus, EndPolicy.TORQUE_OFF, tries=3)
    assert set(failures) == {"left"}
    assert isinstance(failures["left"], CommTimeoutError)
    assert not torque(bus, "right")
    assert bus.faults.error_counts["left"] == 3  # exactly `tries` attempts


def test_retries_recover_from_transient_drops(bus):
    bus.fail_next(4, target="left")
    assert apply_end_policy(bus, EndPolicy.TORQUE_OFF, tries=5) == {}
    assert not torque(bus, "left")


def test_hold_falls_back_to_torque_off(bus):
    bus.fail_next(5, on="read", target="left")  # cannot read where left is
    steps = []
    failures = apply_end_policy(bus, EndPolicy.HOLD, tries=5, report=steps.append)
    assert failures == {}
    assert not torque(bus, "left")
    assert torque(bus, "right")
    actions = [(s["motor"], s["action"], s["ok"]) for s in steps]
    assert actions == [
        ("left", "hold", False),
        ("left", "torque_off", True),
        ("right", "hold", True),
    ]


def test_park_then_release(bus):
    clock = stepping_clock(bus)
    park = {"left": 0.3, "right": -0.2}
    failures = apply_end_policy(
        bus, EndPolicy.PARK_THEN_RELEASE, park_positions=park, clock=clock, sleep=clock.sleep
    )
    assert failures == {}
    for name, goal in park.items():
        assert bus.true_state(name)["position"] == pytest.approx(goal, abs=0.02)
        assert not torque(bus, name)
    assert clock() < 2.0


def test_park_deadline_bounds_the_wait(bus):
    clock = SimClock()  # the bus never moves: the park can never finish
    steps = []
    failures = apply_end_policy(
        bus,
        EndPolicy.PARK_THEN_RELEASE,
        park_positions={"left": 1.0, "right": 1.0},
        clock=clock,
        sleep=clock.sleep,
        park_timeout=0.5,
        report=steps.append,
    )
    assert failures == {}
    assert 0.5 <= clock() <= 0.52
    assert {s["motor"] for s in steps if s["action"] == "park_timeout"} == {"left", "right"}
    assert not torque(bus, "left") and not torque(bus, "right")


def test_bad_arguments_raise_before_touching_motors(bus):
    with pytest.raises(ConfigurationError, match="park positions"):
        apply_end_policy(bus, EndPolicy.PARK_THEN_RELEASE, park_positions={"left": 0.0})
    with pytest.raises(ConfigurationError, match="tries"):
        apply_end_policy(bus, EndPolicy.TORQUE_OFF, tries=0)
    with pytest.raises(ConfigurationError):
        SafeStateGuard(bus, EndPolicy.PARK_THEN_RELEASE)
    assert torque(bus, "left") and torque(bus, "right")


@pytest.mark.parametrize("policy", ["bogus", "", None, 3], ids=repr)
def test_a_bad_policy_is_a_configuration_error(bus, policy):
    with pytest.raises(ConfigurationError, match="end policy"):
        EndPolicy(policy)
    with pytest.raises(ConfigurationError, match="end policy"):
        apply_end_policy(bus, policy)
    with pytest.raises(ConfigurationError, match="end policy"):
        SafeStateGuard(bus, policy)
    assert torque(bus, "left") and torque(bus, "right")  # nothing was touched


def test_a_policy_may_be_given_by_value_or_name(bus):
    assert EndPolicy("hold") is EndPolicy("HOLD") is EndPolicy.HOLD
    assert apply_end_policy(bus, "torque_off") == {}
    assert not torque(bus, "left") and not torque(bus, "right")
    assert SafeStateGuard(bus, "Torque_Off").policy is EndPolicy.TORQUE_OFF


class CallLog:
    """A bus wrapper that records each write call as ``(method, motor)``."""

    def __init__(self, bus):
        self._bus = bus
        self.calls = []

    def __getattr__(self, name):
        attr = getattr(self._bus, name)
        if not name.startswith(("write_", "set_")):
            return attr

        def logged(*args, **kwargs):
            first = args[0]
            if name == "set_torque":
                first = args[1]
            motors = [first] if isinstance(first, str) else list(first)
            self.calls.extend((name, m) for m in motors)
            return attr(*args, **kwargs)

        return logged


def _first(calls, method, motor):
    return calls.index((method, motor))


def test_hold_writes_the_goal_before_changing_the_mode(bus):
    """A real bus toggles torque for the mode's EEPROM write: the goal must be set first."""
    log = CallLog(bus)
    assert apply_end_policy(log, EndPolicy.HOLD, hold_current=0.4) == {}
    for name in bus.motor_names:
        goal = _first(log.calls, "write_goal_positions", name)
        mode = _first(log.calls, "set_operating_mode", name)
        current = _first(log.calls, "write_goal_currents", name)
        torque_on = _first(log.calls, "set_torque", name)
        assert goal < mode < current < torque_on
    assert bus.true_state("left")["mode"] is OperatingMode.CURRENT_BASED_POSITION


def test_park_writes_the_goal_before_changing_the_mode(bus):
    clock = stepping_clock(bus)
    log = CallLog(bus)
    park = {"left": 0.3, "right": -0.2}
    failures = apply_end_policy(
        log, EndPolicy.PARK_THEN_RELEASE, park_positions=park, clock=clock, sleep=clock.sleep
    )
    assert failures == {}
    for name in bus.motor_names:
        assert _first(log.calls, "write_goal_positions", name) < _first(
            log.calls, "set_operating_mode", name
        )
        assert bus.true_state(name)["position"] == pytest.approx(park[name], abs=0.02)


def test_interrupt_during_safe_state_finishes_the_other_motors(bus):
    bus.fail_next(1, exc=KeyboardInterrupt(), target="left")
    with pytest.raises(KeyboardInterrupt):
        apply_end_policy(bus, EndPolicy.TORQUE_OFF)
    assert not torque(bus, "right")


@pytest.mark.parametrize(
    "raised", [RuntimeError("boom"), KeyboardInterrupt(), DisconnectedError("gone")]
)
def test_guard_applies_policy_and_reraises(bus, tmp_path, raised):
    path = tmp_path / "run.jsonl"
    with pytest.raises(type(raised)):
        with RunLog(path) as log, SafeStateGuard(bus, EndPolicy.TORQUE_OFF, log=log):
            log.event("tick", i=0)
            raise raised
    assert not torque(bus, "left") and not torque(bus, "right")
    records = read_run_log(path)
    assert [r["event"] for r in records] == ["start", "tick", "safe_state", "end"]
    assert records[2]["policy"] == "torque_off"
    assert records[2]["reason"].startswith(type(raised).__name__)
    assert records[2]["failures"] == {}
    assert records[3]["error_type"] == type(raised).__name__
    expected = "interrupted" if isinstance(raised, KeyboardInterrupt) else "error"
    assert records[3]["outcome"] == expected


def test_guard_on_normal_exit(bus, tmp_path):
    with RunLog(tmp_path / "r.jsonl") as log, SafeStateGuard(bus, EndPolicy.HOLD, log=log):
        pass
    assert torque(bus, "left")
    records = read_run_log(tmp_path / "r.jsonl")
    assert records[-2]["reason"] == "normal exit"
    assert records[-1]["outcome"] == "ok"


def test_guard_reports_unsafe_motors(bus):
    bus.fail_next(1000, target="right")
    with pytest.raises(HardwareFault, match="right"):
        with SafeStateGuard(bus, EndPolicy.TORQUE_OFF, tries=2):
            pass
    assert not torque(bus, "left")
    bus.clear_faults()
    with pytest.raises(ValueError) as info:
        bus.fail_next(1000, target="right")
        with SafeStateGuard(bus, EndPolicy.TORQUE_OFF, tries=2):
            raise ValueError("original")
    assert "right" in "".join(info.value.__notes__)


def test_guard_applies_once(bus):
    guard = SafeStateGuard(bus, EndPolicy.TORQUE_OFF)
    assert guard.apply("first") == {}
    bus.set_torque(True)
    with guard:
        pass
    assert torque(bus, "left")  # already applied: not repeated


def test_watchdog():
    clock = SimClock()
    dog = Watchdog(0.1, clock=clock, name="pose")
    dog.check()
    clock.advance_to(0.15)
    with pytest.raises(StaleFeedbackError, match="no feedback yet"):
        dog.check()
    dog.feed(0.12)
    dog.check()
    dog.feed(0.05)  # older stamps never make it fresher or staler
    assert dog.last_stamp == 0.12
    dog.check(now=0.22)
    with pytest.raises(StaleFeedbackError, match="pose stale"):
        dog.check(now=0.2201)
    dog.feed()
    assert dog.age() == 0.0
    with pytest.raises(ConfigurationError):
        Watchdog(0.0)


@pytest.mark.parametrize("now", ["x", float("nan"), [1.0]], ids=repr)
def test_watchdog_refuses_a_bad_time(now):
    dog = Watchdog(0.1, clock=SimClock())
    with pytest.raises(ConfigurationError, match="now"):
        dog.check(now)
    with pytest.raises(ConfigurationError, match="now"):
        dog.age(now)


def test_missing_files_are_configuration_errors_naming_the_path(tmp_path):
    from ihmkit.hw.dynamixel.calibration import load_calibration

    missing = tmp_path / "nope.jsonl"
    for read in (read_run_log, load_calibration):
        with pytest.raises(ConfigurationError, match="nope.jsonl") as info:
            read(missing)
        assert isinstance(info.value.__cause__, FileNotFoundError)
        with pytest.raises(ConfigurationError, match=str(tmp_path.name)):
            read(tmp_path)  # a directory


def test_run_log_that_is_not_text_is_corrupt(tmp_path):
    path = tmp_path / "binary.jsonl"
    path.write_bytes(b'{"seq":0}\n\xff\xfe\x00garbage\n')
    with pytest.raises(ConfigurationError, match="UTF-8"):
        read_run_log(path)


@dataclasses.dataclass(frozen=True)
class Sample:
    a: np.ndarray
    mode: FrictionMode


def test_run_log_records_numpy_dataclasses_enums(tmp_path):
    clock = SimClock()
    path = tmp_path / "x.jsonl"
    with RunLog(path, clock=clock, fsync=True) as log:
        clock.advance_to(1.5)
        log.write(
            {
                "arr": np.array([[1.0, 2.0], [3.0, np.nan]]),
                "i": np.int64(3),
                "pose": Pose2D(0.1, 0.2, 0.3),
                "sample": Sample(np.arange(2), FrictionMode.ROTATE),
                "err": ValueError("bad"),
                "inf": float("inf"),
                "nested": {1: (np.float32(0.5),)},
            }
        )
    rec = read_run_log(path)[1]
    assert rec["t"] == 1.5
    assert rec["arr"] == [[1.0, 2.0], [3.0, None]]
    assert rec["i"] == 3
    assert rec["pose"] == {"x": 0.1, "y": 0.2, "theta": 0.3}
    assert rec["sample"] == {"a": [0, 1], "mode": {"left": "high", "right": "high"}}
    assert rec["err"] == {"type": "ValueError", "message": "bad"}
    assert rec["inf"] is None
    assert rec["nested"] == {"1": [0.5]}
    assert [r["seq"] for r in read_run_log(path)] == [0, 1, 2]


def test_run_log_survives_a_crash(tmp_path):
    path = tmp_path / "crash.jsonl"
    log = RunLog(path)
    for i in range(3):
        log.event("tick", i=i)
    # the process dies here: nothing closes the log, yet every record is on disk
    assert [r["i"] for r in read_run_log(path)] == [0, 1, 2]
    log.close()
    log.close()
    with pytest.raises(ConfigurationError, match="closed"):
        log.event("late")


def test_read_run_log_drops_a_cut_off_last_line(tmp_path):
    path = tmp_path / "cut.jsonl"
    path.write_text(json.dumps({"a": 1}) + "\n" + '{"a": 2, "b"')
    assert read_run_log(path) == [{"a": 1}]
    with pytest.raises(ConfigurationError, match=":2:"):
        read_run_log(path, strict=True)
    path.write_text('{"a": 1}\nnot json\n{"a": 3}\n')
    with pytest.raises(ConfigurationError, match=":2:"):
        read_run_log(path)


def test_run_log_reserved_fields_and_threads(tmp_path):
    import threading

    path = tmp_path / "threads.jsonl"
    with RunLog(path) as log:
        with pytest.raises(ConfigurationError, match="reserved"):
            log.write({"seq": 5})

        def writer(i):
            for j in range(200):
                log.event("w", i=i, j=j)

        threads = [threading.Thread(target=writer, args=(i,)) for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    records = read_run_log(path, strict=True)
    assert [r["seq"] for r in records] == list(range(len(records)))
    assert len(records) == 2 + 4 * 200


def test_run_log_append_after_a_crash_starts_a_fresh_line(tmp_path):
    path = tmp_path / "again.jsonl"
    path.write_text('{"seq":0,"event":"tick"}\n{"seq":1,"ev')
    with RunLog(path, append=True) as log:
        log.event("tick", i=1)
    events = [r["event"] for r in read_run_log(path)]
    assert events == ["tick", "start", "tick", "end"]  # the cut-off record is dropped
    with pytest.raises(ConfigurationError, match=":2:"):
        read_run_log(path, strict=True)
    lines = path.read_text().splitlines()
    assert lines[1] == '{"seq":1,"ev'
    assert [json.loads(x)["event"] for x in lines[2:]] == ["start", "tick", "end"]


def test_run_log_survives_sigkill_mid_run(tmp_path):
    import signal
    import subprocess
    import sys
    import textwrap

    path = tmp_path / "killed.jsonl"
    script = textwrap.dedent(
        f"""
        import os, signal
        import numpy as np
        from ihmkit.hw.safety import RunLog
        log = RunLog({str(path)!r}).__enter__()
        for i in range(50):
            log.event("tick", i=i, q=np.array([0.1 * i, -0.1 * i]))
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL
    records = read_run_log(path, strict=True)
    assert [r["event"] for r in records] == ["start"] + ["tick"] * 50
    assert records[-1]["q"] == pytest.approx([4.9, -4.9])
