"""A gripper-only simulated hand, its latent camera, and the pivoting hand builder."""

import math

import pytest

from ihmkit.errors import ConfigurationError, GraspLostError, StaleFeedbackError
from ihmkit.hw.fakes import FakeGripper, FakePoseSource
from ihmkit.hw.interfaces import GripperBoard, PoseSource
from ihmkit.sim import (
    LatentPoseSource,
    PivotPlant,
    RigidObjectPlant,
    SimClock,
    SimulatedHand,
    pivot_hand,
)
from ihmkit.sim.plants import paper_tool
from ihmkit.state import Pose2D


def test_a_hand_can_be_a_gripper_and_a_camera_alone():
    clock = SimClock()
    grip = FakeGripper(0.05, max_rate=0.01)
    hand = SimulatedHand(
        None,
        clock=clock,
        gripper=grip,
        plant=RigidObjectPlant(lambda a: Pose2D(0.0, 0.0, a.separation * 10.0)),
        pose_source=FakePoseSource(clock),
    )
    grip.command_separation(0.045)
    hand.step(0.25)
    state = hand.hand_state()
    assert state.names == ("gripper",)
    assert state.positions[0] == pytest.approx(0.0475)
    assert state.velocities[0] == pytest.approx(-0.01)
    assert state.object_pose.theta == pytest.approx(0.475, abs=0.01)  # last 30 fps frame
    assert hand.actuators().positions == {}
    hand.close()


def test_a_hand_needs_servos_or_a_gripper():
    with pytest.raises(ConfigurationError, match="servos .* or a gripper"):
        SimulatedHand(None)


def test_a_plant_cannot_push_servos_a_gripper_hand_lacks():
    class Pushy:
        object_pose = Pose2D(0, 0, 0)

        def step(self, dt, actuators):
            return {"left": 1.0}

    with pytest.raises(ConfigurationError, match="without servos"):
        SimulatedHand(None, gripper=FakeGripper(), plant=Pushy())


def test_latent_camera_delivers_frames_late_stamped_on_arrival():
    clock = SimClock()
    cam = LatentPoseSource(clock, latency=0.05)
    cam.push(Pose2D(0, 0, 1.0))
    clock.advance(0.03)
    cam.push(Pose2D(0, 0, 2.0))
    with pytest.raises(Exception, match="no pose"):
        cam.latest()
    clock.advance(0.03)  # t = 0.06: the first frame (exposed at 0) has arrived
    got = cam.latest()
    assert got.pose.theta == 1.0 and got.stamp == pytest.approx(0.05)
    clock.advance(0.03)
    assert cam.latest().pose.theta == 2.0


def test_latent_camera_can_keep_the_exposure_stamp():
    clock = SimClock()
    cam = LatentPoseSource(clock, latency=0.05, stamp="exposure")
    clock.advance(0.01)
    cam.push(Pose2D(0, 0, 1.0))
    clock.advance(0.03)
    with pytest.raises(Exception, match="no pose"):
        cam.latest()  # still in flight at t = 0.04
    clock.advance(0.03)  # t = 0.07: arrived, stamped at its exposure
    got = cam.latest()
    assert got.pose.theta == 1.0 and got.stamp == pytest.approx(0.01)
    with pytest.raises(ConfigurationError, match="stamp"):
        LatentPoseSource(clock, stamp="midway")


def test_pivot_hand_measures_the_tool_through_its_devices():
    hand = pivot_hand(seed=3, latency=0.0, angle_noise=0.0)
    assert hand.bus is None
    assert isinstance(hand.gripper, GripperBoard) and isinstance(hand.pose_source, PoseSource)
    assert isinstance(hand.plant, PivotPlant)
    hand.step(0.1)
    assert hand.pose_source.latest().pose.theta == pytest.approx(math.radians(45.0))
    assert hand.plant.stuck  # clamped at 40 mm


def test_pivot_hand_reports_a_drop_from_the_step():
    plant = PivotPlant(paper_tool("tool1"), 0.3)
    hand = pivot_hand(plant)
    hand.gripper.command_separation(0.060)
    with pytest.raises(GraspLostError, match="slipped out"):
        hand.step(1.0)
    assert plant.dropped is not None
    assert hand.on_grasp_lost == "raise"  # the default


def test_pivot_hand_observes_a_drop_and_its_camera_goes_stale():
    plant = PivotPlant(paper_tool("tool1"), 0.3)
    hand = pivot_hand(plant, on_grasp_lost="observe", latency=0.05)
    assert hand.on_grasp_lost == "observe"
    hand.gripper.command_separation(0.060)
    hand.step(1.0)  # nothing raised: the drop is recorded
    assert plant.dropped is not None and "slipped out" in str(hand.lost)
    assert plant.dropped == str(hand.lost)
    hand.step(0.1)  # frames exposed before the drop have arrived by now
    last = hand.pose_source.latest().stamp
    hand.step(0.5)
    assert hand.pose_source.latest().stamp == last  # no frame of the tool since
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest(max_age=0.3)
    # the gripper still moves: only the tool is gone
    hand.gripper.command_separation(0.050)
    hand.step(1.0)
    assert hand.gripper.read_separation()[0] == pytest.approx(0.050)


def test_pivot_hand_rejects_an_unknown_loss_policy():
    with pytest.raises(ConfigurationError, match="on_grasp_lost"):
        pivot_hand(on_grasp_lost="ignore")


@pytest.mark.parametrize("seed", ["x", 1.5, -1])
def test_a_bad_seed_is_a_configuration_error(seed):
    with pytest.raises(ConfigurationError, match="seed must be None, an int >= 0"):
        pivot_hand(seed=seed)
    with pytest.raises(ConfigurationError, match="seed must be None, an int >= 0"):
        LatentPoseSource(SimClock(), latency=0.01, seed=seed)


def test_a_seed_gives_the_same_camera_noise():
    def angles(seed):
        hand = pivot_hand(seed=seed)
        out = []
        for _ in range(5):
            hand.step(1.0 / 30.0)
            out.append(hand.pose_source.latest().pose.theta)
        return out

    assert angles(3) == angles(3)
    assert angles(3) != angles(4)
