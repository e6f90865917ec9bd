"""The board rig: the board emulator on a pty, and the real driver opened on it.

``emu`` and ``rig`` are parametrised indirectly with a dict::

    @pytest.mark.parametrize("emu", [{"switch_time": 0.5, "manual_clock": True}], indirect=True)
    @pytest.mark.parametrize("rig", [{"tries": 2}], indirect=True)

``emu`` takes :class:`~ihmkit.hw.board.BoardEmulator` keywords (plus ``manual_clock``:
drive the emulator from the test's ``clock`` fixture, a :class:`~ihmkit.sim.SimClock`); ``rig``
takes :meth:`~ihmkit.hw.board.SerialBoard.open` keywords.
"""

from dataclasses import dataclass

import pytest

pytest.importorskip("serial")

from ihmkit.hw.board import BoardEmulator, SerialBoard  # noqa: E402
from ihmkit.sim import SimClock  # noqa: E402

SWITCH = 0.05  # s, emulated friction-servo travel (the real one: about 0.5 s)
REPLY = 0.2  # s, generous reply timeout for a loaded CI machine


@dataclass
class PortInfo:
    """What serial.tools.list_ports reports, reduced to what the driver reads."""

    device: str
    serial_number: str | None


@dataclass
class Rig:
    emu: BoardEmulator
    board: SerialBoard


@pytest.fixture
def clock():
    """The test's manual clock (the emulator's, with ``manual_clock``)."""
    return SimClock()


@pytest.fixture
def emu(request):
    """A board emulator on a pty (keywords by indirect parametrisation)."""
    spec = dict(getattr(request, "param", {}))
    if spec.pop("manual_clock", False):
        spec["clock"] = request.getfixturevalue("clock")
    spec.setdefault("switch_time", SWITCH)
    with BoardEmulator(**spec) as emulator:
        yield emulator


@pytest.fixture
def rig(request, emu):
    """``emu`` with the real driver opened on it (``SerialBoard.open`` keywords)."""
    spec = dict(getattr(request, "param", {}))
    spec.setdefault("reply_timeout", REPLY)
    spec.setdefault("port_lister", list)
    with SerialBoard.open(emu.port, **spec) as board:
        yield Rig(emu, board)
