"""Simulated time, plants and the simulated hand."""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import pytest

from ihmkit.errors import (
    ConfigurationError,
    DisconnectedError,
    GraspLostError,
    StaleFeedbackError,
)
from ihmkit.hw.fakes import FakeFrictionBoard, FakeMotor, FakePoseSource, FakeServoBus
from ihmkit.hw.interfaces import FrictionBoard, OperatingMode, PoseSource, ServoBus
from ihmkit.sim import (
    ActuatorState,
    ImposedMotion,
    Plant,
    RigidObjectPlant,
    SimClock,
    SimulatedHand,
)
from ihmkit.state import Finger, Friction, FrictionMode, HandState, Pose2D


def test_vf_hand_exposes_the_hardware_interfaces():
    hand = SimulatedHand.vf_hand()
    assert isinstance(hand.bus, ServoBus)
    assert isinstance(hand.friction_board, FrictionBoard)
    assert isinstance(hand.pose_source, PoseSource)
    assert isinstance(hand.plant, Plant)
    state = hand.hand_state()
    assert isinstance(state, HandState)
    assert state.names == ("left", "right")
    np.testing.assert_allclose(state.positions, np.radians([110.0, 70.0]))
    assert state.friction == FrictionMode.ROTATE
    assert state.object_pose == hand.true_pose


def test_stepping_moves_fingers_and_object_together():
    hand = SimulatedHand.vf_hand()
    bus = hand.bus
    bus.set_torque(True)
    bus.write_goal_positions({"left": math.radians(100.0), "right": math.radians(80.0)})
    start_pose = hand.true_pose
    hand.step(1.0)
    state = hand.hand_state(max_pose_age=1.0 / 30.0 + 1e-9)
    np.testing.assert_allclose(state.positions, np.radians([100.0, 80.0]), atol=1e-6)
    assert state.time == pytest.approx(1.0)
    assert hand.true_pose != start_pose
    assert state.object_pose.distance_to(hand.true_pose) < 1e-9


def test_camera_frames_arrive_at_their_rate():
    hand = SimulatedHand.vf_hand(pose_period=0.1)
    stamps = []
    for _ in range(50):
        hand.step(0.01)
        stamps.append(hand.pose_source.latest().stamp)
    assert sorted(set(np.round(stamps, 9))) == pytest.approx(np.arange(0.0, 0.51, 0.1))


def test_friction_switch_runs_the_world_meanwhile():
    hand = SimulatedHand.vf_hand(switch_delay=0.5)
    hand.bus.set_torque(True)
    hand.bus.write_goal_positions({"left": math.radians(90.0)})
    hand.friction_board.set_friction(Finger.RIGHT, Friction.LOW)
    assert hand.clock() == pytest.approx(0.5)
    assert hand.bus.read_positions()["left"] == pytest.approx(math.radians(90.0), abs=1e-3)
    assert hand.hand_state().friction == FrictionMode.SLIDE_ON_RIGHT


def test_plant_may_block_a_finger():
    class Wall:
        object_pose = Pose2D(0.0, 0.1, 0.0)

        def step(self, dt, act):
            assert isinstance(act, ActuatorState)
            if act.positions["a"] > 0.5:
                return {"a": 0.5}
            return None

    bus = FakeServoBus([FakeMotor("a", 1)])
    hand = SimulatedHand(bus, plant=Wall())
    bus.set_torque(True)
    bus.write_goal_positions({"a": 1.0})
    hand.step(1.0)
    assert bus.read_positions()["a"] == pytest.approx(0.5)


def test_plant_may_impose_velocities_too():
    class Wall:
        object_pose = Pose2D(0.0, 0.1, 0.0)

        def step(self, dt, act):
            assert act.modes["a"] is OperatingMode.CURRENT_BASED_POSITION
            if act.positions["a"] > 0.5:
                return ImposedMotion({"a": 0.5}, {"a": 0.0})
            return ImposedMotion({})

    bus = FakeServoBus([FakeMotor("a", 1)])
    hand = SimulatedHand(bus, plant=Wall())
    bus.set_torque(True)
    bus.write_goal_positions({"a": 1.0})
    hand.step(0.3)
    assert bus.read_positions()["a"] == pytest.approx(0.5)
    assert bus.read_velocities()["a"] == 0.0  # blocked: reads zero
    free = FakeServoBus([FakeMotor("a", 1)])  # the same without the wall keeps moving
    SimulatedHand(free, plant=RigidObjectPlant(lambda act: Pose2D(0.0, 0.0, 0.0)))
    free.set_torque(True)
    free.write_goal_positions({"a": 1.0})
    free.step(0.05)
    assert free.read_velocities()["a"] > 1.0


def test_camera_latency_delivers_frames_late_stamped_at_capture():
    def pose_of(act):
        return Pose2D(act.time, 0.0, 0.0)  # the pose says when it was true

    bus = FakeServoBus([FakeMotor("a", 1)])
    clock = SimClock()
    hand = SimulatedHand(
        bus,
        clock=clock,
        plant=RigidObjectPlant(pose_of),
        pose_source=FakePoseSource(clock),
        pose_period=0.1,
        pose_latency=0.25,
    )
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest()  # the first frame is still in flight
    hand.step(0.24)
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest()
    hand.step(0.02)
    got = hand.pose_source.latest()
    assert got.stamp == pytest.approx(0.0) and got.pose.x == pytest.approx(0.0)
    hand.step(0.5)  # t = 0.76: the frame captured at 0.5 has arrived, 0.6 has not
    got = hand.pose_source.latest()
    assert got.stamp == pytest.approx(0.5) and got.pose.x == pytest.approx(0.5)
    with pytest.raises(ConfigurationError):
        SimulatedHand(FakeServoBus([FakeMotor("a", 1)]), pose_latency=-0.1)


def test_rigid_plant_twist():
    plant = RigidObjectPlant(lambda act: Pose2D(act.time * 0.1, 0.0, 0.0))

    def act(t):
        return ActuatorState(t, {}, {}, {}, {})

    plant.step(0.0, act(0.0))
    plant.step(0.5, act(0.5))
    assert plant.object_pose.x == pytest.approx(0.05)
    np.testing.assert_allclose(plant.object_twist, [0.1, 0.0, 0.0])
    with pytest.raises(ConfigurationError):
        RigidObjectPlant(lambda a: (0, 0, 0)).step(0.1, act(0.1))


def test_scheduled_fault_and_recovery():
    hand = SimulatedHand.vf_hand()
    hand.at(0.25, hand.bus.disconnect)
    hand.at(0.5, hand.bus.reconnect)
    hand.step(0.2)
    hand.hand_state()
    hand.step(0.1)
    with pytest.raises(DisconnectedError):
        hand.hand_state()
    hand.step(0.3)
    assert hand.hand_state().time == pytest.approx(0.6)  # the same objects work again


def test_stale_pose():
    hand = SimulatedHand.vf_hand()
    hand.pose_source.go_stale()
    hand.step(0.5)
    with pytest.raises(StaleFeedbackError):
        hand.hand_state(max_pose_age=0.1)
    assert hand.hand_state(max_pose_age=0.1, require_pose=False).object_pose is None


def test_assembly_is_checked():
    clock = SimClock()
    with pytest.raises(ConfigurationError, match="without a clock"):
        SimulatedHand(FakeServoBus([FakeMotor("a", 1)], clock=clock), clock=clock)
    with pytest.raises(ConfigurationError, match="plant"):
        SimulatedHand(FakeServoBus([FakeMotor("a", 1)]), pose_source=FakePoseSource(clock))
    with pytest.raises(ConfigurationError, match="SimClock"):
        SimulatedHand(
            FakeServoBus([FakeMotor("a", 1)]),
            plant=RigidObjectPlant(lambda act: Pose2D(0.0, 0.0, 0.0)),
            pose_source=FakePoseSource(clock),
        )
    with pytest.raises(ConfigurationError, match="sleep"):
        SimulatedHand(
            FakeServoBus([FakeMotor("a", 1)]), friction_board=FakeFrictionBoard(time.sleep)
        )
    with pytest.raises(ConfigurationError, match="no plant"):
        _ = SimulatedHand(FakeServoBus([FakeMotor("a", 1)])).true_pose


def _run(hand, seconds, rate=100.0):
    bus = hand.bus
    bus.set_torque(True)
    dt = 1.0 / rate
    poses = []
    for k in range(int(round(seconds * rate))):
        t = k * dt
        state = hand.hand_state(max_pose_age=0.05)
        goal = math.radians(90.0) + 0.3 * math.sin(2.0 * math.pi * 0.5 * t)
        bus.write_goal_positions({"left": goal, "right": math.pi - goal})
        poses.append(state.object_pose.as_array())
        hand.clock.sleep(dt)
    return np.array(poses)


def test_simulation_runs_much_faster_than_real_time():
    hand = SimulatedHand.vf_hand()
    t0 = time.perf_counter()
    _run(hand, 10.0)
    wall = time.perf_counter() - t0
    assert hand.clock() == pytest.approx(10.0)
    assert wall < 5.0


def test_simulation_is_deterministic_under_a_seed():
    def poses(seed):
        return _run(SimulatedHand.vf_hand(seed=seed, pose_noise=(1e-3, 1e-3, 1e-2)), 0.5)

    np.testing.assert_array_equal(poses(1), poses(1))
    assert not np.array_equal(poses(1), poses(2))


def test_example_vf_hand_check_runs(tmp_path, capsys, monkeypatch):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "examples" / "vf_hand_check.py"
    spec = importlib.util.spec_from_file_location("vf_hand_check", script)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "vf_hand_check", module)
    spec.loader.exec_module(module)
    log = tmp_path / "check.jsonl"
    assert module.main(["--log", str(log), "--duration", "2"]) == 0
    out = capsys.readouterr().out
    assert "outcome      ok" in out
    from ihmkit.hw.safety import read_run_log

    records = read_run_log(log, strict=True)
    assert records[-1]["outcome"] == "ok"
    modes = {str(r["mode"]) for r in records if r["event"] == "tick"}
    assert len(modes) == 2  # two friction modes in 2 s at 1.5 s per mode


def test_gripper_hand_steps_the_gripper_and_closes():
    from ihmkit.hw.fakes import FakeGripper

    def pose_of(act):
        return Pose2D(0.0, 0.1, act.separation * 10.0)

    grip = FakeGripper(0.05, max_rate=0.01)
    hand = SimulatedHand(
        FakeServoBus([FakeMotor("wrist", 1)]),
        gripper=grip,
        plant=RigidObjectPlant(pose_of),
    )
    grip.command_separation(0.045)
    hand.step(0.25)
    assert grip.read_separation()[0] == pytest.approx(0.0475)
    assert hand.true_pose.theta == pytest.approx(0.475)
    hand.step(0.5)
    assert grip.read_separation()[0] == pytest.approx(0.045)
    hand.close()
    hand.close()
    with pytest.raises(DisconnectedError):
        grip.read_separation()
    with pytest.raises(DisconnectedError):
        hand.hand_state()


def test_failing_scheduled_action_still_finishes_the_step():
    hand = SimulatedHand.vf_hand()

    def boom():
        raise RuntimeError("scripted")

    hand.at(0.1, boom)
    with pytest.raises(RuntimeError, match="scripted"):
        hand.step(0.5)
    assert hand.clock() == pytest.approx(0.5)
    assert hand.pose_source.latest().stamp > 0.45  # the camera kept running to 0.5 s


def test_the_hw_facade_gives_the_sim_objects():
    # the deprecated ihmkit.hw.sim module is tested in tests/hw/test_old_paths.py
    import ihmkit.hw as hw
    import ihmkit.sim as new

    assert hw.SimulatedHand is new.SimulatedHand and hw.SimClock is new.SimClock


class _DroppingPlant:
    """Holds the right finger where it is (an object in the way) until ``drop_at`` s,
    then loses the object: its step raises GraspLostError, as the VF plant's does."""

    def __init__(self, drop_at: float) -> None:
        self.drop_at, self.steps = drop_at, 0
        self.object_pose = Pose2D(0.02, 0.08, 0.0)

    def step(self, dt, actuators):
        if actuators.time > self.drop_at:
            raise GraspLostError(f"dropped at t={actuators.time:.3f} s")
        self.steps += 1
        return ImposedMotion({"right": math.radians(70.0)}, {"right": 0.0})


def _pushing_hand(on_grasp_lost=None):
    options = {} if on_grasp_lost is None else {"on_grasp_lost": on_grasp_lost}
    hand = SimulatedHand.vf_hand(_DroppingPlant(0.5), pose_latency=0.05, **options)
    bus = hand.bus
    bus.set_operating_mode("right", OperatingMode.CURRENT)
    bus.write_goal_currents({"right": 0.48})  # pushes towards the object
    bus.set_torque(True)
    return hand


def test_a_lost_grasp_raises_from_the_clock_advance_by_default():
    hand = _pushing_hand()
    hand.step(0.4)
    assert hand.lost is None
    with pytest.raises(GraspLostError, match="dropped"):
        hand.clock.sleep(0.2)  # out of a controller's own sleep
    assert isinstance(hand.lost, GraspLostError)
    steps = hand.plant.steps
    hand.step(0.5)  # the devices go on, the plant is no longer stepped
    assert hand.plant.steps == steps


def test_observe_mode_records_the_loss_and_the_hand_shows_it_only_in_its_readings():
    hand = _pushing_hand("observe")
    held = hand.bus.read_positions()["right"]
    hand.step(0.4)
    assert hand.bus.read_positions()["right"] == pytest.approx(held)  # the object holds it
    hand.clock.sleep(0.2)  # nothing raised
    assert isinstance(hand.lost, GraspLostError) and "dropped" in str(hand.lost)
    steps = hand.plant.steps
    last = hand.pose_source.latest().stamp
    assert last <= 0.5 + 1e-9  # frames in flight arrived; none captured after the loss
    hand.step(1.0)
    assert hand.plant.steps == steps  # the plant is no longer stepped
    assert hand.pose_source.latest(max_age=None).stamp == last
    with pytest.raises(StaleFeedbackError):
        hand.pose_source.latest(max_age=0.25)  # the camera no longer sees the object
    assert hand.bus.read_positions()["right"] > held + 0.1  # the finger swings freely


def test_on_grasp_lost_is_validated():
    with pytest.raises(ConfigurationError, match="on_grasp_lost"):
        SimulatedHand.vf_hand(on_grasp_lost="ignore")
