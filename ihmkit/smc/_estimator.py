"""The velocity estimator of Sec. V of the gravity-pivoting paper.

The camera gives the tool's angle at 30 fps; a Kalman filter on a constant-velocity
model (white-noise acceleration) gives ``thetadot`` for the sliding surface, Eq. (8).
Between camera frames the filter predicts, so the controller can tick faster than the
camera.

The gain is the filter's steady-state gain for the camera's frame period, computed
once with filterpy's :class:`~filterpy.kalman.KalmanFilter` (the ``filter`` extra) by
running its predict/update recursion to convergence. Each tick then costs a handful of
float operations (filterpy's ``predict`` + ``update``, as the object's methods or as the
pure functions, cost about 18-22 us on the development machine: the whole 20 us budget
of a tick): with a fixed frame period the steady-state filter *is* the Kalman
filter once its covariance has converged (about a second of frames), and the tool
starts at rest in the grasp, where the initial state ``[theta_0, 0]`` is exact.
"""

from __future__ import annotations

import math

from ihmkit._optional import require
from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = ["steady_state_gain", "AngleVelocityEstimator"]


def steady_state_gain(
    frame_period: float, angle_std: float, accel_std: float, *, tol: float = 1e-12
) -> tuple[float, float]:
    """Steady-state Kalman gain ``(k_theta, k_omega)`` of the constant-velocity filter.

    State ``x = [theta, thetadot]``, ``F = [[1, T], [0, 1]]``, ``H = [1, 0]``,
    ``R = angle_std^2``, ``Q`` the discrete white-noise acceleration of variance
    ``accel_std^2`` (filterpy's ``Q_discrete_white_noise``).

    Parameters
    ----------
    frame_period : float
        ``T``, s between measurements.
    angle_std : float
        Measurement noise, rad.
    accel_std : float
        Process noise: standard deviation of the unmodelled acceleration, rad/s^2.
    """
    period = check_scalar("frame_period", frame_period, positive=True)
    r = check_scalar("angle_std", angle_std, positive=True)
    q = check_scalar("accel_std", accel_std, positive=True)
    kalman = require("filterpy.kalman")
    common = require("filterpy.common")
    import numpy as np

    kf = kalman.KalmanFilter(dim_x=2, dim_z=1)
    kf.F = np.array([[1.0, period], [0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0]])
    kf.R = np.array([[r * r]])
    kf.Q = common.Q_discrete_white_noise(2, dt=period, var=q * q)
    kf.P = np.diag([r * r, (10.0 * r / period) ** 2])
    last = None
    for _ in range(10_000):
        kf.predict()
        kf.update(np.array([[0.0]]))
        gain = (float(kf.K[0, 0]), float(kf.K[1, 0]))
        if last is not None and abs(gain[0] - last[0]) + abs(gain[1] - last[1]) * period < tol:
            return gain
        last = gain
    raise ConfigurationError(  # pragma: no cover - the recursion converges for any q, r > 0
        f"the Kalman gain did not converge (T={period}, r={r}, q={q})"
    )


class AngleVelocityEstimator:
    """Angle and angular velocity of the tool from stamped angle measurements.

    Parameters
    ----------
    frame_period : float
        The camera's frame period, s (1/30 in the paper).
    angle_std : float
        Standard deviation of a measured angle, rad.
    accel_std : float
        Process noise, rad/s^2 (larger: faster, noisier velocity).

    Notes
    -----
    :meth:`update` takes the clock time of the tick and the latest measurement with its
    stamp; a stamp already seen is not measured again (the filter predicts to the tick's
    time). Measurements must be finite and neither the ticks' times nor the stamps may
    go backwards: either raises :class:`~ihmkit.errors.ConfigurationError`.
    """

    __slots__ = ("gain", "frame_period", "_theta", "_omega", "_t_meas", "_t_last", "_stamp")

    def __init__(
        self, frame_period: float = 1.0 / 30.0, angle_std: float = 0.003, accel_std: float = 3.0
    ) -> None:
        self.frame_period = check_scalar("frame_period", frame_period, positive=True)
        self.gain = steady_state_gain(self.frame_period, angle_std, accel_std)
        self.reset()

    def reset(self) -> None:
        """Forget everything: the next measurement initialises ``[theta, 0]``."""
        self._theta = math.nan
        self._omega = 0.0
        self._t_meas = -math.inf
        self._t_last = -math.inf
        self._stamp = None

    @property
    def initialised(self) -> bool:
        return self._theta == self._theta

    def update(self, time: float, angle: float, stamp: float | None = None) -> tuple[float, float]:
        """Take the latest measurement and return ``(theta, thetadot)`` at ``time``.

        Parameters
        ----------
        time : float
            Clock time of this tick, s.
        angle : float
            The latest measured angle, rad.
        stamp : float, optional
            When ``angle`` was observed, s (default ``time``: a fresh measurement).
        """
        if not (time >= self._t_last and time < math.inf):
            raise ConfigurationError(
                f"time must be finite and not go backwards: got {time!r} after {self._t_last!r}"
            )
        if not math.isfinite(angle):
            raise ConfigurationError(f"measured angle must be finite, got {angle!r}")
        if stamp is None or time < stamp <= time + 1e-9:  # a clock's rounding
            stamp = time
        elif not (self._t_meas <= stamp <= time):
            raise ConfigurationError(
                f"measurement stamp {stamp!r} must lie between the last one "
                f"({self._t_meas!r}) and the tick's time ({time!r})"
            )
        self._t_last = time
        if stamp != self._stamp:
            self._stamp = stamp
            if self._theta != self._theta:  # first measurement: at rest in the grasp
                self._theta = angle
                self._omega = 0.0
            else:
                h = stamp - self._t_meas
                prior = self._theta + self._omega * h
                residual = angle - prior
                self._theta = prior + self.gain[0] * residual
                self._omega += self.gain[1] * residual
            self._t_meas = stamp
        return self._theta + self._omega * (time - self._t_meas), self._omega
