import math
from types import SimpleNamespace

import numpy as np
import pytest

from ihmkit.errors import CommTimeoutError, ConfigurationError
from ihmkit.experiments import TrackingReference, run_t42_episode
from ihmkit.hw.fakes import FakeMotor, FakeServoBus
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.safety import RunLog, read_run_log
from ihmkit.servo import PAPER_CAMERA, PMPGains
from ihmkit.sim import SimClock, SimulatedHand, T42Camera, t42_hand
from ihmkit.state import Pose2D

TRUE = PMPGains(0.03, -0.05, -0.4, -15.0)


class PMPModelPlant:
    """A plant that is the PMP model of Eqs. (1)-(6) (optionally with its motion turned
    by ``skew``): not the T42 plant, to show the episode works on any Plant."""

    def __init__(self, gains=TRUE, skew=0.0, q0=0.5, start=(0.01778, 0.075)):
        self.gains, self.skew, self.q0, self.start = gains, skew, q0, start
        self._pose = Pose2D(*start, 0.0)

    @property
    def object_pose(self):
        return self._pose

    def step(self, dt, actuators):
        a = 0.5 * (actuators.positions["left"] - actuators.positions["right"])
        b = 0.5 * (actuators.positions["left"] + actuators.positions["right"]) - self.q0
        dx, dy = self.gains.k_x * a, self.gains.k_y * b
        c, s = math.cos(self.skew), math.sin(self.skew)
        x = self.start[0] + c * dx - s * dy
        y = self.start[1] + s * dx + c * dy
        theta = -self.gains.k_theta_x * a - (x - 0.01778) * self.gains.k_theta_y * b
        self._pose = Pose2D(x, y, theta)
        return None


def model_hand(seed=0, **plant_kwargs):
    clock = SimClock()
    motors = [
        FakeMotor(
            n, i, position_limits=(-1.0, 2.0), position=0.5, modes=(OperatingMode.POSITION,)
        )  # fmt: skip
        for n, i in (("left", 1), ("right", 2))
    ]
    camera = T42Camera(clock, PAPER_CAMERA, pixel_noise=0.3, seed=seed)
    return SimulatedHand(FakeServoBus(motors), clock=clock, plant=PMPModelPlant(**plant_kwargs),
                         pose_source=camera, max_substep=0.01)  # fmt: skip


def start_px(hand):
    hand.step(0.2)
    return hand.pose_source.camera.features(hand.pose_source.latest().pose)


def test_regulation_on_any_plant_probes_the_gains_and_reaches_every_set_point():
    hand = model_hand()
    u0, v0, _ = start_px(hand)
    sps = [(u0, v0), (u0 + 40, v0), (u0 + 40, v0 + 20)]
    result = run_t42_episode(hand, sps, adaptive=False)
    assert result.reason == "reached_all" and result.reached_all
    assert len(result.set_points) == 3 and all(sp.reached for sp in result.set_points)
    g = result.gains
    assert g.k_x == pytest.approx(TRUE.k_x, rel=0.05)
    assert g.k_y == pytest.approx(TRUE.k_y, rel=0.05)
    assert g.k_theta_x == pytest.approx(TRUE.k_theta_x, rel=0.1)
    # the last set point was held within 3 px for 1 s: where the camera sees the object now
    last = hand.pose_source.camera.features(hand.pose_source.latest().pose)
    assert math.hypot(last[0] - sps[-1][0], last[1] - sps[-1][1]) < 3.5
    # time adds up over the set points; travel is at least the straight-line distance
    assert result.time_s == pytest.approx(sum(sp.time_s for sp in result.set_points), abs=0.1)
    assert 60.0 - 3 <= result.travel_px <= 60.0 * 1.3
    assert result.set_points[0].time_s == pytest.approx(1.0, abs=0.1)  # SP 1 holds at once
    # each set point's straight line from where the object was, and its time split: the
    # approach to the tolerance, then (settling and) the 1 s hold
    dist = [sp.distance_px for sp in result.set_points]
    assert dist[0] < 2.0 and dist[1:] == pytest.approx([40.0, 20.0], abs=3.0)
    for sp in result.set_points:
        assert 0.0 <= sp.approach_s <= sp.time_s - 1.0 + 1e-9
    assert result.set_points[1].approach_s > 1.0  # 40 px at lambda = 0.6 /s takes seconds
    record = result.as_record()["set_points"][1]
    assert record["distance_px"] == dist[1] and record["approach_s"] > 1.0


def test_adaptation_straightens_the_path_on_a_skewed_plant():
    """The probes see only the primitives' own axes; the plant turns every motion by
    35 deg. Eq. (20)'s H takes up the turn, so the path is shorter than Eq. (16)'s, and
    each set point's heading error is the skew without adaptation and small with it."""
    travel, heading = {}, {}
    for adaptive in (False, True):
        hand = model_hand(seed=1, skew=math.radians(35.0))
        u0, v0, _ = start_px(hand)
        sps = [(u0, v0), (u0 + 40, v0), (u0 + 40, v0 + 15), (u0 - 20, v0 + 15), (u0, v0)]
        result = run_t42_episode(hand, sps, adaptive=adaptive)
        assert result.reached_all, result.message
        travel[adaptive] = result.travel_px
        record = result.as_record()
        heading[adaptive] = record["mean_heading_deg"]
        assert record["set_points"][0]["heading_deg"] is None  # SP 1: the object is there
        later = [sp.heading_deg for sp in result.set_points[1:]]
        if adaptive:
            assert result.correction_deg == pytest.approx(-35.0, abs=12.0)
            assert all(h < 15.0 for h in later)  # the first, while H is still learning
        else:
            assert later == pytest.approx([35.0] * 4, abs=6.0)
    assert travel[True] < travel[False]
    assert heading[True] < 0.5 * heading[False]


def test_tracking_a_circle_on_the_model_plant():
    hand = model_hand()
    u0, v0, _ = start_px(hand)
    ref = TrackingReference("circle", (u0, v0), 20.0, cycles=1)
    result = run_t42_episode(hand, ref, adaptive=False, gain=2.5, max_rate=1.0)
    assert result.reason == "tracked"
    assert result.mean_error_px < 3.0
    assert result.max_error_x_px < 8.0 and result.max_error_y_px < 8.0


def test_lost_prism_is_reported_and_the_fingers_released(tmp_path):
    hand = t42_hand("prism-2x4cm", seed=4)
    u0, v0, _ = start_px(hand)
    with RunLog(tmp_path / "run.jsonl", clock=hand.clock) as log:
        result = run_t42_episode(hand, [(u0, v0), (u0 + 110, v0 + 20)], adaptive=False, log=log)
    assert result.reason == "grasp_lost" and not result.reached_all
    assert "prism" in result.message
    assert [sp.reached for sp in result.set_points] == [True, False]
    # no command after the loss: the servos were opened and released
    for name in ("left", "right"):
        assert hand.bus.true_state(name)["torque"] is False
    records = read_run_log(tmp_path / "run.jsonl")
    assert any(r["event"] == "fault" and r["error_type"] == "GraspLostError" for r in records)
    assert any(r["event"] == "safe_state" for r in records)


def test_lost_prism_is_detected_by_the_runner_when_the_hand_only_observes(tmp_path):
    """End to end with ``on_grasp_lost="observe"``: the hand raises nothing, so the loss
    comes from the runner's own measurement (the camera no longer finds the object); the
    fingers are opened and released, as when the hand reports it."""
    hand = t42_hand("prism-2x4cm", seed=4, on_grasp_lost="observe")
    u0, v0, _ = start_px(hand)
    start = hand.bus.read_positions()
    with RunLog(tmp_path / "run.jsonl", clock=hand.clock) as log:
        result = run_t42_episode(hand, [(u0, v0), (u0 + 110, v0 + 20)], adaptive=False,
                                 stale_is_loss=True, log=log)  # fmt: skip
    assert hand.lost is not None and "prism" in str(hand.lost)  # the plant did lose it
    assert [sp.reached for sp in result.set_points] == [True, False]
    assert result.reason == "grasp_lost" and "no longer seen" in result.message
    assert "prism" not in result.message  # the runner's words, not the plant's
    for name in ("left", "right"):
        assert hand.bus.true_state(name)["torque"] is False
    # opened by open_by (0.3 rad) from the start before the torque went off
    records = read_run_log(tmp_path / "run.jsonl")
    safe = [r for r in records if r["event"] == "safe_state"]
    assert safe and safe[-1]["policy"] == "park_then_release"
    assert hand.bus.read_positions()["left"] == pytest.approx(start["left"] - 0.3, abs=0.02)


def test_an_observed_loss_without_stale_is_loss_ends_as_stale_feedback():
    """The default: a camera that stops delivering might have failed, so the runner holds
    the last goals rather than opening the fingers."""
    hand = t42_hand("prism-2x4cm", seed=4, on_grasp_lost="observe")
    u0, v0, _ = start_px(hand)
    result = run_t42_episode(hand, [(u0, v0), (u0 + 110, v0 + 20)], adaptive=False)
    assert hand.lost is not None
    assert result.reason == "stale_feedback"
    for name in ("left", "right"):
        assert hand.bus.true_state(name)["torque"] is True


def test_stale_is_loss_must_be_a_bool():
    hand = t42_hand("prism-2x4cm", seed=4)
    with pytest.raises(ConfigurationError, match="stale_is_loss must be a bool"):
        run_t42_episode(hand, [(300.0, 240.0)], adaptive=False, stale_is_loss=1)


def test_stale_camera_stops_and_holds():
    hand = model_hand()
    u0, v0, _ = start_px(hand)
    hand.at(6.0, hand.pose_source.go_stale)
    result = run_t42_episode(hand, [(u0 + 40, v0), (u0, v0)], adaptive=True,
                             gains=TRUE, max_pose_age=0.2)  # fmt: skip
    assert result.reason == "stale_feedback"
    assert "stale" in result.message
    stopped = hand.clock()
    held = {n: hand.bus.true_state(n) for n in ("left", "right")}
    assert all(s["torque"] for s in held.values())  # holding, not dropping the object
    for s in held.values():
        assert s["goal_position"] == pytest.approx(s["position"], abs=1e-6)
    assert stopped < 6.0 + 0.2 + 2 / 30 + 0.05  # within the pose age and a tick or two


def test_bad_options_and_set_points():
    hand = model_hand()
    with pytest.raises(ValueError, match="unknown options"):
        run_t42_episode(hand, [(320, 240)], bogus=1)
    with pytest.raises(ValueError, match="finite pairs"):
        run_t42_episode(hand, [(320, 240, 0)])
    with pytest.raises(ValueError):
        TrackingReference("square", (0, 0), 10.0)
    assert np.isfinite(TrackingReference("line", (0, 0), 10.0).duration)


def test_probing_observes_k_theta_y_on_the_t42_plant():
    """Probed off the axis on both sides, PMP2 opening: K_theta_y of the seeded,
    mismatched T42 plant comes out near the nominal plant's finite-difference value."""
    from ihmkit.sim import t42_gain_map

    m = t42_gain_map("cylinder-3cm", pmp1=(-0.2, 0.2), pmp2=(0.0,))
    truth = float(np.mean(m.k_theta_y))
    assert truth < 0
    for seed in (1, 2):
        hand = t42_hand("cylinder-3cm", seed=seed)
        u, v, _ = start_px(hand)
        result = run_t42_episode(hand, [(u, v)], adaptive=False, timeout_s=2.0)
        assert result.gains.k_theta_y == pytest.approx(truth, rel=0.3)


# ---- validation at the boundary ------------------------------------------------------


def test_a_hand_without_its_devices_is_a_configuration_error():
    with pytest.raises(ConfigurationError, match="hand must have bus, pose_source, clock"):
        run_t42_episode(None, [(320, 240)])
    hand = model_hand()
    clock, sleep = hand.clock, hand.clock.sleep
    with pytest.raises(ConfigurationError, match="hand.bus must be a ServoBus"):
        bad_bus = SimpleNamespace(bus=object(), pose_source=hand.pose_source, clock=clock,
                                  sleep=sleep)  # fmt: skip
        run_t42_episode(bad_bus, [(320, 240)])
    with pytest.raises(ConfigurationError, match="hand.pose_source must be a PoseSource"):
        no_camera = SimpleNamespace(bus=hand.bus, pose_source=None, clock=clock, sleep=sleep)
        run_t42_episode(no_camera, [(320, 240)])


def test_no_wall_clock_fallback_for_a_hand_without_a_sleep():
    hand = model_hand()
    bare = SimpleNamespace(bus=hand.bus, pose_source=hand.pose_source, clock=lambda: 0.0)
    with pytest.raises(ConfigurationError, match="no wall-clock fallback"):
        run_t42_episode(bare, [(320, 240)], gains=TRUE)
    # a clock that carries its sleep (a SimClock) is enough, and runs in simulated time
    u0, v0, _ = start_px(hand)
    on_clock = SimpleNamespace(bus=hand.bus, pose_source=hand.pose_source, clock=hand.clock)
    result = run_t42_episode(on_clock, [(u0, v0)], gains=TRUE, hold_s=0.2, timeout_s=2.0)
    assert result.reason == "reached_all"


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"hold_s": "abc"}, "hold_s must be a real number"),
        ({"hold_s": -1.0}, "hold_s must be >= 0"),
        ({"tolerance_px": math.nan}, "tolerance_px must be finite"),
        ({"tolerance_px": 0.0}, "tolerance_px must be > 0"),
        ({"angle_tolerance": -0.1}, "angle_tolerance must be > 0"),
        ({"timeout_s": -1.0}, "timeout_s must be > 0"),
        ({"max_pose_age": 0.0}, "max_pose_age must be > 0"),
        ({"acquire_s": math.inf}, "acquire_s must be finite"),
        ({"open_by": -0.1}, "open_by must be >= 0"),
        ({"probe": (0.1,)}, r"probe must be \(pmp1, pmp2\)"),
        ({"probe": 0.1}, r"probe must be \(pmp1, pmp2\)"),
        ({"probe": (0.2, "x")}, r"probe\[1\] \(pmp2\) must be a real number"),
        ({"probe": (0.0, 0.1)}, r"probe\[0\] \(pmp1\) must be > 0"),
        ({"limits": {"left": (0.0, 1.0)}}, r"limits has no \(lo, hi\) for servo\(s\) \['right'\]"),
        ({"limits": {"left": (0.0, 1.0), "right": (1.0, 0.0)}}, "lo < hi"),
        ({"limits": {"left": (0.0, 1.0), "right": 3.0}}, r"limits\['right'\] must be \(lo, hi\)"),
        ({"names": "lr"}, "names must be two servo names"),
        ({"names": ("left", "left")}, "two different servo names"),
        ({"names": ("left", "thumb")}, "must be servos on the bus"),
        ({"gains": (0.03, -0.05, -0.4, -15.0)}, "gains must be PMPGains"),
        ({"set_points": 5}, "set_points must be finite pairs"),
        ({"set_points": [5]}, "set_points must be finite pairs"),
        ({"set_points": [("x", 1.0)]}, "set_points must be finite pairs"),
        ({"set_points": [(1.0, 2.0), (3.0,)]}, "set_points must be finite pairs"),
        ({"set_points": [(1.0, math.nan)]}, "set_points must be finite pairs"),
        ({"set_points": []}, "set_points must be finite pairs"),
    ],
    ids=lambda v: v if isinstance(v, str) else next(iter(v)) if isinstance(v, dict) else None,
)
def test_bad_runner_options_are_configuration_errors_naming_the_option(options, match):
    hand = model_hand()
    before = hand.clock()
    set_points = options.pop("set_points", [(320, 240)])
    with pytest.raises(ConfigurationError, match=match):
        run_t42_episode(hand, set_points, **options)
    assert hand.clock() == before  # refused before anything moved or waited
    assert not any(hand.bus.true_state(n)["torque"] for n in ("left", "right"))


class _ReadsFailAfter:
    """A ServoBus that stops answering reads after ``t`` s of the hand's clock."""

    def __init__(self, bus, clock, t):
        self._bus, self._clock, self._t = bus, clock, t

    def read_positions(self, names=None):
        if self._clock() > self._t:
            raise CommTimeoutError("no status packet from servos 1, 2", ids=(1, 2), tries=3)
        return self._bus.read_positions(names)

    def __getattr__(self, name):
        return getattr(self._bus, name)


def test_a_failing_hold_falls_back_to_torque_off_and_says_so(tmp_path):
    hand = model_hand()
    u0, v0, _ = start_px(hand)
    flaky = SimpleNamespace(bus=_ReadsFailAfter(hand.bus, hand.clock, hand.clock() + 0.5),
                            pose_source=hand.pose_source, clock=hand.clock,
                            sleep=hand.clock.sleep)  # fmt: skip
    with RunLog(tmp_path / "run.jsonl", clock=hand.clock) as log:
        # an unreachable set point: the run times out, and the final hold cannot read
        result = run_t42_episode(flaky, [(u0 + 200, v0)], gains=TRUE, timeout_s=1.0, log=log)
    assert result.reason == "timeout"
    assert "holding the last goals failed (CommTimeoutError" in result.message
    assert "released (torque off)" in result.message
    assert not any(hand.bus.true_state(n)["torque"] for n in ("left", "right"))
    safe = [r for r in read_run_log(tmp_path / "run.jsonl") if r["event"] == "safe_state"]
    assert len(safe) == 1
    assert safe[0]["policy"] == "torque_off" and safe[0]["fallback_from"] == "hold_position"
    assert "no status packet" in safe[0]["error"] and safe[0]["failed"] == []
