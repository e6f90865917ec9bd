import math

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import control_table as ct
from ihmkit.hw.dynamixel.control_table import MODELS, MotorConfig, model_spec
from ihmkit.hw.interfaces import OperatingMode

XM = MODELS["XM430-W350"]
RX = MODELS["RX-28"]
MX = MODELS["MX-28"]


def test_x_series_addresses_match_reference():
    t = ct.X_SERIES_TABLE
    expected = {
        "model_number": (0, 2),
        "id": (7, 1),
        "baud_rate": (8, 1),
        "drive_mode": (10, 1),
        "operating_mode": (11, 1),
        "homing_offset": (20, 4),
        "current_limit": (38, 2),
        "velocity_limit": (44, 4),
        "max_position_limit": (48, 4),
        "min_position_limit": (52, 4),
        "torque_enable": (64, 1),
        "led": (65, 1),
        "hardware_error_status": (70, 1),
        "bus_watchdog": (98, 1),
        "goal_current": (102, 2),
        "goal_velocity": (104, 4),
        "profile_acceleration": (108, 4),
        "profile_velocity": (112, 4),
        "goal_position": (116, 4),
        "moving": (122, 1),
        "present_current": (126, 2),
        "present_velocity": (128, 4),
        "present_position": (132, 4),
        "present_input_voltage": (144, 2),
        "present_temperature": (146, 1),
    }
    for name, (address, size) in expected.items():
        assert (t[name].address, t[name].size) == (address, size), name


def test_protocol1_addresses_match_reference():
    t = ct.PROTOCOL1_TABLE
    expected = {
        "id": (3, 1),
        "baud_rate": (4, 1),
        "return_delay_time": (5, 1),
        "cw_angle_limit": (6, 2),
        "ccw_angle_limit": (8, 2),
        "max_torque": (14, 2),
        "torque_enable": (24, 1),
        "goal_position": (30, 2),
        "moving_speed": (32, 2),
        "torque_limit": (34, 2),
        "present_position": (36, 2),
        "present_speed": (38, 2),
        "present_load": (40, 2),
        "present_voltage": (42, 1),
        "present_temperature": (43, 1),
        "moving": (46, 1),
    }
    for name, (address, size) in expected.items():
        assert (t[name].address, t[name].size) == (address, size), name


@pytest.mark.parametrize(
    ("name", "number", "protocol"),
    [
        ("XM430-W350", 1020, 2.0),
        ("MX-28", 29, 1.0),
        ("RX-28", 28, 1.0),
        ("RX-64", 64, 1.0),
        ("RX-10", 10, 1.0),
    ],
)
def test_model_numbers(name, number, protocol):
    assert model_spec(name).model_number == number
    assert ct.model_by_number(number, protocol).name == name
    assert model_spec(number, protocol).name == name


def test_ax12_model_number_is_not_an_rx10():
    # 12 is the AX-12's Model Number (unsupported), not the RX-10's
    with pytest.raises(ConfigurationError, match="model number 12"):
        ct.model_by_number(12, 1.0)


def test_field_value_range():
    assert ct.X_SERIES_TABLE["return_delay_time"].value_range == (0, 255)
    assert ct.X_SERIES_TABLE["goal_current"].value_range == (-32768, 32767)
    assert ct.PROTOCOL1_TABLE["moving_speed"].value_range == (0, 65535)


def test_unknown_model_raises():
    with pytest.raises(ConfigurationError, match="unknown servo model"):
        model_spec("AX-99")
    with pytest.raises(ConfigurationError):
        ct.model_by_number(1020, 1.0)


def test_operating_mode_values():
    assert ct.X_OPERATING_MODES[OperatingMode.CURRENT] == 0
    assert ct.X_OPERATING_MODES[OperatingMode.VELOCITY] == 1
    assert ct.X_OPERATING_MODES[OperatingMode.POSITION] == 3
    assert ct.X_OPERATING_MODES[OperatingMode.EXTENDED_POSITION] == 4
    assert ct.X_OPERATING_MODES[OperatingMode.CURRENT_BASED_POSITION] == 5
    assert ct.X_OPERATING_MODES[OperatingMode.PWM] == 16


@pytest.mark.parametrize(
    ("value", "size", "signed"),
    [
        (0, 1, 0),
        (0x7F, 1, 127),
        (0x80, 1, -128),
        (0xFF, 1, -1),
        (0xFFFF, 2, -1),
        (0x8000, 2, -32768),
        (0xFFFFFFFF, 4, -1),
        (0x7FFFFFFF, 4, 2**31 - 1),
        (1193, 2, 1193),
    ],
)
def test_twos_complement(value, size, signed):
    assert ct.to_signed(value, size) == signed
    assert ct.to_unsigned(signed, size) == value


def test_to_unsigned_rejects_overflow():
    with pytest.raises(ConfigurationError):
        ct.to_unsigned(1 << 16, 2)
    with pytest.raises(ConfigurationError):
        ct.to_unsigned(-(1 << 15) - 1, 2)


def test_sign_magnitude():
    assert ct.decode_sign_magnitude(100) == 100
    assert ct.decode_sign_magnitude(1024 + 100) == -100
    assert ct.encode_sign_magnitude(-100) == 1124
    for v in (-1023, -1, 0, 1, 1023):
        assert ct.decode_sign_magnitude(ct.encode_sign_magnitude(v)) == v


def test_position_conversions_closed_form():
    assert ct.ticks_to_rad(2048, XM) == 0.0
    assert ct.ticks_to_rad(3072, XM) == pytest.approx(math.pi / 2)
    assert ct.ticks_to_rad(0, XM) == pytest.approx(-math.pi)
    assert ct.ticks_to_rad(512, RX) == 0.0
    assert ct.ticks_to_rad(1024, RX) == pytest.approx(math.radians(150.0))
    assert ct.ticks_to_rad(2048 + 1024, MX) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("spec", [XM, RX, MX], ids=lambda s: s.name)
def test_position_round_trip_within_half_tick(spec, rng):
    angles = rng.uniform(-0.9, 0.9, 200)
    for angle in angles:
        ticks = ct.rad_to_ticks(float(angle), spec)
        assert abs(ct.ticks_to_rad(ticks, spec) - angle) <= spec.rad_per_tick / 2 + 1e-12
    for ticks in range(0, spec.max_ticks + 1, 37):
        assert ct.rad_to_ticks(ct.ticks_to_rad(ticks, spec), spec) == ticks


def test_current_and_velocity_units():
    assert ct.current_to_amps(1000, XM) == pytest.approx(2.69)
    assert ct.amps_to_current(2.69, XM) == 1000
    assert ct.current_to_amps(ct.to_signed(0xFF9C, 2), XM) == pytest.approx(-0.269)
    rpm = 0.229 * 100
    assert ct.velocity_to_rad_s(100, XM) == pytest.approx(rpm * 2 * math.pi / 60)
    assert ct.rad_s_to_velocity(ct.velocity_to_rad_s(-57, XM), XM) == -57
    with pytest.raises(ConfigurationError, match="no current"):
        ct.current_to_amps(10, RX)


def test_error_bits_named():
    assert ct.decode_error_bits(0x24, ct.X_HARDWARE_ERROR_BITS) == ("overheating", "overload")
    assert ct.decode_error_bits(0, ct.X_HARDWARE_ERROR_BITS) == ()
    assert ct.decode_error_bits(0x02, ct.X_HARDWARE_ERROR_BITS) == ("bit 1",)


def test_motor_config_joint_mapping():
    m = MotorConfig("left", 20, "XM430-W350", direction=-1, offset=0.25)
    assert m.ticks_to_joint(2048) == pytest.approx(0.25)
    for angle in (-1.0, 0.0, 0.5, 1.2):
        back = m.ticks_to_joint(m.joint_to_ticks(angle))
        assert back == pytest.approx(angle, abs=XM.rad_per_tick)
    assert m.joint_to_ticks(0.25 + 0.1) < 2048  # direction -1 turns the motor the other way


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(id=253),
        dict(id=-1),
        dict(direction=0),
        dict(model="nope"),
        dict(offset=math.nan),
        dict(position_limits=(1.0, -1.0)),
        dict(position_limits=(-4.0, 0.0)),
        dict(current_limit=0.0),
        dict(current_limit=10.0),
        dict(velocity_limit=-1.0),
        dict(name=""),
        dict(position_limits=(1.0,)),
        dict(position_limits=(-1.0, 0.0, 1.0)),
        dict(position_limits=1.0),
        dict(position_limits="ab"),
        dict(model=1020),
    ],
)
def test_motor_config_rejects(kwargs):
    base = dict(name="m", id=1, model="XM430-W350")
    base.update(kwargs)
    with pytest.raises(ConfigurationError):
        MotorConfig(**base)


@pytest.mark.parametrize("model", [1020, 28, None, "AX-12"])
def test_motor_config_model_must_be_a_known_name(model):
    with pytest.raises(ConfigurationError, match="XM430-W350") as info:
        MotorConfig("a", 1, model)
    assert repr(model) in str(info.value)


def test_motor_config_position_limits_must_be_a_pair():
    with pytest.raises(ConfigurationError, match=r"position_limits must be a pair.*\(1\.0,\)"):
        MotorConfig("m", 1, "XM430-W350", position_limits=(1.0,))


def test_motor_config_is_frozen():
    m = MotorConfig("m", 1, "RX-28", position_limits=(-1.0, 1.0))
    with pytest.raises(AttributeError):
        m.id = 2
    assert m.max_velocity == RX.max_velocity
