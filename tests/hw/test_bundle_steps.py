"""The setup steps built from a script's options, against the servo and board
emulators (real drivers on ptys), a rendered camera video and real files."""

import json
import math

import numpy as np
import pytest

from ihmkit.errors import (
    ConfigurationError,
    DisconnectedError,
    SafetyLimitError,
    SetupError,
    StaleFeedbackError,
)
from ihmkit.hw.bundle import (
    DEVICE_KEYS,
    FIRST_POSE_TIMEOUT,
    HandDevices,
    SetupStep,
    aruco_camera_steps,
    board_step,
    first_pose_step,
    open_devices,
    servo_bus_steps,
    simulated_hand_step,
)
from ihmkit.hw.fakes import FakePoseSource
from ihmkit.hw.safety import RunLog, read_run_log
from ihmkit.sim import SimClock, SimulatedHand
from ihmkit.state import Finger, Friction, Pose2D

XM = "XM430-W350"


def ticks(rad):
    """XM430 ticks of a joint angle (centre tick 2048 = 0 rad)."""
    return int(round(2048 + rad / (2 * math.pi) * 4096))


@pytest.fixture
def servos():
    pytest.importorskip("dynamixel_sdk")
    from ihmkit.hw.dynamixel.emulator import DxlEmulator

    with DxlEmulator({20: XM, 21: XM}, positions={20: ticks(0.3), 21: ticks(-0.2)}) as emu:
        yield emu


def motors():
    from ihmkit.hw.dynamixel.control_table import MotorConfig

    return [
        MotorConfig("left", 20, XM, position_limits=(-1.0, 1.0)),
        MotorConfig("right", 21, XM, position_limits=(-1.0, 1.0)),
    ]


def save(path, adapter, left_offset, limits=(-1.0, 1.0)):
    from ihmkit.hw.dynamixel.calibration import Calibration, MotorCalibration, save_calibration

    save_calibration(
        path,
        Calibration(
            adapter,
            (
                MotorCalibration("left", 20, XM, left_offset, 1, limits),
                MotorCalibration("right", 21, XM, 0.0, 1, limits),
            ),
        ),
    )


def test_the_servo_bus_opens_with_its_calibration_file(servos, tmp_path):
    path = tmp_path / "hand.json"
    save(path, None, left_offset=-0.2)  # a pty has no adapter serial number
    steps = servo_bus_steps(servos.port, 57600, motors(), calibration=path)
    assert [s.name for s in steps] == [f"calibration file {path}", f"servo bus on {servos.port}"]
    opened = open_devices(steps)
    with HandDevices.from_opened(opened) as hand:
        positions = hand.bus.read_positions()
    assert opened["calibration"].motors[0].offset == -0.2
    assert positions["left"] == pytest.approx(0.3 - 0.2, abs=0.002)  # the file's offset
    assert positions["right"] == pytest.approx(-0.2, abs=0.002)


def test_a_calibration_for_another_hand_fails_at_the_bus_and_names_it(servos, tmp_path):
    path = tmp_path / "other.json"
    save(path, "FT0THER1", left_offset=0.0)
    log_path = tmp_path / "run.jsonl"
    with pytest.raises(SetupError) as info, RunLog(log_path) as log:
        open_devices(servo_bus_steps(servos.port, 57600, motors(), calibration=path), log=log)
    assert info.value.step == f"servo bus on {servos.port}"
    assert isinstance(info.value.cause, ConfigurationError) and "FT0THER1" in str(info.value)
    assert info.value.completed == (f"calibration file {path}",)
    assert servos.register(20, "torque_enable") == 0
    (failed,) = [r for r in read_run_log(log_path) if r["event"] == "setup_failed"]
    assert failed["error"]["type"] == "ConfigurationError"


def test_a_missing_calibration_file_fails_before_the_port_is_opened(servos, tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(SetupError) as info:
        open_devices(servo_bus_steps(servos.port, 57600, motors(), calibration=missing))
    assert info.value.step == f"calibration file {missing}"
    assert info.value.completed == ()
    # the port was never opened: a bus opens on it at once
    with HandDevices.from_opened(open_devices(servo_bus_steps(servos.port, 57600, motors()))):
        pass


def test_a_missing_port_and_a_servo_outside_its_limits_fail_at_the_bus(servos, tmp_path):
    with pytest.raises(SetupError) as info:
        open_devices(servo_bus_steps("/dev/ihmkit-no-such-port", 57600, motors()))
    assert isinstance(info.value.cause, DisconnectedError)
    assert str(info.value).startswith("servo bus on /dev/ihmkit-no-such-port failed: ")
    path = tmp_path / "tight.json"
    save(path, None, left_offset=0.0, limits=(0.5, 1.0))  # left is at 0.3 rad
    with pytest.raises(SetupError) as info:
        open_devices(servo_bus_steps(servos.port, 57600, motors(), calibration=path))
    assert isinstance(info.value.cause, SafetyLimitError) and "'left'" in str(info.value)
    assert servos.register(20, "torque_enable") == 0


def test_board_steps_open_the_board_as_friction_board_or_gripper():
    pytest.importorskip("serial")
    from ihmkit.hw.board import BoardEmulator

    with BoardEmulator(switch_time=0.01) as emu:
        step = board_step(emu.port)
        assert step.key == "friction_board" and step.name == f"friction board on {emu.port}"
        with HandDevices.from_opened(open_devices([step])) as hand:
            hand.friction_board.set_friction(Finger.LEFT, Friction.LOW)
            assert hand.friction_board.read_friction() == {
                Finger.LEFT: Friction.LOW,
                Finger.RIGHT: Friction.HIGH,
            }
        # closed: the port can be opened again at once
        with HandDevices.from_opened(open_devices([board_step(emu.port)])):
            pass
    gripper = board_step("/dev/x", key="gripper", separation_range=(0.03, 0.04))
    assert gripper.name == "gripper board on /dev/x"
    with pytest.raises(SetupError, match="gripper board on /dev/ihmkit-none failed"):
        open_devices([board_step("/dev/ihmkit-none", key="gripper")])
    with pytest.raises(ConfigurationError, match="board key"):
        board_step("/dev/x", key="bus")


@pytest.fixture
def camera_files(tmp_path):
    """A rendered video of marker 7 at (30, 90) mm, its intrinsics and extrinsics."""
    pytest.importorskip("cv2")
    from .test_camera import MARKER, write_camera_files

    hand_to_object = np.eye(4)
    hand_to_object[:3, 3] = [0.03, 0.09, 0.0]
    video, intrinsics, extrinsics = write_camera_files(tmp_path, hand_to_object, 60)
    return video, intrinsics, extrinsics, MARKER


def test_the_camera_steps_load_the_files_open_start_and_give_the_first_pose(camera_files):
    import time

    video, intrinsics, extrinsics, marker = camera_files
    steps = aruco_camera_steps(str(video), intrinsics, marker, 7, extrinsics)
    steps.append(first_pose_step(1.0, clock=time.monotonic, sleep=time.sleep))
    assert [s.name for s in steps] == [
        f"camera files {intrinsics}, {extrinsics}",
        f"camera {str(video)!r}",
        f"camera {str(video)!r} thread",
        f"first object pose (within {FIRST_POSE_TIMEOUT:g} s)",
    ]
    opened = open_devices(steps)
    with HandDevices.from_opened(opened) as hand:
        pose = opened["first_pose"].pose
        assert math.hypot(pose.x - 0.03, pose.y - 0.09) < 2e-3
        assert hand.pose_source.setup is opened["aruco_setup"]
        assert hand.pose_source.setup.markers.keys() == {7}
    with pytest.raises(ConfigurationError, match="closed"):  # closed with the hand
        hand.pose_source.start()


def test_a_camera_that_shows_no_marker_fails_the_first_pose_step_and_is_closed(camera_files):
    video, intrinsics, extrinsics, marker = camera_files
    clock = SimClock()
    steps = aruco_camera_steps(str(video), intrinsics, marker, 9, extrinsics)  # not marker 9
    steps.append(first_pose_step(0.5, clock=clock, sleep=clock.sleep, timeout=0.3))
    with pytest.raises(SetupError) as info:
        open_devices(steps)
    assert info.value.step == "first object pose (within 0.3 s)"
    assert isinstance(info.value.cause, StaleFeedbackError)
    assert "no known ArUco marker" in str(info.value)


def test_a_bad_camera_to_hand_file_fails_the_files_step(camera_files, tmp_path):
    video, intrinsics, _, marker = camera_files
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(np.eye(3).tolist()))
    with pytest.raises(SetupError) as info:
        open_devices(aruco_camera_steps(str(video), intrinsics, marker, 7, bad))
    assert info.value.step.startswith("camera files ")
    assert isinstance(info.value.cause, ConfigurationError) and str(bad) in str(info.value)


def test_the_simulated_hand_step_keeps_its_devices_under_the_device_keys():
    clock = SimClock()
    step = simulated_hand_step("simulated hand", lambda: SimulatedHand.vf_hand(clock=clock))
    assert step.key == DEVICE_KEYS
    opened = open_devices([step, first_pose_step(0.1, clock=clock, sleep=clock.sleep)])
    hand = HandDevices.from_opened(opened, clock=clock, sleep=clock.sleep)
    assert hand.bus.motor_names == ("left", "right") and hand.gripper is None
    assert opened["first_pose"].stamp == 0.0  # the simulated camera had a frame at once


def test_the_first_pose_step_waits_on_the_clock_it_is_given():
    clock = SimClock()
    source = FakePoseSource(clock)
    clock.subscribe(lambda t0, t1: source.push(Pose2D(0, 0.1, 0)) if t1 >= 0.2 > t0 else None)
    steps = [
        SetupStep("camera", "the camera", lambda got: source),
        first_pose_step(0.1, clock=clock, sleep=clock.sleep, key="camera"),
    ]
    opened = open_devices(steps)
    assert opened["first_pose"].stamp == pytest.approx(0.2) and clock() == pytest.approx(0.2)


def test_the_shared_options_parse_into_what_the_steps_take():
    import argparse

    from ihmkit.hw.bundle import add_camera_arguments, add_vf_servo_arguments

    parser = argparse.ArgumentParser()
    add_vf_servo_arguments(parser, current_limit=0.7)
    add_camera_arguments(parser.add_argument_group("camera"), marker_size=0.015)
    args = parser.parse_args(["--servo-port", "/dev/u2d2", "--camera", "0", "--marker-id", "3"])
    assert (args.servo_port, args.servo_baud, args.left_id, args.right_id) == (
        "/dev/u2d2",
        57600,
        20,
        21,
    )
    assert args.current_limit == 0.7 and args.calibration is None and args.board_port is None
    assert (args.camera, args.intrinsics, args.camera_to_hand) == ("0", None, None)
    assert args.marker_size == 0.015 and args.marker_id == 3


def test_real_options_are_required_only_with_real_and_a_numeric_camera_is_an_index(capsys):
    import argparse

    from ihmkit.hw.bundle import add_camera_arguments, check_real_arguments

    parser = argparse.ArgumentParser()
    parser.add_argument("--real", action="store_true")
    parser.add_argument("--board-port")
    add_camera_arguments(parser, marker_size=0.02)
    needed = ("board_port", "camera", "intrinsics")
    check_real_arguments(parser, parser.parse_args([]), needed)  # simulated: nothing needed
    with pytest.raises(SystemExit):
        check_real_arguments(parser, parser.parse_args(["--real", "--camera", "0"]), needed)
    assert "--real needs --board-port, --intrinsics" in capsys.readouterr().err
    args = parser.parse_args(
        ["--real", "--board-port", "/dev/x", "--camera", "2", "--intrinsics", "c.yaml"]
    )
    check_real_arguments(parser, args, needed)
    assert args.camera == 2
