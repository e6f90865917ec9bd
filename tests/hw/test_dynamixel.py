"""The real DynamixelBus + real dynamixel_sdk against the pty emulator, end to end."""

import math
import threading
import time

import pytest

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    PortBusyError,
    SafetyLimitError,
    ServoHardwareError,
)
from ihmkit.hw import _dxl_port
from ihmkit.hw import dynamixel as dxl
from ihmkit.hw.control_table import MODELS, MotorConfig
from ihmkit.hw.dxl_emulator import DxlEmulator, ManualClock
from ihmkit.hw.dynamixel import DynamixelBus, LatencyTimerWarning
from ihmkit.hw.interfaces import OperatingMode, ServoBus
from ihmkit.hw.safety import EndPolicy

pytest.importorskip("dynamixel_sdk")

BAUD = 1_000_000
LATENCY_MS = 30.0  # generous reply window for a loaded CI machine
TICK = MODELS["XM430-W350"].rad_per_tick
X_MOTORS = (
    MotorConfig("left", 20, "XM430-W350", position_limits=(-1.0, 1.0), current_limit=1.0),
    MotorConfig(
        "right",
        21,
        "XM430-W350",
        direction=-1,
        offset=0.1,
        position_limits=(-1.0, 1.0),
        current_limit=1.0,
    ),
)
P1_MOTORS = (
    MotorConfig("left", 1, "RX-28", position_limits=(-1.0, 1.0)),
    MotorConfig("right", 2, "MX-28", direction=-1, position_limits=(-1.0, 1.0)),
)
SETUPS = {
    2.0: ({20: "XM430-W350", 21: "XM430-W350"}, X_MOTORS),
    1.0: ({1: "RX-28", 2: "MX-28"}, P1_MOTORS),
}


def fault_bound(bus: DynamixelBus) -> float:
    """Worst case for a read that fails every try: per try 2 * latency + 2 ms plus bytes,
    with half a second of slack for a loaded CI machine."""
    return bus.retries * (2 * LATENCY_MS + 2 + 5) / 1000 + 0.5


@pytest.fixture
def clock():
    return ManualClock()


@pytest.fixture(params=[2.0, 1.0], ids=["protocol2", "protocol1"])
def rig(request, clock):
    servos, motors = SETUPS[request.param]
    with DxlEmulator(servos, protocol=request.param, clock=clock) as emu:
        bus = DynamixelBus.open(
            emu.port,
            BAUD,
            motors,
            protocol=request.param,
            latency_ms=LATENCY_MS,
            clock=clock,
            sleep=clock.advance,
        )
        try:
            yield emu, bus
        finally:
            bus.close()


@pytest.fixture
def x_rig(clock):
    servos, motors = SETUPS[2.0]
    with DxlEmulator(servos, clock=clock) as emu:
        bus = DynamixelBus.open(
            emu.port, BAUD, motors, latency_ms=LATENCY_MS, clock=clock, sleep=clock.advance
        )
        try:
            yield emu, bus
        finally:
            bus.close()


@pytest.fixture
def p1_rig(clock):
    servos, motors = SETUPS[1.0]
    with DxlEmulator(servos, protocol=1.0, clock=clock) as emu:
        bus = DynamixelBus.open(
            emu.port,
            BAUD,
            motors,
            protocol=1.0,
            latency_ms=LATENCY_MS,
            clock=clock,
            sleep=clock.advance,
        )
        try:
            yield emu, bus
        finally:
            bus.close()


def settle(bus, clock, dt=5.0):
    bus.read_positions()  # the sync write (no reply) is processed before this answers
    clock.advance(dt)


# --- round trips ----------------------------------------------------------------------


def test_is_a_servo_bus(rig):
    _, bus = rig
    assert isinstance(bus, ServoBus)
    assert bus.motor_names == ("left", "right")


def test_ping_and_found_models(rig):
    emu, bus = rig
    assert set(bus.found_models) == set(emu.ids)
    assert [bus.found_models[m.id] for m in bus.motors.values()] == [
        m.model for m in bus.motors.values()
    ]


def test_round_trip_in_radians(rig, clock):
    emu, bus = rig
    assert bus.read_positions() == pytest.approx({"left": 0.0, "right": bus.motors["right"].offset})
    bus.set_torque(True)
    goals = {"left": 0.3, "right": -0.45}
    bus.write_goal_positions(goals)
    settle(bus, clock)
    got = bus.read_positions()
    for name, goal in goals.items():
        m = bus.motors[name]
        assert got[name] == pytest.approx(goal, abs=m.spec.rad_per_tick)
        assert emu.register(m.id, "goal_position") == m.joint_to_ticks(goal)
    assert bus.read_velocities() == pytest.approx({"left": 0.0, "right": 0.0})


def test_direction_and_offset_on_the_wire(x_rig, clock):
    emu, bus = x_rig
    bus.set_torque(True)
    bus.write_goal_positions({"right": 0.1 + 0.5})
    settle(bus, clock)
    assert emu.register(21, "present_position") == 2048 - round(0.5 / TICK)


def test_x_defaults_to_current_based_position(x_rig):
    emu, bus = x_rig
    for m in bus.motors.values():
        assert emu.register(m.id, "operating_mode") == 5
        assert emu.register(m.id, "goal_current") == round(m.current_limit / 2.69e-3)
        assert emu.register(m.id, "current_limit") == round(m.current_limit / 2.69e-3)
        assert bus.mode(m.name) is OperatingMode.CURRENT_BASED_POSITION


def test_protocol1_joint_mode_limits_written(p1_rig):
    emu, bus = p1_rig
    for m in bus.motors.values():
        ticks = sorted(m.joint_to_ticks(v) for v in m.position_limits)
        assert emu.register(m.id, "cw_angle_limit") == ticks[0]
        assert emu.register(m.id, "ccw_angle_limit") == ticks[1]


def test_currents_and_velocities_decoded_signed(x_rig):
    emu, bus = x_rig
    emu.set_register(20, "present_current", -100)
    emu.set_register(21, "present_current", -100)
    got = bus.read_currents()
    assert got["left"] == pytest.approx(-0.269)
    assert got["right"] == pytest.approx(0.269)  # direction -1


def test_velocity_mode_arms_bus_watchdog(x_rig, clock):
    emu, bus = x_rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    assert emu.register(20, "operating_mode") == 1
    assert emu.register(20, "bus_watchdog") == 5  # 0.1 s in 20 ms units
    bus.set_operating_mode("left", OperatingMode.CURRENT)
    assert emu.register(20, "bus_watchdog") == 5
    bus.set_operating_mode("left", OperatingMode.CURRENT_BASED_POSITION)
    assert emu.register(20, "bus_watchdog") == 0


def test_velocity_mode_moves_and_watchdog_stops_dead_host(x_rig, clock):
    emu, bus = x_rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.set_torque(True, ["left"])
    bus.write_goal_velocities({"left": 1.0})
    start = bus.read_positions(["left"])["left"]
    clock.advance(0.05)
    assert bus.read_velocities(["left"])["left"] == pytest.approx(1.0, abs=0.03)
    clock.advance(30.0)  # the host "dies": no packet for far longer than the watchdog
    moved = emu.register(20, "present_position") * TICK - math.pi - start
    assert moved == pytest.approx(0.15, abs=0.01)  # 50 ms + 100 ms watchdog at 1 rad/s
    assert bus.watchdog_tripped() == {"left": True, "right": False}
    bus.rearm_watchdog(["left"])
    assert bus.watchdog_tripped(["left"]) == {"left": False}
    bus.write_goal_velocities({"left": -1.0})
    bus.read_positions()
    clock.advance(0.05)
    assert bus.read_velocities(["left"])["left"] == pytest.approx(-1.0, abs=0.03)


def test_eeprom_write_torque_off_and_confirmed(x_rig):
    emu, bus = x_rig
    bus.set_torque(True)
    bus.write_eeprom("left", "return_delay_time", 0)
    assert emu.register(20, "return_delay_time") == 0
    assert emu.register(20, "torque_enable") == 1  # restored
    with pytest.raises(ConfigurationError, match="not an EEPROM field"):
        bus.write_eeprom("left", "goal_position", 0)


# --- limits ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "goals"),
    [
        ("write_goal_positions", {"left": 0.2, "right": 1.5}),
        ("write_goal_positions", {"left": math.nan}),
        ("write_goal_currents", {"left": 1.2}),
        ("write_goal_velocities", {"left": 100.0}),
    ],
    ids=["position", "nan", "current", "velocity"],
)
def test_limits_refuse_before_sending(x_rig, method, goals):
    emu, bus = x_rig
    before = emu.packets_received
    with pytest.raises(SafetyLimitError):
        getattr(bus, method)(goals)
    assert emu.packets_received == before
    assert emu.register(20, "goal_position") == 2048


def test_unknown_motor_refused(x_rig):
    _, bus = x_rig
    with pytest.raises(ConfigurationError, match="unknown motor"):
        bus.write_goal_positions({"thumb": 0.0})
    with pytest.raises(ConfigurationError):
        bus.read_positions(["thumb"])


def test_protocol1_has_no_current(p1_rig):
    _, bus = p1_rig
    with pytest.raises(ConfigurationError, match="no current"):
        bus.read_currents()
    with pytest.raises(ConfigurationError):
        bus.write_goal_currents({"left": 0.1})


# --- faults ---------------------------------------------------------------------------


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
    assert info.value.tries == bus.retries
    assert bus.motors["left"].id in info.value.ids
    assert f"after {bus.retries} tries" in str(info.value) and "'left'" in str(info.value)
    assert bus.error_counts["left"] >= bus.retries
    emu.clear_faults()
    assert bus.read_positions() == pytest.approx({"left": 0.2, "right": 0.3}, abs=2 * TICK)


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_in_with_block_leaves_torque_off(rig, clock, fault):
    emu, bus = rig
    inject, expected = FAULTS[fault]
    with pytest.raises(expected), bus:
        bus.set_torque(True)
        inject(emu, bus.retries)  # exactly what defeats the reads, not the safety writes
        bus.read_positions(["left"])
    assert bus.closed
    for dxl_id in emu.ids:
        assert emu.register(dxl_id, "torque_enable") == 0


def test_hold_policy_is_current_limited_hold(x_rig, clock):
    emu, bus = x_rig
    bus.end_policy = EndPolicy.HOLD
    bus.hold_current = 0.3
    with bus:
        bus.set_operating_mode("left", OperatingMode.VELOCITY)
        bus.set_torque(True)
        bus.write_goal_velocities({"left": 0.5})
        clock.advance(0.1)
    for dxl_id in (20, 21):
        assert emu.register(dxl_id, "operating_mode") == 5
        assert emu.register(dxl_id, "torque_enable") == 1
        assert emu.register(dxl_id, "goal_current") == round(0.3 / 2.69e-3)
        assert (
            abs(emu.register(dxl_id, "goal_position") - emu.register(dxl_id, "present_position"))
            <= 1
        )


def test_no_failed_read_returns_a_value(rig, clock, rng):
    emu, bus = rig
    bus.set_torque(True)
    bus.write_goal_positions({"left": -0.4, "right": 0.25})
    settle(bus, clock)
    truth = bus.read_positions()
    outcomes = set()
    for _ in range(25):
        kind = rng.choice(["none", "drop", "corrupt", "truncate", "misaddress"])
        n = int(rng.integers(0, 2 * bus.retries + 2))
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


def test_hardware_error_named_and_reboot_restores(x_rig, clock):
    emu, bus = x_rig
    bus.set_torque(True)
    emu.set_hardware_error(21, 0x24)
    with pytest.raises(ServoHardwareError) as info:
        bus.read_positions()
    text = str(info.value)
    assert "'right'" in text and "overheating" in text and "overload" in text
    assert info.value.ids == (21,) and info.value.code == 0x24
    assert bus.read_hardware_errors() == {"left": (), "right": ("overheating", "overload")}
    with pytest.raises(ServoHardwareError):
        bus.set_torque(True, ["right"])
    bus.reboot("right")
    assert bus.read_hardware_errors()["right"] == ()
    assert emu.register(21, "operating_mode") == 5
    assert emu.register(21, "torque_enable") == 1
    assert bus.read_positions() == pytest.approx({"left": 0.0, "right": 0.1})


def test_protocol1_hardware_error_named(p1_rig):
    emu, bus = p1_rig
    emu.set_hardware_error(2, 0x20)
    with pytest.raises(ServoHardwareError, match="overload"):
        bus.read_positions()
    with pytest.raises(ConfigurationError, match="no reboot"):
        bus.reboot("right")
    emu.clear_hardware_error(2)
    assert set(bus.read_positions()) == {"left", "right"}


def test_disconnect_detected_fast_then_reconnect(rig, clock):
    emu, bus = rig
    modes = {n: bus.mode(n) for n in bus.motor_names}
    emu.disconnect()
    t0 = time.perf_counter()
    with pytest.raises(DisconnectedError):
        bus.read_positions()
    assert time.perf_counter() - t0 < 0.5
    t0 = time.perf_counter()
    with pytest.raises(DisconnectedError, match="reconnect"):
        bus.write_goal_positions({"left": 0.0})
    assert time.perf_counter() - t0 < 0.25
    bus.reconnect(emu.reconnect())
    assert {n: bus.mode(n) for n in bus.motor_names} == modes
    assert set(bus.read_positions()) == {"left", "right"}


def test_disconnect_in_with_block_reports_policy_failure(x_rig):
    emu, bus = x_rig
    with pytest.raises(DisconnectedError) as info, bus:
        emu.disconnect()
        bus.read_positions()
    assert any("end policy" in note for note in getattr(info.value, "__notes__", []))
    assert bus.closed


def test_keyboard_interrupt_mid_transaction_leaves_bus_usable(x_rig, monkeypatch):
    emu, bus = x_rig
    port = bus._port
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


def test_threads_share_the_bus(x_rig):
    _, bus = x_rig
    errors = []

    def work():
        try:
            for _ in range(20):
                assert set(bus.read_positions()) == {"left", "right"}
        except Exception as err:  # noqa: BLE001 - collected and asserted below
            errors.append(err)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert not errors


# --- connecting -----------------------------------------------------------------------


def test_connect_all_or_nothing_missing_id():
    motors = X_MOTORS + (MotorConfig("thumb", 22, "XM430-W350"),)
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        with pytest.raises(CommTimeoutError) as info:
            DynamixelBus.open(emu.port, BAUD, motors, latency_ms=LATENCY_MS, retries=1)
        assert "expected" in str(info.value) and "22: 'no answer'" in str(info.value)
        assert info.value.ids == (22,)
        # the port was closed: an exclusive reopen works
        bus = DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS)
        bus.close()


def test_connect_all_or_nothing_wrong_model():
    with DxlEmulator({1: "RX-28", 2: "RX-28"}, protocol=1.0) as emu:
        with pytest.raises(ConfigurationError) as info:
            DynamixelBus.open(emu.port, BAUD, P1_MOTORS, protocol=1.0, latency_ms=LATENCY_MS)
        assert "'MX-28'" in str(info.value) and "2: 'RX-28'" in str(info.value)


def test_connect_refuses_faulted_servo_unless_asked():
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        emu.set_hardware_error(20, 0x20)
        with pytest.raises(ServoHardwareError, match="overload"):
            DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS)
        with DynamixelBus.open(
            emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS, reboot_faulted=True
        ) as bus:
            assert bus.read_hardware_errors() == {"left": (), "right": ()}


def test_port_busy_and_missing():
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        with DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS):
            with pytest.raises(PortBusyError):
                DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS)
    with pytest.raises(DisconnectedError):
        DynamixelBus.open("/dev/ihmkit-no-such-port", BAUD, X_MOTORS)


def test_protocol_mismatch_and_retry_config():
    with pytest.raises(ConfigurationError, match="protocol"):
        DynamixelBus(None, P1_MOTORS, protocol=2.0, connect=False)
    with pytest.raises(ConfigurationError, match="safety_retries"):
        DynamixelBus(None, X_MOTORS, retries=3, safety_retries=2, connect=False)
    with pytest.raises(ConfigurationError, match="unique"):
        DynamixelBus(None, X_MOTORS + X_MOTORS[:1], connect=False)


def test_close_is_idempotent(x_rig):
    _, bus = x_rig
    bus.close()
    bus.close()
    assert bus.closed
    with pytest.raises(DisconnectedError, match="closed"):
        bus.read_positions()


# --- latency timer --------------------------------------------------------------------


def test_latency_timer_read_from_sysfs(tmp_path):
    (tmp_path / "ttyUSB7").mkdir()
    (tmp_path / "ttyUSB7" / "latency_timer").write_text("16\n")
    assert dxl.read_latency_timer_ms("/dev/ttyUSB7", sysfs_root=tmp_path) == 16
    assert dxl.read_latency_timer_ms("/dev/ttyUSB8", sysfs_root=tmp_path) is None
    with pytest.warns(LatencyTimerWarning, match="set it to 1 ms"):
        _dxl_port._warn_latency("/dev/ttyUSB7", 16)
    _dxl_port._warn_latency("/dev/ttyUSB7", 1)  # no warning (warnings are errors here)


def test_import_ihmkit_does_not_load_sdk():
    import subprocess
    import sys

    code = (
        "import sys, ihmkit, ihmkit.hw, ihmkit.hw.dynamixel, ihmkit.hw.dxl_emulator; "
        "assert 'dynamixel_sdk' not in sys.modules and 'serial' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# --- calibration ----------------------------------------------------------------------


def test_calibration_round_trip_and_applied_on_connect(tmp_path, clock):
    from ihmkit.hw.calibration import Calibration, load_calibration, save_calibration

    calibrated = (
        MotorConfig("left", 20, "XM430-W350", offset=0.2, position_limits=(-0.5, 0.9)),
        MotorConfig("right", 21, "XM430-W350", direction=-1, position_limits=(-0.8, 0.8)),
    )
    path = tmp_path / "hand.json"
    save_calibration(path, Calibration.from_motors(calibrated, adapter_serial=None))
    calibration = load_calibration(path)
    assert calibration.motors[0].offset == 0.2
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}, clock=clock) as emu:
        with DynamixelBus.open(
            emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS, calibration=calibration
        ) as bus:
            assert bus.motors["left"].offset == 0.2
            assert bus.motors["right"].direction == -1
            assert bus.read_positions() == pytest.approx({"left": 0.2, "right": 0.0})
            with pytest.raises(SafetyLimitError):
                bus.write_goal_positions({"left": -0.6})


def test_calibration_refused_for_other_adapter_or_servo(tmp_path):
    from ihmkit.hw.calibration import Calibration, load_calibration

    cal = Calibration.from_motors(X_MOTORS, adapter_serial="FT123")
    with pytest.raises(ConfigurationError, match="adapter"):
        cal.apply(X_MOTORS, adapter_serial="FT999")
    swapped = (X_MOTORS[0], MotorConfig("right", 22, "XM430-W350"))
    with pytest.raises(ConfigurationError, match="id 22"):
        cal.apply(swapped, adapter_serial="FT123")
    assert cal.apply(X_MOTORS, adapter_serial="FT123") == X_MOTORS
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "ihmkit-dynamixel-calibration", "version": 99, "motors": []}')
    with pytest.raises(ConfigurationError, match="version 99"):
        load_calibration(bad)
    bad.write_text("{not json")
    with pytest.raises(ConfigurationError, match="not valid JSON"):
        load_calibration(bad)


def test_fault_under_safe_state_guard_keeps_run_log(x_rig, tmp_path):
    from ihmkit.hw.safety import RunLog, SafeStateGuard, read_run_log

    emu, bus = x_rig
    path = tmp_path / "run.jsonl"
    with pytest.raises(CommTimeoutError):
        with RunLog(path) as log, SafeStateGuard(bus, EndPolicy.TORQUE_OFF, log=log):
            bus.set_torque(True)
            for _ in range(3):
                log.event("tick", positions=bus.read_positions())
            # more than defeats the sync read (2 replies per try): the torque-off
            # writes, with their larger budget (safety_retries), still get through
            emu.drop_replies(2 * bus.retries + 2)
            bus.read_positions()
    events = [record["event"] for record in read_run_log(path, strict=True)]
    assert events[0] == "start" and events.count("tick") == 3
    assert "safe_state" in events and events[-1] == "end"
    for dxl_id in emu.ids:
        assert emu.register(dxl_id, "torque_enable") == 0
    assert bus.error_counts["left"] >= bus.retries + 2


def test_protocol1_wheel_mode_velocity(p1_rig, clock):
    emu, bus = p1_rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    assert emu.register(1, "cw_angle_limit") == 0 and emu.register(1, "ccw_angle_limit") == 0
    bus.set_torque(True, ["left"])
    bus.write_goal_velocities({"left": -0.5})
    bus.read_positions(["left"])
    clock.advance(0.1)
    assert bus.read_velocities(["left"])["left"] == pytest.approx(-0.5, abs=0.02)
    with pytest.raises(ConfigurationError, match="no current"):
        bus.set_operating_mode("left", OperatingMode.CURRENT)


def test_works_with_pre_3_8_sdk_signatures(clock):
    import dynamixel_sdk as sdk

    class OldProtocol2(sdk.Protocol2PacketHandler):
        """dynamixel-sdk 3.7.x: rxPacket(port), syncReadTx without fast_option."""

        def rxPacket(self, port, *compat):  # noqa: N802 - SDK name
            return super().rxPacket(port, False)

        def syncReadTx(self, port, start, length, param, param_length, *compat):  # noqa: N802
            assert not compat, "ihmkit passed fast_option to an old SDK"
            return super().syncReadTx(port, start, length, param, param_length, False)

    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}, clock=clock) as emu:
        handler = dxl.open_port_handler(emu.port, BAUD, latency_ms=LATENCY_MS)
        with DynamixelBus(handler, X_MOTORS, packet_handler=OldProtocol2()) as bus:
            assert bus.read_positions() == pytest.approx({"left": 0.0, "right": 0.1})


def test_open_warns_on_high_latency_timer_and_uses_it(monkeypatch, clock):
    monkeypatch.setattr(_dxl_port, "read_latency_timer_ms", lambda port, **kw: 16)
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}, clock=clock) as emu:
        with pytest.warns(LatencyTimerWarning, match="latency timer is 16 ms"):
            bus = DynamixelBus.open(emu.port, BAUD, X_MOTORS)
        try:
            assert bus._port.latency_ms == 16.0  # the reply window follows the adapter
        finally:
            bus.close()


def test_adapter_found_by_serial_number(monkeypatch):
    from types import SimpleNamespace

    from serial.tools import list_ports

    ports = [
        SimpleNamespace(device="/dev/ttyUSB3", serial_number="FT4NQ3A1"),
        SimpleNamespace(device="/dev/ttyACM0", serial_number=None),
    ]
    monkeypatch.setattr(list_ports, "comports", lambda: ports)
    assert dxl.find_port_by_serial("FT4NQ3A1") == "/dev/ttyUSB3"
    assert dxl.adapter_serial_number("/dev/ttyUSB3") == "FT4NQ3A1"
    assert dxl.adapter_serial_number("/dev/ttyACM0") is None
    with pytest.raises(DisconnectedError, match="FT000"):
        dxl.find_port_by_serial("FT000")


# --- review fixes: EEPROM range, velocity modes, reconnect, typed errors -------------


def test_eeprom_value_out_of_range_refused_before_anything_is_sent(x_rig):
    emu, bus = x_rig
    bus.set_torque(True)
    before = emu.packets_received
    with pytest.raises(ConfigurationError, match=r"return_delay_time=256.*0\.\.255"):
        bus.write_eeprom("left", "return_delay_time", 256)
    with pytest.raises(ConfigurationError, match=r"return_delay_time=-1"):
        bus.write_eeprom("left", "return_delay_time", -1)
    with pytest.raises(ConfigurationError, match=r"return_delay_time=1\.5"):
        bus.write_eeprom("left", "return_delay_time", 1.5)
    assert emu.packets_received == before
    assert emu.register(20, "torque_enable") == 1
    assert bus._torque["left"] is True


@pytest.mark.parametrize("failure", ["read_back", "write"])
def test_eeprom_failure_restores_torque_and_cache(x_rig, monkeypatch, failure):
    emu, bus = x_rig
    bus.set_torque(True)
    real_read, real_write = bus._read, bus._write

    def bad_read(m, field, **kw):
        value = real_read(m, field, **kw)
        return value + 1 if field == "return_delay_time" else value

    def bad_write(m, field, value, **kw):
        if field == "return_delay_time":
            raise CommTimeoutError("no status packet", ids=(m.id,), tries=3)
        return real_write(m, field, value, **kw)

    if failure == "read_back":
        monkeypatch.setattr(bus, "_read", bad_read)
        expected = ServoHardwareError
    else:
        monkeypatch.setattr(bus, "_write", bad_write)
        expected = CommTimeoutError
    with pytest.raises(expected):
        bus.write_eeprom("left", "return_delay_time", 10)
    assert emu.register(20, "torque_enable") == 1
    assert bus._torque["left"] is True


def test_goal_velocities_refused_outside_velocity_mode(rig):
    emu, bus = rig
    bus.set_torque(True)
    field = "goal_velocity" if bus.protocol == 2.0 else "moving_speed"
    emu.set_register(bus.motors["left"].id, field, 77)
    before = emu.packets_received
    with pytest.raises(ConfigurationError, match="VELOCITY mode") as info:
        bus.write_goal_velocities({"left": 0.0})
    assert "'left'" in str(info.value)
    assert emu.packets_received == before
    assert emu.register(bus.motors["left"].id, field) == 77  # no Moving Speed 0 (= maximum)
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.write_goal_velocities({"left": 0.0})
    bus.read_positions()
    assert emu.register(bus.motors["left"].id, field) == 0  # in wheel mode 0 is stop


def test_reconnect_finds_the_adapter_by_serial_not_the_old_path(tmp_path, monkeypatch, clock):
    from types import SimpleNamespace

    from serial.tools import list_ports

    link = tmp_path / "ttyUSB0"  # the path the bus was opened on, as /dev/ttyUSB0
    with DxlEmulator(SETUPS[2.0][0], clock=clock) as hand, DxlEmulator({30: "XM430-W350"}) as other:
        link.symlink_to(hand.port)
        bus = DynamixelBus.open(
            str(link), BAUD, X_MOTORS, latency_ms=LATENCY_MS, adapter_serial="FT-HAND"
        )
        try:
            hand.disconnect()
            new_path = hand.reconnect()
            link.unlink()
            link.symlink_to(other.port)  # another adapter took the old path
            ports = [
                SimpleNamespace(device=other.port, serial_number="FT-OTHER"),
                SimpleNamespace(device=new_path, serial_number="FT-HAND"),
            ]
            monkeypatch.setattr(list_ports, "comports", lambda: ports)
            bus.reconnect()
            assert bus.port_name == new_path
            assert bus.read_positions() == pytest.approx({"left": 0.0, "right": 0.1})
            monkeypatch.setattr(list_ports, "comports", lambda: ports[:1])
            with pytest.raises(DisconnectedError, match="FT-HAND"):
                bus.reconnect()  # unplugged: never falls back to a path of another adapter
        finally:
            bus.close()


def test_reconnect_without_serial_uses_the_old_path(tmp_path, clock):
    link = tmp_path / "ttyUSB0"
    with DxlEmulator(SETUPS[2.0][0], clock=clock) as hand:
        link.symlink_to(hand.port)
        with DynamixelBus.open(str(link), BAUD, X_MOTORS, latency_ms=LATENCY_MS) as bus:
            assert bus.adapter_serial is None  # a pty has no USB serial number
            hand.disconnect()
            link.unlink()
            link.symlink_to(hand.reconnect())
            bus.reconnect()
            assert bus.port_name == str(link)
            assert set(bus.read_positions()) == {"left", "right"}


@pytest.mark.parametrize(
    ("call", "shown"),
    [
        (lambda bus: bus.set_operating_mode("left", "bogus"), "'bogus'"),
        (lambda bus: bus.set_operating_mode("left", 3), "3"),
        (lambda bus: bus.read_positions(123), "123"),
        (lambda bus: bus.read_positions("left"), "'left'"),
        (lambda bus: bus.read_velocities([["left"]]), "['left']"),
        (lambda bus: bus.set_torque("no"), "'no'"),
        (lambda bus: bus.set_torque(1), "1"),
        (lambda bus: bus.write_eeprom("left", "return_delay_time", "0"), "'0'"),
    ],
    ids=[
        "mode-str",
        "mode-int",
        "names-int",
        "names-str",
        "names-nested",
        "torque-str",
        "torque-int",
        "eeprom-str",
    ],
)
def test_bad_arguments_raise_typed_errors_naming_the_value(x_rig, call, shown):
    emu, bus = x_rig
    before = emu.packets_received
    with pytest.raises(ConfigurationError) as info:
        call(bus)
    assert shown in str(info.value)
    assert emu.packets_received == before


@pytest.mark.parametrize(
    ("kwargs", "shown"),
    [
        (dict(default_mode="bogus"), "'bogus'"),
        (dict(end_policy="bogus"), "'bogus'"),
    ],
)
def test_bad_bus_options_raise_configuration_error(kwargs, shown):
    with pytest.raises(ConfigurationError, match=shown):
        DynamixelBus(None, X_MOTORS, connect=False, **kwargs)


@pytest.mark.parametrize("baudrate", ["fast", 57600.0, True, 0])
def test_open_refuses_a_baudrate_that_is_not_an_int(baudrate):
    with pytest.raises(ConfigurationError, match="baudrate") as info:
        DynamixelBus.open("/dev/ihmkit-no-such-port", baudrate, X_MOTORS)
    assert repr(baudrate) in str(info.value)


def test_error_counter_incremented_under_the_bus_lock(x_rig):
    emu, bus = x_rig

    class LockChecked(dict):
        def __setitem__(self, key, value):
            assert bus._lock._is_owned(), "error counter changed outside the bus lock"
            super().__setitem__(key, value)

    bus._errors = LockChecked(bus._errors)
    emu.drop_replies(1000)
    with pytest.raises(CommTimeoutError):
        bus.read_positions(["left"])
    assert bus.error_counts["left"] == bus.retries


@pytest.mark.parametrize("start", [OperatingMode.VELOCITY, OperatingMode.CURRENT])
def test_mode_change_into_position_mode_sets_goal_before_torque_on(
    x_rig, clock, monkeypatch, start
):
    emu, bus = x_rig
    bus.set_operating_mode("left", start)
    bus.set_torque(True, ["left"])
    emu.set_register(20, "goal_position", 3000)  # an old goal, far from here
    emu.set_register(20, "present_position", 2100)
    writes = []
    real = bus._write

    def spy(m, field, value, **kw):
        writes.append((m.name, field, value))
        return real(m, field, value, **kw)

    monkeypatch.setattr(bus, "_write", spy)
    bus.set_operating_mode("left", OperatingMode.CURRENT_BASED_POSITION)
    left = [(f, v) for n, f, v in writes if n == "left"]
    torque_on = left.index(("torque_enable", 1))
    assert ("goal_position", 2100) in left[:torque_on]
    assert left.index(("operating_mode", 5)) < left.index(("goal_position", 2100))
    assert emu.register(20, "goal_position") == 2100
    assert emu.register(20, "torque_enable") == 1
    assert bus._torque["left"] is True


def test_protocol1_wheel_to_joint_mode_sets_goal_within_limits(p1_rig, clock):
    emu, bus = p1_rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.set_torque(True, ["left"])
    emu.set_register(1, "goal_position", 100)
    emu.set_register(1, "present_position", 600)
    bus.set_operating_mode("left", OperatingMode.POSITION)
    assert emu.register(1, "goal_position") == 600
    assert emu.register(1, "torque_enable") == 1


def test_sdk_rx_fail_is_a_receive_failure():
    rx = _dxl_port._comm_failure(_dxl_port._COMM_RX_FAIL, (1,))
    tx = _dxl_port._comm_failure(_dxl_port._COMM_TX_FAIL, (1,))
    assert "receive" in rx.detail and "transmit" not in rx.detail
    assert "transmit" in tx.detail


def test_failed_mode_change_forgets_the_mode_and_refuses_velocities(p1_rig, monkeypatch):
    emu, bus = p1_rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.set_torque(True, ["left"])
    real = bus._write

    def failing(m, field, value, **kw):
        if field == "ccw_angle_limit":
            raise CommTimeoutError("no status packet", ids=(m.id,), tries=3)
        return real(m, field, value, **kw)

    monkeypatch.setattr(bus, "_write", failing)
    with pytest.raises(CommTimeoutError):
        bus.set_operating_mode("left", OperatingMode.POSITION)
    with pytest.raises(ConfigurationError, match="last mode change failed"):
        bus.mode("left")
    before = emu.packets_received
    with pytest.raises(ConfigurationError, match="has no mode set"):
        bus.write_goal_velocities({"left": 0.0})  # half in joint mode: 0 would be top speed
    assert emu.packets_received == before
