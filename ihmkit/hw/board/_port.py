"""Opening the board's serial port so that at most the first open resets it.

:func:`open_serial_port` builds a ``serial.Serial`` with the DTR/RTS levels that keep
an Uno-class board from resetting on every open, clears HUPCL (termios, on POSIX) so
that closing the port does not drop DTR, and maps a failed open to the error a user can
act on (no permission, no such device, port busy). The port lister and the lookups of
an adapter by its USB serial number are here too. ``pyserial`` is imported only when a
port is opened or listed. Re-exported by :mod:`ihmkit.hw.board`.

The platform's behaviour is a parameter (``posix_tty``, detected by default), so tests
of the Windows path run anywhere without patching a module global.
"""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Callable, Iterable
from typing import Any

from ihmkit._optional import require
from ihmkit._validation import check_scalar
from ihmkit.errors import CommunicationError, DisconnectedError, PortBusyError
from ihmkit.hw.board._transport import POLL
from ihmkit.hw.board.protocol import DEFAULT_BAUDRATE

__all__ = [
    "open_serial_port",
    "DEFAULT_BAUDRATE",
    "WRITE_TIMEOUT",
    "PortLister",
    "POSIX_TTY",
    "default_port_lister",
    "serial_number_of",
    "find_device",
]

PortLister = Callable[[], Iterable[Any]]
"""Returns objects with ``.device`` and ``.serial_number`` (``serial.tools.list_ports``)."""


def default_port_lister() -> Iterable[Any]:
    list_ports = require("serial.tools.list_ports")

    return list_ports.comports()


POSIX_TTY = sys.platform.startswith(("linux", "darwin", "freebsd"))
"""True where the kernel asserts DTR/RTS on open and HUPCL can be cleared (termios)."""

WRITE_TIMEOUT = 0.05
"""s: longest a write may block (a board that stops reading); a line is ~11 ms of wire."""


def _clear_hupcl(port: Any, posix_tty: bool) -> None:
    """Clear HUPCL so that closing the port does not drop DTR (and reset the board)."""
    if not posix_tty:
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
    posix_tty: bool | None = None,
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
      :meth:`~ihmkit.hw.board.SerialBoard.handshake` waits for its ``READY``. Later
      opens, and closes, do not reset it.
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
    posix_tty : bool, optional
        Whether the kernel asserts DTR/RTS on open and HUPCL can be cleared, i.e. the
        POSIX behaviour above (default: detected, :data:`POSIX_TTY`); False gives the
        Windows behaviour.

    Raises
    ------
    PortBusyError
        If another process holds the port.
    DisconnectedError
        If the device does not exist.
    CommunicationError
        On any other failure to open, e.g. no permission (join the ``dialout`` group).
    """
    serial = require("serial")

    factory = serial.Serial if serial_factory is None else serial_factory
    port = factory()
    port.port = path
    port.baudrate = int(baudrate)
    posix = POSIX_TTY if posix_tty is None else bool(posix_tty)
    port.timeout = POLL
    port.write_timeout = check_scalar("write_timeout", write_timeout, positive=True)
    port.exclusive = exclusive
    port.dtr = posix if dtr is None else bool(dtr)
    port.rts = posix if rts is None else bool(rts)
    try:
        port.open()
    except (serial.SerialException, OSError) as err:
        raise _open_error(path, err) from err
    _clear_hupcl(port, posix)
    return port


def serial_number_of(port_lister: PortLister, path: str) -> str | None:
    """The USB serial number ``port_lister`` reports for ``path`` (None if unknown)."""
    real = os.path.realpath(path)  # /dev/serial/by-id/... is a symlink
    try:
        for info in port_lister():
            if os.path.realpath(info.device) == real:
                return getattr(info, "serial_number", None)
    except (ImportError, OSError):
        return None
    return None


def find_device(port_lister: PortLister, usb_serial: str) -> str | None:
    """The device path of the adapter with serial number ``usb_serial`` (None if absent)."""
    for info in port_lister():
        if getattr(info, "serial_number", None) == usb_serial:
            return info.device
    return None
