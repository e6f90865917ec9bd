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

The port-opening code (:func:`open_serial_port`, HUPCL and DTR handling, port listing)
lives in :mod:`ihmkit.hw._board_port` and is re-exported here; the line transactions
are mixed in from :mod:`ihmkit.hw._board_transport`.
"""

from __future__ import annotations

import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from typing import Any

from ihmkit._validation import check_range, check_scalar
from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    SafetyLimitError,
)
from ihmkit.hw._board_port import (
    _POLL,
    DEFAULT_BAUDRATE,
    WRITE_TIMEOUT,
    PortLister,
    _default_port_lister,
    _find_device,
    _serial_number_of,
    open_serial_port,
)
from ihmkit.hw._board_transport import _BoardTransactions
from ihmkit.hw.board_protocol import (
    BoardIdentity,
    decode_frame,
    encode_command_separation,
    encode_identify,
    encode_ping,
    encode_read_friction,
    encode_read_separation,
    encode_set_friction,
    encode_stop,
    parse_friction_confirm,
    parse_friction_reading,
    parse_identity,
    parse_separation_reading,
)
from ihmkit.state import Finger, Friction

__all__ = ["SerialBoard", "open_serial_port", "DEFAULT_BAUDRATE", "WRITE_TIMEOUT"]

_RECENT = 16  # how many recent sequence numbers count as "late reply, skip it"


def _check_surface(finger: Any, friction: Any) -> tuple[Finger, Friction]:
    try:
        return Finger(finger), Friction(friction)
    except ValueError as err:
        raise ConfigurationError(
            f"need a Finger and a Friction, got {finger!r} and {friction!r}"
        ) from err


class SerialBoard(_BoardTransactions):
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
            board.usb_serial = usb_serial or _serial_number_of(board._port_lister, path)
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
                device = _find_device(self._port_lister, self.usb_serial)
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
