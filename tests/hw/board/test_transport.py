"""The line transport on an in-memory port: tries, resends, junk on the line, deadlines."""

import pytest

from ihmkit.errors import CommTimeoutError, CommunicationError, ConfigurationError
from ihmkit.hw.board import WRITE_TIMEOUT, SerialBoard
from ihmkit.hw.board import protocol as bp

from .helpers import ScriptedPort

serial = pytest.importorskip("serial")


def test_resends_exactly_on_the_retryable_error_codes(monkeypatch):
    """The driver follows ErrorCode.retryable, the one definition of the set."""
    retried = {bp.ErrorCode.UNKNOWN, bp.ErrorCode.ARGS}  # not the real set: who follows it?
    monkeypatch.setattr(bp.ErrorCode, "retryable", property(lambda code: code in retried))
    for code in bp.ErrorCode:
        replies = iter([bp.encode_error, lambda seq, _code: bp.encode_ok(seq)])
        port = ScriptedPort(lambda frame, r=replies, c=code: next(r)(frame.seq, c))
        with SerialBoard(port, tries=2, reply_timeout=0.05) as b:
            if code in retried:
                b.ping()  # the resend is answered OK
                assert len(port.written) == 2
            else:
                with pytest.raises((CommunicationError, ConfigurationError), match="refused"):
                    b.ping()
                assert len(port.written) == 1


def test_write_timeouts_are_bounded_tries():
    """A board that stops reading: each try costs at most the write timeout."""
    port = ScriptedPort(lambda frame: b"", write_error=serial.SerialTimeoutException("stuck"))
    with SerialBoard(port, tries=3, reply_timeout=0.05) as b:
        with pytest.raises(CommTimeoutError, match="3 tries") as info:
            b.ping()
        assert info.value.tries == 3
        assert len(port.written) == 3
        assert b.error_counts["CommTimeoutError"] == 3
    # The bound SerialBoard documents for its defaults (tries=3, reply_timeout=0.05 s):
    assert "tries * (WRITE_TIMEOUT + reply_timeout)`` = 0.3 s" in " ".join(
        SerialBoard.__doc__.split()
    )
    assert 3 * (WRITE_TIMEOUT + 0.05) == pytest.approx(0.3)


@pytest.mark.parametrize(
    "junk",
    [b"5 OK 500", b"12 OK 4", b"\xff\xfe\x00", b"x" * 200, b"1 OK 5" * 30],
    ids=["fragment", "fragment-ending-in-digits", "binary", "long-noise", "long-fragments"],
)
def test_junk_before_a_reply_is_skipped(junk):
    """Bytes with no line end before the reply (a fragment, noise of any length) are
    skipped: the reply is found within the line, with tries=1."""

    def respond(frame):
        return junk + bp.encode_ok(frame.seq, 50000, 0)

    with SerialBoard(ScriptedPort(respond), tries=1, reply_timeout=0.05) as b:
        assert b.read_separation() == pytest.approx((0.05, 0.0))
        assert b.error_counts == {}


def test_the_deadline_caps_every_try():
    """With a deadline, no try starts after it and no wait lasts past it."""
    now = [0.0]

    class SilentPort(ScriptedPort):
        def read(self, size):
            now[0] += 0.005  # each poll costs one read timeout of the clock
            return b""

    board = SerialBoard(
        SilentPort(lambda frame: b""), tries=5, reply_timeout=0.2, clock=lambda: now[0]
    )
    with pytest.raises(CommTimeoutError, match="no reply to ID and no READY"):
        board.handshake(0.3)
    assert now[0] == pytest.approx(0.3, abs=0.006)
