"""The example scripts, run as a user would (simulated, and on emulated hardware)."""

import importlib.util
import math
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ihmkit.hw.safety import read_run_log

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name, monkeypatch):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)
    spec.loader.exec_module(module)
    return module


def test_vf_hand_check_needs_its_ports_for_a_real_run(monkeypatch, capsys):
    module = load("vf_hand_check", monkeypatch)
    with pytest.raises(SystemExit):
        module.main(["--real", "--servo-port", "/dev/null"])
    assert "--real needs --board-port, --camera, --intrinsics" in capsys.readouterr().err


def ticks(deg):
    """XM430 ticks of a joint angle, deg (centre tick 2048 = 0 rad, no offset)."""
    return int(round(2048 + math.radians(deg) / (2 * math.pi) * 4096))


@dataclass
class HandRig:
    """What ``vf_hand_check --real`` is pointed at: emulators and files a user would bring."""

    tmp: Path
    video: Path
    intrinsics: Path
    extrinsics: Path
    marker_size: float

    def argv(self, servos, board, log, *extra, camera=None):
        return [
            "--real", "--servo-port", servos.port, "--board-port", board.port,
            "--camera", str(camera or self.video), "--intrinsics", str(self.intrinsics),
            "--camera-to-hand", str(self.extrinsics), "--marker-size", str(self.marker_size),
            "--marker-id", "7", "--log", str(log), *extra,
        ]  # fmt: skip


@pytest.fixture
def hand_rig(tmp_path, request):
    """A recorded camera video (``frames`` of them at 30 fps, by indirect
    parametrisation; 600 by default), its calibration and the camera's extrinsics."""
    pytest.importorskip("cv2")
    pytest.importorskip("serial")
    from .hw.test_camera import MARKER, write_camera_files

    frames = getattr(request, "param", 600)
    hand_to_object = np.eye(4)
    hand_to_object[:3, 3] = [0.03, 0.09, 0.0]
    video, intrinsics, extrinsics = write_camera_files(tmp_path, hand_to_object, frames)
    return HandRig(tmp_path, video, intrinsics, extrinsics, MARKER)


def emulated_hand(left_deg=110.0, right_deg=70.0):
    from ihmkit.hw.board import BoardEmulator
    from ihmkit.hw.dynamixel.emulator import DxlEmulator

    servos = DxlEmulator(
        {20: "XM430-W350", 21: "XM430-W350"},
        positions={20: ticks(left_deg), 21: ticks(right_deg)},
    )
    return servos, BoardEmulator(switch_time=0.01)


def fault_lines(out):
    return [line for line in out.splitlines() if line.startswith("outcome      FAULT")]


def test_vf_hand_check_on_emulated_hardware(hand_rig, monkeypatch, capsys):
    """--real with the real drivers: DynamixelBus + dynamixel-sdk against the servo
    emulator, SerialBoard against the board emulator, ArucoPoseSource on a video."""
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    servos, board = emulated_hand()
    with servos, board:
        argv = hand_rig.argv(servos, board, log, "--duration", "0.5", "--max-pose-age", "1.0")
        rc = module.main(argv)  # camera thread and emulators share 2 cores in CI
    out = capsys.readouterr().out
    assert rc == 0, out
    records = read_run_log(log, strict=True)
    assert records[-1]["outcome"] == "ok"
    ticks_logged = [r for r in records if r["event"] == "tick"]
    assert len(ticks_logged) > 10
    pose = ticks_logged[-1]["pose"]
    assert math.hypot(pose["x"] - 0.03, pose["y"] - 0.09) < 2e-3  # through JPEG frames
    # the fingers followed the loop's goals through the real SDK and the emulator
    last = ticks_logged[-1]
    assert abs(last["positions"]["left"] - math.radians(110)) < math.radians(10)
    assert out.splitlines()[-1] == "safe state   hold reached for left, right"


@pytest.mark.parametrize("hand_rig", [150], indirect=True)
def test_a_150_frame_video_runs_a_4_s_loop_without_going_stale(hand_rig, monkeypatch, capsys):
    """150 frames at 30 fps are 5 s of camera: played at its rate, the video outlasts a
    4 s loop (read as fast as it decodes, it was used up in half a second)."""
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    servos, board = emulated_hand()
    with servos, board:
        # 0.5 s of pose age: slack for 2 shared CI cores, far below the 3.5 s by which
        # a video decoded at once would have gone stale.
        rc = module.main(
            hand_rig.argv(servos, board, log, "--duration", "4", "--max-pose-age", "0.5")
        )
    out = capsys.readouterr().out
    assert rc == 0, out
    records = read_run_log(log, strict=True)
    assert records[-1]["outcome"] == "ok"
    ticks_logged = [r for r in records if r["event"] == "tick"]
    assert ticks_logged[-1]["t"] - ticks_logged[0]["t"] > 3.9


def test_a_missing_servo_port_is_one_line_and_a_log(hand_rig, monkeypatch, capsys):
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    argv = hand_rig.argv(
        SimpleNamespace(port="/dev/ihmkit-no-servos"), SimpleNamespace(port="/dev/x"), log
    )
    assert module.main(argv) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    (line,) = fault_lines(captured.out)
    assert "servo bus on /dev/ihmkit-no-servos" in line and "DisconnectedError" in line
    records = read_run_log(log, strict=True)
    failed = [r for r in records if r["event"] == "setup_failed"]
    assert failed and failed[0]["step"] == "servo bus on /dev/ihmkit-no-servos"
    assert failed[0]["error"]["type"] == "DisconnectedError"
    # the run ends with the setup's error, which names the step and its cause
    assert records[-1]["event"] == "end" and records[-1]["error_type"] == "SetupError"
    assert "DisconnectedError" in records[-1]["message"]
    assert captured.out.splitlines()[-1] == "safe state   no torque was enabled"


def test_a_camera_file_that_cannot_be_opened_is_one_line(hand_rig, monkeypatch, capsys):
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    junk = hand_rig.tmp / "camera.mp4"
    junk.write_bytes(b"not a video at all")
    servos, board = emulated_hand()
    with servos, board:
        assert module.main(hand_rig.argv(servos, board, log, camera=junk)) == 1
        # the bus and the board opened before the camera are closed again
        assert servos.register(20, "torque_enable") == 0
        from ihmkit.hw.board import SerialBoard

        with SerialBoard.open(board.port, port_lister=list) as again:  # not left locked
            again.ping()
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    (line,) = fault_lines(captured.out)
    assert "camera" in line and str(junk) in line
    records = read_run_log(log, strict=True)
    assert records[-1]["outcome"] == "error"


def test_a_servo_outside_its_limits_is_refused(hand_rig, monkeypatch, capsys):
    """Found at 0 deg with limits 80-140 deg: refused before torque, nothing commanded."""
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    servos, board = emulated_hand(left_deg=0.0)
    with servos, board:
        goal_before = servos.register(20, "goal_position")
        assert module.main(hand_rig.argv(servos, board, log, "--duration", "1")) == 1
        assert servos.register(20, "torque_enable") == 0
        assert servos.register(21, "torque_enable") == 0
        assert servos.register(20, "goal_position") == goal_before
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    (line,) = fault_lines(captured.out)
    assert "left" in line and "limit" in line
    assert not [r for r in read_run_log(log, strict=True) if r["event"] == "tick"]


def test_the_first_command_never_jumps_faster_than_the_set_speed(hand_rig, monkeypatch, capsys):
    """The left finger starts 20 deg from the loop's first goal, inside its limits."""
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    servos, board = emulated_hand(left_deg=90.0)
    max_speed = 0.5  # rad/s
    with servos, board:
        argv = hand_rig.argv(
            servos, board, log, "--duration", "0.3", "--max-pose-age", "1.0",
            "--max-speed", str(max_speed),
        )  # fmt: skip
        assert module.main(argv) == 0, capsys.readouterr().out
    ticks_logged = [r for r in read_run_log(log, strict=True) if r["event"] == "tick"]
    step = max_speed / module.RATE_HZ
    first = ticks_logged[0]
    assert abs(first["goals"]["left"] - first["positions"]["left"]) <= step + 1e-9
    for a, b in zip(ticks_logged, ticks_logged[1:], strict=False):
        assert abs(b["goals"]["left"] - a["goals"]["left"]) <= step + 1e-9
    # 30 ticks of 5 mrad: 8.6 deg of the 20, still on its way at the speed limit
    assert ticks_logged[-1]["goals"]["left"] < math.radians(100)


def test_a_vanished_servo_port_says_the_end_policy_failed(hand_rig, monkeypatch, capsys):
    module = load("vf_hand_check", monkeypatch)
    log = hand_rig.tmp / "run.jsonl"
    servos, board = emulated_hand()
    with servos, board:
        timer = threading.Timer(0.5, servos.disconnect)
        timer.start()
        try:
            argv = hand_rig.argv(servos, board, log, "--duration", "5", "--max-pose-age", "1.0")
            assert module.main(argv) == 1
        finally:
            timer.join()
    lines = capsys.readouterr().out.splitlines()
    (line,) = fault_lines("\n".join(lines))
    assert "DisconnectedError" in line
    assert lines[-1].startswith("safe state   NOT REACHED (hold) for left")
    assert "right" in lines[-1]
    records = read_run_log(log, strict=True)
    assert records[-1]["outcome"] == "error"
    assert [r for r in records if r["event"] == "safe_state"][0]["failures"]


def test_calibration_file_is_loaded(hand_rig, monkeypatch, capsys):
    from ihmkit.hw.dynamixel.calibration import Calibration, MotorCalibration, save_calibration

    def entry(name, dxl_id, centre, offset):
        limits = (math.radians(centre - 40), math.radians(centre + 40))
        return MotorCalibration(name, dxl_id, "XM430-W350", offset, 1, limits)

    module = load("vf_hand_check", monkeypatch)
    path = hand_rig.tmp / "hand.json"
    save_calibration(
        path, Calibration(None, (entry("left", 20, 110, -0.2), entry("right", 21, 70, 0.0)))
    )
    log = hand_rig.tmp / "run.jsonl"
    servos, board = emulated_hand()
    with servos, board:
        argv = hand_rig.argv(
            servos, board, log, "--duration", "0.2", "--max-pose-age", "1.0",
            "--calibration", str(path),
        )  # fmt: skip
        assert module.main(argv) == 0, capsys.readouterr().out
    first = [r for r in read_run_log(log, strict=True) if r["event"] == "tick"][0]
    # the file's offset moved the left finger's reading by -0.2 rad
    assert first["positions"]["left"] == pytest.approx(math.radians(110) - 0.2, abs=0.01)
    assert first["positions"]["right"] == pytest.approx(math.radians(70), abs=0.01)

    other = Calibration("FT0THER1", (entry("left", 20, 110, 0.0), entry("right", 21, 70, 0.0)))
    save_calibration(path, other)
    servos, board = emulated_hand()
    with servos, board:
        assert module.main(hand_rig.argv(servos, board, log, "--calibration", str(path))) == 1
    (line,) = fault_lines(capsys.readouterr().out)
    assert "FT0THER1" in line


def test_board_check_example_runs_on_the_emulator(capsys):
    pytest.importorskip("serial")
    spec = importlib.util.spec_from_file_location(
        "board_check", EXAMPLES / "firmware" / "board_check.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--emulate", "--gripper", "--switch-time", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "board: ihmkit_board 1.0.0" in out
    assert "surfaces: left high, right high" in out


def test_vf_hand_simulated(tmp_path, monkeypatch, capsys):
    module = load("vf_hand", monkeypatch)
    log = tmp_path / "vf.jsonl"
    rc = module.main(["--method", "servo", "--goal", "0.11,0.1,-90", "--log", str(log)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "outcome      reached" in out and "true error" in out
    records = read_run_log(log, strict=True)
    assert records[-1]["event"] == "result" and records[-1]["reason"] == "reached"


def test_vf_hand_needs_its_ports_for_a_real_run(monkeypatch, capsys):
    module = load("vf_hand", monkeypatch)
    with pytest.raises(SystemExit):
        module.main(["--real", "--camera", "0"])
    assert "--real needs --servo-port, --board-port, --intrinsics" in capsys.readouterr().err


def test_vf_hand_on_emulated_hardware(tmp_path, monkeypatch, capsys):
    """--real with the real drivers against the servo and board emulators and a rendered
    camera. The object in the video does not move and no object stops the emulated
    finger that pushes in current mode, so the run cannot reach its goal: it commands
    the emulated servos and surfaces until its measurements say the grasp is gone (or
    the timeout), and ends safely with the log complete."""
    pytest.importorskip("cv2")
    from ihmkit.experiments import object_from_spec
    from ihmkit.hw.board.emulator import BoardEmulator
    from ihmkit.hw.dynamixel.emulator import DxlEmulator
    from ihmkit.kinematics import VFGrasp, VFHand
    from ihmkit.state import FingerSpaceState

    from .hw.test_camera import MARKER, object_to_marker, write_camera_files

    grasp = VFGrasp(VFHand(), object_from_spec("square:0.025"))
    start = FingerSpaceState(0.095, 0.095, 0)
    pose = grasp.pose(start)
    tl, tr = grasp.finger_angles(start)
    hand_to_marker = np.eye(4)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    hand_to_marker[:2, :2] = [[c, -s], [s, c]]
    hand_to_marker[:2, 3] = [pose.x, pose.y]
    hand_to_object = hand_to_marker @ np.linalg.inv(object_to_marker(7))
    video, calibration, extrinsics = write_camera_files(tmp_path, hand_to_object, 900)

    def ticks(rad):
        return int(round(2048 + rad / (2 * math.pi) * 4096))

    module = load("vf_hand", monkeypatch)
    log = tmp_path / "run.jsonl"
    servos = DxlEmulator(
        {20: "XM430-W350", 21: "XM430-W350"}, positions={20: ticks(tl), 21: ticks(tr)}
    )
    with servos, BoardEmulator(switch_time=0.01) as board:
        argv = [
            "--real", "--servo-port", servos.port, "--board-port", board.port,
            "--camera", str(video), "--intrinsics", str(calibration),
            "--camera-to-hand", str(extrinsics), "--marker-size", str(MARKER),
            "--marker-id", "7", "--log", str(log), "--object", "square:0.025",
            "--method", "servo", "--goal", "0.11,0.085,-180", "--timeout", "2.0",
            "--max-pose-age", "1.0",  # camera thread and emulators share 2 cores in CI
        ]  # fmt: skip
        rc = module.main(argv)
    out = capsys.readouterr().out
    assert rc == 1, out  # the object in the video never moves
    records = read_run_log(log, strict=True)
    events = [r["event"] for r in records]
    assert records[-1]["event"] == "result", out
    assert records[-1]["reason"] in ("timeout", "lost_grasp"), out
    assert "safe_state" in events and "loop_end" in events and events.count("tick") > 3
    start_rec = next(r for r in records if r["event"] == "start")
    assert start_rec["state"]["face"] == 0  # the camera pose read through the real driver
    assert abs(start_rec["state"]["d_left"] - 0.095) < 0.01
    ticks_logged = [r for r in records if r["event"] == "tick"]
    assert {r["mode"] for r in ticks_logged} & {"{high, low}", "{low, high}"}
    moved = [abs(r["goal_angle"] - ticks_logged[0]["goal_angle"]) for r in ticks_logged]
    assert max(moved) > math.radians(0.5)  # goals went out to the emulated servos
