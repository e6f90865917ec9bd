"""The line transport under :class:`~ihmkit.hw.board.SerialBoard`.

:class:`LineTransport` owns the port, the lock, the tries, the disconnect latch, the
error counters and the injected clock and sleep. One :meth:`~LineTransport.transact`
runs one request under the lock: it consumes what arrived before (noting a ``READY``
banner, dropping stale replies), sends the request with a fresh sequence number, and
waits for the reply that carries that number and a good checksum, skipping late
replies to earlier tries. A garbled, missing or misnumbered reply is retried up to
``tries`` times; a port that fails on read or write latches the transport
disconnected at once.

What arrives is cut into lines at ``\\n`` and each line is searched for the frame it
ends with (:func:`~ihmkit.hw.board.protocol.find_frame`, for the reply's ``seq`` or a
``READY``): junk before a line - bootloader noise of any length, the unterminated
fragment of a cut-off reply - is skipped, and cannot spoil the next good line. Input
that holds no line end at all is trimmed to its last
:data:`~ihmkit.hw.board.protocol.MAX_LINE` bytes as it comes, so a long stretch of
noise costs the memory of one line and no error.

Waits: reads block for at most the port's read timeout (:data:`POLL`, 5 ms), which is
the granularity of every deadline; deadlines are kept against the injected clock; the
driver's polls (a surface still moving, an adapter not plugged back in yet) go through
the injected ``sleep`` (:attr:`LineTransport.pause`). Nothing calls ``time.sleep``.

Logging (``logging.getLogger("ihmkit.hw.board._transport")``): ``DEBUG`` for each
failed try, ``WARNING`` when the board resets (a ``READY`` banner) and when the port
is lost.
"""

from __future__ import annotations

import logging
import threading
from collections import Counter, deque
from collections.abc import Callable
from typing import Any

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    SafetyLimitError,
)
from ihmkit.hw.board.protocol import (
    MAX_LINE,
    UNSOLICITED_SEQ,
    BoardIdentity,
    ErrorCode,
    Frame,
    find_frame,
    next_seq,
    parse_identity,
)

__all__ = ["LineTransport", "POLL", "port_label"]

_log = logging.getLogger(__name__)

POLL = 0.005
"""s: the port's read timeout, i.e. the granularity of the transport's deadlines."""

_READY_SEQS = frozenset({UNSOLICITED_SEQ})
_READY_WORDS = frozenset({"READY"})

_RECENT = 16
"""How many recent sequence numbers count as "a late reply, skip it"."""


def port_label(port: Any) -> str:
    """The port's device path for messages (``port.port``, else ``port.name``)."""
    for attr in ("port", "name"):
        value = getattr(port, attr, None)
        if isinstance(value, str) and value:
            return value
    return "(unnamed port)"


def format_seconds(value: float) -> str:
    """A duration as a message shows it: rounded to the millisecond, no trailing zeros."""
    return f"{round(float(value), 3):g} s"


def _retryable(code: int) -> bool:
    """True for an ``ERR`` code that :attr:`ErrorCode.retryable` says a resend may cure."""
    try:
        return ErrorCode(code).retryable
    except ValueError:  # a code this host does not know: not retried
        return False


class _BoardReset(PacketError):
    """The board printed READY during a transaction (counted apart from wire faults)."""


class LineTransport:
    """Request/reply transactions over one serial port, with bounded tries.

    Parameters
    ----------
    port : serial.Serial-like
        An open port (``read``, ``write``, ``in_waiting``, ``close``). The transport
        owns it and sets its read ``timeout`` to :data:`POLL`.
    tries : int
        Attempts per transaction (>= 1).
    reply_timeout : float
        Seconds to wait for the reply to one attempt.
    clock : callable
        Monotonic clock for deadlines, s.
    sleep : callable
        ``sleep(seconds)``, for the driver's polls (:meth:`pause`).
    """

    def __init__(
        self,
        port: Any,
        *,
        tries: int,
        reply_timeout: float,
        clock: Callable[[], float],
        sleep: Callable[[float], None],
    ) -> None:
        self.tries = tries
        self.reply_timeout = reply_timeout
        self.clock = clock
        self.pause = sleep
        """``pause(seconds)``: the injected sleep, for every poll of the driver."""
        self.lock = threading.RLock()
        """Held for each transaction; the driver holds it across a handshake."""
        self._seq = 0
        self._recent: deque[int] = deque(maxlen=_RECENT)
        self._rx = bytearray()
        self._ready_seen: BoardIdentity | None = None
        self._disconnected: str | None = None
        self.closed = False
        self._counts: Counter[str] = Counter()
        self.identity: BoardIdentity | None = None
        """What the board last said in ``ID`` or ``READY``."""
        self.resets = 0
        """``READY`` banners seen (each one is a board reset)."""
        self._port: Any = None
        self.label = "(no port)"
        self.attach(port)

    # ---------------------------------------------------------------- port
    @property
    def port(self) -> Any:
        return self._port

    def attach(self, port: Any) -> None:
        """Use ``port`` from now on (after a reconnect); clears the latch and the input."""
        with self.lock:
            self._port = port
            self.label = port_label(port)
            if getattr(port, "timeout", None) != POLL:
                port.timeout = POLL
            self._rx.clear()
            self._disconnected = None

    def close_port(self) -> None:
        """Close the port, if any (a vanished device may fail to close: ignored)."""
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except OSError:
                pass  # the fd is released anyway

    def close(self) -> None:
        """Close for good: every later transaction raises. Idempotent."""
        with self.lock:
            self.closed = True
            self.close_port()

    @property
    def counts(self) -> dict[str, int]:
        """How many failed attempts of each kind (exception class name) so far."""
        with self.lock:
            return dict(self._counts)

    def check_usable(self) -> None:
        if self.closed:
            raise CommunicationError(f"board at {self.label} is closed")
        if self._disconnected is not None:
            raise DisconnectedError(
                f"board at {self.label} disconnected ({self._disconnected}); call reconnect()"
            )

    def _lost(self, err: BaseException, during: str) -> DisconnectedError:
        self._disconnected = f"{during}: {err}"
        self._counts["DisconnectedError"] += 1
        _log.warning("board at %s lost during %s: %s", self.label, during, err)
        self.close_port()
        return DisconnectedError(f"serial board at {self.label} vanished during {during}: {err}")

    # ------------------------------------------------------- transactions
    def transact(
        self,
        build: Callable[[int], bytes],
        what: str,
        *,
        timeout: float | None = None,
        deadline: float | None = None,
    ) -> Frame:
        """Send ``build(seq)`` and return the board's reply to it.

        Parameters
        ----------
        build : callable
            Encodes the request for a sequence number.
        what : str
            The request as messages name it (``"PING"``, ``"F LEFT LOW"``).
        timeout : float, optional
            Seconds to wait for the reply to each try (default ``reply_timeout``).
        deadline : float, optional
            Clock time after which no try starts and no wait lasts (a handshake's).

        Raises
        ------
        ChecksumError, PacketError, CommTimeoutError
            After ``tries`` failed tries (``.tries`` says how many were made).
        DisconnectedError
            At once, if the port fails on read or write.
        SafetyLimitError, ConfigurationError, PacketError
            If the board refuses the request (``ERR`` that a resend cannot cure).
        """
        wait = self.reply_timeout if timeout is None else timeout
        with self.lock:
            self.check_usable()
            sent: set[int] = set()
            last: CommunicationError | None = None
            made = 0
            for attempt in range(1, self.tries + 1):
                until = self.clock() + wait
                if deadline is not None:
                    if self.clock() >= deadline:
                        break
                    until = min(until, deadline)
                self._seq = next_seq(self._seq)
                seq = self._seq
                sent.add(seq)
                self._recent.append(seq)
                made += 1
                self._drain()
                try:
                    self._write(build(seq), what)
                    frame = self._await_reply(seq, sent, until, what)
                except (ChecksumError, PacketError, CommTimeoutError) as err:
                    # A READY mid-transaction: the request may be lost; resend it.
                    key = "BoardReset" if isinstance(err, _BoardReset) else type(err).__name__
                    self._counts[key] += 1
                    _log.debug(
                        "board at %s: %s try %d of %d failed: %s",
                        self.label, what, attempt, self.tries, err,
                    )  # fmt: skip
                    last = err
                    continue
                if frame.is_error:
                    if _retryable(frame.error_code()):
                        self._counts["ChecksumError"] += 1
                        last = ChecksumError(f"board received a garbled {what} request")
                        _log.debug(
                            "board at %s: %s try %d of %d failed: %s",
                            self.label, what, attempt, self.tries, last,
                        )  # fmt: skip
                        continue
                    raise self._board_error(frame, what)
                return frame
            if last is None:
                raise CommTimeoutError(
                    f"board at {self.label}: {what} not sent, the deadline had passed", tries=0
                )
            kind = PacketError if isinstance(last, _BoardReset) else type(last)
            raise kind(
                f"board at {self.label}: {what}: no valid reply after {made} "
                f"{'try' if made == 1 else 'tries'}; last: {last}",
                tries=made,
            ) from last

    def _board_error(self, frame: Frame, what: str) -> Exception:
        code, text = frame.error_code(), frame.error_text()
        message = f"board at {self.label} refused {what}: ERR {code} {text}"
        if code == ErrorCode.RANGE:
            return SafetyLimitError(message)
        if code == ErrorCode.NO_GRIPPER:
            return ConfigurationError(message)
        return PacketError(message, tries=1)

    def _await_reply(self, seq: int, sent: set[int], deadline: float, what: str) -> Frame:
        while True:
            frame = find_frame(self._read_line(deadline, what), seqs=(*sent, UNSOLICITED_SEQ))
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
            _log.warning(
                "board at %s reset (READY %s %s): both surfaces are back HIGH",
                self.label, ident.name, ident.version,
            )  # fmt: skip

    # ------------------------------------------------------------ READY
    def wait_ready(self, deadline: float) -> BoardIdentity | None:
        """Read until a ``READY`` banner or ``deadline``; discard everything else.

        Returns the banner's identity (at once if one arrived since the last call),
        or None if the deadline passed first.
        """
        with self.lock:
            self.check_usable()
            self._drain()
            while self._ready_seen is None:
                try:
                    line = self._read_line(deadline)
                except CommTimeoutError:
                    return None
                try:
                    frame = find_frame(line, seqs=_READY_SEQS, words=_READY_WORDS)
                except (ChecksumError, PacketError):
                    continue  # bootloader noise, a cut-off line
                if frame.seq == UNSOLICITED_SEQ:
                    self._note_unsolicited(frame)
            ident, self._ready_seen = self._ready_seen, None
            return ident

    def forget_ready(self) -> None:
        """Consider every reset so far accounted for (after a handshake)."""
        with self.lock:
            self._ready_seen = None

    # ------------------------------------------------------------ lines
    def _drain(self) -> None:
        """Consume what has arrived before a request; note READY, drop stale replies.

        An unterminated fragment stays (it may be the head of a READY still arriving);
        the reply that follows it is found within the line all the same.
        """
        waiting = self._in_waiting()
        if waiting:
            self._take(self._read(waiting))
        while True:
            nl = self._rx.find(b"\n")
            if nl < 0:
                return
            line = bytes(self._rx[: nl + 1])
            del self._rx[: nl + 1]
            try:
                frame = find_frame(line, seqs=_READY_SEQS, words=_READY_WORDS)
            except (ChecksumError, PacketError):
                continue  # a stale reply, noise
            if frame.seq == UNSOLICITED_SEQ:
                self._note_unsolicited(frame)

    def _take(self, data: bytes) -> None:
        """Append input, keeping at most one line's worth of bytes with no line end."""
        self._rx += data
        nl = self._rx.rfind(b"\n")
        excess = len(self._rx) - (nl + 1) - MAX_LINE
        if excess > 0:
            del self._rx[nl + 1 : nl + 1 + excess]

    def _read_line(self, deadline: float, what: str = "READY") -> bytes:
        """The next complete line (any length: only its last MAX_LINE bytes are kept)."""
        while True:
            nl = self._rx.find(b"\n")
            if nl >= 0:
                line = bytes(self._rx[: nl + 1])
                del self._rx[: nl + 1]
                return line
            if self.clock() >= deadline:
                raise CommTimeoutError(f"no reply to {what} in time")
            waiting = self._in_waiting()
            self._take(self._read(waiting or 1))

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
            if type(err).__name__ == "SerialTimeoutException":  # retried by transact
                raise CommTimeoutError(f"write of {what} timed out") from err
            raise self._lost(err, f"write of {what}") from err
        except (ValueError, TypeError, AttributeError) as err:
            raise self._lost(err, f"write of {what}") from err
