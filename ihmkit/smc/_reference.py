"""The reference trajectory of Sec. IV of the gravity-pivoting paper.

A trapezoidal angular-velocity profile from ``theta0`` to ``theta_f`` is the input of a
critically damped second-order filter of unit DC gain; the filter's output is the
reference velocity ``thetadot_d``, its integral the reference angle ``theta_d`` and its
derivative ``thetaddot_d``: the ``x_d(t)`` of Eq. (8) and the ``thetaddot_d`` of
Eq. (11). The filter is designed and discretised with python-control (the ``control``
extra).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ihmkit._optional import require
from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = ["ReferenceTrajectory", "trapezoidal_velocity", "reference_trajectory"]


def trapezoidal_velocity(
    t: float, distance: float, max_velocity: float, acceleration: float
) -> float:
    """Velocity of a trapezoidal profile that covers ``distance`` (signed), rad/s.

    It accelerates at ``acceleration`` to ``max_velocity``, cruises, and decelerates to
    rest; a short move whose cruise would be empty becomes a triangle.
    """
    d = abs(distance)
    if d == 0.0 or t <= 0.0:
        return 0.0
    v = max_velocity
    ta = v / acceleration
    if acceleration * ta * ta > d:  # triangle: never reaches max_velocity
        ta = math.sqrt(d / acceleration)
        v = acceleration * ta
    tc = d / v - ta  # cruise time
    total = 2.0 * ta + tc
    if t < ta:
        out = acceleration * t
    elif t < ta + tc:
        out = v
    elif t < total:
        out = v - acceleration * (t - ta - tc)
    else:
        out = 0.0
    return math.copysign(out, distance)


@dataclass(frozen=True, slots=True)
class ReferenceTrajectory:
    """Sampled reference ``(theta_d, thetadot_d, thetaddot_d)`` from ``start``.

    Built by :func:`reference_trajectory`. :meth:`at` interpolates linearly between
    samples and holds the final sample (the target, at rest) after the end.

    Parameters
    ----------
    start : float
        Clock time of the first sample, s.
    dt : float
        Sample period, s.
    theta, omega, alpha : tuple of float
        Samples of the angle (rad), velocity (rad/s) and acceleration (rad/s^2).
    """

    start: float
    dt: float
    theta: tuple[float, ...]
    omega: tuple[float, ...]
    alpha: tuple[float, ...]

    @property
    def duration(self) -> float:
        """Time from ``start`` to the last sample, s."""
        return (len(self.theta) - 1) * self.dt

    @property
    def target(self) -> float:
        """The final angle, rad."""
        return self.theta[-1]

    def at(self, time: float) -> tuple[float, float, float]:
        """``(theta_d, thetadot_d, thetaddot_d)`` at clock ``time`` (plain floats)."""
        u = (time - self.start) / self.dt
        if u <= 0.0:
            return self.theta[0], self.omega[0], self.alpha[0]
        i = int(u)
        last = len(self.theta) - 1
        if i >= last:
            return self.theta[last], self.omega[last], self.alpha[last]
        w = u - i
        th, om, al = self.theta, self.omega, self.alpha
        return (
            th[i] + w * (th[i + 1] - th[i]),
            om[i] + w * (om[i + 1] - om[i]),
            al[i] + w * (al[i + 1] - al[i]),
        )


def reference_trajectory(
    theta0: float,
    theta_f: float,
    *,
    max_velocity: float = 0.25,
    acceleration: float = 0.5,
    natural_frequency: float = 3.0,
    dt: float = 0.005,
    start: float = 0.0,
    settle: float | None = None,
) -> ReferenceTrajectory:
    """The paper's reference: a trapezoidal velocity through a critically damped filter.

    The filter is ``G(s) = wn^2 / (s + wn)^2`` (critically damped, unit DC gain) from the
    trapezoidal velocity to ``thetadot_d``; with the integrator in front and the
    derivative behind, the state ``[theta_d, thetadot_d, thetaddot_d]`` is simulated as
    one python-control state-space system discretised with a zero-order hold. The
    trapezoid's samples are scaled so that their sum covers ``theta_f - theta0``
    exactly; unit DC gain then makes ``theta_d`` end at ``theta_f``.

    Parameters
    ----------
    theta0, theta_f : float
        Start and target angles, rad.
    max_velocity : float
        Cruise speed of the trapezoid, rad/s.
    acceleration : float
        Its acceleration and deceleration, rad/s^2.
    natural_frequency : float
        ``wn`` of the filter, rad/s.
    dt : float
        Sample period, s.
    start : float
        Clock time at which the reference starts, s.
    settle : float, optional
        Time simulated after the trapezoid ends, s (default ``10 / wn``).

    Returns
    -------
    ReferenceTrajectory
    """
    theta0 = check_scalar("theta0", theta0)
    theta_f = check_scalar("theta_f", theta_f)
    vmax = check_scalar("max_velocity", max_velocity, positive=True)
    acc = check_scalar("acceleration", acceleration, positive=True)
    wn = check_scalar("natural_frequency", natural_frequency, positive=True)
    dt = check_scalar("dt", dt, positive=True)
    start = check_scalar("start", start)
    settle = 10.0 / wn if settle is None else check_scalar("settle", settle, nonnegative=True)
    if dt * wn > 0.5:
        raise ConfigurationError(
            f"dt = {dt} s is too coarse for natural_frequency = {wn} rad/s (need dt * wn <= 0.5)"
        )
    control = require("control")
    import numpy as np

    distance = theta_f - theta0
    move = _move_time(abs(distance), vmax, acc)
    n = int(math.ceil((move + settle) / dt)) + 1
    u = np.array([trapezoidal_velocity(k * dt, distance, vmax, acc) for k in range(n)])
    if distance != 0.0:
        u *= distance / (u.sum() * dt)
    a = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -wn * wn, -2.0 * wn]]
    b = [[0.0], [0.0], [wn * wn]]
    sysd = control.c2d(control.ss(a, b, np.eye(3), np.zeros((3, 1))), dt, method="zoh")
    resp = control.forced_response(
        sysd, timepts=np.arange(n) * dt, inputs=u, initial_state=[theta0, 0.0, 0.0]
    )
    y = np.asarray(resp.outputs)
    return ReferenceTrajectory(
        start, dt, tuple(y[0].tolist()), tuple(y[1].tolist()), tuple(y[2].tolist())
    )


def _move_time(d: float, vmax: float, acc: float) -> float:
    if d == 0.0:
        return 0.0
    ta = vmax / acc
    v = vmax
    if acc * ta * ta > d:
        ta = math.sqrt(d / acc)
        v = acc * ta
    return 2.0 * ta + (d / v - ta)
