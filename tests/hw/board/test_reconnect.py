"""An unplugged adapter: the disconnect latch, finding the adapter by USB serial number."""

import logging
import threading
import time

import pytest

from ihmkit.errors import ConfigurationError, DisconnectedError
from ihmkit.hw.board import BoardEmulator, SerialBoard
from ihmkit.state import Finger, Friction

from .conftest import REPLY, PortInfo
from .helpers import ScriptedPort


def test_vanish_mid_run_raises_disconnected_quickly(rig):
    """A 100 Hz loop sees the adapter unplugged within a bounded time (< 0.2 s asserted)."""
    board, emu = rig.board, rig.emu
    vanished_at = []

    def unplug():
        emu.vanish()
        vanished_at.append(time.monotonic())

    timer = threading.Timer(0.15, unplug)
    timer.start()
    try:
        deadline = time.monotonic() + 5.0
        with pytest.raises(DisconnectedError):
            while time.monotonic() < deadline:
                board.read_separation()
                time.sleep(0.01)
        raised_at = time.monotonic()
    finally:
        timer.join()
    assert raised_at - vanished_at[0] < 0.2
    start = time.monotonic()
    with pytest.raises(DisconnectedError):  # and stays disconnected, at once
        board.ping()
    assert time.monotonic() - start < 0.05


def test_reconnect_by_usb_serial_number(emu, caplog):
    caplog.set_level(logging.WARNING, logger="ihmkit.hw.board")
    ports = [PortInfo("/dev/ttyS0", None), PortInfo(emu.port, "A10KX9ZQ")]
    with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=lambda: list(ports)) as b:
        assert b.usb_serial == "A10KX9ZQ"  # looked up from the lister at open
        b.ping()
        emu.vanish()
        ports.pop()
        with pytest.raises(DisconnectedError):
            b.ping()
        with pytest.raises(DisconnectedError, match="A10KX9ZQ"):
            b.reconnect(timeout=0.1)  # not plugged back in yet
        with BoardEmulator() as replugged:  # new tty path, same adapter
            ports[:] = [PortInfo(replugged.port, "A10KX9ZQ"), PortInfo("/dev/ttyS0", None)]
            assert b.reconnect(timeout=2.0) == replugged.port
            assert b.ping() < REPLY
            b.set_friction(Finger.RIGHT, Friction.LOW)
            assert replugged.friction[Finger.RIGHT] is Friction.LOW
            assert b.port_name == replugged.port
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("reconnected" in m and replugged.port in m for m in warnings)
    assert any("lost" in m for m in warnings)


def test_reconnect_waits_through_the_injected_sleep():
    """Looking for the adapter polls through the injected sleep and clock, not time.sleep."""
    now = [0.0]
    slept = []

    def sleep(seconds):
        slept.append(seconds)
        now[0] += seconds

    board = SerialBoard(
        ScriptedPort(lambda frame: b""),
        usb_serial="A10KX9ZQ",
        port_lister=list,
        port_opener=lambda device: pytest.fail("nothing to open"),
        clock=lambda: now[0],
        sleep=sleep,
    )
    with pytest.raises(DisconnectedError, match="within 1 s"):
        board.reconnect(timeout=1.0)
    assert sum(slept) == pytest.approx(1.0, abs=0.06) and len(slept) >= 10


def test_open_by_usb_serial_number(emu, tmp_path):
    link = tmp_path / "usb-FTDI_FT232R_A10KX9ZQ-if00-port0"  # like /dev/serial/by-id/
    link.symlink_to(emu.port)
    ports = [PortInfo("/dev/ttyS0", None), PortInfo(emu.port, "A10KX9ZQ")]
    with SerialBoard.open_usb("A10KX9ZQ", port_lister=lambda: list(ports)) as b:
        assert b.port.port == emu.port and b.usb_serial == "A10KX9ZQ"
    with SerialBoard.open(str(link), port_lister=lambda: list(ports)) as b:
        assert b.usb_serial == "A10KX9ZQ"  # found through the symlink
    with pytest.raises(DisconnectedError, match="NOPE"):
        SerialBoard.open_usb("NOPE", port_lister=lambda: list(ports))


def test_reconnect_needs_a_serial_number(rig):
    assert rig.board.usb_serial is None  # a pty has none
    with pytest.raises(ConfigurationError):
        rig.board.reconnect()


def test_reconnect_never_falls_back_to_a_default_baud_rate():
    board = SerialBoard(
        ScriptedPort(lambda frame: b""),  # no baudrate attribute, no opener given
        usb_serial="A10KX9ZQ",
        port_lister=lambda: [PortInfo("/dev/ttyUSB3", "A10KX9ZQ")],
    )
    with pytest.raises(ConfigurationError, match="baudrate"):
        board.reconnect(timeout=0.1)
