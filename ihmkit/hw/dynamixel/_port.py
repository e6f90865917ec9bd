"""Ports of :mod:`ihmkit.hw.dynamixel`: open, lock, latency timer, adapters, SDK results.

* :func:`open_port_handler` builds a ``dynamixel_sdk`` port handler that opens its
  port exclusively, waits for replies in ``select`` instead of spinning, and uses a
  configurable latency allowance; a busy or missing port raises
  :class:`~ihmkit.errors.PortBusyError` / :class:`~ihmkit.errors.DisconnectedError`.
* :func:`read_latency_timer_ms` reads the USB adapter's latency timer (Linux sysfs);
  :class:`LatencyTimerWarning` is issued when it is above 1 ms. Callers that need
  another source (a test, another OS) hand in their own ``latency_reader``.
* :func:`adapter_serial_number` / :func:`find_port_by_serial` tie a port to its
  adapter; both take a ``list_ports`` callable (pyserial's ``comports`` by default).
* The SDK's ``COMM_*`` results are mapped to :mod:`ihmkit.errors` classes here.

``dynamixel_sdk`` and ``serial`` are imported inside the functions that need them.
"""

from __future__ import annotations

import errno
import functools
import os
import select
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ihmkit._optional import require
from ihmkit._validation import check_scalar
from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    HardwareFault,
    PacketError,
    PortBusyError,
)

__all__ = [
    "LatencyTimerWarning",
    "read_latency_timer_ms",
    "adapter_serial_number",
    "find_port_by_serial",
    "make_port_handler",
    "open_port_handler",
    "system_ports",
    "LatencyReader",
    "PortLister",
    "SDK_LATENCY_MS",
    "SYSFS_USB_SERIAL",
]

try:  # a vanished tty fails termios calls with termios.error, not OSError
    import termios

    _PORT_ERRORS: tuple[type[Exception], ...] = (OSError, termios.error)
except ImportError:  # pragma: no cover - not POSIX
    _PORT_ERRORS = (OSError,)

SDK_LATENCY_MS = 16.0
"""The SDK's built-in latency allowance (``port_handler.LATENCY_TIMER``), ms."""

SYSFS_USB_SERIAL = "/sys/bus/usb-serial/devices"

_IDLE_WAIT_S = 0.0005  # longest block per poll of an empty port (replies wake it at once)

_COMM_SUCCESS = 0
_COMM_PORT_BUSY = -1000
_COMM_TX_FAIL = -1001
_COMM_RX_FAIL = -1002
_COMM_TX_ERROR = -2000
_COMM_RX_TIMEOUT = -3001
_COMM_RX_CORRUPT = -3002
_COMM_NOT_AVAILABLE = -9000


class LatencyTimerWarning(UserWarning):
    """The USB serial adapter's latency timer is above 1 ms (it slows every transaction)."""


# --- ports -----------------------------------------------------------------------------


def read_latency_timer_ms(
    port: str, *, sysfs_root: str | os.PathLike = SYSFS_USB_SERIAL
) -> int | None:
    """Latency timer of a USB serial adapter on Linux, ms, or None when unknown.

    Reads ``/sys/bus/usb-serial/devices/<tty>/latency_timer`` (symlinks such as
    ``/dev/serial/by-id/...`` are resolved first). Ptys, non-FTDI adapters and other
    systems have no such file and give None.
    """
    tty_name = Path(os.path.realpath(port)).name
    try:
        text = (Path(sysfs_root) / tty_name / "latency_timer").read_text(encoding="ascii")
        return int(text.strip())
    except (OSError, ValueError):
        return None


def _warn_latency(port: str, timer: int | None, stacklevel: int = 3) -> None:
    if timer is not None and timer > 1:
        tty_name = Path(os.path.realpath(port)).name
        warnings.warn(
            f"{port}: USB latency timer is {timer} ms, which adds up to {2 * timer} ms to "
            f"every servo transaction; set it to 1 ms: "
            f"echo 1 | sudo tee {SYSFS_USB_SERIAL}/{tty_name}/latency_timer "
            "(or the udev rule in the README)",
            LatencyTimerWarning,
            stacklevel=stacklevel,
        )


LatencyReader = Callable[[str], "int | None"]
"""``reader(port) -> latency timer in ms, or None when unknown``."""

PortLister = Callable[[], Iterable[Any]]
"""``lister() -> port infos``, each with ``device`` and ``serial_number`` attributes
(pyserial's ``serial.tools.list_ports.comports`` is the default)."""


def system_ports() -> list[Any]:
    """The serial ports pyserial sees (``serial.tools.list_ports.comports()``)."""
    try:
        list_ports = require("serial.tools.list_ports")
    except ImportError:  # pragma: no cover - pyserial is a dependency of the hw extra
        return []
    return list(list_ports.comports())


def adapter_serial_number(port: str, *, list_ports: PortLister = system_ports) -> str | None:
    """USB serial number of the adapter behind ``port`` (None for ptys and unknown ports)."""
    real = os.path.realpath(port)
    for info in list_ports():
        if info.device in (port, real) and info.serial_number:
            return str(info.serial_number)
    return None


def find_port_by_serial(serial_number: str, *, list_ports: PortLister = system_ports) -> str:
    """Device path of the USB adapter with ``serial_number`` (stable across replugging).

    Raises
    ------
    DisconnectedError
        No adapter with that serial number is plugged in.
    """
    for info in list_ports():
        if info.serial_number == serial_number:
            return str(info.device)
    raise DisconnectedError(f"no USB serial adapter with serial number {serial_number!r}")


@functools.cache
def _port_handler_class() -> type:
    dynamixel_sdk = require("dynamixel_sdk")
    serial = require("serial")

    class ExclusivePortHandler(dynamixel_sdk.PortHandler):
        """SDK port handler that locks the port and uses a configurable latency allowance."""

        def __init__(self, port_name: str, latency_ms: float, exclusive: bool) -> None:
            super().__init__(port_name)
            self.latency_ms = float(latency_ms)
            self.exclusive = bool(exclusive)
            self.tap: bytearray | None = None  # when set, every byte received is copied here

        def setupPort(self, cflag_baud: int) -> bool:  # noqa: N802 - SDK name
            if self.is_open:
                self.closePort()
            self.ser = serial.Serial(
                port=self.port_name,
                baudrate=self.baudrate,
                bytesize=serial.EIGHTBITS,
                timeout=0,
                exclusive=self.exclusive or None,
            )
            self.is_open = True
            self.ser.reset_input_buffer()
            self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
            return True

        def readPort(self, length: int) -> bytes:  # noqa: N802 - SDK name
            # The SDK polls this in a busy loop; when nothing is waiting, block up to
            # IDLE_WAIT_S in select (woken at once by data) instead of spinning, which
            # frees the CPU and the GIL for other threads (an in-process emulator).
            fd = getattr(self.ser, "fd", None)
            if fd is not None and not self.ser.in_waiting:
                select.select([fd], [], [], _IDLE_WAIT_S)
            data = self.ser.read(length)
            if self.tap is not None:
                self.tap += data
            return data

        def clearPort(self) -> None:  # noqa: N802 - SDK name
            if self.tap is not None:  # keep what the flush would throw away
                waiting = self.ser.in_waiting
                if waiting:
                    self.tap += self.ser.read(waiting)
            self.ser.reset_input_buffer()

        def closePort(self) -> None:  # noqa: N802 - SDK name
            if self.ser is not None:
                self.ser.close()
            self.is_open = False

        def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 - SDK name
            self.packet_start_time = self.getCurrentTime()
            self.packet_timeout = (
                self.tx_time_per_byte * packet_length + 2.0 * self.latency_ms + 2.0
            )

    return ExclusivePortHandler


def make_port_handler(
    port: str, *, latency_ms: float = SDK_LATENCY_MS, exclusive: bool = True
) -> Any:
    """An unopened ``dynamixel_sdk.PortHandler`` that opens ``port`` exclusively.

    Parameters
    ----------
    port : str
        Device path (``/dev/ttyUSB0``, ``/dev/serial/by-id/...``, a pty).
    latency_ms : float
        Latency allowance per status packet, ms: the SDK waits
        ``bytes * byte_time + 2 * latency_ms + 2`` ms for a reply.
    exclusive : bool
        Lock the port (``flock``) so that a second owner fails with
        :class:`~ihmkit.errors.PortBusyError`.
    """
    latency_ms = check_scalar("latency_ms", latency_ms, positive=True)
    return _port_handler_class()(port, latency_ms, exclusive)


def _port_error(port: str, err: Exception) -> CommunicationError:
    code = getattr(err, "errno", None)
    if code is None and err.args and isinstance(err.args[0], int):
        code = err.args[0]  # termios.error carries (errno, text)
    text = str(err)
    if code in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EBUSY) or "lock" in text.lower():
        return PortBusyError(f"{port} is busy: another process (or bus) owns it ({text})")
    if code in (errno.ENOENT, errno.ENXIO, errno.ENODEV, errno.EIO):
        return DisconnectedError(f"{port} does not exist or vanished ({text})")
    if code == errno.EACCES:
        return CommunicationError(
            f"no permission to open {port} ({text}); add yourself to the 'dialout' group"
        )
    return CommunicationError(f"cannot open {port}: {text}")


def open_port_handler(
    port: str,
    baudrate: int,
    *,
    latency_ms: float | None = None,
    exclusive: bool = True,
    warn_latency: bool = True,
    latency_reader: LatencyReader = read_latency_timer_ms,
) -> Any:
    """Build and open a port handler at ``baudrate``; warn when the latency timer is high.

    ``latency_ms=None`` uses the adapter's latency timer when it can be read (at least
    4 ms) and the SDK's 16 ms otherwise. ``warn_latency`` warns with
    :class:`LatencyTimerWarning` when that timer is above 1 ms. ``latency_reader``
    reads the timer (:func:`read_latency_timer_ms` by default).

    Raises
    ------
    PortBusyError, DisconnectedError, CommunicationError
        The port is owned by someone else, does not exist, or cannot be opened.
    ConfigurationError
        The baud rate is not a positive int, or not one the SDK supports.
    """
    baudrate = _check_baudrate(baudrate)
    timer = latency_reader(port)
    if warn_latency:
        _warn_latency(port, timer)
    if latency_ms is None:
        latency_ms = SDK_LATENCY_MS if timer is None else max(4.0, float(timer))
    handler = make_port_handler(port, latency_ms=latency_ms, exclusive=exclusive)
    try:
        ok = handler.setBaudRate(baudrate)
    except _PORT_ERRORS as err:
        raise _port_error(port, err) from err
    if not ok:
        raise ConfigurationError(f"baud rate {baudrate} is not supported by dynamixel_sdk")
    return handler


def _check_baudrate(baudrate: int) -> int:
    """``baudrate`` if it is a positive int (bits per second), else ConfigurationError."""
    if isinstance(baudrate, bool) or not isinstance(baudrate, int) or baudrate <= 0:
        raise ConfigurationError(
            f"baudrate must be a positive int (bits per second, e.g. 57600), got {baudrate!r}"
        )
    return baudrate


def _check_protocol(protocol: float) -> float:
    try:
        value = float(protocol)
    except (TypeError, ValueError) as err:
        raise ConfigurationError(f"protocol must be 1.0 or 2.0, got {protocol!r}") from err
    if value not in (1.0, 2.0):
        raise ConfigurationError(f"protocol must be 1.0 or 2.0, got {protocol!r}")
    return value


# --- failures --------------------------------------------------------------------------


class _Failure(Exception):
    """One failed try (internal): the error class to raise if no try succeeds."""

    def __init__(
        self,
        kind: type[IhmkitErrorT],
        detail: str,
        ids: tuple[int, ...],
        *,
        retry: bool = True,
        code: int = 0,
    ) -> None:
        super().__init__(detail)
        self.kind = kind
        self.detail = detail
        self.ids = ids
        self.retry = retry
        self.code = code


IhmkitErrorT = CommunicationError | HardwareFault | ConfigurationError


def _comm_failure(result: int, ids: tuple[int, ...]) -> _Failure:
    if result == _COMM_RX_TIMEOUT:
        return _Failure(CommTimeoutError, "no status packet (timeout)", ids)
    if result == _COMM_RX_CORRUPT:
        return _Failure(
            ChecksumError, "corrupt or incomplete status packet (bad CRC/checksum)", ids
        )
    if result == _COMM_PORT_BUSY:
        return _Failure(PortBusyError, "SDK reports the port in use", ids)
    if result == _COMM_TX_FAIL:
        return _Failure(CommunicationError, "could not transmit the instruction packet", ids)
    if result == _COMM_RX_FAIL:
        return _Failure(CommunicationError, "could not receive the status packet", ids)
    if result == _COMM_TX_ERROR:
        return _Failure(PacketError, "instruction packet rejected by the SDK", ids, retry=False)
    if result == _COMM_NOT_AVAILABLE:
        return _Failure(ConfigurationError, "not available on this protocol", ids, retry=False)
    return _Failure(CommunicationError, f"SDK result {result}", ids)


def _comm_result_error(result: int, what: str, ids: tuple[int, ...], tries: int) -> Exception:
    failure = _comm_failure(result, ids)
    return _make_error(failure, f"{what}: {failure.detail}", tries)


def _make_error(failure: _Failure, message: str, tries: int) -> Exception:
    kind = failure.kind
    if issubclass(kind, CommunicationError):
        return kind(message, ids=failure.ids, tries=tries)
    if issubclass(kind, HardwareFault):
        return kind(message, ids=failure.ids, code=failure.code)
    return kind(message)
