"""The firmware sketch itself, compiled for this host against a tiny Arduino shim
(examples/firmware/host_shim) and served on a pty: the driver must work with it, and
the emulator must answer every request byte for byte as the sketch does.

Building the sketch takes g++ a few seconds: these tests are marked ``slow`` (still
run by the plain ``python -m pytest``, as CI does; ``-m "not slow"`` skips them).
"""

import shutil
import subprocess
import time
from pathlib import Path

import pytest

from ihmkit.errors import SafetyLimitError
from ihmkit.hw.board import BoardEmulator, SerialBoard
from ihmkit.hw.board import protocol as bp
from ihmkit.state import Finger, Friction

from .conftest import REPLY

serial = pytest.importorskip("serial")

pytestmark = pytest.mark.slow

FIRMWARE = Path(__file__).resolve().parents[3] / "examples" / "firmware"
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
