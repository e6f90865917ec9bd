"""The example scripts, run as a user would (simulated, and on emulated hardware)."""

import importlib.util
import json
import math
import sys
from pathlib import Path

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


def test_vf_hand_check_on_emulated_hardware(tmp_path, monkeypatch, capsys):
    """--real with the real drivers: DynamixelBus + dynamixel-sdk against the servo
    emulator, SerialBoard against the board emulator, ArucoPoseSource on a video."""
    cv2 = pytest.importorskip("cv2")
    from ihmkit.hw.board_emulator import BoardEmulator
    from ihmkit.hw.dxl_emulator import DxlEmulator

    from .hw.test_camera import CAMERA_TO_HAND, HEIGHT, INTRINSICS, MARKER, WIDTH, render

    hand_to_object = np.eye(4)
    hand_to_object[:3, 3] = [0.03, 0.09, 0.0]
    frame = cv2.cvtColor(render(hand_to_object, ids=(7,)), cv2.COLOR_GRAY2BGR)
    video = tmp_path / "camera.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (WIDTH, HEIGHT))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for _ in range(600):
        writer.write(frame)
    writer.release()
    calibration = tmp_path / "camera.yaml"
    INTRINSICS.save_opencv_file(str(calibration))
    extrinsics = tmp_path / "camera_to_hand.json"
    extrinsics.write_text(json.dumps(CAMERA_TO_HAND.tolist()))

    def ticks(deg):
        return int(round(2048 + math.radians(deg) / (2 * math.pi) * 4096))

    module = load("vf_hand_check", monkeypatch)
    log = tmp_path / "run.jsonl"
    servos = DxlEmulator(
        {20: "XM430-W350", 21: "XM430-W350"}, positions={20: ticks(110), 21: ticks(70)}
    )
    with servos, BoardEmulator(switch_time=0.01) as board:
        argv = [
            "--real", "--servo-port", servos.port, "--board-port", board.port,
            "--camera", str(video), "--intrinsics", str(calibration),
            "--camera-to-hand", str(extrinsics), "--marker-size", str(MARKER),
            "--marker-id", "7", "--log", str(log), "--duration", "0.5",
            "--max-pose-age", "1.0",  # camera thread and emulators share 2 cores in CI
        ]  # fmt: skip
        rc = module.main(argv)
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
    cv2 = pytest.importorskip("cv2")
    from ihmkit.experiments import object_from_spec
    from ihmkit.hw.board_emulator import BoardEmulator
    from ihmkit.hw.dxl_emulator import DxlEmulator
    from ihmkit.kinematics import VFGrasp, VFHand
    from ihmkit.state import FingerSpaceState

    from .hw.test_camera import (
        CAMERA_TO_HAND,
        HEIGHT,
        INTRINSICS,
        MARKER,
        WIDTH,
        object_to_marker,
        render,
    )  # fmt: skip

    grasp = VFGrasp(VFHand(), object_from_spec("square:0.025"))
    start = FingerSpaceState(0.095, 0.095, 0)
    pose = grasp.pose(start)
    tl, tr = grasp.finger_angles(start)
    hand_to_marker = np.eye(4)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    hand_to_marker[:2, :2] = [[c, -s], [s, c]]
    hand_to_marker[:2, 3] = [pose.x, pose.y]
    hand_to_object = hand_to_marker @ np.linalg.inv(object_to_marker(7))
    frame = cv2.cvtColor(render(hand_to_object, ids=(7,)), cv2.COLOR_GRAY2BGR)
    video = tmp_path / "camera.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (WIDTH, HEIGHT))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for _ in range(900):
        writer.write(frame)
    writer.release()
    calibration = tmp_path / "camera.yaml"
    INTRINSICS.save_opencv_file(str(calibration))
    extrinsics = tmp_path / "camera_to_hand.json"
    extrinsics.write_text(json.dumps(CAMERA_TO_HAND.tolist()))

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
