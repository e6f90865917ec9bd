"""Board resets: the READY banner, the handshake on open, bootloader noise, deadlines."""

import logging
import os
import time

import pytest

from ihmkit.errors import CommTimeoutError
from ihmkit.hw.board import SerialBoard
from ihmkit.hw.board.emulator import DEFAULT_IDENTITY
from ihmkit.state import Finger, Friction


def _ping_once(board: SerialBoard) -> None:
    options = board.options
    board.options = type(options)(tries=1, reply_timeout=options.reply_timeout)
    try:
        board.ping()
    finally:
        board.options = options


def test_reset_then_wait_ready(rig):
    board, emu = rig.board, rig.emu
    board.set_friction(Finger.LEFT, Friction.LOW)
    emu.reset(boot_time=0.6)
    with pytest.raises(CommTimeoutError):  # deaf while booting
        _ping_once(board)
    start = time.monotonic()
    ident = board.wait_ready(timeout=3.0)
    assert ident == DEFAULT_IDENTITY
    assert time.monotonic() - start < 3.0
    assert board.resets == 1
    # Power-up state: both surfaces high.
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}


def test_wait_ready_times_out(rig):
    start = time.monotonic()
    with pytest.raises(CommTimeoutError, match="READY") as info:
        rig.board.wait_ready(timeout=0.1)
    assert time.monotonic() - start < 1.0
    assert rig.emu.port in str(info.value)
    assert "within 0.1 s" in str(info.value)


def test_reset_noticed_during_normal_traffic(rig, caplog):
    caplog.set_level(logging.WARNING, logger="ihmkit.hw.board")
    rig.emu.reset(boot_time=0.0)
    assert rig.emu.vanished.is_set() is False
    deadline = time.monotonic() + 2.0
    while rig.board.resets == 0 and time.monotonic() < deadline:
        rig.board.ping()  # a READY before or during a transaction is noted, the ping succeeds
    assert rig.board.resets == 1
    assert any("reset" in r.getMessage() for r in caplog.records)


def test_handshake_waits_for_ready_after_reset_on_open(emu):
    emu.reset(boot_time=0.3)  # as if opening the port had reset the board
    start = time.monotonic()
    with SerialBoard.open(
        emu.port, reply_timeout=0.1, handshake_timeout=3.0, port_lister=list
    ) as b:
        assert b.identity == DEFAULT_IDENTITY
        assert b.resets == 1
    assert time.monotonic() - start < 3.0


def _noise(rng, size: int, line_ends: bool) -> bytes:
    """Bootloader-like output: random bytes, with or without line ends in it."""
    data = bytearray(rng.integers(0, 256, size, dtype="uint8").tobytes())
    if not line_ends:
        data = data.replace(b"\n", b".")
    return bytes(data)


@pytest.mark.parametrize("size", [30, 100, 1000])
@pytest.mark.parametrize("line_ends", [False, True], ids=["no-line-end", "with-line-ends"])
def test_open_succeeds_through_bootloader_noise(emu, rng, size, line_ends):
    """Noise of any length before READY is discarded; open succeeds once READY comes.

    (30 bytes used to be glued onto the READY line, so open waited out its deadline;
    more than 64 without a line end made open fail at once with PacketError.)"""
    # The noise comes 0.1 s into the boot, after open() has flushed the port's input.
    emu.reset(boot_time=0.4, noise=_noise(rng, size, line_ends), noise_delay=0.1)
    start = time.monotonic()
    with SerialBoard.open(
        emu.port, reply_timeout=0.1, handshake_timeout=3.0, port_lister=list
    ) as b:
        elapsed = time.monotonic() - start
        assert b.identity == DEFAULT_IDENTITY
        assert b.resets == 1
        b.ping()
    assert 0.3 < elapsed < 2.0  # READY came after 0.4 s; the deadline was not waited out


@pytest.mark.parametrize("size", [30, 100])
def test_wait_ready_discards_noise(rig, rng, size):
    rig.emu.reset(boot_time=0.3, noise=_noise(rng, size, line_ends=False))
    assert rig.board.wait_ready(timeout=3.0) == DEFAULT_IDENTITY
    assert rig.board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}


def test_noise_glued_onto_a_reply_is_skipped(rig):
    """Noise that arrives just before a reply, with no line end of its own."""
    rig.emu.reset(boot_time=0.0, noise=b"\x00\xff garbage 12 OK")
    assert rig.board.wait_ready(timeout=2.0) == DEFAULT_IDENTITY
    assert rig.board.read_separation() == pytest.approx((0.05, 0.0))


@pytest.mark.parametrize("timeout", [0.8442, 1.5])
def test_handshake_whose_id_is_never_answered_keeps_its_deadline(emu, timeout):
    """The board resets and prints READY at 0.5 s, but no ID is ever answered: the
    handshake raises by its deadline, naming the port and the deadline asked for,
    rounded. With 0.8442 s the deadline cuts the ID tries after READY short (they
    used to run three reply timeouts, to 1.1 s); with 1.5 s they run out first."""
    with SerialBoard.open(emu.port, reply_timeout=0.2, tries=3, port_lister=list) as b:
        emu.drop_replies(10**6)
        emu.reset(boot_time=0.5)
        start = time.monotonic()
        with pytest.raises(CommTimeoutError) as info:
            b.handshake(timeout)
        elapsed = time.monotonic() - start
    # One read poll (5 ms) past the deadline, plus scheduling slack on a loaded machine.
    assert elapsed < timeout + 0.1
    assert elapsed >= min(timeout, 1.1) - 0.01  # READY at 0.5 s, then 3 tries of 0.2 s
    message = str(info.value)
    assert emu.port in message
    assert f"within {round(timeout, 3):g} s" in message
    assert "0.8442000" not in message


def test_silent_board_fails_the_handshake_by_its_deadline(emu):
    emu.drop_replies(10**6)  # never answers, never resets
    start = time.monotonic()
    with pytest.raises(CommTimeoutError, match="no reply to ID and no READY") as info:
        SerialBoard.open(emu.port, reply_timeout=0.2, handshake_timeout=0.5, port_lister=list)
    assert time.monotonic() - start < 0.5 + 0.1
    assert os.path.basename(emu.port) in str(info.value)
