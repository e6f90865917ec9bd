"""SerialBoard, the real pyserial driver, against the board emulator on a pty."""

import errno
import os
import shutil
import subprocess
import sys
import termios
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

serial = pytest.importorskip("serial")

from ihmkit.errors import (  # noqa: E402
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    PacketError,
    PortBusyError,
    SafetyLimitError,
)
from ihmkit.hw import _board_port  # noqa: E402
from ihmkit.hw import board_protocol as bp  # noqa: E402
from ihmkit.hw.board import WRITE_TIMEOUT, SerialBoard  # noqa: E402
from ihmkit.hw.board_emulator import DEFAULT_IDENTITY, BoardEmulator  # noqa: E402
from ihmkit.hw.interfaces import FrictionBoard, GripperBoard  # noqa: E402
from ihmkit.state import Finger, Friction  # noqa: E402

SWITCH = 0.05  # s, emulated friction-servo travel (the real one: about 0.5 s)
REPLY = 0.2  # s, generous reply timeout for a loaded CI machine


@dataclass
class PortInfo:
    """What serial.tools.list_ports reports, reduced to what reconnect() reads."""

    device: str
    serial_number: str | None


class ManualClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def emu():
    with BoardEmulator(switch_time=SWITCH) as emulator:
        yield emulator


@pytest.fixture
def board(emu):
    with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
        yield b


def test_implements_interfaces(board):
    assert isinstance(board, FrictionBoard)
    assert isinstance(board, GripperBoard)


def test_open_handshakes_and_identifies(board):
    assert board.identity == DEFAULT_IDENTITY
    assert board.identify() == DEFAULT_IDENTITY
    rtt = board.ping()
    assert 0.0 < rtt < REPLY


def test_emulated_wire_time():
    # "1 PING *F7\n" (11 bytes) out and "1 OK *92\n" (9 bytes) back at 57600 baud, 8N1.
    wire = (11 + 9) * 10 / 57600
    with BoardEmulator(baudrate=57600) as emu:
        with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
            rtts = [b.ping() for _ in range(5)]
    assert min(rtts) >= 0.95 * wire


def test_friction_set_and_confirm(board, emu):
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}
    start = time.monotonic()
    board.set_friction(Finger.LEFT, Friction.LOW)
    # The board only confirms once the servo has travelled.
    assert time.monotonic() - start >= SWITCH * 0.9
    assert emu.friction == {Finger.LEFT: Friction.LOW, Finger.RIGHT: Friction.HIGH}
    board.set_friction(Finger.RIGHT, Friction.LOW)
    board.set_friction(Finger.LEFT, Friction.HIGH)
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.LOW}


def test_confirmation_waits_for_the_servo():
    clock = ManualClock()  # the emulated servos move only when this clock advances
    with BoardEmulator(switch_time=0.5, clock=clock) as emu:
        clock.now = 10.0  # power-up move done
        with SerialBoard.open(
            emu.port, reply_timeout=0.05, switch_timeout=0.05, tries=2, port_lister=list
        ) as b:
            b.set_friction(Finger.LEFT, Friction.HIGH)  # already there: confirmed at once
            with pytest.raises(CommTimeoutError):
                b.set_friction(Finger.LEFT, Friction.LOW)  # servo frozen: never confirmed
            clock.now = 10.6
            b.set_friction(Finger.LEFT, Friction.LOW)  # arrived: confirmed at once
            assert b.read_friction()[Finger.LEFT] is Friction.LOW


def test_slow_servo_resends_are_confirmed(emu):
    # The host gives up on each try before the servo has moved and re-sends; the
    # board confirms the newest request once the servo arrives.
    emu.switch_time = 0.15
    with SerialBoard.open(
        emu.port, reply_timeout=0.06, switch_timeout=0.0, tries=10, port_lister=list
    ) as b:
        b.set_friction(Finger.RIGHT, Friction.LOW)
        assert b.error_counts.get("CommTimeoutError", 0) >= 1
        assert "PacketError" not in b.error_counts
        assert b.read_friction()[Finger.RIGHT] is Friction.LOW


def test_gripper_moves_with_speed_limit():
    clock = ManualClock()
    with BoardEmulator(gripper_speed=0.05, initial_separation=0.05, clock=clock) as emu:
        with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
            assert b.read_separation() == pytest.approx((0.05, 0.0))
            b.command_separation(0.03)
            clock.now = 0.1
            sep, rate = b.read_separation()
            assert sep == pytest.approx(0.045, abs=1e-6)
            assert rate == pytest.approx(-0.05, abs=1e-6)
            b.stop()
            clock.now = 1.0
            assert b.read_separation() == pytest.approx((0.045, 0.0), abs=1e-6)
            b.command_separation(0.06)
            clock.now = 2.0
            assert b.read_separation() == pytest.approx((0.06, 0.0), abs=1e-6)


def test_gripper_limits(emu):
    with SerialBoard.open(
        emu.port, reply_timeout=REPLY, separation_range=(0.01, 0.08), port_lister=list
    ) as b:
        sent = len(emu.requests)
        with pytest.raises(SafetyLimitError):
            b.command_separation(0.09)  # refused before sending
        with pytest.raises(ConfigurationError):
            b.command_separation(-0.01)
        assert len(emu.requests) == sent
    with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
        with pytest.raises(SafetyLimitError, match="ERR 4"):
            b.command_separation(0.2)  # refused by the board


def test_no_gripper_fitted():
    with BoardEmulator(gripper=False) as emu:
        with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
            with pytest.raises(ConfigurationError, match="ERR 5"):
                b.read_separation()
            b.ping()  # the port is still usable


@pytest.mark.parametrize(
    ("inject", "error", "count_key"),
    [
        (lambda e, n: e.corrupt_replies(n, "checksum"), ChecksumError, "ChecksumError"),
        (lambda e, n: e.corrupt_replies(n, "truncate"), PacketError, "PacketError"),
        (lambda e, n: e.wrong_seq_replies(n), PacketError, "PacketError"),
        (lambda e, n: e.drop_replies(n), CommTimeoutError, "CommTimeoutError"),
    ],
    ids=["garbled-checksum", "garbled-truncated", "wrong-seq", "timeout"],
)
def test_fault_is_retried_then_raised(emu, inject, error, count_key):
    reply = 0.25  # generous: a loaded CI machine can stall a reply for ~0.1 s
    with SerialBoard.open(emu.port, reply_timeout=reply, tries=3, port_lister=list) as b:
        inject(emu, 2)  # fewer faults than tries: the read succeeds
        assert b.read_separation() == pytest.approx((0.05, 0.0))
        assert b.error_counts[count_key] >= 2

        inject(emu, 3)  # as many faults as tries: typed error, in bounded time
        start = time.monotonic()
        with pytest.raises(error) as info:
            b.read_separation()
        elapsed = time.monotonic() - start
        assert info.value.tries == 3
        assert elapsed < 3 * reply + 1.0
        # The fault has cleared: the same board object works again.
        assert b.read_separation() == pytest.approx((0.05, 0.0))


def test_vanish_mid_run_raises_disconnected_quickly(board, emu):
    """A 100 Hz loop sees the adapter unplugged within a bounded time (< 0.2 s asserted)."""
    vanished_at = []

    def unplug():
        emu.vanish()
        vanished_at.append(time.monotonic())

    timer = threading.Timer(0.15, unplug)
    timer.start()
    try:
        deadline = time.monotonic() + 5.0
        with pytest.raises(DisconnectedError):
            while time.monotonic() < deadline:
                board.read_separation()
                time.sleep(0.01)
        raised_at = time.monotonic()
    finally:
        timer.join()
    assert raised_at - vanished_at[0] < 0.2
    start = time.monotonic()
    with pytest.raises(DisconnectedError):  # and stays disconnected, at once
        board.ping()
    assert time.monotonic() - start < 0.05


def test_reset_then_wait_ready(board, emu):
    board.set_friction(Finger.LEFT, Friction.LOW)
    emu.reset(boot_time=0.6)
    with pytest.raises(CommTimeoutError):  # deaf while booting
        _ping_once(board)
    start = time.monotonic()
    ident = board.wait_ready(timeout=3.0)
    assert ident == DEFAULT_IDENTITY
    assert time.monotonic() - start < 3.0
    assert board.resets == 1
    # Power-up state: both surfaces high.
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}


def _ping_once(board: SerialBoard) -> None:
    tries, board.tries = board.tries, 1
    try:
        board.ping()
    finally:
        board.tries = tries


def test_wait_ready_times_out(board):
    start = time.monotonic()
    with pytest.raises(CommTimeoutError, match="READY"):
        board.wait_ready(timeout=0.1)
    assert time.monotonic() - start < 1.0


def test_reset_noticed_during_normal_traffic(board, emu):
    emu.reset(boot_time=0.0)
    assert emu.vanished.is_set() is False
    deadline = time.monotonic() + 2.0
    while board.resets == 0 and time.monotonic() < deadline:
        board.ping()  # a READY before or during a transaction is noted, the ping succeeds
    assert board.resets == 1


def test_handshake_waits_for_ready_after_reset_on_open(emu):
    emu.reset(boot_time=0.3)  # as if opening the port had reset the board
    start = time.monotonic()
    with SerialBoard.open(
        emu.port, reply_timeout=0.1, handshake_timeout=3.0, port_lister=list
    ) as b:
        assert b.identity == DEFAULT_IDENTITY
        assert b.resets == 1
    assert time.monotonic() - start < 3.0


def test_reconnect_by_usb_serial_number(emu):
    ports = [PortInfo("/dev/ttyS0", None), PortInfo(emu.port, "A10KX9ZQ")]
    with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=lambda: list(ports)) as b:
        assert b.usb_serial == "A10KX9ZQ"  # looked up from the lister at open
        b.ping()
        emu.vanish()
        ports.pop()
        with pytest.raises(DisconnectedError):
            b.ping()
        with pytest.raises(DisconnectedError, match="A10KX9ZQ"):
            b.reconnect(timeout=0.1)  # not plugged back in yet
        with BoardEmulator() as replugged:  # new tty path, same adapter
            ports[:] = [PortInfo(replugged.port, "A10KX9ZQ"), PortInfo("/dev/ttyS0", None)]
            assert b.reconnect(timeout=2.0) == replugged.port
            assert b.ping() < REPLY
            b.set_friction(Finger.RIGHT, Friction.LOW)
            assert replugged.friction[Finger.RIGHT] is Friction.LOW


def test_open_by_usb_serial_number(emu, tmp_path):
    link = tmp_path / "usb-FTDI_FT232R_A10KX9ZQ-if00-port0"  # like /dev/serial/by-id/
    link.symlink_to(emu.port)
    ports = [PortInfo("/dev/ttyS0", None), PortInfo(emu.port, "A10KX9ZQ")]
    with SerialBoard.open_usb("A10KX9ZQ", port_lister=lambda: list(ports)) as b:
        assert b.port.port == emu.port and b.usb_serial == "A10KX9ZQ"
    with SerialBoard.open(str(link), port_lister=lambda: list(ports)) as b:
        assert b.usb_serial == "A10KX9ZQ"  # found through the symlink
    with pytest.raises(DisconnectedError, match="NOPE"):
        SerialBoard.open_usb("NOPE", port_lister=lambda: list(ports))


def test_reconnect_needs_a_serial_number(board):
    assert board.usb_serial is None  # a pty has none
    with pytest.raises(ConfigurationError):
        board.reconnect()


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


def test_port_settings(emu, monkeypatch):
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
    monkeypatch.setattr(_board_port, "_POSIX_TTY", False)  # as on Windows
    with SerialBoard.open(emu.port, serial_factory=RecordingSerial, port_lister=list):
        assert RecordingSerial.seen["dtr"] is False and RecordingSerial.seen["rts"] is False
    with SerialBoard.open(emu.port, dtr=True, serial_factory=RecordingSerial, port_lister=list):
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


def test_port_is_exclusive(board, emu):
    with pytest.raises(PortBusyError):
        SerialBoard.open(emu.port, port_lister=list)
    board.ping()


def test_missing_port_is_named():
    with pytest.raises(DisconnectedError, match="ihmkit-no-such-port"):
        SerialBoard.open("/dev/ihmkit-no-such-port", port_lister=list)


@pytest.mark.parametrize(
    ("finger", "friction"),
    [("bogus", Friction.LOW), (Finger.LEFT, "sticky"), (None, None), (1, 2)],
    ids=["finger", "friction", "none", "ints"],
)
def test_bad_surface_is_refused_before_sending(board, emu, finger, friction):
    sent = len(emu.requests)
    with pytest.raises(ConfigurationError):
        board.set_friction(finger, friction)
    assert len(emu.requests) == sent
    board.set_friction("left", "low")  # the enums' values are accepted
    assert emu.friction[Finger.LEFT] is Friction.LOW


@pytest.mark.parametrize("tries", [True, False, 0, -1, 1.5, "3"])
def test_bad_tries_are_refused(tries):
    with pytest.raises(ConfigurationError, match="tries"):
        SerialBoard(ScriptedPort(lambda frame: b""), tries=tries)


class ScriptedPort:
    """An in-memory port: each request line written is answered by ``respond(frame)``."""

    def __init__(self, respond, write_error=None):
        self.respond = respond
        self.write_error = write_error
        self.timeout = None
        self.rx = bytearray()
        self.written = []

    @property
    def in_waiting(self):
        return len(self.rx)

    def read(self, size):
        out = bytes(self.rx[:size])
        del self.rx[:size]
        return out

    def write(self, data):
        self.written.append(data)
        if self.write_error is not None:
            raise self.write_error
        self.rx += self.respond(bp.decode_frame(data))
        return len(data)

    def close(self):
        pass


def test_resends_exactly_on_the_retryable_error_codes(monkeypatch):
    """The driver follows ErrorCode.retryable, the one definition of the set."""
    retried = {bp.ErrorCode.UNKNOWN, bp.ErrorCode.ARGS}  # not the real set: who follows it?
    monkeypatch.setattr(bp.ErrorCode, "retryable", property(lambda code: code in retried))
    for code in bp.ErrorCode:
        replies = iter([bp.encode_error, lambda seq, _code: bp.encode_ok(seq)])
        port = ScriptedPort(lambda frame, r=replies, c=code: next(r)(frame.seq, c))
        with SerialBoard(port, tries=2, reply_timeout=0.05) as b:
            if code in retried:
                b.ping()  # the resend is answered OK
                assert len(port.written) == 2
            else:
                with pytest.raises((CommunicationError, ConfigurationError), match="refused"):
                    b.ping()
                assert len(port.written) == 1


def test_write_timeouts_are_bounded_tries():
    """A board that stops reading: each try costs at most the write timeout."""
    port = ScriptedPort(lambda frame: b"", write_error=serial.SerialTimeoutException("stuck"))
    with SerialBoard(port, tries=3, reply_timeout=0.05) as b:
        with pytest.raises(CommTimeoutError, match="3 tries") as info:
            b.ping()
        assert info.value.tries == 3
        assert len(port.written) == 3
        assert b.error_counts["CommTimeoutError"] == 3
    # The bound SerialBoard documents for its defaults (tries=3, reply_timeout=0.05 s):
    assert "tries * (WRITE_TIMEOUT + reply_timeout)`` = 0.3 s" in " ".join(
        SerialBoard.__doc__.split()
    )
    assert 3 * (WRITE_TIMEOUT + 0.05) == pytest.approx(0.3)


def test_close_is_idempotent(board):
    board.close()
    board.close()
    with pytest.raises(CommunicationError, match="closed"):
        board.ping()


class _InterruptOnce:
    """Wraps a port: the first write goes out, then a KeyboardInterrupt hits."""

    def __init__(self, port):
        self._port = port
        self.armed = True

    def write(self, data):
        n = self._port.write(data)
        if self.armed:
            self.armed = False
            raise KeyboardInterrupt
        return n

    def __getattr__(self, name):
        return getattr(self._port, name)

    def __setattr__(self, name, value):
        if name in ("_port", "armed"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._port, name, value)


def test_usable_after_interrupt_mid_transaction(emu):
    port = serial.Serial(emu.port, 57600, timeout=0.01)
    wrapped = _InterruptOnce(port)
    with SerialBoard(wrapped, reply_timeout=REPLY) as b:
        with pytest.raises(KeyboardInterrupt):
            b.read_separation()
        # The interrupted request's reply arrives late; the next transaction skips it.
        for _ in range(5):
            assert b.read_separation() == pytest.approx((0.05, 0.0))
        assert "PacketError" not in b.error_counts


def test_threads_share_the_board(board):
    errors = []

    def work(call):
        try:
            for _ in range(30):
                call()
        except Exception as err:  # pragma: no cover - reported below
            errors.append(err)

    threads = [
        threading.Thread(target=work, args=(board.ping,)),
        threading.Thread(target=work, args=(board.read_separation,)),
        threading.Thread(target=work, args=(board.read_friction,)),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=20)
    assert not errors
    # Interleaved transactions would show up as garbled or misnumbered replies.
    assert not {"ChecksumError", "PacketError"} & set(board.error_counts)


def test_emulator_closes_cleanly():
    before = set(os.listdir("/proc/self/fd")) if os.path.isdir("/proc/self/fd") else None
    emu = BoardEmulator()
    b = SerialBoard.open(emu.port, port_lister=list)
    b.ping()
    b.close()
    emu.close()
    emu.close()
    assert not emu._thread.is_alive()
    assert not [t for t in threading.enumerate() if t is emu._thread]
    if before is not None:  # no fd left behind (others may have closed some meanwhile)
        assert set(os.listdir("/proc/self/fd")) <= before


# ------------------------------------------------------------------------------------
# The firmware sketch itself, compiled for this host against a tiny Arduino shim
# (examples/firmware/host_shim) and served on a pty: the driver must work with it, and
# the emulator must answer every request byte for byte as the sketch does.

FIRMWARE = Path(__file__).resolve().parents[2] / "examples" / "firmware"
FW_IDENTITY = bp.BoardIdentity("ihmkit_board", "1.0.0", "VF000001")


@pytest.fixture(scope="module")
def firmware_binary(tmp_path_factory):
    cxx = shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        pytest.skip("no C++ compiler to build the firmware sketch for the host")
    out = tmp_path_factory.mktemp("fw") / "ihmkit_board_host"
    cmd = [
        cxx, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-O1",
        "-DGRIPPER_FITTED=1", "-DSWITCH_MS=50",
        "-I", str(FIRMWARE / "host_shim"), "-include", "Arduino.h",
        "-x", "c++", str(FIRMWARE / "ihmkit_board" / "ihmkit_board.ino"),
        "-x", "none", str(FIRMWARE / "host_shim" / "host_main.cpp"),
        "-o", str(out),
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    return out


@pytest.fixture
def firmware(firmware_binary):
    proc = subprocess.Popen([str(firmware_binary)], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        path = proc.stdout.readline().decode().strip()
        assert path.startswith("/dev/")
        yield path
    finally:
        proc.stdin.close()
        proc.wait(timeout=10)
        proc.stdout.close()


def _with_crc(body: bytes) -> bytes:
    return body + b" *" + f"{bp.crc8(body):02X}".encode() + b"\n"


def _bad_crc(body: bytes) -> bytes:
    return body + b" *" + f"{bp.crc8(body) ^ 0xA5:02X}".encode() + b"\n"


CONFORMANCE_REQUESTS = [
    bp.encode_ping(1),
    bp.encode_identify(2),
    bp.encode_read_friction(3),
    bp.encode_set_friction(4, Finger.LEFT, Friction.LOW),
    bp.encode_read_friction(5),
    bp.encode_set_friction(6, Finger.LEFT, Friction.LOW),
    bp.encode_set_friction(7, Finger.RIGHT, Friction.LOW),
    bp.encode_set_friction(8, Finger.LEFT, Friction.HIGH),
    bp.encode_read_friction(9),
    bp.encode_read_separation(10),
    bp.encode_command_separation(11, 0.09),
    bp.encode_frame(12, "G", "abc"),
    bp.encode_frame(13, "G"),
    bp.encode_frame(14, "XYZ"),
    bp.encode_frame(15, "PING", "extra"),
    bp.encode_frame(16, "F", "L"),
    bp.encode_frame(17, "F", "Q", "H"),
    bp.encode_frame(18, "FQ", "x"),
    _bad_crc(b"19 PING"),
    b"garbage\n",
    b"1 PING *f7\n",
    _with_crc(b"0 PING"),
    _with_crc(b"20  PING"),
    _with_crc(b"21 F L H X Y Z"),
    b"x" * 80 + b"\n",
    _with_crc(b"300 PING"),
    bp.encode_stop(22),
    bp.encode_frame(23, "S", "now"),
    bp.encode_read_separation(24),
    bp.encode_ping(25),
]


def _replies(path: str) -> list[bytes]:
    with serial.Serial(path, 57600, timeout=2.0) as port:
        time.sleep(0.2)  # let the power-up surface move finish (FQ would say MH)
        port.reset_input_buffer()  # the READY banner
        out = []
        for request in CONFORMANCE_REQUESTS:
            port.write(request)
            out.append(port.readline())
        return out


def test_emulator_answers_exactly_like_the_sketch(firmware):
    from_sketch = _replies(firmware)
    with BoardEmulator(
        switch_time=0.05,
        gripper_speed=0.02,
        gripper_range=(0.0, 0.08),
        initial_separation=0.05,
        identity=FW_IDENTITY,
    ) as emu:
        from_emulator = _replies(emu.port)
    assert all(line.endswith(b"\n") for line in from_sketch)
    assert from_emulator == from_sketch
    assert from_sketch[18] == bp.encode_error(19, bp.ErrorCode.CHECKSUM)
    assert from_sketch[24] == bp.encode_error(0, bp.ErrorCode.OVERFLOW)


def test_driver_runs_the_sketch(firmware):
    with SerialBoard.open(firmware, reply_timeout=REPLY, port_lister=list) as b:
        assert b.identity == FW_IDENTITY
        assert b.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}
        start = time.monotonic()
        b.set_friction(Finger.RIGHT, Friction.LOW)
        assert time.monotonic() - start >= 0.045
        assert b.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.LOW}
        b.command_separation(0.03)  # 1 s of travel at the sketch's 20 mm/s
        sep, rate = b.read_separation()
        assert 0.03 <= sep <= 0.05 and rate == pytest.approx(-0.02)
        deadline = time.monotonic() + 10.0
        while b.read_separation() != pytest.approx((0.03, 0.0)) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert b.read_separation() == pytest.approx((0.03, 0.0))
        with pytest.raises(SafetyLimitError):
            b.command_separation(0.1)
        # (No assertion on error_counts: the READY banner can be cut in half by the
        # input flush of open(), and a starved sketch process can miss a reply
        # deadline on a loaded machine; both are retried.)


def test_importing_the_board_modules_loads_no_serial_or_cv2():
    code = (
        "import sys, ihmkit, ihmkit.hw.board, ihmkit.hw.board_emulator, "
        "ihmkit.hw.board_protocol, ihmkit.hw.camera; "
        "print(sorted({'serial', 'cv2'} & set(sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == "[]"


def test_board_check_example_runs_on_the_emulator(capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("board_check", FIRMWARE / "board_check.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--emulate", "--gripper", "--switch-time", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "board: ihmkit_board 1.0.0" in out
    assert "surfaces: left high, right high" in out
