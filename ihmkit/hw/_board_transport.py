"""The line transactions under :class:`~ihmkit.hw.board.SerialBoard`.

:class:`_BoardTransactions` runs one request under the board lock: it drains stale
input (keeping a ``READY`` banner), sends the request with a fresh sequence number,
and waits for the reply that carries that number and a good checksum, skipping late
replies to earlier tries. A garbled, missing or misnumbered reply is retried up to
``tries`` times; a port that fails on read or write marks the board disconnected at
once.

The mixin expects these attributes of the board: ``_port``, ``_lock``, ``_closed``,
``_disconnected``, ``_counts``, ``_seq``, ``_recent``, ``_rx``, ``_ready_seen``,
``identity``, ``resets``, ``tries``, ``reply_timeout`` and ``_clock``.
"""

from __future__ import annotations

from collections.abc import Callable

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    SafetyLimitError,
)
from ihmkit.hw.board_protocol import (
    MAX_LINE,
    UNSOLICITED_SEQ,
    ErrorCode,
    Frame,
    decode_frame,
    next_seq,
    parse_identity,
)


def _retryable(code: int) -> bool:
    """True for an ``ERR`` code that :attr:`ErrorCode.retryable` says a resend may cure."""
    try:
        return ErrorCode(code).retryable
    except ValueError:  # a code this host does not know: not retried
        return False


class _BoardReset(PacketError):
    """The board printed READY during a transaction (counted apart from wire faults)."""


class _BoardTransactions:
    """Line transactions mixed into :class:`~ihmkit.hw.board.SerialBoard`."""

    def _close_port(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except OSError:
                pass  # a vanished device may fail to close; the fd is released anyway

    def _check_usable(self) -> None:
        if self._closed:
            raise CommunicationError("board is closed")
        if self._disconnected is not None:
            raise DisconnectedError(f"board disconnected ({self._disconnected}); call reconnect()")

    def _lost(self, err: BaseException, during: str) -> DisconnectedError:
        self._disconnected = f"{during}: {err}"
        self._counts["DisconnectedError"] += 1
        self._close_port()
        return DisconnectedError(f"serial board vanished during {during}: {err}")

    def _transact(
        self, build: Callable[[int], bytes], what: str, *, timeout: float | None = None
    ) -> Frame:
        wait = self.reply_timeout if timeout is None else timeout
        with self._lock:
            self._check_usable()
            sent: set[int] = set()
            last: CommunicationError | None = None
            for _attempt in range(self.tries):
                self._seq = next_seq(self._seq)
                seq = self._seq
                sent.add(seq)
                self._recent.append(seq)
                self._drain()
                try:
                    self._write(build(seq), what)
                    frame = self._await_reply(seq, sent, self._clock() + wait, what)
                except (ChecksumError, PacketError, CommTimeoutError) as err:
                    # A READY mid-transaction: the request may be lost; resend it.
                    key = "BoardReset" if isinstance(err, _BoardReset) else type(err).__name__
                    self._counts[key] += 1
                    last = err
                    continue
                if frame.is_error:
                    if _retryable(frame.error_code()):
                        self._counts["ChecksumError"] += 1
                        last = ChecksumError(f"board received a garbled {what} request")
                        continue
                    raise self._board_error(frame, what)
                return frame
            assert last is not None
            kind = PacketError if isinstance(last, _BoardReset) else type(last)
            raise kind(
                f"{what}: no valid reply after {self.tries} tries; last: {last}", tries=self.tries
            ) from last

    def _board_error(self, frame: Frame, what: str) -> Exception:
        code, text = frame.error_code(), frame.error_text()
        message = f"board refused {what}: ERR {code} {text}"
        if code == ErrorCode.RANGE:
            return SafetyLimitError(message)
        if code == ErrorCode.NO_GRIPPER:
            return ConfigurationError(message)
        return PacketError(message, tries=1)

    def _await_reply(self, seq: int, sent: set[int], deadline: float, what: str) -> Frame:
        while True:
            line = self._read_line(deadline, what)
            frame = decode_frame(line)
            if frame.seq == seq:
                return frame
            if frame.seq == UNSOLICITED_SEQ:
                self._note_unsolicited(frame)
                if frame.is_ready:
                    raise _BoardReset(f"board reset (READY) while awaiting {what}")
                raise PacketError(f"board sent {frame.word} instead of a reply to {what}")
            if frame.seq in sent or frame.seq in self._recent:
                continue  # a late reply to an earlier try: skip it
            raise PacketError(f"reply to {what} carries seq {frame.seq}, expected {seq}")

    def _note_unsolicited(self, frame: Frame) -> None:
        if frame.is_ready:
            ident = parse_identity(frame)
            self.identity = ident
            self._ready_seen = ident
            self.resets += 1

    def _drain(self) -> None:
        """Consume what has arrived before a request; keep READY, drop stale replies."""
        waiting = self._in_waiting()
        if waiting:
            self._rx += self._read(waiting)
        while True:
            nl = self._rx.find(b"\n")
            if nl < 0:
                if len(self._rx) > MAX_LINE:
                    self._rx.clear()
                return
            line = bytes(self._rx[: nl + 1])
            del self._rx[: nl + 1]
            try:
                frame = decode_frame(line)
            except (ChecksumError, PacketError):
                continue
            if frame.seq == UNSOLICITED_SEQ:
                self._note_unsolicited(frame)

    def _read_line(self, deadline: float, what: str = "READY") -> bytes:
        while True:
            nl = self._rx.find(b"\n")
            if nl >= 0:
                line = bytes(self._rx[: nl + 1])
                del self._rx[: nl + 1]
                return line
            if len(self._rx) > MAX_LINE:
                junk = bytes(self._rx[:24])
                self._rx.clear()
                raise PacketError(f"over-long line from the board while awaiting {what}: {junk!r}")
            if self._clock() >= deadline:
                raise CommTimeoutError(f"no reply to {what} in time")
            waiting = self._in_waiting()
            self._rx += self._read(waiting or 1)

    def _in_waiting(self) -> int:
        try:
            return int(self._port.in_waiting)
        except (OSError, ValueError, TypeError, AttributeError) as err:
            raise self._lost(err, "in_waiting") from err

    def _read(self, size: int) -> bytes:
        try:
            return bytes(self._port.read(size))
        except (OSError, ValueError, TypeError, AttributeError) as err:
            raise self._lost(err, "read") from err

    def _write(self, data: bytes, what: str) -> None:
        try:
            self._port.write(data)
        except OSError as err:
            if type(err).__name__ == "SerialTimeoutException":  # retried by _transact
                raise CommTimeoutError(f"write of {what} timed out") from err
            raise self._lost(err, f"write of {what}") from err
        except (ValueError, TypeError, AttributeError) as err:
            raise self._lost(err, f"write of {what}") from err
