"""The in-memory fakes: protocol conformance, motion, limits and every injected fault."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    SafetyLimitError,
    ServoHardwareError,
    StaleFeedbackError,
)
from ihmkit.hw.fakes import FakeFrictionBoard, FakeGripper, FakeMotor, FakePoseSource, FakeServoBus
from ihmkit.hw.interfaces import (
    FrictionBoard,
    GripperBoard,
    OperatingMode,
    PoseSource,
    ServoBus,
)
from ihmkit.sim import SimClock
from ihmkit.state import Finger, Friction, Pose2D


@pytest.fixture
def two_servo_bus():
    return FakeServoBus(
        [
            FakeMotor("left", 20, position_limits=(-1.0, 2.5)),
            FakeMotor("right", 21, position_limits=(-1.0, 2.5)),
        ]
    )


READS = ("read_positions", "read_velocities", "read_currents")


def test_fakes_implement_the_protocols():
    clock = SimClock()
    assert isinstance(FakeServoBus([FakeMotor("a", 1)]), ServoBus)
    assert isinstance(FakeFrictionBoard(clock.sleep), FrictionBoard)
    assert isinstance(FakeGripper(), GripperBoard)
    assert isinstance(FakePoseSource(clock), PoseSource)


def test_motor_config_is_validated():
    with pytest.raises(ConfigurationError, match="position_limits"):
        FakeMotor("a", 1, position_limits=(1.0, 0.0))
    with pytest.raises(ConfigurationError, match="id"):
        FakeMotor("a", 300)
    with pytest.raises(ConfigurationError, match="unique"):
        FakeServoBus([FakeMotor("a", 1), FakeMotor("a", 2)])


def test_position_mode_reaches_goal_within_speed_limit(two_servo_bus):
    bus = two_servo_bus
    bus.set_torque(True)
    bus.write_goal_positions({"left": 1.0, "right": -0.5})
    dt = 0.01
    for _ in range(10):
        before = bus.read_positions()
        bus.step(dt)
        after = bus.read_positions()
        for n in bus.motor_names:
            assert abs(after[n] - before[n]) <= bus.motor(n).max_velocity * dt + 1e-12
    for _ in range(200):
        bus.step(dt)
    pos = bus.read_positions()
    assert pos["left"] == pytest.approx(1.0, abs=1e-6)
    assert pos["right"] == pytest.approx(-0.5, abs=1e-6)
    assert bus.read_velocities()["left"] == pytest.approx(0.0, abs=1e-3)


def test_torque_off_servo_does_not_move(two_servo_bus):
    bus = two_servo_bus
    bus.write_goal_positions({"left": 1.0})
    bus.step(1.0)
    assert bus.read_positions()["left"] == 0.0
    assert bus.read_currents()["left"] == 0.0


def test_velocity_and_current_modes_integrate_and_stop_at_limits(two_servo_bus):
    bus = two_servo_bus
    bus.set_operating_mode("left", OperatingMode.VELOCITY)
    bus.set_operating_mode("right", OperatingMode.CURRENT)
    bus.write_goal_velocities({"left": 1.0})
    bus.write_goal_currents({"right": -0.8})
    bus.set_torque(True)
    bus.step(0.5)
    pos = bus.read_positions()
    assert pos["left"] == pytest.approx(0.5)
    assert pos["right"] == pytest.approx(-0.25 * 4.8 * 0.5)
    assert bus.read_currents()["right"] == pytest.approx(-0.8)
    bus.step(10.0)
    pos = bus.read_positions()
    assert pos == {"left": 2.5, "right": -1.0}


def test_lazy_clock_advances_motion():
    clock = SimClock()
    bus = FakeServoBus([FakeMotor("a", 1, time_constant=0.01)], clock=clock)
    bus.set_torque(True)
    bus.write_goal_positions({"a": 0.3})
    clock.sleep(1.0)
    assert bus.read_positions()["a"] == pytest.approx(0.3, abs=1e-9)


def test_limits_are_enforced_before_anything_is_written(two_servo_bus):
    bus = two_servo_bus
    with pytest.raises(SafetyLimitError, match="right"):
        bus.write_goal_positions({"left": 0.5, "right": 3.0})
    assert bus.true_state("left")["goal_position"] == 0.0  # all or nothing
    with pytest.raises(SafetyLimitError):
        bus.write_goal_currents({"left": 10.0})
    with pytest.raises(SafetyLimitError):
        bus.write_goal_velocities({"left": -100.0})
    with pytest.raises(ConfigurationError, match="unknown"):
        bus.read_positions(["thumb"])
    with pytest.raises(ConfigurationError):
        bus.write_goal_positions({"left": math.nan})


@pytest.mark.parametrize("read", READS)
@pytest.mark.parametrize(
    ("inject", "error"),
    [
        (lambda b: b.fail_next(1), CommTimeoutError),
        (lambda b: b.corrupt_next(1), ChecksumError),
    ],
    ids=["drop", "corrupt"],
)
def test_failed_read_raises_and_bus_recovers(two_servo_bus, read, inject, error):
    bus = two_servo_bus
    inject(bus)
    result = "untouched"
    with pytest.raises(error) as info:
        result = getattr(bus, read)()
    assert result == "untouched"  # a failed read never returns a value
    assert set(info.value.ids) == {20, 21}
    assert getattr(bus, read)() == getattr(bus, read)()  # the same object works again


def test_drop_next_n_counts_and_targets(two_servo_bus):
    bus = two_servo_bus
    bus.fail_next(3, on="read", target="right")
    bus.write_goal_positions({"right": 0.1})  # writes are not affected
    bus.read_positions(["left"])  # other motors are not affected
    for _ in range(3):
        with pytest.raises(CommTimeoutError):
            bus.read_positions()
    assert bus.faults.error_counts == {"left": 3, "right": 3}
    assert bus.read_positions() == {"left": 0.0, "right": 0.0}


def test_failed_write_changes_nothing(two_servo_bus):
    bus = two_servo_bus
    bus.fail_next(1, on="write")
    with pytest.raises(CommTimeoutError):
        bus.write_goal_positions({"left": 1.0})
    assert bus.true_state("left")["goal_position"] == 0.0
    bus.write_goal_positions({"left": 1.0})
    assert bus.true_state("left")["goal_position"] == 1.0


def test_custom_exception_instance_is_raised(two_servo_bus):
    bus = two_servo_bus
    bus.fail_next(1, exc=OSError("read failed"))
    with pytest.raises(OSError, match="read failed"):
        bus.read_positions()
    with pytest.raises(ConfigurationError):
        bus.fail_next(0)


def test_hardware_error_until_reboot(two_servo_bus):
    bus = two_servo_bus
    bus.set_torque(True)
    bus.set_hardware_error("left", code=0x04)
    assert bus.true_state("left")["torque"] is False
    for read in READS:
        with pytest.raises(ServoHardwareError) as info:
            getattr(bus, read)()
        assert info.value.ids == (20,)
        assert info.value.code == 0x04
    assert bus.read_positions(["right"]) == {"right": 0.0}  # the other servo is fine
    with pytest.raises(ServoHardwareError):
        bus.set_torque(True, ["left"])
    bus.set_torque(False, ["left"])  # torque off is still accepted
    bus.reboot("left")
    assert bus.read_positions()["left"] == 0.0
    assert bus.true_state("left")["torque"] is False
    assert bus.true_state("left")["mode"] is OperatingMode.CURRENT_BASED_POSITION


def test_disconnect_until_reconnect(two_servo_bus):
    bus = two_servo_bus
    bus.disconnect()
    for call in (
        lambda: bus.read_positions(),
        lambda: bus.write_goal_positions({"left": 0.1}),
        lambda: bus.set_torque(False),
        lambda: bus.set_operating_mode("left", OperatingMode.POSITION),
    ):
        with pytest.raises(DisconnectedError):
            call()
    bus.reconnect()
    assert bus.read_positions() == {"left": 0.0, "right": 0.0}


def test_close_is_idempotent_and_final(two_servo_bus):
    bus = two_servo_bus
    bus.close()
    bus.close()
    with pytest.raises(DisconnectedError, match="close"):
        bus.read_positions()


def test_position_noise_is_seeded():
    def reads(seed):
        bus = FakeServoBus([FakeMotor("a", 1)], position_noise=0.01, seed=seed)
        return [bus.read_positions()["a"] for _ in range(5)]

    assert reads(3) == reads(3)
    assert reads(3) != reads(4)
    assert np.std(reads(3)) > 0.0


def test_friction_board_switch_takes_simulated_time():
    clock = SimClock()
    board = FakeFrictionBoard(clock.sleep, switch_delay=0.5)
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}
    board.set_friction(Finger.LEFT, Friction.LOW)
    assert clock() == pytest.approx(0.5)
    board.set_friction(Finger.LEFT, Friction.LOW)  # already there: no wait
    assert clock() == pytest.approx(0.5)
    assert board.read_friction()[Finger.LEFT] is Friction.LOW


@pytest.mark.parametrize(
    ("inject", "error"),
    [
        (lambda b: b.fail_next(1), CommTimeoutError),
        (lambda b: b.corrupt_next(1), ChecksumError),
        (lambda b: b.disconnect(), DisconnectedError),
    ],
    ids=["drop", "corrupt", "disconnect"],
)
def test_friction_board_faults(inject, error):
    clock = SimClock()
    board = FakeFrictionBoard(clock.sleep)
    inject(board)
    with pytest.raises(error):
        board.set_friction(Finger.RIGHT, Friction.LOW)
    assert board.true_friction()[Finger.RIGHT] is Friction.HIGH
    board.reconnect()
    board.set_friction(Finger.RIGHT, Friction.LOW)
    assert board.read_friction()[Finger.RIGHT] is Friction.LOW


def test_friction_board_unconfirmed_switch_is_an_error():
    clock = SimClock()
    board = FakeFrictionBoard(clock.sleep)
    board.fail_next(1, on="read")  # the confirmation is lost
    with pytest.raises(CommTimeoutError):
        board.set_friction(Finger.LEFT, Friction.LOW)
    assert board.true_friction()[Finger.LEFT] is Friction.HIGH


def test_gripper_rate_limit_and_limits():
    grip = FakeGripper(0.05, limits=(0.01, 0.08), max_rate=0.02)
    grip.command_separation(0.07)
    grip.step(0.5)
    sep, rate = grip.read_separation()
    assert sep == pytest.approx(0.06)
    assert rate == pytest.approx(0.02)
    grip.step(1.0)
    grip.step(0.01)
    assert grip.read_separation() == pytest.approx((0.07, 0.0))
    with pytest.raises(SafetyLimitError):
        grip.command_separation(0.09)
    grip.fail_next(1)
    with pytest.raises(CommunicationError):
        grip.read_separation()
    assert grip.read_separation()[0] == pytest.approx(0.07)


def test_pose_source_staleness_and_noise():
    clock = SimClock()
    src = FakePoseSource(clock, max_age=0.1)
    with pytest.raises(StaleFeedbackError, match="no pose"):
        src.latest()
    src.push(Pose2D(0.01, 0.08, 0.2))
    clock.sleep(0.05)
    got = src.latest()
    assert got.pose == Pose2D(0.01, 0.08, 0.2)
    assert got.stamp == 0.0
    src.go_stale()
    clock.sleep(0.06)
    src.push(Pose2D(0.02, 0.08, 0.2))  # dropped: the camera stopped
    with pytest.raises(StaleFeedbackError, match="old"):
        src.latest()
    assert src.latest(max_age=1.0).pose.x == 0.01
    src.resume()
    src.push(Pose2D(0.02, 0.08, 0.2))
    assert src.latest().pose.x == 0.02

    noisy = [FakePoseSource(clock, noise=(1e-3, 1e-3, 1e-2), seed=5) for _ in range(2)]
    for s in noisy:
        s.push(Pose2D(0.0, 0.0, 0.0))
    assert noisy[0].latest().pose == noisy[1].latest().pose
    assert noisy[0].latest().pose != Pose2D(0.0, 0.0, 0.0)


@pytest.mark.parametrize("max_age", ["x", -0.1, float("nan"), None], ids=repr)
def test_pose_source_refuses_a_bad_max_age(max_age):
    src = FakePoseSource(SimClock())
    src.push(Pose2D(0.0, 0.1, 0.0))
    if max_age is None:
        assert src.latest(max_age).pose.y == 0.1  # None: the default bound
        return
    with pytest.raises(ConfigurationError, match="max_age"):
        src.latest(max_age)


@pytest.mark.parametrize(
    ("finger", "friction"),
    [("bogus", Friction.LOW), (Finger.LEFT, "sticky"), (None, None), (1, 2)],
    ids=["finger", "friction", "none", "ints"],
)
def test_friction_board_refuses_a_bad_surface(finger, friction):
    board = FakeFrictionBoard(lambda dt: None, switch_delay=0.0)
    with pytest.raises(ConfigurationError):  # as SerialBoard.set_friction does
        board.set_friction(finger, friction)
    assert board.switches == 0
    board.set_friction("left", "low")
    assert board.true_friction()[Finger.LEFT] is Friction.LOW


def test_a_bare_str_of_names_is_refused(two_servo_bus):
    bus = two_servo_bus
    for call in (
        lambda: bus.read_positions("left"),
        lambda: bus.read_currents("left"),
        lambda: bus.set_torque(True, "left"),
    ):
        with pytest.raises(ConfigurationError, match="str"):
            call()
    assert not bus.true_state("left")["torque"]


def test_pose_source_faults():
    clock = SimClock()
    src = FakePoseSource(clock)
    src.push(Pose2D(0.0, 0.1, 0.0))
    src.disconnect()
    with pytest.raises(DisconnectedError):
        src.latest()
    src.reconnect()
    src.fail_next(1)
    with pytest.raises(CommTimeoutError):
        src.latest()
    assert src.latest().pose.y == 0.1


def test_bus_watchdog_stops_a_current_mode_finger_when_the_host_goes_quiet():
    bus = FakeServoBus([FakeMotor("left", 20, position_limits=(-math.pi, 3.0), bus_watchdog=0.1)])
    bus.set_operating_mode("left", OperatingMode.CURRENT)
    bus.write_goal_currents({"left": 0.48})  # 15 % of the current limit, as in a VF slide
    bus.set_torque(True)
    for _ in range(10):  # the host talks every 10 ms: the watchdog stays quiet
        bus.step(0.01)
        bus.read_positions()
    assert bus.read_velocities()["left"] > 0.0
    bus.disconnect()
    bus.step(0.09)
    assert bus.true_state("left")["velocity"] > 0.0  # not yet
    bus.step(0.02)
    state = bus.true_state("left")
    assert state["watchdog_tripped"] and state["velocity"] == 0.0
    where = state["position"]
    bus.step(1.0)
    assert bus.true_state("left")["position"] == where
    bus.reconnect()
    bus.write_goal_currents({"left": 0.48})  # a write re-arms it
    bus.step(0.05)
    assert bus.true_state("left")["position"] > where


def test_bus_watchdog_leaves_position_modes_alone():
    bus = FakeServoBus([FakeMotor("a", 1, bus_watchdog=0.05)])
    bus.set_torque(True)
    bus.write_goal_positions({"a": 0.5})
    bus.step(2.0)
    assert not bus.true_state("a")["watchdog_tripped"]
    assert bus.read_positions()["a"] == pytest.approx(0.5)
    assert bus.error_counts == {}


def test_gripper_with_lazy_clock():
    clock = SimClock()
    grip = FakeGripper(0.02, max_rate=0.01, clock=clock)
    grip.command_separation(0.03)
    clock.sleep(0.5)
    assert grip.read_separation() == pytest.approx((0.025, 0.01))
    clock.sleep(2.0)
    assert grip.read_separation()[0] == pytest.approx(0.03)


def test_goal_velocity_needs_velocity_mode_as_on_the_real_bus(two_servo_bus):
    with pytest.raises(ConfigurationError, match="need velocity mode; not in it: left"):
        two_servo_bus.write_goal_velocities({"left": 0.0})
    two_servo_bus.set_operating_mode("left", OperatingMode.VELOCITY)
    two_servo_bus.write_goal_velocities({"left": 0.0})


def test_fake_motor_takes_the_field_names_of_motor_config():
    import dataclasses

    from ihmkit.hw.dynamixel.control_table import MotorConfig

    fake = {f.name for f in dataclasses.fields(FakeMotor)}
    real = {f.name for f in dataclasses.fields(MotorConfig)}
    # the limits are named alike; the model, direction and offset have no fake meaning
    assert {"name", "id", "position_limits", "current_limit", "velocity_limit"} <= fake & real
    m = FakeMotor("a", 1, position_limits=(-1.0, 2.0), velocity_limit=2.0, current_limit=1.5)
    assert (m.position_limits, m.max_velocity, m.current_limit) == ((-1.0, 2.0), 2.0, 1.5)


def test_fake_motor_old_field_names_are_deprecated_aliases():
    with pytest.warns(DeprecationWarning, match="position_limits"):
        m = FakeMotor("a", 1, min_position=-1.0, max_position=2.0)
    assert m.position_limits == (-1.0, 2.0)
    with pytest.warns(DeprecationWarning, match="current_limit"):
        assert FakeMotor("a", 1, max_current=1.0).current_limit == 1.0
    with pytest.warns(DeprecationWarning, match="velocity_limit"):
        assert FakeMotor("a", 1, max_velocity=1.0).velocity_limit == 1.0
    with pytest.raises(TypeError, match="unexpected"):
        FakeMotor("a", 1, maximum=1.0)


def test_fake_current_based_position_limit_is_a_magnitude_set_on_mode_change():
    bus = FakeServoBus([FakeMotor("a", 1, position=0.0, current_limit=1.0)])
    bus.set_operating_mode("a", OperatingMode.CURRENT)
    bus.write_goal_currents({"a": -0.48})  # pushing: signed in current mode
    bus.set_torque(True)
    bus.step(0.05)
    assert bus.read_velocities()["a"] < 0.0
    bus.set_operating_mode("a", OperatingMode.CURRENT_BASED_POSITION)
    assert bus.true_state("a")["goal_current"] == 1.0  # the stated limit, not -0.48 A
    with pytest.raises(SafetyLimitError, match="negative"):
        bus.write_goal_currents({"a": -0.48})  # as DynamixelBus: refused, nothing written
    goal = bus.read_positions()["a"] + 0.3
    bus.write_goal_positions({"a": goal})
    for _ in range(40):
        bus.step(0.01)
    # the loop closes on its goal (it never runs away from it)
    assert bus.read_positions()["a"] == pytest.approx(goal, abs=1e-3)
    assert bus.read_currents()["a"] == pytest.approx(0.0, abs=0.02)


def test_fake_motor_old_positional_arguments_are_deprecated():
    # the order of e624c71: name, id, min_position, max_position, max_velocity, max_current,
    # time_constant, position, bus_watchdog
    with pytest.warns(DeprecationWarning, match="positional") as record:
        m = FakeMotor("a", 1, -1.0, 1.0, 2.0, 1.5, 0.02, 0.5, 0.1)
    assert len(record) == 1  # one warning for the call, not one per argument
    assert record[0].filename == __file__  # points at the caller
    assert m.position_limits == (-1.0, 1.0)
    assert (m.velocity_limit, m.current_limit) == (2.0, 1.5)
    assert (m.time_constant, m.position, m.bus_watchdog) == (0.02, 0.5, 0.1)
    with pytest.warns(DeprecationWarning, match="positional"):
        short = FakeMotor("a", 1, -1.0, 1.0)
    assert short.position_limits == (-1.0, 1.0)
    assert short.velocity_limit == 4.8  # the rest keep their defaults
    with pytest.warns(DeprecationWarning, match="positional"):
        mixed = FakeMotor("a", 1, -1.0, current_limit=1.0)
    assert mixed.position_limits == (-1.0, math.pi)
    assert mixed.current_limit == 1.0


def test_fake_motor_old_positional_arguments_refuse_clashes_and_extras():
    with pytest.warns(DeprecationWarning), pytest.raises(TypeError, match="multiple values"):
        FakeMotor("a", 1, -1.0, min_position=-2.0)
    with pytest.warns(DeprecationWarning), pytest.raises(TypeError, match="multiple values"):
        FakeMotor("a", 1, -1.0, 1.0, 2.0, 1.5, 0.02, time_constant=0.1)
    with pytest.raises(TypeError, match="at most 9 positional"):
        FakeMotor("a", 1, -1.0, 1.0, 2.0, 1.5, 0.02, 0.5, 0.1, 7.0)
    with pytest.warns(DeprecationWarning), pytest.raises(ConfigurationError):
        FakeMotor("a", 1, 1.0, -1.0)  # still validated: lo < hi


@pytest.mark.parametrize(
    ("old", "value"),
    [("min_position", -1.0), ("max_position", 2.0), ("max_current", 1.5)],
    ids=["min_position", "max_position", "max_current"],
)
def test_fake_motor_old_attribute_names_are_deprecated_read_only(old, value):
    m = FakeMotor("a", 1, position_limits=(-1.0, 2.0), current_limit=1.5)
    with pytest.warns(DeprecationWarning, match=old) as record:
        assert getattr(m, old) == value
    assert record[0].filename == __file__
    # read-only: a frozen slots dataclass refuses the write (Python 3.11's frozen
    # __setattr__ raises TypeError for a name that is not a field, later ones AttributeError)
    with pytest.raises((AttributeError, TypeError)):
        setattr(m, old, 0.0)
    assert (m.position_limits, m.current_limit) == ((-1.0, 2.0), 1.5)


def test_fake_motor_max_velocity_is_the_limit_in_force_without_warning():
    # as MotorConfig.max_velocity: a current name, not a deprecated one
    assert FakeMotor("a", 1, velocity_limit=2.5).max_velocity == 2.5
