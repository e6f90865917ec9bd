"""The Kalman velocity estimator: filterpy's filter, predicting between frames."""

import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.smc import AngleVelocityEstimator, steady_state_gain


def test_matches_filterpys_kalman_filter_once_converged(rng):
    from filterpy.common import Q_discrete_white_noise
    from filterpy.kalman import KalmanFilter

    period, r, q = 1.0 / 30.0, 0.004, 0.5
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F = np.array([[1.0, period], [0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0]])
    kf.R *= r * r
    kf.Q = Q_discrete_white_noise(2, dt=period, var=q * q)
    est = AngleVelocityEstimator(period, r, q)
    z = 1.0 + 0.2 * np.arange(300) * period + rng.normal(0.0, r, 300)
    kf.x = np.array([[z[0]], [0.0]])
    kf.P = np.diag([r * r, 1e-12])  # start the object converged: both are the same filter
    for _ in range(2000):  # let the covariance reach steady state
        kf.predict()
        kf.update(np.array([[0.0]]))
    kf.x = np.array([[z[0]], [0.0]])
    est.update(0.0, z[0])
    for k in range(1, 300):
        kf.predict()
        kf.update(np.array([[z[k]]]))
        theta, omega = est.update(k * period, z[k])
        assert theta == pytest.approx(kf.x[0, 0], abs=1e-9)
        assert omega == pytest.approx(kf.x[1, 0], abs=1e-7)
    assert omega == pytest.approx(0.2, abs=0.05)
    assert est.gain == pytest.approx((kf.K[0, 0], kf.K[1, 0]), rel=1e-6)


def test_predicts_between_frames_and_measures_each_frame_once():
    est = AngleVelocityEstimator(0.1, 0.001, 1.0)
    for k in range(100):  # a tool turning at -0.5 rad/s, frames at 10 Hz
        stamp = 0.1 * k
        est.update(stamp, 1.0 - 0.05 * k, stamp=stamp)
    theta, omega = est.update(9.93, 1.0 - 0.05 * 99, stamp=stamp)  # same frame, later tick
    assert omega == pytest.approx(-0.5, abs=1e-3)
    assert theta == pytest.approx(1.0 - 0.5 * 9.93, abs=1e-3)
    again = est.update(9.96, 123.0, stamp=stamp)  # the stamp says: not a new measurement
    assert again[1] == omega


def test_first_measurement_starts_at_rest():
    est = AngleVelocityEstimator()
    assert not est.initialised
    assert est.update(2.0, 0.7) == (0.7, 0.0)
    assert est.initialised


@pytest.mark.parametrize("angle", [math.nan, math.inf], ids=["nan", "inf"])
def test_rejects_non_finite_angles(angle):
    est = AngleVelocityEstimator()
    with pytest.raises(ConfigurationError, match="angle must be finite"):
        est.update(0.0, angle)


def test_rejects_time_going_backwards_and_stamps_from_the_future():
    est = AngleVelocityEstimator()
    est.update(1.0, 0.5)
    with pytest.raises(ConfigurationError, match="backwards"):
        est.update(0.9, 0.5)
    with pytest.raises(ConfigurationError, match="backwards"):
        est.update(math.nan, 0.5)
    with pytest.raises(ConfigurationError, match="stamp"):
        est.update(1.1, 0.5, stamp=1.2)
    with pytest.raises(ConfigurationError, match="stamp"):
        est.update(1.2, 0.5, stamp=0.5)  # older than the last measurement


def test_gain_rejects_bad_noise():
    with pytest.raises(ConfigurationError, match="angle_std"):
        steady_state_gain(1 / 30, 0.0, 1.0)
    with pytest.raises(ConfigurationError, match="frame_period"):
        AngleVelocityEstimator(-1.0)
