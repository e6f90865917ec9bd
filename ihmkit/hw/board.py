"""Driver for the ihmkit friction-switch / gripper board over a serial port.

:class:`SerialBoard` implements :class:`~ihmkit.hw.interfaces.FrictionBoard` and
:class:`~ihmkit.hw.interfaces.GripperBoard` over the line protocol of
:mod:`ihmkit.hw.board_protocol`. It takes an already-open ``serial.Serial``-like port
(``read``, ``write``, ``in_waiting``, ``close``); :meth:`SerialBoard.open` builds the
real one so that only the first open after plug-in can reset an Arduino-class board
(see :func:`open_serial_port`).

Each request is one transaction under a lock: stale input is drained first, the
request goes out with a fresh sequence number, and the reply must carry that number
and a good checksum. A garbled, missing or misnumbered reply is retried up to
``tries`` times in all, then raised as :class:`~ihmkit.errors.ChecksumError`,
:class:`~ihmkit.errors.CommTimeoutError` or :class:`~ihmkit.errors.PacketError`.
A port that fails on read or write (unplugged adapter) raises
:class:`~ihmkit.errors.DisconnectedError` at once, without retries, and every later
call raises it too until :meth:`SerialBoard.reconnect` finds the adapter again by its
USB serial number.
"""

from __future__ import annotations

import errno
import os
import sys
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable
from typing import Any

from ihmkit._validation import check_range, check_scalar
from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    PortBusyError,
    SafetyLimitError,
)
from ihmkit.hw.board_protocol import (
    MAX_LINE,
    UNSOLICITED_SEQ,
    BoardIdentity,
    ErrorCode,
    Frame,
    decode_frame,
    encode_command_separation,
    encode_identify,
    encode_ping,
    encode_read_friction,
    encode_read_separation,
    encode_set_friction,
    encode_stop,
    next_seq,
    parse_friction_confirm,
    parse_friction_reading,
    parse_identity,
    parse_separation_reading,
)
from ihmkit.state import Finger, Friction

__all__ = ["SerialBoard", "open_serial_port", "DEFAULT_BAUDRATE", "WRITE_TIMEOUT"]

DEFAULT_BAUDRATE = 57600
_POLL = 0.005  # s: the port's read timeout, i.e. the granularity of our deadlines
_RECENT = 16  # how many recent sequence numbers count as "late reply, skip it"

PortLister = Callable[[], Iterable[Any]]
"""Returns objects with ``.device`` and ``.serial_number`` (``serial.tools.list_ports``)."""


def _default_port_lister() -> Iterable[Any]:
    from serial.tools import list_ports

    return list_ports.comports()


_POSIX_TTY = sys.platform.startswith(("linux", "darwin", "freebsd"))
"""True where the kernel asserts DTR/RTS on open and HUPCL can be cleared (termios)."""

WRITE_TIMEOUT = 0.05
"""s: longest a write may block (a board that stops reading); a line is ~11 ms of wire."""


def _clear_hupcl(port: Any) -> None:
    """Clear HUPCL so that closing the port does not drop DTR (and reset the board)."""
    if not _POSIX_TTY:
        return
    import termios

    try:
        fd = port.fileno()
        attrs = termios.tcgetattr(fd)
        attrs[2] &= ~termios.HUPCL
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
    except (termios.error, OSError, AttributeError):
        # Not a tty (a test double, a socket URL): there is no HUPCL to clear.
        pass


def _open_error(path: str, err: Exception) -> CommunicationError:
    """Map a failed ``open()`` to the error a user can act on."""
    code = getattr(err, "errno", None)
    if code is None and err.args and isinstance(err.args[0], int):
        code = err.args[0]
    text = str(err)
    if code == errno.EACCES:
        return CommunicationError(
            f"no permission to open serial port {path} ({text}); add yourself to the "
            "'dialout' group (sudo usermod -aG dialout $USER, then log in again)"
        )
    if code in (errno.ENOENT, errno.ENXIO, errno.ENODEV):
        return DisconnectedError(f"serial port {path} does not exist: {text}")
    if code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK) or "lock" in text.lower():
        return PortBusyError(f"serial port {path} is busy or locked: {text}")
    return CommunicationError(f"cannot open serial port {path}: {text}")


def open_serial_port(
    path: str,
    baudrate: int = DEFAULT_BAUDRATE,
    *,
    exclusive: bool = True,
    dtr: bool | None = None,
    rts: bool | None = None,
    write_timeout: float = WRITE_TIMEOUT,
    serial_factory: Callable[[], Any] | None = None,
) -> Any:
    """Open ``path`` as a ``serial.Serial`` so that at most the first open resets the board.

    An Uno-class board resets on an *assertion* of DTR (a falling edge of the DTR#
    pin through the auto-reset capacitor); de-asserting it does nothing. What happens:

    * POSIX (Linux, macOS, FreeBSD), by default: pyserial's ``open()`` calls
      ``os.open()``, in which the Linux kernel asserts DTR and RTS (on every open);
      then it takes the ``flock``, sets the line (``tcsetattr``, HUPCL untouched),
      writes the DTR and RTS levels asked for (``TIOCMBIS``: asserted, so no change
      on Linux, the assertion itself elsewhere) and flushes the input. This function
      then clears HUPCL, so closing the port leaves DTR and RTS asserted, and the
      next open's assertion is no edge at all: only the first
      open after plugging the board in (DTR idle until then) resets it, and
      :meth:`SerialBoard.handshake` waits for its ``READY``. Later opens, and closes,
      do not reset it.
    * Windows, by default: DTR and RTS are set low *before* ``open()``, which Windows
      honours (the lines never rise), so no open resets the board.

    ``dtr=False`` on POSIX de-asserts DTR right after the kernel asserted it, so DTR
    is idle at close and *every* open resets an Uno-class board; use it only for a
    board that must not see DTR asserted.

    Parameters
    ----------
    path : str
        Device path, e.g. ``/dev/ttyACM0`` or ``/dev/serial/by-id/...``.
    baudrate : int
        Line rate, baud.
    exclusive : bool
        Take an exclusive lock (POSIX ``flock``) so that no second process shares it.
    dtr, rts : bool, optional
        DTR and RTS levels to hold while the port is open. Default (None): asserted on
        POSIX, as explained above; low on Windows. Native-USB boards (Leonardo, Micro)
        do not reset on DTR but send nothing until the host asserts it: on Windows
        pass ``dtr=True``. Adapters wired to reset on RTS behave like DTR ones.
    write_timeout : float
        Longest a write may block, s (a board that stops reading); a timed-out write
        is a failed try of the transaction.
    serial_factory : callable, optional
        Builds the unopened port object (default ``serial.Serial``); for tests.

    Raises
    ------
    PortBusyError
        If another process holds the port.
    DisconnectedError
        If the device does not exist.
    CommunicationError
        On any other failure to open, e.g. no permission (join the ``dialout`` group).
    """
    import serial

    factory = serial.Serial if serial_factory is None else serial_factory
    port = factory()
    port.port = path
    port.baudrate = int(baudrate)
    port.timeout = _POLL
    port.write_timeout = check_scalar("write_timeout", write_timeout, positive=True)
    port.exclusive = exclusive
    port.dtr = _POSIX_TTY if dtr is None else bool(dtr)
    port.rts = _POSIX_TTY if rts is None else bool(rts)
    try:
        port.open()
    except (serial.SerialException, OSError) as err:
        raise _open_error(path, err) from err
    _clear_hupcl(port)
    return port


def _check_surface(finger: Any, friction: Any) -> tuple[Finger, Friction]:
    try:
        return Finger(finger), Friction(friction)
    except ValueError as err:
        raise ConfigurationError(
            f"need a Finger and a Friction, got {finger!r} and {friction!r}"
        ) from err


def _retryable(code: int) -> bool:
    """True for an ``ERR`` code that :attr:`ErrorCode.retryable` says a resend may cure."""
    try:
        return ErrorCode(code).retryable
    except ValueError:  # a code this host does not know: not retried
        return False


class _BoardReset(PacketError):
    """The board printed READY during a transaction (counted apart from wire faults)."""


class SerialBoard:
    """The friction-switch / parallel-gripper board, over a serial port.

    Parameters
    ----------
    port : serial.Serial-like
        An open port. The driver owns it from now on and closes it in :meth:`close`.
        Its read ``timeout`` is set to a short poll interval.
    tries : int
        Attempts per transaction (>= 1) before a wire fault is raised.
    reply_timeout : float
        Seconds to wait for a reply to one attempt.
    switch_timeout : float
        Extra seconds allowed for a surface change to be confirmed (the hobby servo
        travels for about 0.5 s before the board answers).
    separation_range : tuple of float, optional
        ``(min, max)`` gripper separation, m, enforced before anything is sent.
    usb_serial : str, optional
        The USB adapter's serial number, used by :meth:`reconnect`.
    port_lister : callable, optional
        Lists ports (default ``serial.tools.list_ports.comports``).
    port_opener : callable, optional
        Opens a device path and returns a port (default :func:`open_serial_port` at
        the current port's baud rate).
    clock : callable
        Monotonic clock for deadlines, s.
    sleep : callable
        ``sleep(seconds)`` used between polls (a surface still moving, an adapter
        not yet plugged back in).

    Attributes
    ----------
    identity : BoardIdentity or None
        What the board last said in ``ID`` or ``READY``.
    resets : int
        ``READY`` banners seen since the driver was built (each one is a board reset:
        both surfaces are back at their power-up setting, HIGH).

    Notes
    -----
    Time bounds with the defaults: a board that stops answering raises
    :class:`~ihmkit.errors.CommTimeoutError` after ``tries * reply_timeout`` = 0.15 s
    (plus ``switch_timeout`` per try for :meth:`set_friction`). A board that also stops
    reading, so that writes block, adds the port's write timeout per try (with
    :meth:`open`: :data:`WRITE_TIMEOUT`), at most
    ``tries * (WRITE_TIMEOUT + reply_timeout)`` = 0.3 s in all. An unplugged adapter
    raises :class:`~ihmkit.errors.DisconnectedError` on the first read or write after
    it vanished, without retries (a few ms), so a 100 Hz loop sees it within a tick.
    A transaction at 57600 baud takes about 4 ms (``PING``) to 6 ms (``GQ``) of wire
    time plus the USB adapter's latency (set the FTDI latency timer to 1 ms).
    """

    def __init__(
        self,
        port: Any,
        *,
        tries: int = 3,
        reply_timeout: float = 0.05,
        switch_timeout: float = 1.0,
        separation_range: tuple[float, float] | None = None,
        usb_serial: str | None = None,
        port_lister: PortLister | None = None,
        port_opener: Callable[[str], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
            raise ConfigurationError(f"tries must be an int >= 1, got {tries!r}")
        self.tries = tries
        self.reply_timeout = check_scalar("reply_timeout", reply_timeout, positive=True)
        self.switch_timeout = check_scalar("switch_timeout", switch_timeout, nonnegative=True)
        self.separation_range = (
            None if separation_range is None else check_range("separation_range", *separation_range)
        )
        self.usb_serial = usb_serial
        self._port_lister = _default_port_lister if port_lister is None else port_lister
        self._port_opener = port_opener
        self._clock = clock
        self._sleep = sleep
        self._lock = threading.RLock()
        self._seq = 0
        self._recent: deque[int] = deque(maxlen=_RECENT)
        self._rx = bytearray()
        self._ready_seen: BoardIdentity | None = None
        self._disconnected: str | None = None
        self._closed = False
        self._counts: Counter[str] = Counter()
        self.identity: BoardIdentity | None = None
        self.resets = 0
        self._port = port
        self._set_poll(port)

    # ------------------------------------------------------------ building
    @classmethod
    def open(
        cls,
        path: str,
        baudrate: int = DEFAULT_BAUDRATE,
        *,
        usb_serial: str | None = None,
        handshake_timeout: float | None = 3.0,
        exclusive: bool = True,
        dtr: bool | None = None,
        rts: bool | None = None,
        write_timeout: float = WRITE_TIMEOUT,
        serial_factory: Callable[[], Any] | None = None,
        port_lister: PortLister | None = None,
        **kwargs: Any,
    ) -> SerialBoard:
        """Open the board at ``path`` and check that it answers (the handshake).

        Only the first open after plugging the board in can reset it; the handshake
        waits for the ``READY`` that follows. ``usb_serial`` defaults to the serial
        number that ``port_lister`` reports for ``path`` (none for a pty).
        ``handshake_timeout=None`` skips the handshake. ``exclusive``, ``dtr``, ``rts``,
        ``write_timeout`` and ``serial_factory`` go to :func:`open_serial_port` (on
        Windows, ``dtr=True`` for native-USB boards such as the Leonardo), the other
        keyword arguments to the constructor.
        """

        def opener(device: str) -> Any:
            return open_serial_port(
                device,
                baudrate,
                exclusive=exclusive,
                dtr=dtr,
                rts=rts,
                write_timeout=write_timeout,
                serial_factory=serial_factory,
            )

        port = opener(path)
        try:
            board = cls(port, port_lister=port_lister, port_opener=opener, **kwargs)
            board.usb_serial = usb_serial or board._serial_number_of(path)
            if handshake_timeout is not None:
                board.handshake(handshake_timeout)
        except BaseException:
            port.close()
            raise
        return board

    @classmethod
    def open_usb(
        cls,
        usb_serial: str,
        baudrate: int = DEFAULT_BAUDRATE,
        *,
        port_lister: PortLister | None = None,
        **kwargs: Any,
    ) -> SerialBoard:
        """Open the board behind the USB adapter with serial number ``usb_serial``.

        The path is looked up with ``port_lister`` (``serial.tools.list_ports`` by
        default), so it does not matter which ``ttyUSB``/``ttyACM`` index it got.
        Other keyword arguments go to :meth:`open`.

        Raises
        ------
        DisconnectedError
            If no adapter with that serial number is plugged in.
        """
        lister = _default_port_lister if port_lister is None else port_lister
        found = [
            info.device for info in lister() if getattr(info, "serial_number", None) == usb_serial
        ]
        if not found:
            raise DisconnectedError(f"no serial adapter with USB serial number {usb_serial!r}")
        return cls.open(found[0], baudrate, usb_serial=usb_serial, port_lister=lister, **kwargs)

    @property
    def port(self) -> Any:
        """The port object in use (replaced by :meth:`reconnect`)."""
        return self._port

    @property
    def error_counts(self) -> dict[str, int]:
        """How many failed attempts of each kind (exception class name) so far."""
        with self._lock:
            return dict(self._counts)

    # ---------------------------------------------------------- public API
    def ping(self) -> float:
        """Send ``PING``; return the round-trip time, s."""
        start = self._clock()
        self._transact(encode_ping, "PING")
        return self._clock() - start

    def identify(self) -> BoardIdentity:
        """Ask the firmware's name, version and serial number."""
        frame = self._transact(encode_identify, "ID")
        self.identity = parse_identity(frame)
        return self.identity

    def set_friction(self, finger: Finger, friction: Friction) -> None:
        """Move one finger's surface; return once the board confirms the servo moved.

        Raises
        ------
        ConfigurationError
            If ``finger`` or ``friction`` is not a :class:`Finger` / :class:`Friction`
            (or one of their values), before anything is sent.
        """
        finger, friction = _check_surface(finger, friction)
        frame = self._transact(
            lambda seq: encode_set_friction(seq, finger, friction),
            f"F {finger.name} {friction.name}",
            timeout=self.reply_timeout + self.switch_timeout,
        )
        got = parse_friction_confirm(frame)
        if got != (finger, friction):
            raise PacketError(f"board confirmed {got} for a request of {(finger, friction)}")

    def read_friction(self) -> dict[Finger, Friction]:
        """Both surfaces; waits (up to ``switch_timeout``) for a moving one to settle."""
        deadline = self._clock() + self.switch_timeout
        while True:
            reading = parse_friction_reading(self._transact(encode_read_friction, "FQ"))
            if not reading.moving:
                return reading.surfaces
            if self._clock() >= deadline:
                names = ", ".join(sorted(f.name for f in reading.moving))
                raise CommTimeoutError(
                    f"friction surface(s) {names} still moving after {self.switch_timeout} s"
                )
            self._sleep(min(0.02, self.switch_timeout))

    def command_separation(self, separation: float) -> None:
        """Command the gripper's finger separation, m (the board moves at its speed limit)."""
        value = check_scalar("separation", separation, nonnegative=True)
        if self.separation_range is not None:
            lo, hi = self.separation_range
            if not lo <= value <= hi:
                raise SafetyLimitError(f"separation {value!r} m is outside [{lo}, {hi}] m")
        frame = self._transact(lambda seq: encode_command_separation(seq, value), "G")
        if len(frame.args) != 2 or frame.args[0] != "G":
            raise PacketError(f"unexpected reply to G: {frame}")

    def read_separation(self) -> tuple[float, float]:
        """Return ``(separation m, separation rate m/s)``."""
        return parse_separation_reading(self._transact(encode_read_separation, "GQ"))

    def stop(self) -> None:
        """Stop the gripper where it is."""
        self._transact(encode_stop, "S")

    def handshake(self, timeout: float = 3.0) -> BoardIdentity:
        """Make sure the board answers, whether or not opening the port reset it.

        Sends one ``ID``; if that fails, listens (sending nothing, so as not to feed
        the bootloader) for the ``READY`` banner, then asks ``ID`` again.

        Raises
        ------
        CommTimeoutError
            If the board neither answers nor prints ``READY`` within ``timeout`` s.
        """
        deadline = self._clock() + check_scalar("timeout", timeout, nonnegative=True)
        try:
            ident = self.identify()
        except (CommTimeoutError, ChecksumError, PacketError) as err:
            remaining = deadline - self._clock()
            if remaining <= 0:
                raise CommTimeoutError(f"board does not answer within {timeout} s") from err
            self.wait_ready(remaining)
            ident = self.identify()
        with self._lock:
            self._ready_seen = None  # any reset so far is accounted for by this handshake
        return ident

    def wait_ready(self, timeout: float = 3.0) -> BoardIdentity:
        """Wait for the firmware's ``READY`` banner after a reset, against a deadline.

        Returns at once if a ``READY`` arrived since the last call. Other lines that
        arrive meanwhile are discarded.

        Raises
        ------
        CommTimeoutError
            If no ``READY`` arrives within ``timeout`` s.
        """
        with self._lock:
            self._check_usable()
            deadline = self._clock() + check_scalar("timeout", timeout, nonnegative=True)
            self._drain()
            while self._ready_seen is None:
                try:
                    line = self._read_line(deadline)
                except CommTimeoutError as err:
                    raise CommTimeoutError(f"no READY from the board within {timeout} s") from err
                try:
                    self._note_unsolicited(decode_frame(line))
                except (ChecksumError, PacketError):
                    continue  # bootloader noise
            ident, self._ready_seen = self._ready_seen, None
            return ident

    def reconnect(self, timeout: float = 5.0) -> str:
        """Find the adapter again by its USB serial number, reopen it and handshake.

        Returns the device path found (it may differ from the old one: ``ttyUSB1``
        instead of ``ttyUSB0``).

        Raises
        ------
        ConfigurationError
            If no USB serial number is known.
        DisconnectedError
            If no adapter with that serial number appears within ``timeout`` s.
        """
        if not self.usb_serial:
            raise ConfigurationError("reconnect needs the adapter's usb_serial number")
        deadline = self._clock() + check_scalar("timeout", timeout, nonnegative=True)
        with self._lock:
            if self._closed:
                raise CommunicationError("board is closed")
            while True:
                device = self._find_device(self.usb_serial)
                if device is not None:
                    break
                if self._clock() >= deadline:
                    raise DisconnectedError(
                        f"no serial adapter with USB serial number {self.usb_serial!r} "
                        f"appeared within {timeout} s"
                    )
                self._sleep(0.05)
            self._close_port()
            opener = self._port_opener or self._default_opener
            self._port = opener(device)
            self._set_poll(self._port)
            self._rx.clear()
            self._disconnected = None
            self.handshake(max(0.0, deadline - self._clock()) + self.reply_timeout)
            return device

    def close(self) -> None:
        """Close the port. Idempotent."""
        with self._lock:
            self._closed = True
            self._close_port()

    def __enter__(self) -> SerialBoard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------ internals
    def _default_opener(self, device: str) -> Any:
        return open_serial_port(device, getattr(self._port, "baudrate", DEFAULT_BAUDRATE))

    @staticmethod
    def _set_poll(port: Any) -> None:
        if getattr(port, "timeout", None) != _POLL:
            port.timeout = _POLL

    def _serial_number_of(self, path: str) -> str | None:
        real = os.path.realpath(path)  # /dev/serial/by-id/... is a symlink
        try:
            for info in self._port_lister():
                if os.path.realpath(info.device) == real:
                    return getattr(info, "serial_number", None)
        except (ImportError, OSError):
            return None
        return None

    def _find_device(self, usb_serial: str) -> str | None:
        for info in self._port_lister():
            if getattr(info, "serial_number", None) == usb_serial:
                return info.device
        return None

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
