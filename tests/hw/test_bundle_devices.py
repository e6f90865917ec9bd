"""HandDevices (the bundle, its closing order, taking a simulated hand's parts) and
wait_for_pose (the one wait for a camera's first fresh pose)."""

import pytest

from ihmkit.errors import CommTimeoutError, ConfigurationError, StaleFeedbackError
from ihmkit.hw.bundle import (
    DEVICE_KEYS,
    FIRST_POSE_TIMEOUT,
    HandDevices,
    wait_for_pose,
)
from ihmkit.hw.fakes import FakeFrictionBoard, FakeGripper, FakeMotor, FakePoseSource, FakeServoBus
from ihmkit.hw.interfaces import StampedPose
from ihmkit.sim import SimClock, SimulatedHand
from ihmkit.state import Pose2D


def recording(device, name, closed, fail=None):
    """``device`` whose close() appends ``name`` to ``closed`` (then raises ``fail``)."""
    close = device.close

    def recorded_close():
        closed.append(name)
        close()
        if fail is not None:
            raise fail

    device.close = recorded_close
    return device


def parts(closed, fail=None):
    clock = SimClock()
    fail = fail or {}
    devices = {
        "bus": FakeServoBus([FakeMotor("left", 1)]),
        "friction_board": FakeFrictionBoard(clock.sleep),
        "gripper": FakeGripper(),
        "pose_source": FakePoseSource(clock),
    }
    out = {k: recording(d, k, closed, fail.get(k)) for k, d in devices.items()}
    return {**out, "clock": clock, "sleep": clock.sleep}


def test_close_goes_camera_first_servos_last():
    closed = []
    HandDevices(**parts(closed)).close()
    assert closed == ["pose_source", "gripper", "friction_board", "bus"]


def test_the_context_manager_closes_on_an_error_and_keeps_the_error():
    closed = []
    with pytest.raises(KeyError, match="inside"), HandDevices(**parts(closed)):
        raise KeyError("inside")
    assert closed == ["pose_source", "gripper", "friction_board", "bus"]


def test_every_device_is_closed_when_one_close_fails():
    closed = []
    fail = {"gripper": CommTimeoutError("gripper gone"), "bus": OSError("bus gone")}
    hand = HandDevices(**parts(closed, fail))
    with pytest.raises(CommTimeoutError, match="gripper gone") as info:
        hand.close()
    assert closed == ["pose_source", "gripper", "friction_board", "bus"]
    assert any("bus gone" in note for note in info.value.__notes__)


def test_a_close_failure_after_an_error_becomes_a_note_of_that_error():
    closed = []
    hand = HandDevices(**parts(closed, {"bus": OSError("bus gone")}))
    with pytest.raises(ValueError, match="the run") as info, hand:
        raise ValueError("the run")
    assert closed[-1] == "bus"
    assert any("bus gone" in note for note in info.value.__notes__)


class BothBoards:
    """One board with friction surfaces and a gripper (as one SerialBoard can be)."""

    def __init__(self, closed):
        self.closed = closed

    def set_friction(self, finger, friction): ...

    def read_friction(self): ...

    def command_separation(self, separation): ...

    def read_separation(self): ...

    def close(self):
        self.closed.append("board")


def test_a_board_that_is_both_friction_board_and_gripper_is_closed_once():
    closed = []
    board, source = BothBoards(closed), parts(closed)["pose_source"]
    hand = HandDevices(friction_board=board, gripper=board, pose_source=source)
    hand.close()
    assert closed == ["pose_source", "board"]
    assert hand.devices() == (board, source)


def test_devices_are_checked_against_their_protocols():
    clock = SimClock()
    with pytest.raises(ConfigurationError, match=r"bus must be a ServoBus, got FakePoseSource"):
        HandDevices(bus=FakePoseSource(clock))
    with pytest.raises(ConfigurationError, match="pose_source must be a PoseSource.*latest"):
        HandDevices(pose_source=FakeGripper())
    with pytest.raises(ConfigurationError, match="at least one device"):
        HandDevices()
    with pytest.raises(ConfigurationError, match="clock must be callable"):
        HandDevices(gripper=FakeGripper(), clock=0.0)


def test_require_names_what_a_method_lacks():
    hand = HandDevices(gripper=FakeGripper())
    assert hand.require("gripper") is hand
    with pytest.raises(ConfigurationError, match="pivoting needs a pose_source"):
        hand.require("gripper", "pose_source", method="pivoting")
    with pytest.raises(ConfigurationError, match="no device fields"):
        hand.require("camera")


def test_from_hand_takes_a_simulated_hands_parts():
    sim = SimulatedHand.vf_hand(seed=1)
    hand = HandDevices.from_hand(sim)
    assert hand.parts() == (sim.bus, sim.friction_board, None, sim.pose_source)
    assert hand.clock is sim.clock and hand.sleep == sim.clock.sleep
    hand.sleep(0.25)  # the simulation's sleep advances its clock
    assert sim.clock() == pytest.approx(0.25)
    with pytest.raises(ConfigurationError, match="needs a clock"):
        HandDevices.from_hand(object())


def test_from_opened_takes_the_device_keys_and_ignores_the_rest():
    clock = SimClock()
    gripper, source = FakeGripper(), FakePoseSource(clock)
    opened = {"calibration": object(), "gripper": gripper, "pose_source": source}
    hand = HandDevices.from_opened(opened, clock=clock, sleep=clock.sleep)
    assert hand.parts() == (None, None, gripper, source)
    assert DEVICE_KEYS == ("bus", "friction_board", "gripper", "pose_source")


def test_from_opened_closes_what_it_was_handed_when_they_make_no_bundle():
    closed = []
    p = parts(closed)
    opened = {"bus": p["pose_source"], "gripper": p["gripper"]}  # a camera as the bus
    with pytest.raises(ConfigurationError, match="bus must be a ServoBus"):
        HandDevices.from_opened(opened)
    assert closed == ["gripper", "pose_source"]


def test_wait_for_pose_returns_the_first_fresh_pose_on_the_hands_clock():
    clock = SimClock()
    source = FakePoseSource(clock)
    pose = Pose2D(0.01, 0.09, 0.2)
    arrival = 0.137
    clock.subscribe(lambda t0, t1: source.push(pose) if t0 < arrival <= t1 else None)
    got = wait_for_pose(source, 0.05, clock=clock, sleep=clock.sleep, poll=0.01)
    assert isinstance(got, StampedPose) and got.pose == pose
    assert got.stamp == pytest.approx(0.14)  # the first poll after it arrived
    assert clock() == pytest.approx(0.14)


def test_wait_for_pose_gives_up_after_its_timeout_with_stale_feedback():
    clock = SimClock()
    source = FakePoseSource(clock)
    with pytest.raises(StaleFeedbackError, match=r"within 0\.5 s of waiting") as info:
        wait_for_pose(source, 0.1, clock=clock, sleep=clock.sleep, timeout=0.5, poll=0.03)
    assert isinstance(info.value.__cause__, StaleFeedbackError)
    assert clock() == pytest.approx(0.5)  # waited exactly its timeout, not a poll more


def test_a_pose_too_old_is_waited_out_like_none():
    clock = SimClock()
    source = FakePoseSource(clock)
    source.push(Pose2D(0.0, 0.1, 0.0))
    clock.advance(1.0)
    with pytest.raises(StaleFeedbackError, match=r"1\.100 s old"):
        wait_for_pose(source, 0.2, clock=clock, sleep=clock.sleep, timeout=0.1)


def test_other_errors_of_the_source_are_not_waited_out():
    clock = SimClock()
    source = FakePoseSource(clock)
    source.fail_next(1, CommTimeoutError)
    with pytest.raises(CommTimeoutError):
        wait_for_pose(source, 0.2, clock=clock, sleep=clock.sleep)
    assert clock() == 0.0


def test_hand_devices_wait_with_the_documented_timeout():
    clock = SimClock()
    hand = HandDevices(pose_source=FakePoseSource(clock), clock=clock, sleep=clock.sleep)
    with pytest.raises(StaleFeedbackError):
        hand.wait_for_pose(0.1)
    assert clock() == pytest.approx(FIRST_POSE_TIMEOUT)
    with pytest.raises(ConfigurationError, match="waiting for a pose needs a pose_source"):
        HandDevices(gripper=FakeGripper()).wait_for_pose(0.1)


@pytest.mark.parametrize(
    "kwargs", [{"max_age": -1.0}, {"timeout": -0.1}, {"poll": 0.0}], ids=["age", "timeout", "poll"]
)
def test_wait_for_pose_validates_its_arguments(kwargs):
    clock = SimClock()
    args = {"max_age": 0.1, **kwargs}
    with pytest.raises(ConfigurationError):
        wait_for_pose(FakePoseSource(clock), clock=clock, sleep=clock.sleep, **args)
