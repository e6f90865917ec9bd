"""What differs by protocol version: default modes, mode switching (X series Operating
Mode and Bus Watchdog, Protocol 1.0 joint and wheel mode), EEPROM writes, hardware
errors and reboot."""

import math

import pytest

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    ConfigurationError,
    ServoHardwareError,
)
from ihmkit.hw import dynamixel as dxl
from ihmkit.hw.dynamixel import DynamixelBus
from ihmkit.hw.dynamixel.emulator import DxlEmulator
from ihmkit.hw.interfaces import OperatingMode

from .rigs import (
    BAUD,
    LATENCY_MS,
    P1_ONLY,
    TICK,
    X_MOTORS,
    X_ONLY,
)

pytest.importorskip("dynamixel_sdk")


@X_ONLY
def test_x_defaults_to_current_based_position(rig):
    emu, bus = rig
    for m in bus.motors.values():
        assert emu.register(m.id, "operating_mode") == 5
        assert emu.register(m.id, "goal_current") == round(m.current_limit / 2.69e-3)
        assert emu.register(m.id, "current_limit") == round(m.current_limit / 2.69e-3)
        assert bus.mode(m.name) is OperatingMode.CURRENT_BASED_POSITION


@P1_ONLY
def test_protocol1_joint_mode_limits_written(rig):
    emu, bus = rig
    for m in bus.motors.values():
        ticks = sorted(m.joint_to_ticks(v) for v in m.position_limits)
        assert emu.register(m.id, "cw_angle_limit") == ticks[0]
        assert emu.register(m.id, "ccw_angle_limit") == ticks[1]


@X_ONLY
def test_velocity_mode_arms_bus_watchdog(rig, clock):
    emu, bus = rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    assert emu.register(20, "operating_mode") == 1
    assert emu.register(20, "bus_watchdog") == 5  # 0.1 s in 20 ms units
    bus.set_operating_mode("left", OperatingMode.CURRENT)
    assert emu.register(20, "bus_watchdog") == 5
    bus.set_operating_mode("left", OperatingMode.CURRENT_BASED_POSITION)
    assert emu.register(20, "bus_watchdog") == 0


@X_ONLY
def test_velocity_mode_moves_and_watchdog_stops_dead_host(rig, clock):
    emu, bus = rig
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


@X_ONLY
def test_eeprom_write_torque_off_and_confirmed(rig):
    emu, bus = rig
    bus.set_torque(True)
    bus.write_eeprom("left", "return_delay_time", 0)
    assert emu.register(20, "return_delay_time") == 0
    assert emu.register(20, "torque_enable") == 1  # restored
    with pytest.raises(ConfigurationError, match="not an EEPROM field"):
        bus.write_eeprom("left", "goal_position", 0)


@P1_ONLY
def test_protocol1_wheel_mode_velocity(rig, clock):
    emu, bus = rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    assert emu.register(1, "cw_angle_limit") == 0 and emu.register(1, "ccw_angle_limit") == 0
    bus.set_torque(True, ["left"])
    bus.write_goal_velocities({"left": -0.5})
    bus.read_positions(["left"])
    clock.advance(0.1)
    assert bus.read_velocities(["left"])["left"] == pytest.approx(-0.5, abs=0.02)
    with pytest.raises(ConfigurationError, match="no current"):
        bus.set_operating_mode("left", OperatingMode.CURRENT)


@X_ONLY
def test_eeprom_value_out_of_range_refused_before_anything_is_sent(rig):
    emu, bus = rig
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
    assert bus.torque["left"] is True


@X_ONLY
@pytest.mark.parametrize("failure", ["read_back", "write"])
def test_eeprom_failure_restores_torque_and_cache(rig, monkeypatch, failure):
    emu, bus = rig
    bus.set_torque(True)
    real_read, real_write = bus._registers.read, bus._registers.write

    def bad_read(m, field, **kw):
        value = real_read(m, field, **kw)
        return value + 1 if field == "return_delay_time" else value

    def bad_write(m, field, value, **kw):
        if field == "return_delay_time":
            raise CommTimeoutError("no status packet", ids=(m.id,), tries=3)
        return real_write(m, field, value, **kw)

    if failure == "read_back":
        monkeypatch.setattr(bus._registers, "read", bad_read)
        expected = ServoHardwareError
    else:
        monkeypatch.setattr(bus._registers, "write", bad_write)
        expected = CommTimeoutError
    with pytest.raises(expected):
        bus.write_eeprom("left", "return_delay_time", 10)
    assert emu.register(20, "torque_enable") == 1
    assert bus.torque["left"] is True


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


@X_ONLY
@pytest.mark.parametrize("start", [OperatingMode.VELOCITY, OperatingMode.CURRENT])
def test_mode_change_into_position_mode_sets_goal_before_torque_on(rig, clock, monkeypatch, start):
    emu, bus = rig
    bus.set_operating_mode("left", start)
    bus.set_torque(True, ["left"])
    emu.set_register(20, "goal_position", 3000)  # an old goal, far from here
    emu.set_register(20, "present_position", 2100)
    writes = []
    real = bus._registers.write

    def spy(m, field, value, **kw):
        writes.append((m.name, field, value))
        return real(m, field, value, **kw)

    monkeypatch.setattr(bus._registers, "write", spy)
    bus.set_operating_mode("left", OperatingMode.CURRENT_BASED_POSITION)
    left = [(f, v) for n, f, v in writes if n == "left"]
    torque_on = left.index(("torque_enable", 1))
    assert ("goal_position", 2100) in left[:torque_on]
    assert left.index(("operating_mode", 5)) < left.index(("goal_position", 2100))
    assert emu.register(20, "goal_position") == 2100
    assert emu.register(20, "torque_enable") == 1
    assert bus.torque["left"] is True


@P1_ONLY
def test_protocol1_wheel_to_joint_mode_sets_goal_within_limits(rig, clock):
    emu, bus = rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.set_torque(True, ["left"])
    emu.set_register(1, "goal_position", 100)
    emu.set_register(1, "present_position", 600)
    bus.set_operating_mode("left", OperatingMode.POSITION)
    assert emu.register(1, "goal_position") == 600
    assert emu.register(1, "torque_enable") == 1


@P1_ONLY
def test_failed_mode_change_forgets_the_mode_and_refuses_velocities(rig, monkeypatch):
    emu, bus = rig
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.set_torque(True, ["left"])
    real = bus._registers.write

    def failing(m, field, value, **kw):
        if field == "ccw_angle_limit":
            raise CommTimeoutError("no status packet", ids=(m.id,), tries=3)
        return real(m, field, value, **kw)

    monkeypatch.setattr(bus._registers, "write", failing)
    with pytest.raises(CommTimeoutError):
        bus.set_operating_mode("left", OperatingMode.POSITION)
    with pytest.raises(ConfigurationError, match="last mode change failed"):
        bus.mode("left")
    before = emu.packets_received
    with pytest.raises(ConfigurationError, match="has no mode set"):
        bus.write_goal_velocities({"left": 0.0})  # half in joint mode: 0 would be top speed
    assert emu.packets_received == before


@X_ONLY
def test_hardware_error_named_and_reboot_restores(rig, clock):
    emu, bus = rig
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


@P1_ONLY
def test_protocol1_hardware_error_named(rig):
    emu, bus = rig
    emu.set_hardware_error(2, 0x20)
    with pytest.raises(ServoHardwareError, match="overload"):
        bus.read_positions()
    with pytest.raises(ConfigurationError, match="no reboot"):
        bus.reboot("right")
    emu.clear_hardware_error(2)
    assert set(bus.read_positions()) == {"left", "right"}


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


@pytest.mark.parametrize("params", [b"", b"\x01\x02\x03\x04", b"\xff\xff\xfd\x00"])
def test_status_fields_read_the_named_offsets(params):
    import dynamixel_sdk as sdk

    from ihmkit.hw.dynamixel import Protocol1, Protocol2

    # alert bit, no instruction error; the SDK hands packets over unstuffed
    p2 = sdk.Protocol2PacketHandler().removeStuffing(list(DxlEmulator._p2_packet(21, 0x80, params)))
    assert Protocol2.status_fields(p2) == (21, len(params), 0x80)
    assert Protocol2.alert(0x80) and not Protocol2.alert(0x06)
    p1 = DxlEmulator._p1_packet(2, 0x20, params)  # overload bit
    assert Protocol1.status_fields(p1) == (2, len(params), 0x20)
    assert Protocol1.alert(0x20) and not Protocol1.alert(0x10)  # 0x10: our checksum


def test_error_bytes_become_typed_failures():
    from ihmkit.hw.dynamixel import Protocol1, Protocol2
    from ihmkit.hw.dynamixel._port import _Failure

    Protocol2.check_error_byte(0x80, 20)  # an alert alone is the caller's business
    with pytest.raises(_Failure) as crc:
        Protocol2.check_error_byte(0x03, 20)
    assert crc.value.kind is ChecksumError and crc.value.retry
    with pytest.raises(_Failure) as refused:
        Protocol2.check_error_byte(0x86, 20)  # alert + data limit error
    assert refused.value.kind is ServoHardwareError and not refused.value.retry
    assert refused.value.code == 6 and "data limit" in refused.value.detail
    Protocol1.check_error_byte(0x20, 1)  # overload: an alert, not an instruction error
    with pytest.raises(_Failure) as checksum:
        Protocol1.check_error_byte(0x10, 1)
    assert checksum.value.kind is ChecksumError


def test_protocol_objects_say_what_the_version_has():
    from ihmkit.hw.dynamixel import Protocol1, Protocol2, protocol_for

    assert isinstance(protocol_for(2), Protocol2) and isinstance(protocol_for(1.0), Protocol1)
    with pytest.raises(ConfigurationError, match="1.0 or 2.0"):
        protocol_for(3.0)
    assert Protocol2.has_reboot and Protocol2.has_watchdog and Protocol2.has_current_control
    assert not (Protocol1.has_reboot or Protocol1.has_watchdog or Protocol1.has_current_control)
    assert OperatingMode.CURRENT not in Protocol1.modes
    assert Protocol1.decode_velocity(Protocol1.encode_velocity(-5)) == -5
    assert Protocol1.encode_velocity(-5000) == 1023 | 0x400  # clipped to the 10-bit magnitude
