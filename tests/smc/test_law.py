"""The sliding-mode law of Eqs. (8)-(12) and the controllers' ticks."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.smc import (
    TABLE_II,
    PIController,
    PIParams,
    SlidingModeController,
    SlidingModeParams,
    boundary_layer_bound,
    gripper_velocity,
    pivot_acceleration,
    sat,
    sliding_mode_separation,
    sliding_surface,
)
from ihmkit.state import HandState, Pose2D

WIDE = SlidingModeParams(d_min=0.0, d_max=0.2, lam=3.0, phi=0.1)


def test_sat_is_eq10():
    assert [sat(z) for z in (-3.0, -1.0, -0.25, 0.0, 0.5, 1.0, 7.0)] == [
        -1.0, -1.0, -0.25, 0.0, 0.5, 1.0, 1.0
    ]  # fmt: skip


def test_law_makes_sdot_the_boundary_layer_dynamics(rng):
    """With the exact model, u_d of Eqs. (9)-(11) gives sdot = -k_s sat(s / phi)."""
    for _ in range(300):
        theta = rng.uniform(-1.2, 1.2)
        omega = -rng.uniform(1e-3, 1.0)  # falling: sgn(thetadot) = -1
        theta_d, omega_d, alpha_d = theta + rng.normal(0, 0.1), rng.normal(0, 0.3), rng.normal()
        u_d, s, clipped = sliding_mode_separation(
            TABLE_II, WIDE, -1.0, theta, omega, theta_d, omega_d, alpha_d
        )
        assert not clipped
        assert s == sliding_surface(3.0, theta - theta_d, omega - omega_d)
        accel = pivot_acceleration(TABLE_II, theta, omega, u_d)
        sdot = accel - alpha_d + 3.0 * (omega - omega_d)
        assert sdot == pytest.approx(-600.0 * sat(s / 0.1), abs=1e-6)


def test_law_saturates_to_the_window():
    params = SlidingModeParams(d_min=0.040, d_max=0.0455)
    far_behind = sliding_mode_separation(TABLE_II, params, -1.0, 1.0, 0.0, 0.0, -0.3, 0.0)
    assert far_behind == (0.0455, pytest.approx(0.0 + 0.3 + 3.0), True)  # open: let it fall
    far_ahead = sliding_mode_separation(TABLE_II, params, -1.0, 0.0, -0.5, 1.0, 0.0, 0.0)
    assert far_ahead[0] == 0.040 and far_ahead[2]  # squeeze


def test_gripper_velocity_is_eq12():
    assert gripper_velocity(4.0, 0.041, 0.043) == pytest.approx(0.008)


def test_boundary_layer_bound():
    assert boundary_layer_bound(SlidingModeParams(0.04, 0.045, lam=4.0, phi=0.2)) == (0.05, 0.4)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(d_min=0.045, d_max=0.040), "d_min < d_max"),
        (dict(d_min=0.040, d_max=0.040), "d_min < d_max"),
        (dict(d_min=0.04, d_max=0.045, k_s=-600.0), "k_s must be > 0"),
        (dict(d_min=0.04, d_max=0.045, lam=0.0), "lam must be > 0"),
        (dict(d_min=0.04, d_max=0.045, phi=math.nan), "phi must be finite"),
        (dict(d_min=0.04, d_max=0.045, k_v=-4.0), "k_v must be > 0"),
    ],
    ids=["inverted", "empty", "k_s", "lambda", "phi", "k_v"],
)
def test_bad_parameters_are_rejected(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        SlidingModeParams(**kwargs)


def test_bad_pi_parameters_are_rejected():
    with pytest.raises(ConfigurationError, match="d_min < d_max"):
        PIParams(d_min=0.05, d_max=0.04)
    with pytest.raises(ConfigurationError, match="k_i must be positive"):
        PIParams(d_min=0.04, d_max=0.045, k_i=-1.0)


def state(t, theta, d=0.042):
    return HandState(t, [d], [0.0], object_pose=Pose2D(0.0, 0.0, theta), names=("gripper",))


def test_tick_commands_the_velocity_loop_inside_the_window():
    params = SlidingModeParams(d_min=0.040, d_max=0.0455)
    ctl = SlidingModeController(0.0, params, period=0.01)
    cmd = ctl.tick(state(5.0, math.radians(45.0)))
    assert ctl.reference is not None and ctl.reference.start == 5.0
    # at rest on the reference: s = 0; u_d balances the model's gravity at 45 deg
    assert cmd.s == pytest.approx(0.0)
    mgl = TABLE_II.mass * TABLE_II.gravity * TABLE_II.com_distance
    want = (175.0 - mgl * math.cos(math.radians(45.0)) / 0.05) / 3871.0
    assert cmd.u_d == pytest.approx(want, rel=1e-9)
    assert cmd.u_v == pytest.approx(-4.0 * (0.042 - want))
    assert cmd.separation == pytest.approx(0.042 + cmd.u_v * 0.01)
    # the separation is measured from the actuator named "gripper"
    two = HandState(5.01, [1.0, 0.0455], [0, 0], object_pose=Pose2D(0, 0, 0.78),
                    names=("wrist", "gripper"))  # fmt: skip
    ctl2 = SlidingModeController(0.0, params)
    assert ctl2.tick(two).separation <= 0.0455


def test_ticks_reject_bad_input():
    params = SlidingModeParams(d_min=0.040, d_max=0.0455)
    ctl = SlidingModeController(0.0, params)
    with pytest.raises(ConfigurationError, match="no object pose"):
        ctl.tick(HandState(0.0, [0.04], [0.0], names=("gripper",)))
    with pytest.raises(InfeasibleStateError, match="gravity cannot"):
        SlidingModeController(math.radians(80.0), params).tick(state(0.0, 0.2))
    ctl.tick(state(1.0, 0.5))
    with pytest.raises(ConfigurationError, match="backwards"):
        ctl.tick(state(0.5, 0.5))
    with pytest.raises(ConfigurationError, match="SlidingModeParams"):
        SlidingModeController(0.0, PIParams(0.04, 0.045))


def test_pi_opens_while_the_tool_lags_and_freezes_its_integral_when_clipped():
    ctl = PIController(0.0, PIParams(d_min=0.040, d_max=0.0455, k_p=0.01, k_i=0.01))
    first = ctl.tick(state(0.0, 0.8))
    assert first.u_d == pytest.approx(0.040)
    cmds = [ctl.tick(state(0.01 * k, 0.8)) for k in range(1, 400)]  # stuck: it lags more
    u = np.array([c.u_d for c in cmds])
    assert np.all(np.diff(u) >= -1e-15) and u[-1] == 0.0455
    assert cmds[-1].saturated


@pytest.mark.parametrize("kind", ["smc", "pi"])
def test_controllers_hold_d_min_once_the_tool_has_arrived(kind):
    """d_min is where friction stops the tool at theta_d(t_f) (Sec. III-A): once the
    estimate reaches the target the command is d_min, and stays so (gravity cannot bring
    an overshoot back); with hold_on_arrival=False the law keeps acting."""

    def make(hold):
        if kind == "smc":
            return SlidingModeController(
                0.0, SlidingModeParams(d_min=0.040, d_max=0.0455, hold_on_arrival=hold)
            )
        return PIController(0.0, PIParams(d_min=0.040, d_max=0.0455, hold_on_arrival=hold))

    held, free = make(True), make(False)
    # at rest at the start, arrives (just past) at once, then reads 0.6 deg above the
    # target long after the reference has ended (noise, or a tool nudged back)
    ticks = [(0.01 * k, 0.3) for k in range(5)] + [(0.05 + 0.01 * k, -0.002) for k in range(5)]
    ticks += [(8.0 + 0.01 * k, 0.01) for k in range(300)]
    for k, (t, theta) in enumerate(ticks):
        a = held.tick(state(t, theta, d=0.0452))
        b = free.tick(state(t, theta, d=0.0452))
        if k < 5:
            assert not held.feedback.arrived and a.u_d == b.u_d
    assert held.feedback.arrived
    assert a.u_d == 0.040 and a.separation < 0.0452 and not a.saturated
    assert b.u_d > 0.040  # the law alone commands more than the window's bottom
