"""Ports: busy and missing ports, baud rates, the latency timer (injected reader),
adapters by serial number (injected lister)."""

import pytest

from ihmkit.errors import (
    ConfigurationError,
    DisconnectedError,
    PortBusyError,
)
from ihmkit.hw import dynamixel as dxl
from ihmkit.hw.dynamixel import DynamixelBus, LatencyTimerWarning, _port
from ihmkit.hw.dynamixel.emulator import DxlEmulator

from .rigs import (
    BAUD,
    LATENCY_MS,
    X_MOTORS,
)

pytest.importorskip("dynamixel_sdk")


def test_port_busy_and_missing():
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}) as emu:
        with DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS):
            with pytest.raises(PortBusyError):
                DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_ms=LATENCY_MS)
    with pytest.raises(DisconnectedError):
        DynamixelBus.open("/dev/ihmkit-no-such-port", BAUD, X_MOTORS)


@pytest.mark.parametrize("baudrate", ["fast", 57600.0, True, 0])
def test_open_refuses_a_baudrate_that_is_not_an_int(baudrate):
    with pytest.raises(ConfigurationError, match="baudrate") as info:
        DynamixelBus.open("/dev/ihmkit-no-such-port", baudrate, X_MOTORS)
    assert repr(baudrate) in str(info.value)


def test_latency_timer_read_from_sysfs(tmp_path):
    (tmp_path / "ttyUSB7").mkdir()
    (tmp_path / "ttyUSB7" / "latency_timer").write_text("16\n")
    assert dxl.read_latency_timer_ms("/dev/ttyUSB7", sysfs_root=tmp_path) == 16
    assert dxl.read_latency_timer_ms("/dev/ttyUSB8", sysfs_root=tmp_path) is None
    with pytest.warns(LatencyTimerWarning, match="set it to 1 ms"):
        _port._warn_latency("/dev/ttyUSB7", 16)
    _port._warn_latency("/dev/ttyUSB7", 1)  # no warning (warnings are errors here)


def test_open_warns_on_high_latency_timer_and_uses_it(clock):
    with DxlEmulator({20: "XM430-W350", 21: "XM430-W350"}, clock=clock) as emu:
        with pytest.warns(LatencyTimerWarning, match="latency timer is 16 ms"):
            bus = DynamixelBus.open(emu.port, BAUD, X_MOTORS, latency_reader=lambda port: 16)
        try:
            assert bus.port_handler.latency_ms == 16.0  # the reply window follows the adapter
        finally:
            bus.close()


def test_adapter_found_by_serial_number():
    from types import SimpleNamespace

    ports = [
        SimpleNamespace(device="/dev/ttyUSB3", serial_number="FT4NQ3A1"),
        SimpleNamespace(device="/dev/ttyACM0", serial_number=None),
    ]

    def lister():
        return ports

    assert dxl.find_port_by_serial("FT4NQ3A1", list_ports=lister) == "/dev/ttyUSB3"
    assert dxl.adapter_serial_number("/dev/ttyUSB3", list_ports=lister) == "FT4NQ3A1"
    assert dxl.adapter_serial_number("/dev/ttyACM0", list_ports=lister) is None
    with pytest.raises(DisconnectedError, match="FT000"):
        dxl.find_port_by_serial("FT000", list_ports=lister)


def test_system_ports_lists_pyserial_ports():
    from serial.tools import list_ports

    assert [p.device for p in dxl.system_ports()] == [p.device for p in list_ports.comports()]
