"""The reference trajectory: a trapezoid through a critically damped filter."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.smc import reference_trajectory, trapezoidal_velocity


def test_trapezoid_covers_its_distance_and_respects_its_limits():
    t = np.arange(0.0, 10.0, 1e-4)
    for distance in (-1.0, 0.05, 2.0):
        v = np.array([trapezoidal_velocity(x, distance, 0.3, 0.5) for x in t])
        assert np.sum(v) * 1e-4 == pytest.approx(distance, rel=1e-3)
        assert np.max(np.abs(v)) <= 0.3 + 1e-12
        assert np.max(np.abs(np.diff(v))) <= 0.5 * 1e-4 + 1e-12


def test_reference_matches_an_independent_integration():
    """Against scipy's ODE solver on the continuous filter fed the exact trapezoid."""
    from scipy.integrate import solve_ivp

    theta0, target, wn = math.radians(60.0), 0.0, 3.0
    ref = reference_trajectory(theta0, target, max_velocity=0.25, acceleration=0.5,
                               natural_frequency=wn, dt=0.002)  # fmt: skip
    distance = target - theta0

    def rhs(t, x):
        u = trapezoidal_velocity(t, distance, 0.25, 0.5)
        return [x[1], x[2], wn * wn * (u - x[1]) - 2.0 * wn * x[2]]

    times = np.linspace(0.0, ref.duration, 400)
    sol = solve_ivp(rhs, (0.0, ref.duration), [theta0, 0.0, 0.0], t_eval=times,
                    max_step=0.002, rtol=1e-9, atol=1e-12)  # fmt: skip
    got = np.array([ref.at(t) for t in times]).T
    np.testing.assert_allclose(got[0], sol.y[0], atol=2e-3)
    np.testing.assert_allclose(got[1], sol.y[1], atol=3e-3)
    np.testing.assert_allclose(got[2], sol.y[2], atol=2e-2)


def test_reference_starts_at_rest_ends_on_target_and_never_overshoots():
    theta0 = math.radians(50.0)
    ref = reference_trajectory(theta0, 0.0, start=3.0)
    assert ref.at(0.0) == (theta0, 0.0, 0.0)  # before the start: held
    assert ref.at(3.0)[0] == theta0
    assert ref.target == pytest.approx(0.0, abs=1e-4)
    assert ref.at(1e6) == (ref.theta[-1], ref.omega[-1], ref.alpha[-1])
    theta = np.array(ref.theta)
    assert np.all(np.diff(theta) <= 1e-12)  # critically damped: monotone, no overshoot
    assert theta.min() >= -1e-9
    # the samples are consistent: omega is theta's derivative, alpha omega's
    np.testing.assert_allclose(np.gradient(theta, ref.dt), ref.omega, atol=2e-3)
    np.testing.assert_allclose(np.gradient(np.array(ref.omega), ref.dt), ref.alpha, atol=2e-2)


def test_bad_reference_inputs_are_rejected():
    with pytest.raises(ConfigurationError, match="max_velocity"):
        reference_trajectory(0.5, 0.0, max_velocity=-1.0)
    with pytest.raises(ConfigurationError, match="finite"):
        reference_trajectory(float("nan"), 0.0)
    with pytest.raises(ConfigurationError, match="too coarse"):
        reference_trajectory(0.5, 0.0, dt=0.5)
