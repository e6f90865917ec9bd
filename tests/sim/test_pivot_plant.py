"""The gravity-pivoting plant: stick-slip friction, Hertz fingertips, drops, lag."""

import math
from types import MappingProxyType

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.sim import ActuatorState, Plant
from ihmkit.sim.plants import PivotPlant, PivotPlantParams, paper_tool
from ihmkit.smc import PivotModel, pivot_acceleration

EMPTY = MappingProxyType({})
G = 9.81


def act(t, d):
    return ActuatorState(t, EMPTY, EMPTY, EMPTY, EMPTY, separation=d)


def drive(plant, profile, duration, dt=0.002):
    """Step ``plant`` with separation ``profile(t)``; return times and true angles."""
    times, angles = [], []
    for k in range(1, int(round(duration / dt)) + 1):
        plant.step(dt, act(k * dt, profile(k * dt)))
        times.append(k * dt)
        angles.append(plant.theta)
    return np.array(times), np.array(angles)


def test_is_a_plant_and_needs_a_gripper():
    plant = PivotPlant(paper_tool("tool1"), 0.5)
    assert isinstance(plant, Plant)
    assert plant.object_pose.theta == 0.5
    assert plant.object_pose.x == pytest.approx(0.12 * math.cos(0.5))
    with pytest.raises(ConfigurationError, match="gripper"):
        plant.step(0.01, ActuatorState(0.0, EMPTY, EMPTY, EMPTY, EMPTY))


def test_paper_tools_follow_table_i_and_the_added_masses():
    t1, t2, t3 = (paper_tool(n) for n in ("tool1", "tool2", "tool3"))
    assert (t1.inertia, t1.mass) == pytest.approx((10.64e-4, 52.83e-3))
    # the added masses at 0.15 m move the centre of mass out
    assert t2.mass * t2.com_distance == pytest.approx(t1.mass * 0.12 + 15.67e-3 * 0.15)
    assert t3.mass * t3.com_distance == pytest.approx(t1.mass * 0.12 + 2 * 15.67e-3 * 0.15)
    heavy = paper_tool("tool3", mass_scale=1.6)
    assert (heavy.mass, heavy.inertia) == pytest.approx((1.6 * t3.mass, 1.6 * t3.inertia))
    with pytest.raises(ConfigurationError, match="unknown tool"):
        paper_tool("hammer")


def test_normal_force_is_hertzian_and_never_negative():
    p = paper_tool("tool1")
    dc = p.contact_separation
    assert p.normal_force(dc + 0.001) == 0.0
    assert p.normal_force(dc - 0.001) == pytest.approx(3.2e4 * 1e-3**1.5)
    assert p.normal_force(dc - 0.004) / p.normal_force(dc - 0.001) == pytest.approx(8.0)
    for f in (0.1, 1.0, 20.0):
        assert p.normal_force(p.separation_for_force(f)) == pytest.approx(f)
    lin = PivotPlantParams(1e-3, 0.05, 0.1, deformation="linear")
    assert lin.normal_force(0.0) == 175.0 and lin.normal_force(0.05) == 0.0


def test_tool3_breaks_free_half_a_millimetre_inside_its_slip_out_point():
    """The paper's experiment 3: tool 3 nearly slipped out at d_max, and with d_max
    lowered 0.5 mm it still turned. Opening from a firm grasp at 45 deg, it breaks free
    more than 0.5 mm (of separation) before it would slip out."""
    tool3 = paper_tool("tool3")
    tau = tool3.mass * G * tool3.com_distance * math.cos(math.radians(45.0))
    breakaway = tool3.separation_for_force(tau / tool3.mu_static)
    d_max = tool3.contact_separation - 0.0006  # the experiments' window top
    assert d_max - 0.0005 > breakaway  # it turns with d_max lowered by 0.5 mm
    assert tool3.slip_out_separation() > d_max  # held there ...
    assert tool3.slip_out_separation() - d_max < 0.0001  # ... only just
    heavy = paper_tool("tool3", mass_scale=1.6)
    assert heavy.slip_out_separation() < d_max  # 60 % heavier: it would slip out there


def test_sliding_follows_eq5_with_the_papers_friction():
    """Coulomb + viscous, linear fingertips: the plant's acceleration is Eq. (5)."""
    p = PivotPlantParams(
        2e-3, 0.08, 0.11, friction="coulomb", deformation="linear", mu_static=0.05, sigma=0.05,
        finger_lag=1e-6, finger_max_rate=10.0,
    )  # fmt: skip
    model = PivotModel(2e-3, 0.08, 0.11, 0.05, 0.05, 175.0, 3871.0)
    d = p.separation_for_force(0.6)
    plant = PivotPlant(p, 0.3, separation0=d)
    plant.step(0.0, act(0.0, d))
    plant.stuck, plant.omega = False, -0.4  # sliding down
    w0, h = plant.omega, 1e-3
    plant.step(h, act(h, d))
    got = (plant.omega - w0) / h
    assert got == pytest.approx(pivot_acceleration(model, 0.3, w0, d), rel=0.03)


def test_stiction_holds_until_gravity_beats_mu_static():
    """Opening slowly, the tool breaks away where m g l cos(theta) = mu_s f_n."""
    p = paper_tool("tool2")
    theta0 = math.radians(30.0)
    tau = p.mass * G * p.com_distance * math.cos(theta0)
    d_break = p.separation_for_force(tau / p.mu_static)
    start = d_break - 0.0005
    plant = PivotPlant(p, theta0, separation0=start)

    def profile(t):
        return start + 0.5e-3 * t  # 0.5 mm/s

    times, angles = drive(plant, profile, 1.4)
    moved = np.argmax(np.abs(angles - theta0) > 1e-6)
    assert moved > 0
    lag = p.finger_lag * 0.5e-3  # the fingertips trail a ramp by rate * time constant
    assert profile(times[moved]) - lag == pytest.approx(d_break, abs=2e-5)
    # Stribeck: once it slides the friction falls, so it keeps going (it slips),
    # at the pace Table II's viscous term allows
    assert angles[-1] < theta0 - math.radians(1.5)
    assert np.all(np.diff(angles[moved:]) <= 0.0)


def test_closing_stops_the_tool_and_it_sticks():
    p = paper_tool("tool1")
    open_d = p.separation_for_force(0.3 * p.mass * G * p.com_distance / p.mu_kinetic)
    plant = PivotPlant(p, math.radians(40.0), separation0=open_d)
    drive(plant, lambda t: open_d, 0.2)
    assert plant.omega < -0.1 and not plant.stuck
    tight = p.separation_for_force(20.0)
    drive(plant, lambda t: tight, 0.3)
    assert plant.stuck and plant.omega == 0.0
    held = plant.theta
    drive(plant, lambda t: tight, 0.5)
    assert plant.theta == held


def test_coulomb_has_no_stiction_bump():
    p = paper_tool("tool1", friction="coulomb")
    tau = p.mass * G * p.com_distance  # at theta = 0
    d_kinetic = p.separation_for_force(tau / p.mu_kinetic)
    plant = PivotPlant(p, 0.0, separation0=d_kinetic + 2e-5)
    drive(plant, lambda t: d_kinetic + 2e-5, 0.1)
    assert plant.theta < 0.0  # Coulomb breaks away at mu_kinetic already


def test_opening_past_the_slip_out_point_drops_the_tool():
    p = paper_tool("tool3")
    out = p.slip_out_separation()
    assert p.normal_force(out) * 2 * p.grip_friction == pytest.approx(p.mass * G)
    plant = PivotPlant(p, 0.2, separation0=out - 1e-4)
    drive(plant, lambda t: out - 1e-4, 0.5)  # just inside: held
    assert plant.dropped is None
    with pytest.raises(GraspLostError, match="slipped out of the pinch"):
        drive(plant, lambda t: out + 1e-3, 1.0)
    with pytest.raises(GraspLostError, match="already dropped"):
        plant.step(0.01, act(2.0, out))


def test_fingers_lag_the_gripper_with_a_speed_limit():
    p = paper_tool("tool1", finger_lag=0.05, finger_max_rate=0.01)
    plant = PivotPlant(p, 0.0, separation0=0.030)
    drive(plant, lambda t: 0.0302, 0.05)  # small step: first-order lag
    assert plant.finger_separation == pytest.approx(0.030 + 0.0002 * (1 - math.exp(-1)), rel=1e-3)
    plant2 = PivotPlant(p, 0.0, separation0=0.030)
    drive(plant2, lambda t: 0.036, 0.1)  # large step: speed-limited
    assert plant2.finger_separation == pytest.approx(0.031, abs=1e-6)


def test_halving_the_step_does_not_change_the_motion():
    """Stick-slip under an opening-closing cycle, at the default step and half of it."""

    def run(step):
        p = paper_tool("tool2", step=step)
        d_a = p.separation_for_force(0.5)
        d_b = p.separation_for_force(4.0)
        plant = PivotPlant(p, math.radians(45.0), separation0=d_b)

        def profile(t):  # open, close, open, close: two stick-slip episodes
            return d_a if (t % 1.0) < 0.5 else d_b

        return drive(plant, profile, 2.0)[1]

    coarse, fine = run(2e-4), run(1e-4)
    assert coarse[0] - coarse[-1] > math.radians(5.0)  # it really moved
    assert np.max(np.abs(coarse - fine)) < math.radians(0.2)
    assert abs(coarse[-1] - fine[-1]) < math.radians(0.1)


def test_bad_parameters_are_rejected():
    with pytest.raises(ConfigurationError, match="friction"):
        PivotPlantParams(1e-3, 0.05, 0.1, friction="lugre")
    with pytest.raises(ConfigurationError, match="mu_static"):
        PivotPlantParams(1e-3, 0.05, 0.1, mu_static=0.01)
    with pytest.raises(ConfigurationError, match="step"):
        PivotPlantParams(1e-3, 0.05, 0.1, step=0.0)
