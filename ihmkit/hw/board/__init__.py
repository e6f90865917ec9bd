"""The serial friction-switch / gripper board: driver, line transport, protocol, emulator.

==========================  ===========================================================
module                      what it holds
==========================  ===========================================================
:mod:`.protocol`            the line protocol: frames, CRC-8, encoders and parsers, no I/O
``_transport``              :class:`LineTransport`: port, lock, tries, disconnect latch,
                            counters, clock and sleep; one request/reply per transaction
``_port``                   :func:`open_serial_port` (DTR/HUPCL so that only the first
                            open resets the board), port listing by USB serial number
``_driver``                 :class:`SerialBoard`, the public SI layer, and its
                            :class:`BoardOptions`
:mod:`.emulator`            :class:`BoardEmulator`, the firmware on a pty (loaded on use)
==========================  ===========================================================

``import ihmkit.hw.board`` imports neither pyserial nor the emulator (which needs a
POSIX pty); ``serial`` is imported when a port is opened. The old module paths
``ihmkit.hw.board_protocol`` and ``ihmkit.hw.board_emulator`` are deprecated aliases
of :mod:`.protocol` and :mod:`.emulator` (they warn on import; removed in the next
release).
"""

import importlib

from ihmkit.hw.board import protocol
from ihmkit.hw.board._driver import BoardOptions, SerialBoard
from ihmkit.hw.board._port import (
    POSIX_TTY,
    WRITE_TIMEOUT,
    PortLister,
    default_port_lister,
    open_serial_port,
)
from ihmkit.hw.board._transport import POLL, LineTransport
from ihmkit.hw.board.protocol import DEFAULT_BAUDRATE, BoardIdentity

_LAZY = {"BoardEmulator": "emulator", "DEFAULT_IDENTITY": "emulator", "emulator": None}

__all__ = [
    "SerialBoard",
    "BoardOptions",
    "BoardIdentity",
    "LineTransport",
    "open_serial_port",
    "default_port_lister",
    "PortLister",
    "DEFAULT_BAUDRATE",
    "WRITE_TIMEOUT",
    "POLL",
    "POSIX_TTY",
    "protocol",
    *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        module = importlib.import_module("ihmkit.hw.board.emulator")
        value = module if _LAZY[name] is None else getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ihmkit.hw.board' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
