"""The transport: typed errors after bounded tries, counters under the lock, the
disconnect latch, faults inside a with block."""

import time

import pytest

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    ServoHardwareError,
)
from ihmkit.hw.dynamixel import DynamixelBus, _port
from ihmkit.hw.safety import EndPolicy

from .rigs import (
    TICK,
    X_MOTORS,
    X_ONLY,
    fault_bound,
    settle,
)

pytest.importorskip("dynamixel_sdk")


FAULTS = {
    "drop": (lambda emu, n: emu.drop_replies(n), CommTimeoutError),
    "corrupt": (lambda emu, n: emu.corrupt_replies(n), ChecksumError),
    "truncate": (lambda emu, n: emu.truncate_replies(n), PacketError),
    "misaddress": (lambda emu, n: emu.misaddress_replies(n), PacketError),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_typed_error_bounded_and_recovers(rig, clock, fault):
    emu, bus = rig
    inject, expected = FAULTS[fault]
    bus.set_torque(True)
    bus.write_goal_positions({"left": 0.2, "right": 0.3})
    settle(bus, clock)
    inject(emu, 1000)
    t0 = time.perf_counter()
    with pytest.raises(expected) as info:
        bus.read_positions()
    elapsed = time.perf_counter() - t0
    assert elapsed < fault_bound(bus)
    assert info.value.tries == bus.tries
    assert bus.motors["left"].id in info.value.ids
    assert f"after {bus.tries} tries" in str(info.value) and "'left'" in str(info.value)
    assert bus.error_counts["left"] >= bus.tries
    emu.clear_faults()
    assert bus.read_positions() == pytest.approx({"left": 0.2, "right": 0.3}, abs=2 * TICK)


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_in_with_block_leaves_torque_off(rig, clock, fault):
    emu, bus = rig
    inject, expected = FAULTS[fault]
    with pytest.raises(expected), bus:
        bus.set_torque(True)
        inject(emu, bus.tries)  # exactly what defeats the reads, not the safety writes
        bus.read_positions(["left"])
    assert bus.closed
    for dxl_id in emu.ids:
        assert emu.register(dxl_id, "torque_enable") == 0


def test_no_failed_read_returns_a_value(rig, clock, rng):
    emu, bus = rig
    bus.set_torque(True)
    bus.write_goal_positions({"left": -0.4, "right": 0.25})
    settle(bus, clock)
    truth = bus.read_positions()
    outcomes = set()
    for _ in range(25):
        kind = rng.choice(["none", "drop", "corrupt", "truncate", "misaddress"])
        n = int(rng.integers(0, 2 * bus.tries + 2))
        if kind != "none":
            FAULTS[kind][0](emu, n)
        try:
            got = bus.read_positions()
        except CommunicationError:
            outcomes.add("raised")
        else:
            outcomes.add("value")
            assert got == pytest.approx(truth, abs=1e-12)
        emu.clear_faults()
    assert outcomes == {"raised", "value"}


@X_ONLY
def test_disconnect_in_with_block_reports_policy_failure(rig):
    emu, bus = rig
    with pytest.raises(DisconnectedError) as info, bus:
        emu.disconnect()
        bus.read_positions()
    assert any("end policy" in note for note in getattr(info.value, "__notes__", []))
    assert bus.closed


@X_ONLY
def test_keyboard_interrupt_mid_transaction_leaves_bus_usable(rig, monkeypatch):
    emu, bus = rig
    port = bus.port_handler
    real = port.readPort
    calls = {"n": 0}

    def interrupted(length):
        calls["n"] += 1
        if calls["n"] == 1:
            raise KeyboardInterrupt
        return real(length)

    monkeypatch.setattr(port, "readPort", interrupted)
    with pytest.raises(KeyboardInterrupt):
        bus.read_positions()
    assert port.is_using is False
    assert bus.read_positions() == pytest.approx({"left": 0.0, "right": 0.1})


@X_ONLY
def test_error_counter_incremented_under_the_bus_lock(rig):
    emu, bus = rig

    class LockChecked(dict):
        def __setitem__(self, key, value):
            assert bus._transport.lock._is_owned(), "error counter changed outside the bus lock"
            super().__setitem__(key, value)

    bus._transport._errors = LockChecked(bus._transport._errors)
    emu.drop_replies(1000)
    with pytest.raises(CommTimeoutError):
        bus.read_positions(["left"])
    assert bus.error_counts["left"] == bus.tries


def test_sdk_rx_fail_is_a_receive_failure():
    rx = _port._comm_failure(_port._COMM_RX_FAIL, (1,))
    tx = _port._comm_failure(_port._COMM_TX_FAIL, (1,))
    assert "receive" in rx.detail and "transmit" not in rx.detail
    assert "transmit" in tx.detail


@X_ONLY
def test_fault_under_safe_state_guard_keeps_run_log(rig, tmp_path):
    from ihmkit.hw.safety import RunLog, SafeStateGuard, read_run_log

    emu, bus = rig
    path = tmp_path / "run.jsonl"
    with pytest.raises(CommTimeoutError):
        with RunLog(path) as log, SafeStateGuard(bus, EndPolicy.TORQUE_OFF, log=log):
            bus.set_torque(True)
            for _ in range(3):
                log.event("tick", positions=bus.read_positions())
            # more than defeats the sync read (2 replies per try): the torque-off
            # writes, with their larger budget (safety_tries), still get through
            emu.drop_replies(2 * bus.tries + 2)
            bus.read_positions()
    events = [record["event"] for record in read_run_log(path, strict=True)]
    assert events[0] == "start" and events.count("tick") == 3
    assert "safe_state" in events and events[-1] == "end"
    for dxl_id in emu.ids:
        assert emu.register(dxl_id, "torque_enable") == 0
    assert bus.error_counts["left"] >= bus.tries + 2


@X_ONLY
def test_failed_tries_logged_at_debug_and_reconnect_at_warning(rig, caplog):
    import logging

    emu, bus = rig
    caplog.set_level(logging.DEBUG, logger="ihmkit.hw.dynamixel")
    emu.drop_replies(1)
    assert set(bus.read_positions(["left"])) == {"left"}
    tries = [r for r in caplog.records if "try 1 of" in r.getMessage()]
    assert len(tries) == 1 and tries[0].levelno == logging.DEBUG
    assert "reading present_position" in tries[0].getMessage()
    emu.disconnect()
    with pytest.raises(DisconnectedError):
        bus.read_positions()
    bus.reconnect(emu.reconnect())
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert any("reconnected on" in r.getMessage() for r in warnings)


def test_reconnect_without_a_known_baud_rate_is_refused():
    class Handler:  # a port handler that does not say its baud rate
        port_name = "/dev/ttyFAKE"

        def closePort(self):  # noqa: N802 - SDK name
            pass

    bus = DynamixelBus(Handler(), X_MOTORS, connect=False)
    with pytest.raises(ConfigurationError, match="baud rate"):
        bus.reconnect()  # never a silent default of 57600


class _RecordingPort:
    """A stand-in SDK port handler: records flushes, keeps the busy flag."""

    port_name = "/dev/ttyTEST"
    latency_ms = 4.0
    tx_time_per_byte = 0.01
    baudrate = 1_000_000

    def __init__(self):
        self.is_using = False
        self.flushes = 0
        self.closed = False

    def clearPort(self):  # noqa: N802 - SDK name
        self.flushes += 1

    def closePort(self):  # noqa: N802 - SDK name
        self.closed = True


def _transport(waits):
    from ihmkit.hw.dynamixel import Transport

    port = _RecordingPort()
    return port, Transport(port, {20: "left"}, tries=3, safety_tries=6, sleep=waits.append)


def test_transport_interrupt_marks_the_wire_dirty_and_the_next_call_resyncs():
    waits = []
    port, transport = _transport(waits)

    def interrupted():
        port.is_using = True
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        transport.run("reading", (20,), interrupted, 3)
    assert port.is_using is False and transport.dirty and port.flushes == 1
    assert transport.run("reading", (20,), lambda: 42, 3) == 42
    assert transport.resyncs == 1 and port.flushes == 2 and not transport.dirty
    assert waits == [pytest.approx((2 * 4.0 + 0.5 + 0.01 * 30 + 2.0) / 1000)]
    assert transport.run("reading", (20,), lambda: 43, 3) == 43
    assert transport.resyncs == 1  # clean again: the normal path costs nothing


def test_transport_counts_failed_tries_and_stops_at_a_refusal():
    from ihmkit.hw.dynamixel._port import _Failure

    waits = []
    _, transport = _transport(waits)
    calls = []

    def times_out():
        calls.append(1)
        raise _Failure(CommTimeoutError, "no status packet (timeout)", (20,))

    with pytest.raises(CommTimeoutError, match="after 3 tries") as info:
        transport.run("reading present_position", (20,), times_out, 3)
    assert info.value.tries == 3 and len(calls) == 3 and len(waits) == 2
    assert transport.error_counts == {"left": 3}

    def refused():
        raise _Failure(ServoHardwareError, "refused", (20,), retry=False, code=7)

    with pytest.raises(ServoHardwareError) as hw:
        transport.run("writing", (20,), refused, 3)
    assert hw.value.code == 7 and transport.error_counts == {"left": 4}


def test_transport_latches_a_vanished_port():
    waits = []
    port, transport = _transport(waits)

    def vanished():
        raise OSError(5, "Input/output error")

    with pytest.raises(DisconnectedError, match="vanished"):
        transport.run("reading", (20,), vanished, 3)
    with pytest.raises(DisconnectedError, match="reconnect"):
        transport.run("reading", (20,), lambda: 1, 3)
    fresh = _RecordingPort()
    transport.replace_port(fresh)
    assert port.closed and transport.port is fresh and transport.disconnected is None
    assert transport.run("reading", (20,), lambda: 1, 3) == 1
    transport.close()
    assert fresh.closed and transport.closed
    with pytest.raises(DisconnectedError, match="closed"):
        transport.run("reading", (20,), lambda: 1, 3)
