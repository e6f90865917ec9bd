"""Calibration files: round trip, applied on connect, refused for another hand."""

import pytest

from ihmkit.errors import (
    ConfigurationError,
    SafetyLimitError,
)
from ihmkit.hw.dynamixel import DynamixelBus
from ihmkit.hw.dynamixel.control_table import MotorConfig
from ihmkit.hw.dynamixel.emulator import DxlEmulator

from .rigs import (
    BAUD,
    LATENCY_MS,
    X_MOTORS,
)

pytest.importorskip("dynamixel_sdk")


def test_calibration_round_trip_and_applied_on_connect(tmp_path, clock):
    from ihmkit.hw.dynamixel.calibration import Calibration, load_calibration, save_calibration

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
    from ihmkit.hw.dynamixel.calibration import Calibration, load_calibration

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
