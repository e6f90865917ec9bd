"""Wire faults on the board's line: retried within bounded tries, then typed errors."""

import time

import pytest

from ihmkit.errors import ChecksumError, CommTimeoutError, PacketError
from ihmkit.hw.board import SerialBoard

from .conftest import REPLY
from .helpers import InterruptOnce

serial = pytest.importorskip("serial")


@pytest.mark.parametrize(
    ("inject", "error", "count_key"),
    [
        (lambda e, n: e.corrupt_replies(n, "checksum"), ChecksumError, "ChecksumError"),
        (lambda e, n: e.corrupt_replies(n, "truncate"), PacketError, "PacketError"),
        (lambda e, n: e.wrong_seq_replies(n), PacketError, "PacketError"),
        (lambda e, n: e.drop_replies(n), CommTimeoutError, "CommTimeoutError"),
    ],
    ids=["garbled-checksum", "garbled-truncated", "wrong-seq", "timeout"],
)
def test_fault_is_retried_then_raised(emu, inject, error, count_key):
    reply = 0.25  # generous: a loaded CI machine can stall a reply for ~0.1 s
    with SerialBoard.open(emu.port, reply_timeout=reply, tries=3, port_lister=list) as b:
        inject(emu, 2)  # fewer faults than tries: the read succeeds
        assert b.read_separation() == pytest.approx((0.05, 0.0))
        assert b.error_counts[count_key] >= 2

        inject(emu, 3)  # as many faults as tries: typed error, in bounded time
        start = time.monotonic()
        with pytest.raises(error) as info:
            b.read_separation()
        elapsed = time.monotonic() - start
        assert info.value.tries == 3
        assert elapsed < 3 * reply + 1.0
        assert emu.port in str(info.value)  # the message names the port
        # The fault has cleared: the same board object works again.
        assert b.read_separation() == pytest.approx((0.05, 0.0))


@pytest.mark.parametrize("rig", [{"tries": 1, "reply_timeout": 0.1}], indirect=True)
def test_cut_off_reply_does_not_spoil_the_next_one(rig):
    """Half a reply and no line end (a glitch cut it off): that try fails, but the
    fragment left in the input cannot spoil the next good reply, even with tries=1."""
    rig.emu.corrupt_replies(1, "cut")
    with pytest.raises(CommTimeoutError):
        rig.board.read_separation()
    for _ in range(3):
        assert rig.board.read_separation() == pytest.approx((0.05, 0.0))
    rig.emu.corrupt_replies(1, "cut")
    with pytest.raises(CommTimeoutError):
        rig.board.ping()
    assert rig.board.identify().serial == rig.emu.identity.serial
    assert "PacketError" not in rig.board.error_counts
    assert "ChecksumError" not in rig.board.error_counts


def test_usable_after_interrupt_mid_transaction(emu):
    port = serial.Serial(emu.port, 57600, timeout=0.01)
    with SerialBoard(InterruptOnce(port), reply_timeout=REPLY) as b:
        with pytest.raises(KeyboardInterrupt):
            b.read_separation()
        # The interrupted request's reply arrives late; the next transaction skips it.
        for _ in range(5):
            assert b.read_separation() == pytest.approx((0.05, 0.0))
        assert "PacketError" not in b.error_counts
