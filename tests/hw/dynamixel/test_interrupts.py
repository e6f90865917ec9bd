"""After an exception inside a transaction the next call never takes an earlier reply.

Dynamixel replies carry no sequence number: the reply to an interrupted request, if it
arrives after the flush, looks like the reply to the next request of the same length.
These tests interrupt reads (KeyboardInterrupt, from a readPort that raises and from a
real SIGALRM timer at random points) against the wire-level emulator and check every
next call. The bus sleeps in wall time here, because the emulator answers in wall time.
"""

import dataclasses
import signal
import statistics
import time

import pytest

from ihmkit.errors import CommTimeoutError, CommunicationError
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.safety import EndPolicy

from .rigs import SETUPS, X_ONLY, real_sleep

pytest.importorskip("dynamixel_sdk")

REST = {"left": 0.46, "right": -0.31}  # rad, the issue's reproduction


def at_rest(protocol, positions=REST):
    """Emulator start ticks that put the motors of ``protocol`` at ``positions``."""
    _, motors = SETUPS[protocol]
    return {m.id: m.joint_to_ticks(positions[m.name]) for m in motors}


def exact(bus, positions=REST):
    """The positions the bus must read: ``positions`` rounded to the servo's ticks."""
    return {n: m.ticks_to_joint(m.joint_to_ticks(positions[n])) for n, m in bus.motors.items()}


def interrupt_next_read(monkeypatch, port):
    """Make the port's next readPort raise KeyboardInterrupt (once)."""
    real = port.readPort
    state = {"armed": True}

    def read(length):
        if state["armed"]:
            state["armed"] = False
            raise KeyboardInterrupt
        return real(length)

    monkeypatch.setattr(port, "readPort", read)


@pytest.mark.parametrize("protocol", [2.0, 1.0], ids=["protocol2", "protocol1"])
def test_issue_reproduction_interrupted_read_then_other_reads_are_right(
    make_rig, monkeypatch, protocol
):
    emu, bus = make_rig(protocol, positions=at_rest(protocol), sleep=real_sleep)
    truth = exact(bus)
    for _ in range(3):  # the issue saw it three runs in three
        interrupt_next_read(monkeypatch, bus.port_handler)
        with pytest.raises(KeyboardInterrupt):
            bus.read_positions()
        assert bus.read_velocities() == {"left": 0.0, "right": 0.0}  # not 56 rad/s of ticks
        assert bus.read_positions() == pytest.approx(truth, abs=1e-12)  # not -pi
    assert bus.resyncs == 3


def _interrupt_at_random(bus, call, rng, span_s):
    """Run ``call`` with a SIGALRM KeyboardInterrupt armed at a random point; return
    True when the interrupt landed inside it."""
    delay = float(rng.uniform(0.0, span_s))
    try:
        signal.setitimer(signal.ITIMER_REAL, max(delay, 1e-6))
        try:
            call()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
    except KeyboardInterrupt:
        return True
    except CommunicationError:  # a loaded machine may time the call out: also allowed
        return False
    return False


@pytest.fixture
def alarm_interrupts():
    def handler(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, handler)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.slow
@pytest.mark.parametrize("protocol", [2.0, 1.0], ids=["protocol2", "protocol1"])
def test_hundreds_of_random_interrupts_never_spoil_the_next_call(
    make_rig, alarm_interrupts, rng, protocol
):
    # A short reply window keeps the resynchronisations quick; extra tries absorb a
    # loaded machine (a timeout is retried, never taken as a value).
    emu, bus = make_rig(
        protocol, positions=at_rest(protocol), sleep=real_sleep, latency_ms=8.0, tries=5
    )
    emu.reply_delay = 0.0005  # the servos' factory Return Delay Time, 500 us
    truth = exact(bus)
    calls = {
        "sync": bus.read_positions,  # a sync read on 2.0, one read per motor on 1.0
        "single": lambda: bus.read_positions(["left"]),
    }
    spans = {}  # interrupt anywhere in a typical call of each kind
    for kind, call in calls.items():
        durations = []
        for _ in range(20):
            t0 = time.perf_counter()
            call()
            durations.append(time.perf_counter() - t0)
        spans[kind] = statistics.median(durations)
    interrupted = wrong = 0
    trials = 200
    for i in range(trials):
        kind = "sync" if i % 2 else "single"
        interrupted += _interrupt_at_random(bus, calls[kind], rng, spans[kind])
        if rng.random() < 0.5:
            got = bus.read_velocities()
            wrong += got != {"left": 0.0, "right": 0.0}
        else:
            got = bus.read_positions()
            wrong += any(abs(got[n] - truth[n]) > 1e-12 for n in truth)
    assert wrong == 0
    assert interrupted >= trials // 5, f"only {interrupted} of {trials} calls were interrupted"
    assert bus.resyncs >= interrupted // 2  # most interrupts land with the wire in use


@X_ONLY
def test_normal_path_never_resynchronises(rig):
    _, bus = rig
    for _ in range(50):
        bus.read_positions()
        bus.write_goal_positions({"left": 0.0, "right": 0.1})
    assert bus.resyncs == 0


def test_failed_read_resynchronises_once_before_the_next_call(make_rig):
    waits = []
    emu, bus = make_rig(2.0, sleep=waits.append)
    window = 2 * bus.port_handler.latency_ms / 1000
    emu.drop_replies(1000)
    with pytest.raises(CommTimeoutError):
        bus.read_positions(["left"])
    assert bus.resyncs == bus.tries - 1  # before each retry
    emu.clear_faults()
    assert bus.read_positions(["left"]) == {"left": 0.0}
    assert bus.resyncs == bus.tries  # and once before the next call, then never again
    bus.read_positions(["left"])
    assert bus.resyncs == bus.tries
    assert len(waits) == bus.tries and all(w > window for w in waits)


@pytest.mark.parametrize("protocol", [2.0, 1.0], ids=["protocol2", "protocol1"])
def test_hold_after_an_interrupt_holds_the_right_positions(make_rig, monkeypatch, protocol):
    # tight limits around where the servos are: a goal from the wrong register would be
    # refused, and the motor torqued off instead of held
    _, motors = SETUPS[protocol]
    motors = tuple(
        dataclasses.replace(m, position_limits=(REST[m.name] - 0.1, REST[m.name] + 0.1))
        for m in motors
    )
    emu, bus = make_rig(protocol, motors=motors, positions=at_rest(protocol), sleep=real_sleep)
    bus.replace_options(end_policy=EndPolicy.HOLD)
    with pytest.raises(KeyboardInterrupt), bus:
        bus.set_torque(True)
        bus.read_velocities()
        interrupt_next_read(monkeypatch, bus.port_handler)
        bus.read_velocities()
    for m in motors:
        assert emu.register(m.id, "torque_enable") == 1
        assert emu.register(m.id, "goal_position") == m.joint_to_ticks(REST[m.name])
        if protocol == 2.0:
            assert emu.register(m.id, "operating_mode") == 5
    assert bus.closed


@X_ONLY
def test_hold_after_an_interrupt_in_velocity_mode(rig, monkeypatch, clock):
    emu, bus = rig
    bus._transport.sleep = real_sleep  # the emulator answers in wall time
    bus.replace_options(end_policy=EndPolicy.HOLD, hold_current=0.3)
    with pytest.raises(KeyboardInterrupt), bus:
        bus.set_operating_mode("left", OperatingMode.VELOCITY)
        bus.set_torque(True)
        bus.write_goal_velocities({"left": 0.5})
        clock.advance(0.1)
        interrupt_next_read(monkeypatch, bus.port_handler)
        bus.read_positions()
    for dxl_id in (20, 21):
        assert emu.register(dxl_id, "operating_mode") == 5
        assert emu.register(dxl_id, "torque_enable") == 1
        assert emu.register(dxl_id, "goal_current") == round(0.3 / 2.69e-3)
        here = emu.register(dxl_id, "present_position")
        assert abs(emu.register(dxl_id, "goal_position") - here) <= 1
