"""One VF episode through the hardware interfaces: the three methods, reasons, faults."""

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.experiments import (
    REASONS,
    VFControlOptions,
    run_vf_episode,
    standard_goals,
    standard_start,
)
from ihmkit.hw.fakes import FakeMotor
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.safety import read_run_log
from ihmkit.kinematics import Polygon, VFGrasp, VFHand
from ihmkit.sim import SimulatedHand, vf_sim_hand
from ihmkit.sim.plants import VFImperfections
from ihmkit.state import Finger, FingerSpaceState

from .kinematic_vf_plant import KinematicVFPlant


@pytest.fixture(scope="module")
def grasp():
    return VFGrasp(VFHand(), Polygon.square(0.025))


@pytest.fixture(scope="module")
def setup(grasp):
    start = standard_start(grasp)
    return start, standard_goals(grasp, start)


def _log_is_complete(path):
    records = read_run_log(path, strict=True)
    events = [r["event"] for r in records]
    assert events[0] == "config" and events[-1] == "result"
    return records, events


def test_servo_reaches_a_position_goal(grasp, setup, tmp_path):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, seed=1)
    goal = grasp.pose(goals["goal-1"], Finger.LEFT)
    result = run_vf_episode(hand, grasp, goal, "servo", log=tmp_path / "run.jsonl")
    assert result.reason == "reached" and result.reached
    assert result.error_m <= 0.003 + 1e-12
    assert hand.true_pose.distance_to(goal) < 0.005  # the plant's truth, never seen by it
    assert result.switches >= 1 and result.path_length_m > 0.0
    assert result.trajectory.shape[1] == 4 and len(result.trajectory) == result.ticks
    records, events = _log_is_complete(tmp_path / "run.jsonl")
    assert "safe_state" in events and "tick" in events
    loop_end = next(r for r in records if r["event"] == "loop_end")
    assert loop_end["outcome"] == "ok" and loop_end["stopped"] is True
    assert records[-1]["reason"] == "reached"


def test_hybrid_turns_and_tracks_the_plan(grasp, setup):
    start, goals = setup
    goal = grasp.pose(goals["goal-2"], Finger.LEFT)  # one clockwise turn
    hybrid = run_vf_episode(vf_sim_hand(grasp, start, seed=2), grasp, goal, "hybrid")
    planner = run_vf_episode(vf_sim_hand(grasp, start, seed=2), grasp, goal, "planner")
    assert hybrid.reached and hybrid.face_reached and hybrid.error_m <= 0.003 + 1e-12
    assert planner.reason in ("reached", "completed")
    # open loop: the plan's switches, and a re-seat before each turn from {low, high}
    assert planner.switches == planner.extra["plan_switches"] + planner.extra["reseats"]
    assert hybrid.switches >= planner.switches
    assert hybrid.replans >= 0 and len(hybrid.via_points) == len(planner.via_points)


def test_planner_runs_open_loop_on_a_perfect_hand(grasp, setup):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, imperfections=VFImperfections.none(), seed=0)
    goal = grasp.pose(goals["goal-1"], Finger.LEFT)
    result = run_vf_episode(hand, grasp, goal, "planner")
    assert result.reason in ("reached", "completed")
    assert result.error_m < 0.006  # the lattice and the switching offset, no drift


def test_unreachable_goal_is_refused_before_any_motion(grasp, setup, tmp_path):
    start, _ = setup
    hand = vf_sim_hand(grasp, start, seed=0)
    before = dict(hand.plant.initial_positions)
    far = FingerSpaceState(0.2, 0.09, 0)  # past the contact range
    result = run_vf_episode(hand, grasp, far, "hybrid", log=tmp_path / "u.jsonl")
    assert result.reason == "unreachable" and not result.reached
    assert "contact range" in result.message or "workspace" in result.message
    assert not any(hand.bus.true_state(n)["torque"] for n in ("left", "right"))
    hand.step(0.5)
    assert hand.bus.read_positions() == pytest.approx(before, abs=0.02)
    records, _ = _log_is_complete(tmp_path / "u.jsonl")
    assert records[-1]["reason"] == "unreachable"


@pytest.mark.parametrize(
    "fault, expect",
    [
        ("camera", "StaleFeedbackError"),
        ("switch", "CommTimeoutError"),
        ("servo", "ServoHardwareError"),
    ],
    ids=["dropped_frames", "switch_never_confirmed", "servo_error"],
)
def test_faults_end_safely_with_the_log_complete(grasp, setup, tmp_path, fault, expect):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, seed=3)
    if fault == "camera":  # a burst of dropped frames: the camera stops for good
        hand.at(2.0, hand.pose_source.go_stale)
    elif fault == "switch":  # every later surface switch goes unconfirmed
        hand.at(0.2, lambda: hand.friction_board.faults.fail_next(1000, on="read"))
    else:
        hand.at(2.0, lambda: hand.bus.set_hardware_error("right"))
    goal = grasp.pose(goals["goal-2"], Finger.LEFT)
    log = tmp_path / f"{fault}.jsonl"
    result = run_vf_episode(hand, grasp, goal, "servo", log=log)
    assert result.reason == "fault" and expect in result.message
    records, events = _log_is_complete(log)
    assert "fault" in events and "safe_state" in events and "loop_end" in events
    assert events.index("fault") < events.index("safe_state") < events.index("loop_end")
    # the end policy holds the healthy finger where it is (current-limited hold)
    left = hand.bus.true_state("left")
    assert left["mode"] is OperatingMode.CURRENT_BASED_POSITION and left["torque"]


def test_lost_grasp_is_a_reason(grasp, setup):
    start, goals = setup

    class Dropping(KinematicVFPlant):
        def step(self, dt, act):
            if act.time > 1.0:
                raise GraspLostError("the test drops the object")
            return super().step(dt, act)

    tl, tr = grasp.finger_angles(start)
    hand = SimulatedHand.vf_hand(
        Dropping(grasp, start),
        left=FakeMotor("left", 20, position_limits=(0.0, math.pi), position=tl),
        right=FakeMotor("right", 21, position_limits=(0.0, math.pi), position=tr),
    )
    result = run_vf_episode(hand, grasp, goals["goal-1"], "servo")
    assert result.reason == "lost_grasp" and "drops" in result.message


def test_a_lost_grasp_is_measured_on_a_hand_that_does_not_raise(grasp, setup, tmp_path):
    """On a real hand nothing raises: with ``on_grasp_lost="observe"`` the runner learns
    of the loss from its readings alone (the camera loses the object, the pushing finger
    closes on nothing). The true pads are 2 cm shorter than the model's, so a goal near
    the model's edge slides the object off them."""
    start, _ = setup
    true = VFGrasp(VFHand(contact_range=(0.065, 0.11)), grasp.polygon)
    goal = FingerSpaceState(start.d_left, 0.124, 0)  # inside the model's range (13 cm)
    hand = vf_sim_hand(true, start, seed=1, on_grasp_lost="observe")
    log = tmp_path / "lost.jsonl"
    result = run_vf_episode(hand, grasp, goal, "servo", log=log)
    assert isinstance(hand.lost, GraspLostError)  # the plant lost it ...
    lost_at = float(re.search(r"t=([0-9.]+) s", str(hand.lost)).group(1))
    assert result.reason == "lost_grasp"  # ... and the runner measured it
    assert "no fresh camera pose" in result.message and "nothing holds it back" in result.message
    # it ticked on after the loss until its readings told it, within a second
    assert lost_at < result.trajectory[-1, 0] < lost_at + 1.0
    records, events = _log_is_complete(log)
    assert events.index("fault") < events.index("safe_state") < events.index("loop_end")
    assert records[events.index("fault")]["error_type"] == "GraspLostError"
    assert records[-1]["reason"] == "lost_grasp"
    for name in ("left", "right"):  # the end policy holds both fingers where they are
        state = hand.bus.true_state(name)
        assert state["mode"] is OperatingMode.CURRENT_BASED_POSITION and state["torque"]


def test_a_camera_fault_is_not_a_lost_grasp_on_a_hand_that_does_not_raise(grasp, setup):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, seed=3, on_grasp_lost="observe")
    hand.at(2.0, hand.pose_source.go_stale)  # the object is held; the camera stops
    result = run_vf_episode(hand, grasp, grasp.pose(goals["goal-2"], Finger.LEFT), "servo")
    assert hand.lost is None
    assert result.reason == "fault" and "StaleFeedbackError" in result.message


def test_timeout_is_a_reason(grasp, setup):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, seed=0)
    result = run_vf_episode(hand, grasp, goals["goal-4"], "servo", timeout=2.0)
    assert result.reason == "timeout" and result.time_s == pytest.approx(2.0, abs=0.1)
    assert set(r for r in REASONS) >= {"reached", "timeout", "lost_grasp", "unreachable", "fault"}


def test_runs_on_another_plant(grasp):
    """Any Plant: here a kinematic plant with creeping contacts, not VFPlant."""
    start = FingerSpaceState(0.09, 0.09, 0)
    tl, tr = grasp.finger_angles(start)
    hand = SimulatedHand.vf_hand(
        KinematicVFPlant(grasp, start, slip=0.003),
        seed=1,
        pose_noise=(3e-4, 3e-4, 3e-3),
        max_substep=0.005,
        left=FakeMotor("left", 20, position_limits=(0.0, math.pi), position=tl),
        right=FakeMotor("right", 21, position_limits=(0.0, math.pi), position=tr),
    )
    result = run_vf_episode(hand, grasp, FingerSpaceState(0.1, 0.1, 3), "hybrid")
    assert result.reached and result.face_reached


def test_same_seed_same_numbers(grasp, setup):
    start, goals = setup
    goal = grasp.pose(goals["goal-1"], Finger.LEFT)
    a = run_vf_episode(vf_sim_hand(grasp, start, seed=7), grasp, goal, "hybrid").to_record()
    b = run_vf_episode(vf_sim_hand(grasp, start, seed=7), grasp, goal, "hybrid").to_record()
    assert a == b


def test_model_error_goal_pose_is_matched_to_the_model(grasp, setup):
    start, goals = setup
    model = VFGrasp(VFHand(), Polygon.square(0.03))  # 20 % too big
    goal = grasp.pose(goals["goal-1"], Finger.LEFT)
    result = run_vf_episode(vf_sim_hand(grasp, start, seed=4), model, goal, "servo")
    assert result.reached and result.error_m <= 0.003 + 1e-12


def test_a_pushing_finger_at_its_limit_means_a_lost_grasp(grasp, setup):
    from ihmkit.experiments._vf_io import Measurement, VFHandIO
    from ihmkit.hw.safety import Watchdog
    from ihmkit.state import FrictionMode, Pose2D

    start, _ = setup
    hand = vf_sim_hand(grasp, start, seed=0)
    io = VFHandIO(hand, grasp.hand, Watchdog(0.5, clock=hand.clock))
    io.set_mode(FrictionMode.SLIDE_ON_RIGHT)  # the left finger holds, the right one pushes
    lo, hi = grasp.hand.theta_right_limits
    tol = math.radians(1.0)

    def at(theta_right, theta_left=1.5):
        return Measurement(0.0, Pose2D(0.0, 0.1, 0.0), 0.0, theta_left, theta_right)

    assert io.lost_by_fingers(at(1.6), tol) is None
    assert io.lost_by_fingers(at(lo), tol) is None  # the right finger closes to larger angles
    assert "right finger" in io.lost_by_fingers(at(hi - 0.5 * tol), tol)
    assert io.lost_by_fingers(at(1.6, theta_left=0.0), tol) is None  # the driver may go there


# ---- validation at the boundary ------------------------------------------------------


def _bare(hand, **drop_or_replace):
    devices = {k: getattr(hand, k) for k in ("bus", "friction_board", "pose_source", "clock")}
    devices["sleep"] = hand.clock.sleep
    devices.update(drop_or_replace)
    return SimpleNamespace(**{k: v for k, v in devices.items() if v is not None})


def test_a_hand_without_its_devices_is_a_configuration_error(grasp, setup):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, seed=1)
    goal = grasp.pose(goals["goal-1"], Finger.LEFT)
    before = hand.clock()
    with pytest.raises(ConfigurationError, match="the hand needs a 'bus'"):
        run_vf_episode(None, grasp, goal, "servo")
    with pytest.raises(ConfigurationError, match="the hand needs a 'friction_board'"):
        run_vf_episode(_bare(hand, friction_board=None), grasp, goal, "servo")
    with pytest.raises(ConfigurationError, match="hand.pose_source must be a PoseSource"):
        run_vf_episode(_bare(hand, pose_source=object()), grasp, goal, "servo")
    with pytest.raises(ConfigurationError, match="callable 'clock'"):
        run_vf_episode(_bare(hand, clock=None), grasp, goal, "servo")
    no_sleep = _bare(hand, sleep=None, clock=lambda: 0.0)
    with pytest.raises(ConfigurationError, match="needs a 'sleep'"):
        run_vf_episode(no_sleep, grasp, goal, "servo")
    assert hand.clock() == before


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"options": {"gain": 0.4}}, "options must be a VFControlOptions"),
        ({"hold_current": -1.0}, "hold_current must be >= 0"),
        ({"hold_current": "x"}, "hold_current must be a real number"),
        ({"epsilon": "x"}, "epsilon must be a real number"),
        ({"beta": math.nan}, "beta must be finite"),
        ({"plan_margin": -0.001}, "plan_margin must be >= 0"),
        ({"log_ticks": "no"}, "log_ticks must be a bool"),
        ({"planner": object()}, "planner must be a VFPlanner"),
        ({"gain": math.nan}, "gain must be finite"),
        ({"split": "yes"}, "split must be a bool"),
        ({"timeout": -1.0}, "timeout must be > 0"),
        ({"end_policy": "drop"}, "end policy must be one of"),
    ],
    ids=lambda v: next(iter(v)) if isinstance(v, dict) else None,
)
def test_bad_arguments_are_refused_before_the_hand_moves(grasp, setup, tmp_path, kwargs, match):
    start, goals = setup
    hand = vf_sim_hand(grasp, start, seed=1)
    goal = grasp.pose(goals["goal-1"], Finger.LEFT)
    before = hand.clock()
    with pytest.raises(ConfigurationError, match=match):
        run_vf_episode(hand, grasp, goal, "hybrid", log=tmp_path / "run.jsonl", **kwargs)
    assert hand.clock() == before  # nothing ran, nothing was waited for
    assert not (tmp_path / "run.jsonl").exists()


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("split", "x", "split must be a bool"),
        ("reseat_before_turn", 1, "reseat_before_turn must be a bool"),
        ("hysteresis", math.nan, "hysteresis must be finite"),
        ("tolerance", -0.003, "tolerance must be > 0"),
        ("max_replans", 1.5, "max_replans must be an int >= 0"),
    ],
)
def test_bad_control_options_name_the_field(field, value, match):
    with pytest.raises(ConfigurationError, match=match):
        VFControlOptions(**{field: value})
    assert VFControlOptions(split=np.bool_(False)).split is False
