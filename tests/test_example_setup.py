"""The setup of the four example scripts, as a user meets it: the run log opened first,
a failing step (a missing port, a calibration made for another hand, a servo outside the
file's limits, a camera that shows no marker) printed as one line naming the step, the
log complete, what was opened closed again."""

import math
from types import SimpleNamespace

import pytest

from ihmkit.hw.safety import read_run_log

from . import test_examples
from .test_examples import emulated_hand, fault_lines, load

hand_rig = test_examples.hand_rig  # the recorded video and camera files (a fixture)

NO_SERVOS = "/dev/ihmkit-no-servos"
NO_BOARD = "/dev/ihmkit-no-board"

MISSING_PORT = {
    "vf_hand_check": (
        ["--servo-port", NO_SERVOS, "--board-port", NO_BOARD, "--camera", "0",
         "--intrinsics", "unused.yaml"],
        f"servo bus on {NO_SERVOS}",
    ),
    "vf_hand": (
        ["--servo-port", NO_SERVOS, "--board-port", NO_BOARD, "--camera", "0",
         "--intrinsics", "unused.yaml"],
        f"servo bus on {NO_SERVOS}",
    ),
    "t42_servo": (
        ["--servo-port", NO_SERVOS, "--camera", "0", "--intrinsics", "unused.yaml"],
        f"servo bus on {NO_SERVOS}",
    ),
    "gravity_pivot": (
        ["--board-port", NO_BOARD, "--camera", "0", "--intrinsics", "unused.yaml"],
        f"gripper board on {NO_BOARD}",
    ),
}  # fmt: skip


def check_one_line(captured, step, error_type):
    """One FAULT line naming the step and the error type, no traceback; the line."""
    assert "Traceback" not in captured.out + captured.err
    (line,) = fault_lines(captured.out)
    assert line.startswith(f"outcome      FAULT in setup: {step} failed: {error_type}: "), line
    return line


def check_log(path, step, error_type):
    """The log ends with the failed setup: the step, its error, and an end record."""
    records = read_run_log(path, strict=True)
    (failed,) = [r for r in records if r["event"] == "setup_failed"]
    assert failed["step"] == step and failed["error"]["type"] == error_type
    assert records[-1]["event"] == "end" and records[-1]["outcome"] == "error"
    assert records[-1]["error_type"] == "SetupError" and error_type in records[-1]["message"]
    assert records[0]["event"] in ("start", "options")  # the log was opened before the setup
    return records


@pytest.mark.parametrize("name", list(MISSING_PORT))
def test_a_missing_port_is_one_line_and_a_complete_log(name, tmp_path, monkeypatch, capsys):
    pytest.importorskip("serial")
    pytest.importorskip("dynamixel_sdk")
    module = load(name, monkeypatch)
    argv, step = MISSING_PORT[name]
    log = tmp_path / "run.jsonl"
    assert module.main(["--real", *argv, "--log", str(log)]) == 1
    captured = capsys.readouterr()
    check_one_line(captured, step, "DisconnectedError")
    records = check_log(log, step, "DisconnectedError")
    assert not [r for r in records if r["event"] in ("tick", "setup")]


@pytest.mark.parametrize("name", list(MISSING_PORT))
def test_a_run_log_that_cannot_be_written_is_one_line(name, tmp_path, monkeypatch, capsys):
    module = load(name, monkeypatch)
    log = tmp_path / "no-such-dir" / "run.jsonl"
    assert module.main(["--log", str(log)]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    assert captured.out.splitlines() == [
        f"run log      {log} cannot be written: No such file or directory"
    ]


def calibration_file(path, adapter, motors, limits):
    """A calibration file: ``motors`` are (name, id, model), all with ``limits``, rad."""
    from ihmkit.hw.dynamixel.calibration import Calibration, MotorCalibration, save_calibration

    entries = tuple(MotorCalibration(n, i, m, 0.0, 1, limits) for n, i, m in motors)
    save_calibration(path, Calibration(adapter, entries))
    return path


RX_TICK = math.radians(300.0) / 1024.0
T42_MOTORS = (("left", 1, "RX-28"), ("right", 2, "RX-28"))


def t42_argv(port, log, calibration):
    return ["--real", "--servo-port", port, "--camera", "0", "--intrinsics", "unused.yaml",
            "--calibration", str(calibration), "--log", str(log)]  # fmt: skip


def test_t42_servo_loads_its_calibration_file(tmp_path, monkeypatch, capsys):
    """The file's limits are the bus's: the servos start at 0.3 rad, inside the example's
    default limits (-1, 2) rad and outside the file's (0.5, 1.5): refused, nothing torqued.
    A file made for another adapter is refused, naming it."""
    pytest.importorskip("dynamixel_sdk")
    from ihmkit.hw.dynamixel.emulator import DxlEmulator

    module = load("t42_servo", monkeypatch)
    opened = []
    monkeypatch.setattr(module, "open_camera", lambda args: opened.append(args) or (None, None))
    log = tmp_path / "t42.jsonl"
    start = 512 + round(0.3 / RX_TICK)
    tight = calibration_file(tmp_path / "t42.json", None, T42_MOTORS, (0.5, 1.5))
    with DxlEmulator({1: "RX-28", 2: "RX-28"}, protocol=1.0, positions={1: start, 2: start}) as emu:
        assert module.main(t42_argv(emu.port, log, tight)) == 1
        assert emu.register(1, "torque_enable") == emu.register(2, "torque_enable") == 0
        line = check_one_line(capsys.readouterr(), f"servo bus on {emu.port}", "SafetyLimitError")
        assert "'left'" in line and "'right'" in line and "0.5000" in line
        check_log(log, f"servo bus on {emu.port}", "SafetyLimitError")

        other = calibration_file(tmp_path / "other.json", "FT0THER1", T42_MOTORS, (-1.0, 2.0))
        assert module.main(t42_argv(emu.port, log, other)) == 1
        line = check_one_line(capsys.readouterr(), f"servo bus on {emu.port}", "ConfigurationError")
        assert "FT0THER1" in line
    assert not opened  # the camera is never opened after a failed bus


def vf_argv(rig, port, log, *extra, camera=None):
    return rig.argv(SimpleNamespace(port=port), SimpleNamespace(port=NO_BOARD), log,
                    *extra, camera=camera)  # fmt: skip


def test_vf_hand_loads_its_calibration_file(hand_rig, monkeypatch, capsys):
    """The servos start at 110 and 70 deg, inside the VF hand's finger limits and outside
    the file's (0.1, 1.5) rad for the left finger: refused before torque, the board and
    the camera never opened."""
    pytest.importorskip("dynamixel_sdk")
    module = load("vf_hand", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    motors = (("left", 20, "XM430-W350"), ("right", 21, "XM430-W350"))
    tight = calibration_file(hand_rig.tmp / "hand.json", None, motors, (0.1, 1.5))
    servos, _ = emulated_hand()
    with servos:
        argv = vf_argv(hand_rig, servos.port, log, "--calibration", str(tight))
        assert module.main(argv) == 1
        assert servos.register(20, "torque_enable") == 0
    line = check_one_line(capsys.readouterr(), f"servo bus on {servos.port}", "SafetyLimitError")
    assert "'left'" in line and "'right'" not in line  # 70 deg = 1.22 rad is inside
    records = check_log(log, f"servo bus on {servos.port}", "SafetyLimitError")
    assert records[1]["completed"] == [f"calibration file {tight}"]


def test_a_camera_that_shows_no_marker_fails_the_setup_and_closes_the_board(
    hand_rig, monkeypatch, capsys
):
    """gravity_pivot on the board emulator and a video of marker 7, told to look for
    marker 9: the first pose never comes, the setup fails after FIRST_POSE_TIMEOUT with
    one line, and the board is closed (it opens again at once)."""
    from ihmkit.hw.board import BoardEmulator, SerialBoard
    from ihmkit.hw.bundle import FIRST_POSE_TIMEOUT

    module = load("gravity_pivot", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    with BoardEmulator(initial_separation=0.035) as board:
        argv = [
            "--real", "--board-port", board.port, "--camera", str(hand_rig.video),
            "--intrinsics", str(hand_rig.intrinsics), "--camera-to-hand",
            str(hand_rig.extrinsics), "--marker-size", str(hand_rig.marker_size),
            "--marker-id", "9", "--log", str(log),
        ]  # fmt: skip
        assert module.main(argv) == 1
        with SerialBoard.open(board.port, port_lister=list) as again:
            again.ping()
    step = f"first object pose (within {FIRST_POSE_TIMEOUT:g} s)"
    line = check_one_line(capsys.readouterr(), step, "StaleFeedbackError")
    assert "no known ArUco marker" in line
    records = check_log(log, step, "StaleFeedbackError")
    failed = next(r for r in records if r["event"] == "setup_failed")
    assert failed["completed"][0] == f"gripper board on {board.port}"
    waited = records[-1]["t"] - next(r for r in records if r["event"] == "config")["t"]
    assert waited >= FIRST_POSE_TIMEOUT
