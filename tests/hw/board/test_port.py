"""Opening the board's serial port: DTR/RTS and HUPCL, exclusivity, errors a user can act on."""

import errno
import termios

import pytest

from ihmkit.errors import CommunicationError, DisconnectedError, PortBusyError
from ihmkit.hw.board import WRITE_TIMEOUT, SerialBoard, open_serial_port

serial = pytest.importorskip("serial")


class RecordingSerial(serial.Serial):
    """pyserial, noting the settings it was given when open() was called."""

    seen: dict = {}

    def open(self):
        RecordingSerial.seen = {
            "dtr": self.dtr,
            "rts": self.rts,
            "exclusive": self.exclusive,
            "write_timeout": self.write_timeout,
        }
        super().open()


def test_port_settings(emu):
    with SerialBoard.open(emu.port, serial_factory=RecordingSerial, port_lister=list) as b:
        # POSIX: DTR and RTS stay asserted, as the kernel's open() left them.
        assert RecordingSerial.seen == {
            "dtr": True,
            "rts": True,
            "exclusive": True,
            "write_timeout": WRITE_TIMEOUT,
        }
        cflag = termios.tcgetattr(b.port.fileno())[2]
        assert cflag & termios.HUPCL == 0  # closing will not drop DTR either
    assert emu.resets == 0
    with SerialBoard.open(emu.port, dtr=False, serial_factory=RecordingSerial, port_lister=list):
        assert RecordingSerial.seen["dtr"] is False  # the explicit option is kept
    # As on Windows: the platform behaviour is a parameter, not a patched global.
    with open_serial_port(emu.port, serial_factory=RecordingSerial, posix_tty=False):
        assert RecordingSerial.seen["dtr"] is False and RecordingSerial.seen["rts"] is False
    with open_serial_port(emu.port, dtr=True, serial_factory=RecordingSerial, posix_tty=False):
        assert RecordingSerial.seen["dtr"] is True  # native-USB boards need DTR to send


class AdapterLines:
    """The DTR line of one USB-serial adapter and the Uno-class board behind it."""

    def __init__(self) -> None:
        self.dtr = False  # idle after plug-in
        self.resets = 0

    def drive_dtr(self, level: bool) -> None:
        if level and not self.dtr:
            self.resets += 1  # an assertion edge through the auto-reset capacitor
        self.dtr = level


def linux_serial(lines: AdapterLines) -> type:
    """pyserial on a pty, with DTR driven as Linux's tty layer drives a real adapter."""

    class LinuxSerial(serial.Serial):
        def _reconfigure_port(self, force_update=False):
            if not self.is_open:  # inside open(): the kernel's open() asserted DTR
                lines.drive_dtr(True)
            super()._reconfigure_port(force_update)

        def _update_dtr_state(self):  # TIOCMBIS / TIOCMBIC (a pty has no DTR)
            lines.drive_dtr(bool(self._dtr_state))

        def close(self):
            if self.fd is not None and termios.tcgetattr(self.fd)[2] & termios.HUPCL:
                lines.drive_dtr(False)  # the kernel drops DTR on the last close
            super().close()

    return LinuxSerial


def test_only_the_first_open_after_plug_in_resets_the_board(emu):
    lines = AdapterLines()
    for _ in range(3):
        with SerialBoard.open(emu.port, serial_factory=linux_serial(lines), port_lister=list) as b:
            b.ping()
            assert lines.dtr
    assert lines.resets == 1  # the first open; later opens and closes do not reset it
    assert lines.dtr  # left asserted after the last close

    lines = AdapterLines()  # dtr=False: de-asserted after each open, so each open resets
    for _ in range(3):
        with SerialBoard.open(
            emu.port, dtr=False, serial_factory=linux_serial(lines), port_lister=list
        ):
            pass
    assert lines.resets == 3


def test_no_permission_advises_the_dialout_group():
    class DeniedSerial(serial.Serial):
        def open(self):
            raise serial.SerialException(
                errno.EACCES, f"could not open port {self.port}: [Errno 13] Permission denied"
            )

    with pytest.raises(CommunicationError, match="dialout") as info:
        SerialBoard.open("/dev/ttyACM7", serial_factory=DeniedSerial, port_lister=list)
    assert not isinstance(info.value, PortBusyError)
    assert "/dev/ttyACM7" in str(info.value)
    assert isinstance(info.value.__cause__, serial.SerialException)


def test_port_is_exclusive(rig):
    with pytest.raises(PortBusyError):
        SerialBoard.open(rig.emu.port, port_lister=list)
    rig.board.ping()


def test_missing_port_is_named():
    with pytest.raises(DisconnectedError, match="ihmkit-no-such-port"):
        SerialBoard.open("/dev/ihmkit-no-such-port", port_lister=list)
