import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, GraspLostError, StaleFeedbackError
from ihmkit.hw.fakes import FakeMotor, FakeServoBus
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.servo import PAPER_CAMERA
from ihmkit.sim import SimClock, T42Camera, t42_hand, t42_pinch_angle
from ihmkit.state import Pose2D


def test_camera_delivers_each_frame_one_frame_late():
    clock = SimClock()
    cam = T42Camera(clock, PAPER_CAMERA, pixel_noise=0.0, angle_noise=0.0)
    first = Pose2D(0.018, 0.075, 0.0)
    cam.push(first, stamp=0.0)
    with pytest.raises(StaleFeedbackError):
        cam.latest()
    clock.advance(1 / 30)
    cam.push(Pose2D(0.019, 0.075, 0.1), stamp=1 / 30)
    got = cam.latest()
    assert got.stamp == 0.0
    np.testing.assert_allclose(got.pose.as_array(), first.as_array(), atol=1e-12)


def test_camera_noise_is_in_pixels(rng):
    clock = SimClock()
    cam = T42Camera(clock, PAPER_CAMERA, pixel_noise=0.5, angle_noise=0.01, seed=5)
    pose = Pose2D(0.018, 0.075, 0.2)
    feats = []
    for k in range(2000):
        cam.push(pose, stamp=k / 30)
        if k:
            feats.append(PAPER_CAMERA.features(cam.latest().pose))
    err = np.array(feats) - PAPER_CAMERA.features(pose)
    np.testing.assert_allclose(err.std(axis=0), [0.5, 0.5, 0.01], rtol=0.08)
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=0.05)


def test_camera_sees_nothing_outside_the_image_or_when_invisible():
    clock = SimClock()
    shown = {"on": True}
    cam = T42Camera(clock, latency_frames=0, pixel_noise=0.0, visible=lambda: shown["on"])
    cam.push(Pose2D(0.5, 0.075, 0.0), stamp=0.0)  # far outside the image
    with pytest.raises(StaleFeedbackError):
        cam.latest()
    shown["on"] = False
    cam.push(Pose2D(0.018, 0.075, 0.0), stamp=0.0)
    with pytest.raises(StaleFeedbackError):
        cam.latest()


def test_rx_servos_have_no_current_mode():
    bus = FakeServoBus([FakeMotor("a", 1, modes=(OperatingMode.POSITION,))])
    assert bus.true_state("a")["mode"] is OperatingMode.POSITION
    with pytest.raises(ConfigurationError, match="no current_based_position mode"):
        bus.set_operating_mode("a", OperatingMode.CURRENT_BASED_POSITION)
    with pytest.raises(ConfigurationError, match="without current control"):
        bus.write_goal_currents({"a": 0.1})
    bus.set_operating_mode("a", OperatingMode.POSITION)


def test_t42_hand_runs_and_loses_a_prism_at_the_side():
    hand = t42_hand("prism-2x4cm", seed=2)
    q = hand.bus.read_positions()
    assert q["left"] == pytest.approx(t42_pinch_angle("prism-2x4cm"))
    hand.bus.set_torque(True)
    hand.step(0.2)
    start = hand.pose_source.latest().pose
    assert abs(start.x - hand.true_pose.x) < 1e-3
    with pytest.raises(GraspLostError, match="prism"):
        for k in range(1, 200):
            d = 0.004 * k
            hand.bus.write_goal_positions({"left": q["left"] + d, "right": q["right"] - d})
            hand.step(1 / 30)
    # the camera no longer sees the object: the pose goes stale
    hand.step(0.5)
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest(max_age=0.2)
    assert hand.on_grasp_lost == "raise"  # the default


def _lose_the_prism(hand, q, steps=200):
    """Open the fingers apart until the hand records a loss; returns the steps taken."""
    for k in range(1, steps):
        d = 0.004 * k
        hand.bus.write_goal_positions({"left": q["left"] + d, "right": q["right"] - d})
        hand.step(1 / 30)
        if hand.lost is not None:
            return k
    raise AssertionError("the prism was never lost")


@pytest.mark.parametrize("own_plant", [False, True])
def test_t42_hand_observes_a_lost_prism_and_its_camera_goes_stale(own_plant):
    """In observe mode nothing is raised; the camera sees no object after the loss, both
    with the T42 plant and with a plant the camera cannot ask (``own_plant``)."""
    from ihmkit.sim.plants import T42Plant

    class Opaque:  # a T42 plant behind an interface the camera does not know
        def __init__(self):
            self.inner = T42Plant("prism-2x4cm", seed=2)

        @property
        def object_pose(self):
            return self.inner.object_pose

        def step(self, dt, actuators):
            return self.inner.step(dt, actuators)

    plant = Opaque() if own_plant else None
    hand = t42_hand("prism-2x4cm", seed=2, on_grasp_lost="observe", plant=plant)
    assert hand.on_grasp_lost == "observe"
    q = hand.bus.read_positions()
    hand.bus.set_torque(True)
    hand.step(0.2)
    seen = hand.pose_source.frames_seen
    assert seen > 0
    _lose_the_prism(hand, q)
    assert "prism" in str(hand.lost)
    at_loss = hand.pose_source.frames_seen
    assert at_loss > seen
    assert not hand.pose_source.visible()
    hand.step(0.5)
    assert hand.pose_source.frames_seen == at_loss  # no frame captured since
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest(max_age=0.2)
    # the fingers move freely to their goals
    goal = {"left": q["left"] + 1.0, "right": q["right"] - 1.0}
    hand.bus.write_goal_positions(goal)
    hand.step(1.0)
    for name, value in hand.bus.read_positions().items():
        assert value == pytest.approx(goal[name], abs=1e-3)


def test_pinch_angle_gives_the_squeeze():
    from ihmkit.sim import ActuatorState
    from ihmkit.sim.plants import T42Plant

    q = t42_pinch_angle("cylinder-4cm", 0.5)
    plant = T42Plant("cylinder-4cm", creep=0.0, servo_resolution=0.0, mismatch=0.0)
    plant.step(0.0, ActuatorState(0.0, {"left": q, "right": q}, {}, {}, {}))
    assert plant.contact_forces[0] == pytest.approx(0.5, abs=1e-4)
    with pytest.raises(ConfigurationError, match="no servo angle"):
        t42_pinch_angle("cylinder-2cm", 5.0)
    assert math.isfinite(q)


@pytest.mark.parametrize("seed", ["x", 1.5, -1])
def test_a_bad_seed_is_a_configuration_error(seed):
    with pytest.raises(ConfigurationError, match="seed must be an int"):
        t42_hand("cylinder-3cm", seed=seed)
    with pytest.raises(ConfigurationError, match="seed must be None, an int >= 0"):
        T42Camera(SimClock(), PAPER_CAMERA, seed=seed)
