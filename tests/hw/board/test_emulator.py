"""The board emulator itself: wire time, fault injection, clean shutdown."""

import os
import threading

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.hw.board import BoardEmulator, SerialBoard

from .conftest import REPLY


def test_emulated_wire_time():
    # "1 PING *F7\n" (11 bytes) out and "1 OK *92\n" (9 bytes) back at 57600 baud, 8N1.
    wire = (11 + 9) * 10 / 57600
    with BoardEmulator(baudrate=57600) as emu:
        with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
            rtts = [b.ping() for _ in range(5)]
    assert min(rtts) >= 0.95 * wire


def test_unknown_corruption_is_refused(emu):
    with pytest.raises(ConfigurationError, match="cut"):
        emu.corrupt_replies(1, "scramble")
    with pytest.raises(ConfigurationError, match="bytes"):
        emu.reset(noise="text")


def test_emulator_closes_cleanly():
    before = set(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else None
    emu = BoardEmulator()
    b = SerialBoard.open(emu.port, port_lister=list)
    b.ping()
    b.close()
    emu.close()
    emu.close()
    assert not emu._thread.is_alive()
    assert not [t for t in threading.enumerate() if t is emu._thread]
    if before is not None:  # no fd left behind (others may have closed some meanwhile)
        assert set(os.listdir("/proc/self/fd")) <= before
