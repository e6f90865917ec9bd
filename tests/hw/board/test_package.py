"""The board package: its public names, what importing it costs.

The deprecated old module paths are tested in ``tests/hw/test_old_paths.py``.
"""

import subprocess
import sys


def test_the_facade_and_the_package_give_the_same_objects():
    from ihmkit import hw
    from ihmkit.hw import board
    from ihmkit.hw.board import emulator

    assert hw.SerialBoard is board.SerialBoard
    assert hw.BoardEmulator is emulator.BoardEmulator is board.BoardEmulator
    assert hw.BoardOptions is board.BoardOptions
    from ihmkit.hw.board import DEFAULT_BAUDRATE, WRITE_TIMEOUT, open_serial_port  # noqa: F401
    from ihmkit.hw.board.emulator import DEFAULT_IDENTITY
    from ihmkit.hw.board.protocol import crc8

    assert DEFAULT_IDENTITY is emulator.DEFAULT_IDENTITY and crc8(b"123456789") == 0xF4
    assert set(board.__all__) <= set(dir(board))


def test_importing_the_board_modules_loads_no_serial_or_cv2():
    code = (
        "import sys, ihmkit, ihmkit.hw.board, ihmkit.hw.board.emulator, "
        "ihmkit.hw.board.protocol, ihmkit.hw.camera; "
        "print(sorted({'serial', 'cv2'} & set(sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == "[]"


def test_the_driver_does_not_load_the_emulator():
    code = (
        "import sys; from ihmkit.hw.board import SerialBoard; "
        "print('ihmkit.hw.board.emulator' in sys.modules, 'tty' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.split() == ["False", "False"]
