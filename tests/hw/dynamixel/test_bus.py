"""DynamixelBus, the public layer: round trips in SI units, limits, connecting,
closing, the end policy, reconnecting, threads."""

import math
import threading
import time

import pytest

from ihmkit.errors import (
    CommTimeoutError,
    ConfigurationError,
    DisconnectedError,
    SafetyLimitError,
    ServoHardwareError,
)
from ihmkit.hw.dynamixel import DynamixelBus
from ihmkit.hw.dynamixel.control_table import MotorConfig
from ihmkit.hw.dynamixel.emulator import DxlEmulator
from ihmkit.hw.interfaces import OperatingMode, ServoBus
from ihmkit.hw.safety import EndPolicy

from .rigs import (
    BAUD,
    LATENCY_MS,
    P1_MOTORS,
    P1_ONLY,
    SETUPS,
    TICK,
    X_MOTORS,
    X_ONLY,
    settle,
)

pytest.importorskip("dynamixel_sdk")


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


@X_ONLY
def test_direction_and_offset_on_the_wire(rig, clock):
    emu, bus = rig
    bus.set_torque(True)
    bus.write_goal_positions({"right": 0.1 + 0.5})
    settle(bus, clock)
    assert emu.register(21, "present_position") == 2048 - round(0.5 / TICK)


@X_ONLY
def test_currents_and_velocities_decoded_signed(rig):
    emu, bus = rig
    emu.set_register(20, "present_current", -100)
    emu.set_register(21, "present_current", -100)
    got = bus.read_currents()
    assert got["left"] == pytest.approx(-0.269)
    assert got["right"] == pytest.approx(0.269)  # direction -1


@X_ONLY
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
def test_limits_refuse_before_sending(rig, method, goals):
    emu, bus = rig
    before = emu.packets_received
    with pytest.raises(SafetyLimitError):
        getattr(bus, method)(goals)
    assert emu.packets_received == before
    assert emu.register(20, "goal_position") == 2048


@X_ONLY
def test_unknown_motor_refused(rig):
    _, bus = rig
    with pytest.raises(ConfigurationError, match="unknown motor"):
        bus.write_goal_positions({"thumb": 0.0})
    with pytest.raises(ConfigurationError):
        bus.read_positions(["thumb"])


@P1_ONLY
def test_protocol1_has_no_current(rig):
    _, bus = rig
    with pytest.raises(ConfigurationError, match="no current"):
        bus.read_currents()
    with pytest.raises(ConfigurationError):
        bus.write_goal_currents({"left": 0.1})


@X_ONLY
def test_hold_policy_is_current_limited_hold(rig, clock):
    emu, bus = rig
    bus.replace_options(end_policy=EndPolicy.HOLD, hold_current=0.3)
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


def test_connect_all_or_nothing_missing_id():
    motors = X_MOTORS + (MotorConfig("thumb", 22, "XM430-W350"),)
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        with pytest.raises(CommTimeoutError) as info:
            DynamixelBus.open(emu.port, BAUD, motors, latency_ms=LATENCY_MS, tries=1)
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


@X_ONLY
def test_close_is_idempotent(rig):
    _, bus = rig
    bus.close()
    bus.close()
    assert bus.closed
    with pytest.raises(DisconnectedError, match="closed"):
        bus.read_positions()


@X_ONLY
def test_threads_share_the_bus(rig):
    _, bus = rig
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


def test_reconnect_finds_the_adapter_by_serial_not_the_old_path(tmp_path, clock):
    from types import SimpleNamespace

    plugged = []  # what the injected port lister reports

    link = tmp_path / "ttyUSB0"  # the path the bus was opened on, as /dev/ttyUSB0
    with DxlEmulator(SETUPS[2.0][0], clock=clock) as hand, DxlEmulator({30: "XM430-W350"}) as other:
        link.symlink_to(hand.port)
        bus = DynamixelBus.open(
            str(link),
            BAUD,
            X_MOTORS,
            latency_ms=LATENCY_MS,
            adapter_serial="FT-HAND",
            list_ports=lambda: plugged,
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
            plugged[:] = ports
            bus.reconnect()
            assert bus.port_name == new_path
            assert bus.read_positions() == pytest.approx({"left": 0.0, "right": 0.1})
            plugged[:] = ports[:1]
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


@X_ONLY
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
def test_bad_arguments_raise_typed_errors_naming_the_value(rig, call, shown):
    emu, bus = rig
    before = emu.packets_received
    with pytest.raises(ConfigurationError) as info:
        call(bus)
    assert shown in str(info.value)
    assert emu.packets_received == before


def test_import_ihmkit_does_not_load_sdk():
    import subprocess
    import sys

    code = (
        "import sys, ihmkit, ihmkit.hw, ihmkit.hw.dynamixel, ihmkit.hw.dynamixel.emulator; "
        "assert 'dynamixel_sdk' not in sys.modules and 'serial' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def _motors_with_limits(protocol, limits):
    import dataclasses

    _, motors = SETUPS[protocol]
    return tuple(dataclasses.replace(m, position_limits=limits) for m in motors)


@pytest.mark.parametrize("protocol", [2.0, 1.0], ids=["protocol2", "protocol1"])
def test_servo_outside_its_limits_on_connect_is_refused(clock, protocol):
    servos, _ = SETUPS[protocol]
    motors = _motors_with_limits(protocol, (0.3, 0.9))  # the servos power up at 0 / 0.1 rad
    with DxlEmulator(servos, protocol=protocol, clock=clock) as emu:
        with pytest.raises(SafetyLimitError) as info:
            DynamixelBus.open(
                emu.port, BAUD, motors, protocol=protocol, latency_ms=LATENCY_MS, clock=clock
            )
        text = str(info.value)
        assert "'left'" in text and "outside its position limits" in text
        assert "BRING_INSIDE" in text
        for dxl_id in servos:
            assert emu.register(dxl_id, "torque_enable") == 0  # nothing was torqued on
        # the port was closed: an exclusive reopen works
        DynamixelBus.open(
            emu.port,
            BAUD,
            _motors_with_limits(protocol, (-1.0, 1.0)),
            protocol=protocol,
            latency_ms=LATENCY_MS,
        ).close()


@pytest.mark.parametrize("protocol", [2.0, 1.0], ids=["protocol2", "protocol1"])
def test_servo_outside_its_limits_brought_inside_at_a_bounded_speed(clock, protocol):
    from ihmkit.hw.dynamixel import OutsideLimits

    servos, _ = SETUPS[protocol]
    motors = _motors_with_limits(protocol, (0.3, 0.9))
    speed = 0.25
    with DxlEmulator(servos, protocol=protocol, clock=clock) as emu:
        t0 = clock()
        with DynamixelBus.open(
            emu.port,
            BAUD,
            motors,
            protocol=protocol,
            latency_ms=LATENCY_MS,
            clock=clock,
            sleep=clock.advance,
            outside_limits=OutsideLimits.BRING_INSIDE,
            bring_inside_speed=speed,
        ) as bus:
            elapsed = clock() - t0
            got = bus.read_positions()
            for m in motors:
                assert got[m.name] == pytest.approx(0.3, abs=m.spec.rad_per_tick)
                assert emu.register(m.id, "torque_enable") == 0  # back as it was found
            speed_field = "profile_velocity" if protocol == 2.0 else "moving_speed"
            assert emu.register(motors[0].id, speed_field) == 0  # restored
    # the farthest motor travelled 0.3 rad (right: 0.3 - 0.1 offset... at most 0.3 rad):
    # at 0.25 rad/s that takes 1.2 s, never a jump
    farthest = max(0.3 - 0.0, 0.3 - SETUPS[protocol][1][1].offset)
    assert elapsed >= farthest / speed * 0.9


@X_ONLY  # Protocol 1.0 models have no current control
def test_negative_goal_current_refused_outside_current_mode(rig):
    emu, bus = rig
    before = emu.packets_received
    with pytest.raises(SafetyLimitError, match="negative.*limit of the position loop"):
        bus.write_goal_currents({"left": -0.48})
    assert emu.packets_received == before
    bus.write_goal_currents({"left": 0.48})
    bus.read_positions()
    assert emu.register(20, "goal_current") == round(0.48 / 2.69e-3)
    bus.set_operating_mode("left", OperatingMode.CURRENT)
    bus.write_goal_currents({"left": -0.48})  # a pushing current: signed
    bus.read_positions()
    assert emu.register(20, "goal_current") == round(-0.48 / 2.69e-3)


@X_ONLY
def test_mode_change_into_current_based_position_sets_the_current_limit(rig):
    emu, bus = rig
    bus.set_operating_mode("left", OperatingMode.CURRENT)
    bus.set_torque(True, ["left"])
    bus.write_goal_currents({"left": -0.48})  # pushing
    bus.set_operating_mode("left", OperatingMode.CURRENT_BASED_POSITION)
    limit = bus.motors["left"].current_limit
    assert emu.register(20, "goal_current") == round(limit / 2.69e-3)  # not -0.48 A
    assert emu.register(20, "torque_enable") == 1


def test_the_facade_names_are_the_package_objects():
    # the deprecated module paths (ihmkit.hw.control_table, ...) are tested in
    # tests/hw/test_old_paths.py; the facade names stay, silently
    import ihmkit.hw as hw
    from ihmkit.hw import dynamixel
    from ihmkit.hw.dynamixel.control_table import MotorConfig
    from ihmkit.hw.dynamixel.emulator import DxlEmulator

    assert MotorConfig is hw.MotorConfig is dynamixel.MotorConfig
    assert DxlEmulator is hw.DxlEmulator
    assert hw.DynamixelBus is dynamixel.DynamixelBus
    assert hw.load_calibration is dynamixel.calibration.load_calibration
    for name in ("open_port_handler", "scan", "read_latency_timer_ms", "find_port_by_serial"):
        assert callable(getattr(dynamixel, name))


def test_unknown_bus_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="retry"):
        DynamixelBus(None, X_MOTORS, connect=False, retry=3)
