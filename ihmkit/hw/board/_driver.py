"""Driver for the ihmkit friction-switch / gripper board over a serial port.

:class:`SerialBoard` implements :class:`~ihmkit.hw.interfaces.FrictionBoard` and
:class:`~ihmkit.hw.interfaces.GripperBoard` in SI units over the line protocol of
:mod:`ihmkit.hw.board.protocol`. It takes an already-open ``serial.Serial``-like port
(``read``, ``write``, ``in_waiting``, ``close``); :meth:`SerialBoard.open` builds the
real one so that only the first open after plug-in can reset an Arduino-class board
(see :func:`~ihmkit.hw.board.open_serial_port`).

The driver is the public layer over a :class:`~ihmkit.hw.board._transport.LineTransport`
(port, lock, tries, disconnect latch, counters, clock and sleep): each request is one
transaction there; a garbled, missing or misnumbered reply is retried up to ``tries``
times in all, then raised as :class:`~ihmkit.errors.ChecksumError`,
:class:`~ihmkit.errors.CommTimeoutError` or :class:`~ihmkit.errors.PacketError`.
A port that fails on read or write (unplugged adapter) raises
:class:`~ihmkit.errors.DisconnectedError` at once, without retries, and every later
call raises it too until :meth:`SerialBoard.reconnect` finds the adapter again by its
USB serial number. Options are validated once into a frozen :class:`BoardOptions`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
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
from ihmkit.hw.board._port import (
    WRITE_TIMEOUT,
    PortLister,
    default_port_lister,
    find_device,
    open_serial_port,
    serial_number_of,
)
from ihmkit.hw.board._transport import LineTransport, format_seconds
from ihmkit.hw.board.protocol import (
    DEFAULT_BAUDRATE,
    BoardIdentity,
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

__all__ = ["SerialBoard", "BoardOptions"]

_log = logging.getLogger(__name__)

_SETTLE_POLL = 0.02  # s between FQ polls while a surface is still moving
_RECONNECT_POLL = 0.05  # s between looks for the adapter in reconnect()


@dataclass(frozen=True, slots=True)
class BoardOptions:
    """How :class:`SerialBoard` talks to the board, validated once.

    Parameters
    ----------
    tries : int
        Attempts per transaction (>= 1) before a wire fault is raised.
    reply_timeout : float
        Seconds to wait for a reply to one attempt (> 0).
    switch_timeout : float
        Extra seconds allowed for a surface change to be confirmed (>= 0; the hobby
        servo travels for about 0.5 s before the board answers).
    separation_range : tuple of float, optional
        ``(min, max)`` gripper separation, m, enforced before anything is sent (the
        board's own range is a constant of its firmware, not readable over the wire).

    Raises
    ------
    ConfigurationError
        If a value is of the wrong type or out of range.
    """

    tries: int = 3
    reply_timeout: float = 0.05
    switch_timeout: float = 1.0
    separation_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        tries = self.tries
        if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
            raise ConfigurationError(f"tries must be an int >= 1, got {tries!r}")
        reply = check_scalar("reply_timeout", self.reply_timeout, positive=True)
        switch = check_scalar("switch_timeout", self.switch_timeout, nonnegative=True)
        object.__setattr__(self, "reply_timeout", reply)
        object.__setattr__(self, "switch_timeout", switch)
        if self.separation_range is not None:
            object.__setattr__(
                self, "separation_range", check_range("separation_range", *self.separation_range)
            )


def _check_surface(finger: Any, friction: Any) -> tuple[Finger, Friction]:
    try:
        return Finger(finger), Friction(friction)
    except ValueError as err:
        raise ConfigurationError(
            f"need a Finger and a Friction, got {finger!r} and {friction!r}"
        ) from err


class SerialBoard:
    """The friction-switch / parallel-gripper board, over a serial port.

    Parameters
    ----------
    port : serial.Serial-like
        An open port. The driver owns it from now on and closes it in :meth:`close`.
        Its read ``timeout`` is set to a short poll interval.
    tries, reply_timeout, switch_timeout, separation_range
        The fields of :class:`BoardOptions` (see there), or give ``options``.
    options : BoardOptions, optional
        All of them at once (then the four keywords above must not be given).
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

    Logging goes to the ``ihmkit.hw.board`` loggers: ``DEBUG`` for each failed try,
    ``WARNING`` on a board reset, a lost port and a reconnect.
    """

    def __init__(
        self,
        port: Any,
        *,
        tries: int | None = None,
        reply_timeout: float | None = None,
        switch_timeout: float | None = None,
        separation_range: tuple[float, float] | None = None,
        options: BoardOptions | None = None,
        usb_serial: str | None = None,
        port_lister: PortLister | None = None,
        port_opener: Callable[[str], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        given = {
            k: v
            for k, v in (
                ("tries", tries),
                ("reply_timeout", reply_timeout),
                ("switch_timeout", switch_timeout),
                ("separation_range", separation_range),
            )
            if v is not None
        }
        if options is None:
            options = BoardOptions(**given)
        elif not isinstance(options, BoardOptions):
            raise ConfigurationError(f"options must be a BoardOptions, got {options!r}")
        elif given:
            raise ConfigurationError(f"give either options or {sorted(given)}, not both")
        if usb_serial is not None and not isinstance(usb_serial, str):
            raise ConfigurationError(f"usb_serial must be a str, got {usb_serial!r}")
        self._options = options
        self._usb_serial = usb_serial
        self._port_lister = default_port_lister if port_lister is None else port_lister
        self._port_opener = port_opener
        self._baudrate = getattr(port, "baudrate", None)  # what reconnect() reopens at
        self._transport = LineTransport(
            port,
            tries=options.tries,
            reply_timeout=options.reply_timeout,
            clock=clock,
            sleep=sleep,
        )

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

        lister = default_port_lister if port_lister is None else port_lister
        port = opener(path)
        try:
            board = cls(
                port,
                port_lister=lister,
                port_opener=opener,
                usb_serial=usb_serial or serial_number_of(lister, path),
                **kwargs,
            )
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
        lister = default_port_lister if port_lister is None else port_lister
        device = find_device(lister, usb_serial)
        if device is None:
            raise DisconnectedError(f"no serial adapter with USB serial number {usb_serial!r}")
        return cls.open(device, baudrate, usb_serial=usb_serial, port_lister=lister, **kwargs)

    # ----------------------------------------------------------- properties
    @property
    def options(self) -> BoardOptions:
        """The validated options (frozen; assign a new :class:`BoardOptions` to change)."""
        return self._options

    @options.setter
    def options(self, options: BoardOptions) -> None:
        if not isinstance(options, BoardOptions):
            raise ConfigurationError(f"options must be a BoardOptions, got {options!r}")
        with self._transport.lock:
            self._options = options
            self._transport.tries = options.tries
            self._transport.reply_timeout = options.reply_timeout

    @property
    def tries(self) -> int:
        """Attempts per transaction (``options.tries``)."""
        return self._options.tries

    @property
    def reply_timeout(self) -> float:
        """Seconds to wait for one reply (``options.reply_timeout``)."""
        return self._options.reply_timeout

    @property
    def switch_timeout(self) -> float:
        """Extra seconds for a surface change (``options.switch_timeout``)."""
        return self._options.switch_timeout

    @property
    def separation_range(self) -> tuple[float, float] | None:
        """Gripper separation limits, m (``options.separation_range``)."""
        return self._options.separation_range

    @property
    def usb_serial(self) -> str | None:
        """The USB adapter's serial number (None if unknown, e.g. a pty)."""
        return self._usb_serial

    @property
    def port(self) -> Any:
        """The port object in use (replaced by :meth:`reconnect`)."""
        return self._transport.port

    @property
    def port_name(self) -> str:
        """The device path messages name."""
        return self._transport.label

    @property
    def identity(self) -> BoardIdentity | None:
        """What the board last said in ``ID`` or ``READY``."""
        return self._transport.identity

    @property
    def resets(self) -> int:
        """``READY`` banners seen since the driver was built (each one is a board
        reset: both surfaces are back at their power-up setting, HIGH)."""
        return self._transport.resets

    @property
    def error_counts(self) -> dict[str, int]:
        """How many failed attempts of each kind (exception class name) so far."""
        return self._transport.counts

    # ---------------------------------------------------------- public API
    def ping(self) -> float:
        """Send ``PING``; return the round-trip time, s."""
        start = self._transport.clock()
        self._transport.transact(encode_ping, "PING")
        return self._transport.clock() - start

    def identify(self) -> BoardIdentity:
        """Ask the firmware's name, version and serial number."""
        return self._identify(None)

    def _identify(self, deadline: float | None) -> BoardIdentity:
        frame = self._transport.transact(encode_identify, "ID", deadline=deadline)
        ident = parse_identity(frame)
        self._transport.identity = ident
        return ident

    def set_friction(self, finger: Finger, friction: Friction) -> None:
        """Move one finger's surface; return once the board confirms the servo moved.

        Raises
        ------
        ConfigurationError
            If ``finger`` or ``friction`` is not a :class:`Finger` / :class:`Friction`
            (or one of their values), before anything is sent.
        """
        finger, friction = _check_surface(finger, friction)
        frame = self._transport.transact(
            lambda seq: encode_set_friction(seq, finger, friction),
            f"F {finger.name} {friction.name}",
            timeout=self.reply_timeout + self.switch_timeout,
        )
        got = parse_friction_confirm(frame)
        if got != (finger, friction):
            raise PacketError(
                f"board at {self.port_name} confirmed {got} for a request of {(finger, friction)}"
            )

    def read_friction(self) -> dict[Finger, Friction]:
        """Both surfaces; waits (up to ``switch_timeout``) for a moving one to settle."""
        clock = self._transport.clock
        deadline = clock() + self.switch_timeout
        while True:
            reading = parse_friction_reading(self._transport.transact(encode_read_friction, "FQ"))
            if not reading.moving:
                return reading.surfaces
            if clock() >= deadline:
                names = ", ".join(sorted(f.name for f in reading.moving))
                raise CommTimeoutError(
                    f"board at {self.port_name}: friction surface(s) {names} still moving "
                    f"after {format_seconds(self.switch_timeout)}"
                )
            self._transport.pause(min(_SETTLE_POLL, self.switch_timeout))

    def command_separation(self, separation: float) -> None:
        """Command the gripper's finger separation, m (the board moves at its speed limit)."""
        value = check_scalar("separation", separation, nonnegative=True)
        if self.separation_range is not None:
            lo, hi = self.separation_range
            if not lo <= value <= hi:
                raise SafetyLimitError(f"separation {value!r} m is outside [{lo}, {hi}] m")
        frame = self._transport.transact(lambda seq: encode_command_separation(seq, value), "G")
        if len(frame.args) != 2 or frame.args[0] != "G":
            raise PacketError(f"unexpected reply to G from the board at {self.port_name}: {frame}")

    def read_separation(self) -> tuple[float, float]:
        """Return ``(separation m, separation rate m/s)``."""
        return parse_separation_reading(self._transport.transact(encode_read_separation, "GQ"))

    def stop(self) -> None:
        """Stop the gripper where it is."""
        self._transport.transact(encode_stop, "S")

    def handshake(self, timeout: float = 3.0) -> BoardIdentity:
        """Make sure the board answers, whether or not opening the port reset it.

        Sends ``ID``; if that fails, listens (sending nothing, so as not to feed the
        bootloader) for the ``READY`` banner, discarding any noise before it, then
        asks ``ID`` again. Every try and every wait ends by the deadline ``timeout``
        s from now: the handshake returns or raises within it (plus at most one
        port write timeout and one read poll).

        Raises
        ------
        CommTimeoutError
            If the board neither answers nor prints ``READY`` within ``timeout`` s;
            the message names the port and ``timeout``.
        """
        timeout = check_scalar("timeout", timeout, nonnegative=True)
        transport = self._transport
        deadline = transport.clock() + timeout
        with transport.lock:
            try:
                ident = self._identify(deadline)
            except (CommTimeoutError, ChecksumError, PacketError) as first:
                if transport.wait_ready(deadline) is None:
                    raise CommTimeoutError(
                        f"board at {self.port_name} does not answer within "
                        f"{format_seconds(timeout)}: no reply to ID and no READY"
                    ) from first
                try:
                    ident = self._identify(deadline)
                except (CommTimeoutError, ChecksumError, PacketError) as err:
                    raise CommTimeoutError(
                        f"board at {self.port_name} printed READY but did not answer ID "
                        f"within {format_seconds(timeout)}",
                        tries=err.tries,
                    ) from err
            transport.forget_ready()  # any reset so far is accounted for by this handshake
        return ident

    def wait_ready(self, timeout: float = 3.0) -> BoardIdentity:
        """Wait for the firmware's ``READY`` banner after a reset, against a deadline.

        Returns at once if a ``READY`` arrived since the last call. Everything else
        that arrives meanwhile is discarded: other lines, and noise of any length
        (a bootloader's output), with or without line ends, glued onto the banner or
        not.

        Raises
        ------
        CommTimeoutError
            If no ``READY`` arrives within ``timeout`` s (the message names the port
            and ``timeout``).
        """
        timeout = check_scalar("timeout", timeout, nonnegative=True)
        ident = self._transport.wait_ready(self._transport.clock() + timeout)
        if ident is None:
            raise CommTimeoutError(
                f"no READY from the board at {self.port_name} within {format_seconds(timeout)}"
            )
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
        timeout = check_scalar("timeout", timeout, nonnegative=True)
        transport = self._transport
        deadline = transport.clock() + timeout
        with transport.lock:
            if transport.closed:
                raise CommunicationError(f"board at {self.port_name} is closed")
            while True:
                device = find_device(self._port_lister, self.usb_serial)
                if device is not None:
                    break
                if transport.clock() >= deadline:
                    raise DisconnectedError(
                        f"no serial adapter with USB serial number {self.usb_serial!r} "
                        f"appeared within {format_seconds(timeout)}"
                    )
                transport.pause(_RECONNECT_POLL)
            opener = self._port_opener
            if opener is None:
                baudrate = self._baudrate
                if baudrate is None:
                    raise ConfigurationError(
                        "reconnect needs a port_opener, or a port with a baudrate to reopen at"
                    )

                def opener(dev: str) -> Any:
                    return open_serial_port(dev, baudrate)

            old = self.port_name
            transport.close_port()
            transport.attach(opener(device))
            _log.warning(
                "board with USB serial %s reconnected: %s -> %s", self.usb_serial, old, device
            )
            self.handshake(max(0.0, deadline - transport.clock()) + self.reply_timeout)
            return device

    def close(self) -> None:
        """Close the port. Idempotent."""
        self._transport.close()

    def __enter__(self) -> SerialBoard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
