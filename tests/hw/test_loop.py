"""The control loop under every injected fault: typed error, bounded time, safe state, log.

Each fault is scripted at ``FAULT_AT`` s of simulated time into a 100 Hz loop; the
loop must raise the documented error within ``BOUND`` s of simulated time, leave every
servo in the end policy's state (motor by motor) and leave a readable run log that
ends with the fault, the safe state and the outcome.
"""

from __future__ import annotations

import math

import pytest

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    ConfigurationError,
    DisconnectedError,
    ServoHardwareError,
    StaleFeedbackError,
)
from ihmkit.hw.fakes import FakeMotor
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.loop import LoopResult, run_loop
from ihmkit.hw.safety import EndPolicy, RunLog, SafeStateGuard, Watchdog, read_run_log
from ihmkit.sim import SimulatedHand

RATE = 100.0
FAULT_AT = 0.503
BOUND = 0.1  # s: "a disconnect at 100 Hz is raised within about 100 ms"
POSE_TIMEOUT = 0.1


def make_controller(hand, watchdog):
    bus = hand.bus

    def tick(now):
        state = hand.hand_state()
        stamped = hand.pose_source.latest()
        watchdog.feed(stamped.stamp)
        goal = math.radians(90.0) + 0.2 * math.sin(2.0 * math.pi * now)
        bus.write_goal_positions({"left": goal, "right": math.pi - goal})
        return {"positions": state.positions, "pose": stamped.pose}

    return tick


def run(hand, path, policy=EndPolicy.HOLD, duration=1.0):
    clock = hand.clock
    watchdog = Watchdog(POSE_TIMEOUT, clock=clock, name="object pose")
    hand.bus.set_torque(True)
    with RunLog(path, clock=clock) as log:
        guard = SafeStateGuard(
            hand.bus, policy, log=log, hold_current=0.5, clock=clock, sleep=clock.sleep
        )
        return run_loop(
            make_controller(hand, watchdog),
            rate_hz=RATE,
            duration=duration,
            clock=clock,
            sleep=clock.sleep,
            watchdog=watchdog,
            guard=guard,
            log=log,
        )


def test_clean_run(tmp_path):
    hand = SimulatedHand.vf_hand()
    result = run(hand, tmp_path / "ok.jsonl")
    assert isinstance(result, LoopResult)
    assert result.ticks == 100
    assert result.end == pytest.approx(1.0)
    assert result.overruns == 0
    assert result.skipped == 0
    records = read_run_log(tmp_path / "ok.jsonl")
    events = [r["event"] for r in records]
    assert events == ["start"] + ["tick"] * 100 + ["safe_state", "loop_end", "end"]
    assert records[-2]["outcome"] == "ok"
    assert len(records[1]["positions"]) == 2
    for name in hand.bus.motor_names:  # HOLD: powered, current limited
        state = hand.bus.true_state(name)
        assert state["torque"]
        assert state["mode"] is OperatingMode.CURRENT_BASED_POSITION
        assert state["goal_current"] == pytest.approx(0.5)


FAULTS = [
    ("disconnect", lambda h: h.bus.disconnect(), DisconnectedError),
    ("drop", lambda h: h.bus.fail_next(1, on="read"), CommTimeoutError),
    ("corrupt", lambda h: h.bus.corrupt_next(1, on="read"), ChecksumError),
    ("hw_error", lambda h: h.bus.set_hardware_error("left", 0x20), ServoHardwareError),
    ("camera_stale", lambda h: h.pose_source.go_stale(), StaleFeedbackError),
    ("board_gone", lambda h: h.friction_board.disconnect(), DisconnectedError),
]


@pytest.mark.parametrize(("inject", "error"), [f[1:] for f in FAULTS], ids=[f[0] for f in FAULTS])
@pytest.mark.parametrize("policy", [EndPolicy.HOLD, EndPolicy.TORQUE_OFF])
def test_fault_ends_in_typed_error_safe_state_and_intact_log(tmp_path, inject, error, policy):
    hand = SimulatedHand.vf_hand()
    hand.at(FAULT_AT, lambda: inject(hand))
    path = tmp_path / "fault.jsonl"
    with pytest.raises(error):
        run(hand, path, policy=policy)

    records = read_run_log(path, strict=True)
    events = [r["event"] for r in records]
    assert events[-4:] == ["fault", "safe_state", "loop_end", "end"]
    fault, safe, loop_end, end = records[-4:]
    assert fault["error_type"] == error.__name__
    bound = BOUND + (POSE_TIMEOUT if error is StaleFeedbackError else 0.0)
    assert FAULT_AT <= fault["time"] <= FAULT_AT + bound
    if error is not StaleFeedbackError:  # seen by the very next tick
        assert fault["time"] <= FAULT_AT + 1.0 / RATE + 1e-9
    assert loop_end["outcome"] == "fault"
    assert end["outcome"] == "error" and end["error_type"] == error.__name__
    assert all(r["event"] == "tick" for r in records[1:-4])  # nothing lost before it

    steps = {(s["motor"], s["action"]): s["ok"] for s in safe["steps"]}
    bus_reachable = not hand.bus.faults.disconnected
    if bus_reachable:
        assert safe["failures"] == {}
        for name in hand.bus.motor_names:
            torque = hand.bus.true_state(name)["torque"]
            held = policy is EndPolicy.HOLD and not (error is ServoHardwareError and name == "left")
            assert torque is held, name
        if error is ServoHardwareError and policy is EndPolicy.HOLD:
            # left cannot hold (hardware error): torqued off; right still holds
            assert steps[("left", "hold")] is False
            assert steps[("left", "torque_off")] is True
            assert steps[("right", "hold")] is True
    else:
        # an unplugged bus cannot be made safe from the host: every motor is tried and
        # reported (the servos' own Bus Watchdog stops them on real hardware)
        assert set(safe["failures"]) == {"left", "right"}
        assert {m for m, _ in steps} == {"left", "right"}


def test_same_objects_work_again_after_the_fault_clears(tmp_path):
    hand = SimulatedHand.vf_hand()
    hand.at(FAULT_AT, hand.bus.disconnect)
    with pytest.raises(DisconnectedError):
        run(hand, tmp_path / "a.jsonl")
    hand.bus.reconnect()
    result = run(hand, tmp_path / "b.jsonl")
    assert result.ticks == 100
    assert read_run_log(tmp_path / "b.jsonl")[-1]["outcome"] == "ok"


def test_keyboard_interrupt_mid_run(tmp_path):
    hand = SimulatedHand.vf_hand()

    def interrupt():
        raise KeyboardInterrupt

    calls = []

    def tick(now):
        calls.append(now)
        if len(calls) == 30:
            interrupt()
        return None

    path = tmp_path / "ki.jsonl"
    hand.bus.set_torque(True)
    with pytest.raises(KeyboardInterrupt):
        with RunLog(path, clock=hand.clock) as log:
            run_loop(
                tick,
                rate_hz=RATE,
                duration=1.0,
                clock=hand.clock,
                sleep=hand.clock.sleep,
                guard=SafeStateGuard(hand.bus, EndPolicy.TORQUE_OFF, log=log),
                log=log,
            )
    records = read_run_log(path, strict=True)
    assert [r["event"] for r in records][-4:] == ["fault", "safe_state", "loop_end", "end"]
    assert records[-1]["outcome"] == "interrupted"
    assert not any(hand.bus.true_state(n)["torque"] for n in hand.bus.motor_names)


def test_one_motor_unreachable_during_safe_state_does_not_skip_the_other(tmp_path):
    hand = SimulatedHand.vf_hand()

    def fault():
        hand.bus.set_hardware_error("right")
        hand.bus.fail_next(1000, target="left")  # left stops answering as well

    hand.at(FAULT_AT, fault)
    path = tmp_path / "x.jsonl"
    with pytest.raises((ServoHardwareError, CommTimeoutError)) as info:
        run(hand, path, policy=EndPolicy.TORQUE_OFF)
    safe = read_run_log(path)[-3]
    assert set(safe["failures"]) == {"left"}
    assert not hand.bus.true_state("right")["torque"]
    assert "left" in "".join(info.value.__notes__)


def test_loop_without_guard_or_log_and_arguments():
    hand = SimulatedHand.vf_hand()
    result = run_loop(
        lambda now: None, rate_hz=50.0, duration=0.2, clock=hand.clock, sleep=hand.clock.sleep
    )
    assert result.ticks == 10
    assert hand.clock() == pytest.approx(0.2)
    with pytest.raises(ConfigurationError):
        run_loop(lambda now: None, rate_hz=0.0, duration=1.0)


def test_slow_tick_is_counted_as_overrun():
    hand = SimulatedHand.vf_hand()

    def slow(now):
        hand.clock.sleep(0.025)

    starts = []

    def slow_logged(now):
        starts.append(now)
        slow(now)

    result = run_loop(
        slow_logged, rate_hz=100.0, duration=0.1, clock=hand.clock, sleep=hand.clock.sleep
    )
    assert result.overruns > 0
    assert result.ticks + result.skipped == 10
    assert result.max_lateness > 0.01
    # late ticks are skipped, never run back to back
    assert all(b - a >= 0.025 - 1e-9 for a, b in zip(starts, starts[1:], strict=False))
    assert hand.clock() >= 0.1


def test_unplugged_bus_in_current_mode_is_stopped_by_the_servo_bus_watchdog(tmp_path):
    """The host cannot reach an unplugged bus; the servos' own watchdog makes it safe."""
    left = FakeMotor(
        "left", 20, position_limits=(-math.pi, math.pi), position=1.9, bus_watchdog=0.1
    )
    hand = SimulatedHand.vf_hand(left=left)
    hand.bus.set_operating_mode("left", OperatingMode.CURRENT)
    hand.bus.set_torque(True)
    hand.at(FAULT_AT, hand.bus.disconnect)

    def tick(now):
        hand.bus.read_positions()
        hand.bus.write_goal_currents({"left": 0.1})
        return None

    path = tmp_path / "unplug.jsonl"
    with pytest.raises(DisconnectedError):
        with RunLog(path, clock=hand.clock) as log:
            run_loop(
                tick,
                rate_hz=RATE,
                duration=1.0,
                clock=hand.clock,
                sleep=hand.clock.sleep,
                guard=SafeStateGuard(hand.bus, EndPolicy.TORQUE_OFF, log=log, tries=3),
                log=log,
            )
    raised_at = hand.clock()
    assert raised_at <= FAULT_AT + BOUND
    assert set(read_run_log(path)[-3]["failures"]) == {"left", "right"}
    hand.step(0.15)
    state = hand.bus.true_state("left")
    assert state["watchdog_tripped"] and state["velocity"] == 0.0


def test_stop_ends_the_loop_early_and_normally(tmp_path):
    from ihmkit.sim import SimClock

    clock = SimClock()
    seen = []

    def tick(now):
        seen.append(now)
        return {"n": len(seen)}

    with RunLog(tmp_path / "stop.jsonl", clock=clock) as log:
        result = run_loop(
            tick,
            rate_hz=10.0,
            duration=5.0,
            clock=clock,
            sleep=clock.sleep,
            log=log,
            stop=lambda: len(seen) >= 3,
        )
    assert result.stopped and result.ticks == 3 and len(seen) == 3
    assert clock() == pytest.approx(0.2)  # no sleep to the end of the duration
    records = read_run_log(tmp_path / "stop.jsonl")
    end = next(r for r in records if r["event"] == "loop_end")
    assert end["outcome"] == "ok" and end["stopped"] is True and end["ticks"] == 3
