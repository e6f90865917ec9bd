"""run_pivot_episode: the sliding mode and the PI on simulated pinched tools."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.experiments import DEFAULT_WINDOW, run_pivot_episode
from ihmkit.sim import PivotPlant, PivotPlantParams, pivot_hand
from ihmkit.sim.plants import paper_tool
from ihmkit.smc import TABLE_II as M
from ihmkit.smc import pivot_acceleration
from ihmkit.state import Pose2D

CONTACT = M.f0 / M.stiffness


def exact_hand():
    """Eq. (5) itself: Coulomb + viscous, linear fingertips, Table II's tool, a clean
    camera, fingertips that follow the gripper."""
    p = PivotPlantParams(
        M.inertia, M.mass, M.com_distance, mu_kinetic=M.mu, mu_static=M.mu, sigma=M.sigma,
        f0=M.f0, stiffness=M.stiffness, friction="coulomb", deformation="linear",
        finger_lag=1e-3, finger_max_rate=1.0,
    )  # fmt: skip
    plant = PivotPlant(p, math.radians(45.0))
    hand = pivot_hand(plant, latency=0.0, angle_noise=0.0, separation=CONTACT - 0.0057,
                      gripper_max_rate=0.5)  # fmt: skip
    truth = [(hand.clock(), plant.theta, plant.omega)]
    hand.clock.subscribe(lambda a, b: truth.append((b, plant.theta, plant.omega)))
    return hand, plant, truth


def test_boundary_layer_is_reached_kept_and_bounds_the_error():
    """Slotine & Li Sec. 7.2: once |s| <= phi, |e| decays to within phi / lambda."""
    lam, phi = 3.0, 0.2
    hand, plant, truth = exact_hand()

    def kick():  # a tap on the tool: s leaves the layer
        plant.stuck = False
        plant.omega -= 0.6

    hand.at(3.0, kick)
    ep = run_pivot_episode(
        hand, 0.0, d_min=CONTACT - 0.0057, d_max=CONTACT - 0.0002,
        lam=lam, phi=phi, k_s=20.0, k_v=100.0,
    )  # fmt: skip
    assert ep.reason == "completed" and not ep.dropped
    times = np.array([x[0] for x in truth])
    idx = np.searchsorted(times, np.array(ep.trajectory["t"]) + ep.start + 1e-9) - 1
    t = np.array(ep.trajectory["t"]) + ep.start
    e = np.array([truth[i][1] for i in idx]) - np.array(ep.trajectory["theta_d"])
    s = np.array([truth[i][2] for i in idx]) - np.array(ep.trajectory["omega_d"]) + lam * e
    before = t < 3.0 - 1e-6
    assert np.all(np.abs(s[before]) <= phi)  # starts on the reference, stays in the layer
    kicked = np.flatnonzero(t > 3.0 + 1e-6)[0]  # the first tick that sees the tap
    assert abs(s[kicked]) > phi  # the kick threw it out
    after = np.arange(kicked, len(t))
    back = after[np.argmax(np.abs(s[after]) <= phi)]
    assert t[back] - 3.0 < 0.2  # reached again quickly (k_s = 20 rad/s^2 beyond the layer)
    assert np.all(np.abs(s[back:]) <= phi)  # and kept
    dt = t[back:] - t[back]
    bound = abs(e[back]) * np.exp(-lam * dt) + phi / lam * (1.0 - np.exp(-lam * dt))
    assert np.all(np.abs(e[back:]) <= bound + 1e-3)
    assert ep.final_error < phi / lam


@pytest.mark.parametrize("tool", ["tool1", "tool2", "tool3"])
def test_table_ii_model_brings_each_tool_within_a_degree_on_the_stribeck_plant(tool):
    """The must-show: Stribeck plant, Table II model, the paper's window: every tool ends
    within 1 deg (the paper's worst final error) and none is dropped."""
    for seed in (1, 2, 3):
        plant = PivotPlant(paper_tool(tool), math.radians(45.0))
        hand = pivot_hand(plant, seed=seed, separation=DEFAULT_WINDOW[0])
        ep = run_pivot_episode(hand, 0.0)
        assert ep.reason == "completed" and not ep.dropped
        assert 0.0 < ep.saturated_fraction < 1.0
        assert ep.rms_error <= ep.max_error
        traj = ep.trajectory
        assert all(ep.d_min <= c <= ep.d_max for c in traj["command"])
        assert traj["theta_d"][-1] == pytest.approx(0.0, abs=1e-3)
        assert ep.final_error < math.radians(1.0)


def test_a_heavier_tool_is_reported_honestly():
    plant = PivotPlant(paper_tool("tool3", mass_scale=1.6), math.radians(45.0))
    hand = pivot_hand(plant, seed=1, separation=CONTACT - 0.006)
    ep = run_pivot_episode(hand, 0.0)
    assert ep.dropped == (ep.reason == "dropped") == (plant.dropped is not None)
    assert ep.reason in ("completed", "dropped")
    for value in ep.errors_deg().values():
        assert value is not None and math.isfinite(value)


def test_opening_past_the_slip_out_point_is_reported_as_a_drop():
    plant = PivotPlant(paper_tool("tool1"), math.radians(45.0))
    hand = pivot_hand(plant, seed=1, separation=CONTACT - 0.006)
    ep = run_pivot_episode(hand, 0.0, d_max=CONTACT + 0.001)
    assert ep.dropped and ep.reason == "dropped"
    assert "slipped out" in ep.message
    for value in ep.errors_deg().values():
        assert value is not None and math.isfinite(value)
    # the gripper was left at the last command (nothing more to hold)
    assert hand.gripper.read_separation()[0] <= CONTACT + 0.001


def test_a_drop_is_detected_by_the_runner_when_the_hand_only_observes():
    """End to end with ``on_grasp_lost="observe"``: the hand raises nothing, so the drop
    comes from the runner's own measurement (the camera no longer finds the tool)."""
    plant = PivotPlant(paper_tool("tool1"), math.radians(45.0))
    hand = pivot_hand(plant, seed=1, separation=CONTACT - 0.006, on_grasp_lost="observe")
    ep = run_pivot_episode(hand, 0.0, d_max=CONTACT + 0.001, stale_is_loss=True)
    assert plant.dropped is not None and hand.lost is not None  # the plant did drop it
    assert ep.dropped and ep.reason == "dropped"
    assert "no longer seen" in ep.message and "slipped out" not in ep.message
    # the tool slid out barely turned: the overshoot check could not have seen it
    assert abs(ep.trajectory["theta"][-1] - math.radians(45.0)) < math.radians(5.0)
    for value in ep.errors_deg().values():
        assert value is not None and math.isfinite(value)


def test_an_observed_drop_without_stale_is_loss_is_measurements_stopped():
    plant = PivotPlant(paper_tool("tool1"), math.radians(45.0))
    hand = pivot_hand(plant, seed=1, separation=CONTACT - 0.006, on_grasp_lost="observe")
    ep = run_pivot_episode(hand, 0.0, d_max=CONTACT + 0.001)
    assert hand.lost is not None
    assert ep.reason == "measurements_stopped" and not ep.dropped


def test_a_heavy_tool_dropped_past_the_target_is_seen_by_the_overshoot_check():
    """A tool that falls past the target while the camera still sees it: the overshoot
    check fires from the measured angle alone (the plant raises nothing)."""

    class Falling:  # once the gripper opens past contact it turns freely, for good
        def __init__(self):
            self.theta, self.omega, self.free = math.radians(45.0), 0.0, False

        @property
        def object_pose(self):
            return Pose2D(0.0, 0.0, self.theta)

        def step(self, dt, actuators):
            self.free = self.free or actuators.separation > CONTACT - 0.004
            if self.free:
                self.omega -= 40.0 * dt
                self.theta += self.omega * dt

    hand = pivot_hand(Falling(), seed=1, separation=CONTACT - 0.006, on_grasp_lost="observe")
    ep = run_pivot_episode(hand, 0.0, d_max=CONTACT + 0.001)
    assert ep.dropped and ep.reason == "dropped" and "past the target" in ep.message


def test_stale_is_loss_must_be_a_bool():
    with pytest.raises(ConfigurationError, match="stale_is_loss must be a bool"):
        run_pivot_episode(pivot_hand(), 0.0, stale_is_loss="yes")


def test_measurements_stopping_holds_the_last_command_and_stops():
    plant = PivotPlant(paper_tool("tool2"), math.radians(45.0))
    hand = pivot_hand(plant, seed=2, separation=CONTACT - 0.006)
    hand.at(2.0, hand.pose_source.go_stale)
    ep = run_pivot_episode(hand, 0.0, max_pose_age=0.2)
    assert ep.reason == "measurements_stopped" and "old" in ep.message
    assert ep.trajectory["t"][-1] < 2.3
    last = ep.trajectory["command"][-1]
    hand.step(1.0)
    assert hand.gripper.read_separation()[0] == pytest.approx(last)


class Eq5Plant:
    """A user's plant: Eq. (5) with explicit Euler and no stiction (not ihmkit's plant)."""

    def __init__(self, theta):
        self.theta, self.omega = theta, 0.0

    @property
    def object_pose(self):
        return Pose2D(0.0, 0.0, self.theta)

    def step(self, dt, actuators):
        for _ in range(max(1, round(dt / 1e-4))):
            h = dt / max(1, round(dt / 1e-4))
            acc = pivot_acceleration(M, self.theta, self.omega, actuators.separation)
            if self.omega == 0.0 and abs(acc) * M.inertia < M.mu * max(
                0.0, M.f0 - M.stiffness * actuators.separation
            ):
                continue  # held by friction at rest
            new = self.omega + h * acc
            self.omega = 0.0 if new * self.omega < 0.0 else new
            self.theta += h * self.omega


def test_works_on_any_plant():
    hand = pivot_hand(Eq5Plant(math.radians(40.0)), seed=4, separation=CONTACT - 0.0057)
    ep = run_pivot_episode(hand, math.radians(5.0), d_min=CONTACT - 0.0057,
                           d_max=CONTACT - 0.0002, controller="smc")  # fmt: skip
    assert ep.reason == "completed"
    assert ep.final_error < math.radians(1.0)


def test_pi_baseline_runs_on_the_same_hand():
    plant = PivotPlant(paper_tool("tool1"), math.radians(45.0))
    ep = run_pivot_episode(pivot_hand(plant, seed=7, separation=CONTACT - 0.006), 0.0,
                           controller="pi")  # fmt: skip
    assert ep.reason in ("completed", "dropped")
    assert ep.final_error is not None and math.isfinite(ep.final_error)


def test_bad_input_is_rejected():
    hand = pivot_hand()
    with pytest.raises(ConfigurationError, match="controller"):
        run_pivot_episode(hand, 0.0, controller="bang-bang")
    with pytest.raises(ConfigurationError, match="d_min < d_max"):
        run_pivot_episode(hand, 0.0, d_min=0.045, d_max=0.044)
    with pytest.raises(ConfigurationError, match="k_s must be > 0"):
        run_pivot_episode(hand, 0.0, k_s=-1.0)
    with pytest.raises(ConfigurationError, match="target"):
        run_pivot_episode(hand, math.nan)
    with pytest.raises(ConfigurationError, match="gripper"):
        run_pivot_episode(object(), 0.0)


@pytest.mark.parametrize("accel_std", [10.0, 3.0], ids=["fast-estimator", "default"])
def test_boundary_layer_with_table_ii_gains_is_left_only_briefly(accel_std):
    """k_s = 600, k_v = 4 (Table II) on the exact plant: with a fast velocity estimate
    (accel_std 10 rad/s^2) s stays in the layer from the first second on and the error
    bound holds; with the default (3 rad/s^2, chosen for the noisy stick-slip plant) the
    estimate's lag lets s out for a few ticks as the reference decelerates."""
    lam, phi = 3.0, 0.2
    hand, plant, truth = exact_hand()
    ep = run_pivot_episode(hand, 0.0, d_min=CONTACT - 0.0057, d_max=CONTACT - 0.0002,
                           lam=lam, phi=phi, accel_std=accel_std)  # fmt: skip
    assert ep.reason == "completed"
    times = np.array([x[0] for x in truth])
    t = np.array(ep.trajectory["t"]) + ep.start
    idx = np.searchsorted(times, t + 1e-9) - 1
    e = np.array([truth[i][1] for i in idx]) - np.array(ep.trajectory["theta_d"])
    s = np.array([truth[i][2] for i in idx]) - np.array(ep.trajectory["omega_d"]) + lam * e
    outside = np.flatnonzero(np.abs(s) > phi)
    if accel_std == 3.0:
        assert 0 < len(outside) <= 20  # at most 0.2 s of the 11.9 s run
        assert ep.final_error < phi / lam
        return
    back = outside[-1] + 1 if len(outside) else 0
    assert t[back] - ep.start < 1.5
    dt = t[back:] - t[back]
    bound = abs(e[back]) * np.exp(-lam * dt) + phi / lam * (1.0 - np.exp(-lam * dt))
    assert np.all(np.abs(e[back:]) <= bound + 1e-3)


def test_halving_the_plant_step_leaves_the_closed_loop_tracking_unchanged():
    """RMS and maximum tracking errors do not move with the step; the final error, set by
    the last stick-slip jump, is as sensitive to it as to the camera's noise (reported)."""
    out = []
    for step in (2e-4, 1e-4):
        plant = PivotPlant(paper_tool("tool2", step=step), math.radians(45.0))
        ep = run_pivot_episode(pivot_hand(plant, seed=1, separation=CONTACT - 0.006), 0.0)
        assert ep.reason == "completed"
        out.append(ep)
    assert out[0].rms_error == pytest.approx(out[1].rms_error, abs=math.radians(0.25))
    assert out[0].max_error == pytest.approx(out[1].max_error, abs=math.radians(0.5))


@pytest.mark.parametrize("tries", [-5, 0, "x", 1.5, True, None])
def test_hold_tries_must_be_a_positive_int(tries):
    hand = pivot_hand()
    before = hand.clock()
    with pytest.raises(ConfigurationError, match=r"hold_tries must be an int"):
        run_pivot_episode(hand, 0.0, hold_tries=tries)
    assert hand.clock() == before  # refused before the first measurement


def test_hold_on_arrival_must_be_a_bool():
    with pytest.raises(ConfigurationError, match="hold_on_arrival must be a bool"):
        run_pivot_episode(pivot_hand(), 0.0, hold_on_arrival="x")


@pytest.mark.parametrize("tries", [1, 3])
def test_hold_tries_bounds_the_attempts_to_re_send_the_last_command(tries):
    plant = PivotPlant(paper_tool("tool2"), math.radians(45.0))
    hand = pivot_hand(plant, seed=2, separation=CONTACT - 0.006)

    hand.at(2.0, lambda: hand.gripper.fail_next(5, on="write"))
    ep = run_pivot_episode(hand, 0.0, hold_tries=tries)
    assert ep.reason == "fault" and "CommTimeoutError" in ep.message
    # the tick's command met the first fault; the hold then tried ``tries`` times
    assert hand.gripper.faults.pending == 5 - 1 - tries
