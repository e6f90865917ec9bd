"""Tick-by-tick gravity-pivoting controllers: the sliding mode and a PI baseline.

Each controller turns the current :class:`~ihmkit.state.HandState` (the gripper's
separation as its actuator position, the tool's angle as the pose's ``theta``) into a
:class:`PivotCommand`: the separation to command now, through the gripper velocity loop
of Eq. (12) of the gravity-pivoting paper. The same object runs on a simulated or a
real gripper: it sees only what the hand's interfaces measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.smc._estimator import AngleVelocityEstimator
from ihmkit.smc._law import SlidingModeParams, _check_window, sliding_mode_separation
from ihmkit.smc._model import TABLE_II, PivotModel
from ihmkit.smc._reference import ReferenceTrajectory, reference_trajectory
from ihmkit.state import HandState

__all__ = [
    "PivotCommand",
    "ReferenceDesign",
    "SlidingModeController",
    "PIParams",
    "PIController",
]


@dataclass(frozen=True, slots=True)
class PivotCommand:
    """What one tick decided (plain floats; m, rad, s).

    Parameters
    ----------
    separation : float
        The separation to command now, m (inside the window).
    u_d : float
        The law's separation command (Eq. 9 for the sliding mode), m.
    u_v : float
        The gripper velocity of Eq. (12), m/s.
    s : float
        The sliding variable of Eq. (8), rad/s (the PI's angle error, rad).
    theta, omega : float
        The estimator's angle, rad, and velocity, rad/s.
    theta_d, omega_d : float
        The reference, rad and rad/s.
    saturated : bool
        Whether the window clipped ``u_d``.
    """

    separation: float
    u_d: float
    u_v: float
    s: float
    theta: float
    omega: float
    theta_d: float
    omega_d: float
    saturated: bool


@dataclass(frozen=True, slots=True)
class ReferenceDesign:
    """How the reference is built from the measured start angle (see
    :func:`~ihmkit.smc.reference_trajectory`).

    The paper gives no numbers. The default cruise, 0.15 rad/s, is within what gravity
    alone can drive the lightest tool to against Table II's viscous friction
    (``m g l cos 45 / sigma`` = 0.22 rad/s for tool 1), and makes a 45 deg turn last
    about 5.5 s, as the paper's Fig. 4 (the tool still tracking at t = 5 s) suggests.
    """

    max_velocity: float = 0.15
    acceleration: float = 0.5
    natural_frequency: float = 3.0
    dt: float = 0.005

    def __post_init__(self) -> None:
        for name in ("max_velocity", "acceleration", "natural_frequency", "dt"):
            value = check_scalar(f"ReferenceDesign.{name}", getattr(self, name), positive=True)
            object.__setattr__(self, name, value)


def _gravity_direction(theta0: float, target: float) -> float:
    """``sgn(thetadot)`` for a move gravity can make, else :class:`InfeasibleStateError`."""
    if target == theta0:
        return -1.0 if math.cos(theta0) >= 0.0 else 1.0
    direction = 1.0 if target > theta0 else -1.0
    # gravity's torque -m g l cos(theta) must push along the move over the whole path
    lo, hi = min(theta0, target), max(theta0, target)
    if direction < 0.0:
        ok = -math.pi / 2.0 < lo and hi < math.pi / 2.0
    else:
        ok = math.pi / 2.0 < lo and hi < 3.0 * math.pi / 2.0
    if not ok:
        raise InfeasibleStateError(
            f"gravity cannot turn the tool from {math.degrees(theta0):.1f} deg to "
            f"{math.degrees(target):.1f} deg: it pulls towards -90 deg and the move must not "
            "cross the vertical"
        )
    return direction


class _Feedback:
    """The measured side shared by both controllers (composition, not a base class)."""

    __slots__ = ("target", "design", "estimator", "reference", "direction", "index", "arrived")

    def __init__(self, target: float, design: ReferenceDesign, estimator) -> None:
        self.target = check_scalar("target", target)
        if not isinstance(design, ReferenceDesign):
            raise ConfigurationError(f"reference must be a ReferenceDesign, got {design!r}")
        self.design = design
        self.estimator = estimator if estimator is not None else AngleVelocityEstimator()
        self.reference: ReferenceTrajectory | None = None
        self.direction = 0.0
        self.index = 0
        self.arrived = False

    def read(self, state: HandState, pose_stamp: float | None) -> tuple[float, float, float]:
        """``(separation, theta_hat, omega_hat)``; builds the reference at the first call."""
        if not isinstance(state, HandState):
            raise ConfigurationError(f"state must be a HandState, got {state!r}")
        pose = state.object_pose
        if pose is None:
            raise ConfigurationError("the HandState has no object pose: no tool angle to track")
        if self.reference is None:
            self.index = state.names.index("gripper") if "gripper" in state.names else 0
            if state.positions.shape[0] <= self.index:
                raise ConfigurationError("the HandState has no gripper separation")
            self.direction = _gravity_direction(pose.theta, self.target)
            d = self.design
            self.reference = reference_trajectory(
                pose.theta,
                self.target,
                max_velocity=d.max_velocity,
                acceleration=d.acceleration,
                natural_frequency=d.natural_frequency,
                dt=d.dt,
                start=state.time,
            )
        theta, omega = self.estimator.update(state.time, pose.theta, pose_stamp)
        if self.direction * (theta - self.target) >= 0.0:
            self.arrived = True  # reached or passed: gravity cannot bring it back
        return float(state.positions[self.index]), theta, omega


def _velocity_loop(k_v, lo, hi, max_rate, period, d, u_d) -> tuple[float, float]:
    u_v = -k_v * (d - u_d)  # Eq. (12)
    if max_rate is not None:
        u_v = max(-max_rate, min(max_rate, u_v))
    goal = d + u_v * period
    return (lo if goal < lo else (hi if goal > hi else goal)), u_v


class SlidingModeController:
    """The boundary-layer sliding-mode controller of Sec. IV of the gravity-pivoting paper.

    Parameters
    ----------
    target : float
        ``theta_d(t_f)``, rad.
    params : SlidingModeParams
        Gains and window.
    model : PivotModel
        The controller's model for ``f_hat`` and ``b_hat`` (Table II by default).
    period : float
        The tick period, s: the velocity of Eq. (12) is commanded as the separation it
        reaches in one period.
    reference : ReferenceDesign
        The reference's trapezoid and filter.
    estimator : AngleVelocityEstimator, optional
        The velocity estimator (default: 30 fps camera).
    """

    def __init__(
        self,
        target: float,
        params: SlidingModeParams,
        *,
        model: PivotModel = TABLE_II,
        period: float = 0.01,
        reference: ReferenceDesign | None = None,
        estimator: AngleVelocityEstimator | None = None,
    ) -> None:
        if not isinstance(params, SlidingModeParams):
            raise ConfigurationError(f"params must be SlidingModeParams, got {params!r}")
        if not isinstance(model, PivotModel):
            raise ConfigurationError(f"model must be a PivotModel, got {model!r}")
        self.params = params
        self.model = model
        self.period = check_scalar("period", period, positive=True)
        self.feedback = _Feedback(target, reference or ReferenceDesign(), estimator)

    @property
    def reference(self) -> ReferenceTrajectory | None:
        """The reference, built at the first tick from the measured angle."""
        return self.feedback.reference

    def tick(self, state: HandState, pose_stamp: float | None = None) -> PivotCommand:
        """One control tick: estimate, Eqs. (8)-(11), Eq. (12); the command to send.

        Parameters
        ----------
        state : HandState
            The gripper's separation (the actuator named ``"gripper"``, else the first)
            and the tool's angle as ``object_pose.theta``.
        pose_stamp : float, optional
            When the pose was observed (the camera frame's stamp), s; ticks between
            frames then predict instead of measuring the same frame again.
        """
        fb = self.feedback
        d, theta, omega = fb.read(state, pose_stamp)
        theta_d, omega_d, alpha_d = fb.reference.at(state.time)
        p = self.params
        u_d, s, saturated = sliding_mode_separation(
            self.model, p, fb.direction, theta, omega, theta_d, omega_d, alpha_d
        )
        if p.hold_on_arrival and fb.arrived:
            u_d, saturated = p.d_min, False  # hold: d_min is where friction stops the tool
        goal, u_v = _velocity_loop(p.k_v, p.d_min, p.d_max, p.max_rate, self.period, d, u_d)
        return PivotCommand(goal, u_d, u_v, s, theta, omega, theta_d, omega_d, saturated)


@dataclass(frozen=True, slots=True)
class PIParams:
    """A PI controller on the angle error with the same window and velocity loop.

    ``u_d = d_min + k_p e + k_i int(e) dt``, ``e`` the angle by which the tool lags the
    reference along the move (rad), clipped to ``[d_min, d_max]`` with the integral
    frozen while clipped (anti-windup); then Eq. (12) with ``k_v``.

    Parameters
    ----------
    d_min, d_max : float
        The window, m.
    k_p : float
        m of separation per rad of error.
    k_i : float
        m per rad s.
    k_v : float
        Gain of Eq. (12), 1/s.
    max_rate : float or None
        Largest commanded separation rate, m/s.
    hold_on_arrival : bool
        As :class:`~ihmkit.smc.SlidingModeParams`: ``d_min`` once the tool has arrived.
    """

    d_min: float
    d_max: float
    k_p: float = 0.02
    k_i: float = 0.02
    k_v: float = 4.0
    max_rate: float | None = None
    hold_on_arrival: bool = True

    def __post_init__(self) -> None:
        for name in ("k_p", "k_i", "k_v"):
            value = getattr(self, name)
            out = check_scalar(f"PIParams.{name}", value)
            if out < 0.0 or (name == "k_v" and out == 0.0):
                raise ConfigurationError(f"PIParams.{name} must be positive, got {value!r}")
            object.__setattr__(self, name, out)
        _check_window(self)
        if self.max_rate is not None:
            rate = check_scalar("PIParams.max_rate", self.max_rate, positive=True)
            object.__setattr__(self, "max_rate", rate)


class PIController:
    """The baseline: a PI law on the angle, no model (see :class:`PIParams`).

    Parameters are those of :class:`SlidingModeController` without the model.
    """

    def __init__(
        self,
        target: float,
        params: PIParams,
        *,
        period: float = 0.01,
        reference: ReferenceDesign | None = None,
        estimator: AngleVelocityEstimator | None = None,
    ) -> None:
        if not isinstance(params, PIParams):
            raise ConfigurationError(f"params must be PIParams, got {params!r}")
        self.params = params
        self.period = check_scalar("period", period, positive=True)
        self.feedback = _Feedback(target, reference or ReferenceDesign(), estimator)
        self._integral = 0.0
        self._last_time: float | None = None

    @property
    def reference(self) -> ReferenceTrajectory | None:
        return self.feedback.reference

    def tick(self, state: HandState, pose_stamp: float | None = None) -> PivotCommand:
        """One tick of the PI law and Eq. (12); see :meth:`SlidingModeController.tick`."""
        fb = self.feedback
        d, theta, omega = fb.read(state, pose_stamp)
        theta_d, omega_d, _ = fb.reference.at(state.time)
        p = self.params
        lag = fb.direction * (theta_d - theta)  # > 0: the tool is behind the reference
        dt = 0.0 if self._last_time is None else state.time - self._last_time
        self._last_time = state.time
        u = p.d_min + p.k_p * lag + p.k_i * (self._integral + lag * dt)
        saturated = not p.d_min <= u <= p.d_max
        if not saturated:
            self._integral += lag * dt
        u_d = min(p.d_max, max(p.d_min, u))
        if p.hold_on_arrival and fb.arrived:
            u_d, saturated = p.d_min, False
        goal, u_v = _velocity_loop(p.k_v, p.d_min, p.d_max, p.max_rate, self.period, d, u_d)
        return PivotCommand(goal, u_d, u_v, lag, theta, omega, theta_d, omega_d, saturated)
