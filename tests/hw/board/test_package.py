"""The board package: its public names, the old module paths, what importing it costs."""

import subprocess
import sys


def test_old_import_paths_are_the_new_modules():
    import ihmkit.hw.board_emulator as old_emulator
    import ihmkit.hw.board_protocol as old_protocol
    from ihmkit import hw
    from ihmkit.hw import board
    from ihmkit.hw.board import emulator, protocol

    assert old_protocol is protocol
    assert old_emulator is emulator
    assert hw.SerialBoard is board.SerialBoard
    assert hw.BoardEmulator is emulator.BoardEmulator is board.BoardEmulator
    assert hw.BoardOptions is board.BoardOptions
    from ihmkit.hw.board import DEFAULT_BAUDRATE, WRITE_TIMEOUT, open_serial_port  # noqa: F401
    from ihmkit.hw.board_emulator import DEFAULT_IDENTITY
    from ihmkit.hw.board_protocol import crc8

    assert DEFAULT_IDENTITY is emulator.DEFAULT_IDENTITY and crc8(b"123456789") == 0xF4
    assert set(board.__all__) <= set(dir(board))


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


def test_the_driver_does_not_load_the_emulator():
    code = (
        "import sys; from ihmkit.hw.board import SerialBoard; "
        "print('ihmkit.hw.board.emulator' in sys.modules, 'tty' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.split() == ["False", "False"]
