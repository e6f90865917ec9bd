"""Cost of one board transaction in the driver (in-memory port: no wire, no pty).

The port answers each request at once, so this measures what the host spends per
transaction (encode, drain, decode, sequence bookkeeping), the part the driver adds
to the ~4-6 ms of wire time at 57600 baud. ``noisy`` puts a cut-off fragment before
each reply, so the frame is found within the line (the slow path).
"""

from __future__ import annotations

import pytest

from ihmkit.hw.board import SerialBoard
from ihmkit.hw.board import protocol as bp


class AnsweringPort:
    """Answers GQ with ``OK 42100 -3000`` at once (optionally after a fragment)."""

    def __init__(self, junk: bytes = b"") -> None:
        self.timeout = None
        self.rx = bytearray()
        self.junk = junk

    @property
    def in_waiting(self) -> int:
        return len(self.rx)

    def read(self, size: int) -> bytes:
        out = bytes(self.rx[:size])
        del self.rx[:size]
        return out

    def write(self, data: bytes) -> int:
        frame = bp.decode_frame(data)
        self.rx += self.junk + bp.encode_ok(frame.seq, 42100, -3000)
        return len(data)

    def close(self) -> None:
        pass


@pytest.mark.benchmark(group="board-transaction")
@pytest.mark.parametrize("junk", [b"", b"17 OK 421"], ids=["clean", "noisy"])
def test_board_read_separation(benchmark, junk):
    board = SerialBoard(AnsweringPort(junk), tries=1, reply_timeout=0.05)
    result = benchmark(board.read_separation)
    assert result == pytest.approx((0.0421, -0.003))
    assert board.error_counts == {}
