"""One gravity-pivoting episode on any hand: the gripper, the camera, the clock.

:func:`run_pivot_episode` ticks a :class:`~ihmkit.smc.SlidingModeController` (or the PI
baseline) through :func:`ihmkit.hw.loop.run_loop`, reading the tool's angle from the
hand's pose source and the separation from its gripper, and commanding the gripper. It
never reads a plant: the same call runs on :func:`ihmkit.sim.pivot_hand` with any
:class:`~ihmkit.sim.Plant`, or on a real gripper and camera.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from typing import Any

from ihmkit._validation import check_int, check_scalar
from ihmkit.errors import (
    CommunicationError,
    ConfigurationError,
    GraspLostError,
    HardwareFault,
    StaleFeedbackError,
)
from ihmkit.hw.interfaces import GripperBoard, PoseSource
from ihmkit.hw.loop import run_loop
from ihmkit.hw.safety import RunLog, Watchdog
from ihmkit.smc import (
    TABLE_II,
    AngleVelocityEstimator,
    PIController,
    PIParams,
    PivotModel,
    ReferenceDesign,
    SlidingModeController,
    SlidingModeParams,
)
from ihmkit.state import HandState

__all__ = ["PivotEpisode", "run_pivot_episode", "DEFAULT_WINDOW"]

DEFAULT_WINDOW = (175.0 / 3871.0 - 0.0061, 175.0 / 3871.0 - 0.0006)
"""``(d_min, d_max)``, m: the paper's 5.5 mm window, ending 0.6 mm inside the separation
where the Table II model's normal force vanishes (``f0 / k`` = 45.2 mm, the simulated
fingertips' first contact): just inside where the heaviest tool slips out of the
simulated pinch (0.55 mm), as the paper's ``d_max`` was (Sec. V, experiment 3)."""

_FINAL_WINDOW = 0.5  # s of measurements averaged for the final error


@dataclass(frozen=True, slots=True)
class PivotEpisode:
    """What one episode measured (rad, m, s; errors from the measured angle).

    Parameters
    ----------
    final_error : float or None
        ``|mean measured angle over the last 0.5 s - target|``, rad (None: no measurement).
    rms_error, max_error : float or None
        RMS and largest ``|theta_measured - theta_d|`` over the ticks, rad.
    dropped : bool
        Whether the tool left the grasp.
    reason : str
        ``"completed"``, ``"dropped"``, ``"measurements_stopped"`` or ``"fault"``.
    message : str
        The error that ended the run, if any.
    saturated_fraction : float
        Fraction of ticks whose ``u_d`` the window clipped.
    d_min, d_max : float
        The window, m.
    trajectory : dict of str to list of float
        Per tick: ``t`` (s from ``start``), ``theta`` (measured), ``theta_hat``,
        ``omega_hat``, ``theta_d``, ``omega_d``, ``u_d``, ``s`` (the sliding variable; the
        PI's lag), ``command`` and ``separation`` (measured).
    target : float
        The target, rad.
    start : float
        Clock time of the episode's start, s.
    ticks : int
        Ticks run.
    """

    final_error: float | None
    rms_error: float | None
    max_error: float | None
    dropped: bool
    reason: str
    message: str
    saturated_fraction: float
    d_min: float
    d_max: float
    target: float
    start: float
    ticks: int
    trajectory: dict[str, list[float]] = field(repr=False)

    def errors_deg(self) -> dict[str, float | None]:
        """The three errors in degrees (None stays None)."""
        return {
            name: None if value is None else math.degrees(value)
            for name, value in (
                ("final_error_deg", self.final_error),
                ("rms_error_deg", self.rms_error),
                ("max_error_deg", self.max_error),
            )
        }


def _devices(hand: Any):
    try:
        gripper, source, clock = hand.gripper, hand.pose_source, hand.clock
    except AttributeError as err:
        raise ConfigurationError(
            "hand must have gripper, pose_source, clock and sleep (or clock.sleep)"
        ) from err
    sleep = getattr(hand, "sleep", None) or getattr(clock, "sleep", None)
    if not isinstance(gripper, GripperBoard):
        raise ConfigurationError(f"hand.gripper must be a GripperBoard, got {gripper!r}")
    if not isinstance(source, PoseSource):
        raise ConfigurationError(f"hand.pose_source must be a PoseSource, got {source!r}")
    if not callable(clock) or not callable(sleep):
        raise ConfigurationError("hand.clock and its sleep must be callables")
    return gripper, source, clock, sleep


def run_pivot_episode(
    hand: Any,
    target: float,
    *,
    model: PivotModel | None = None,
    controller: str = "smc",
    d_min: float = DEFAULT_WINDOW[0],
    d_max: float = DEFAULT_WINDOW[1],
    lam: float = 3.0,
    phi: float = 0.2,
    k_s: float = 600.0,
    k_v: float = 4.0,
    k_p: float = 0.02,
    k_i: float = 0.02,
    rate_hz: float = 100.0,
    settle: float = 3.0,
    duration: float | None = None,
    reference: ReferenceDesign | None = None,
    angle_std: float = 0.003,
    accel_std: float = 3.0,
    frame_period: float = 1.0 / 30.0,
    max_pose_age: float = 0.25,
    overshoot_limit: float = math.radians(30.0),
    log: RunLog | None = None,
    hold_tries: int = 3,
    hold_on_arrival: bool = True,
    stale_is_loss: bool = False,
) -> PivotEpisode:
    """Turn the pinched tool to ``target`` along the paper's reference, and measure it.

    Parameters
    ----------
    hand : object
        Its devices: ``gripper`` (:class:`~ihmkit.hw.interfaces.GripperBoard`),
        ``pose_source`` (the tool's angle as the pose's ``theta``), ``clock`` and
        ``sleep`` (or ``clock.sleep``).
    target : float
        ``theta_d(t_f)``, rad.
    model : PivotModel, optional
        The sliding mode's model (Table II by default).
    controller : {"smc", "pi"}
        The boundary-layer sliding mode or the PI baseline.
    d_min, d_max : float
        The window, m.
    lam, phi, k_s, k_v : float
        The sliding mode's gains (:class:`~ihmkit.smc.SlidingModeParams`).
    k_p, k_i : float
        The PI's gains (:class:`~ihmkit.smc.PIParams`).
    rate_hz : float
        Tick rate, Hz (faster than the camera: the estimator predicts between frames).
    settle : float
        Run time after the reference has ended, s.
    duration : float, optional
        Run time, s, instead of the reference's length plus ``settle``.
    reference : ReferenceDesign, optional
        The reference's trapezoid and filter.
    angle_std, accel_std, frame_period : float
        The estimator's noise model and the camera period it assumes. A larger
        ``accel_std`` follows a stick-slip jump sooner but makes the velocity noisier: at
        10 rad/s^2 the 0.15 deg camera noise gives about 0.1 rad/s of velocity noise at
        rest, which the boundary layer (``k_s / (b_hat phi)`` = 46 mm per rad/s) turns
        into commands across the whole window, and a tool that stopped short stays there.
    max_pose_age : float
        Oldest pose the loop accepts, s; older (the camera stopped) ends the run with
        ``reason="measurements_stopped"`` after re-sending the last command.
    overshoot_limit : float
        A measured angle this far past the target (rad) means the tool fell out of the
        grasp: the run ends with ``dropped=True`` (a real hand's drop detection; a
        simulated plant raises :class:`~ihmkit.errors.GraspLostError` itself).
    log : RunLog, optional
        Receives the loop's records (one per tick with the command).
    hold_tries : int
        Attempts to re-send the last command when the run ends early (>= 1).
    hold_on_arrival : bool
        Close to ``d_min`` once the estimated angle has reached the target (both
        controllers; :class:`~ihmkit.smc.SlidingModeParams`).
    stale_is_loss : bool
        A pose older than ``max_pose_age`` after the first one means the tool is gone (a
        camera that runs but no longer finds the tool, as when it slips out of the pinch
        and falls out of view): the run ends ``dropped=True`` instead of
        ``reason="measurements_stopped"``. A tool that slides out of the pinch barely
        turns first, so the overshoot check alone does not see such a drop.

    Returns
    -------
    PivotEpisode
    """
    gripper, source, clock, sleep = _devices(hand)
    target = check_scalar("target", target)
    model = TABLE_II if model is None else model
    if not isinstance(model, PivotModel):
        raise ConfigurationError(f"model must be a PivotModel, got {model!r}")
    rate_hz = check_scalar("rate_hz", rate_hz, positive=True)
    settle = check_scalar("settle", settle, nonnegative=True)
    max_pose_age = check_scalar("max_pose_age", max_pose_age, positive=True)
    overshoot_limit = check_scalar("overshoot_limit", overshoot_limit, positive=True)
    hold_tries = check_int("hold_tries", hold_tries, minimum=1)
    if not isinstance(hold_on_arrival, bool):
        raise ConfigurationError(f"hold_on_arrival must be a bool, got {hold_on_arrival!r}")
    if not isinstance(stale_is_loss, bool):
        raise ConfigurationError(f"stale_is_loss must be a bool, got {stale_is_loss!r}")
    period = 1.0 / rate_hz
    estimator = AngleVelocityEstimator(frame_period, angle_std, accel_std)
    if controller == "smc":
        params = SlidingModeParams(
            d_min, d_max, lam=lam, phi=phi, k_s=k_s, k_v=k_v, hold_on_arrival=hold_on_arrival
        )
        ctl = SlidingModeController(
            target, params, model=model, period=period, reference=reference, estimator=estimator
        )
    elif controller == "pi":
        params = PIParams(d_min, d_max, k_p=k_p, k_i=k_i, k_v=k_v, hold_on_arrival=hold_on_arrival)
        ctl = PIController(target, params, period=period, reference=reference, estimator=estimator)
    else:
        raise ConfigurationError(f"controller must be 'smc' or 'pi', got {controller!r}")

    traj: dict[str, list[float]] = {
        k: []
        for k in (
            "t",
            "theta",
            "theta_hat",
            "omega_hat",
            "theta_d",
            "omega_d",
            "u_d",
            "s",
            "command",
            "separation",
        )  # fmt: skip
    }
    watchdog = Watchdog(max_pose_age, clock=clock, name="tool angle")
    # the first measurement fixes the start and the reference's length
    first = _first_pose(source, clock, sleep, max_pose_age, period)
    watchdog.feed(first.stamp)
    start = float(clock())
    last_command: list[float] = []
    saturated = [0]
    done = [False]

    def tick(now: float) -> dict[str, Any]:
        stamped = source.latest(max_pose_age)
        watchdog.feed(stamped.stamp)
        d, rate = gripper.read_separation()
        state = HandState(now, [d], [rate], object_pose=stamped.pose, names=("gripper",))
        cmd = ctl.tick(state, stamped.stamp)
        gripper.command_separation(cmd.separation)
        last_command[:] = [cmd.separation]
        saturated[0] += cmd.saturated
        theta = stamped.pose.theta
        for key, value in (
            ("t", now - start), ("theta", theta), ("theta_hat", cmd.theta),
            ("omega_hat", cmd.omega), ("theta_d", cmd.theta_d), ("omega_d", cmd.omega_d),
            ("u_d", cmd.u_d), ("s", cmd.s), ("command", cmd.separation), ("separation", d),
        ):  # fmt: skip
            traj[key].append(value)
        if ctl.feedback.direction * (theta - target) > overshoot_limit:
            raise GraspLostError(
                f"the tool fell {math.degrees(abs(theta - target)):.1f} deg past the target: "
                "it has left the grasp"
            )
        return {"theta": theta, "command": cmd.separation, "u_d": cmd.u_d, "s": cmd.s}

    # the reference is built at the first tick; its length is known from the design
    design = reference or ReferenceDesign()
    span = abs(target - first.pose.theta)
    move = span / design.max_velocity + design.max_velocity / design.acceleration
    if duration is None:
        duration = move + 10.0 / design.natural_frequency + settle
    duration = check_scalar("duration", duration, positive=True)
    reason, message, dropped = "completed", "", False
    try:
        run_loop(
            tick,
            rate_hz=rate_hz,
            duration=duration,
            clock=clock,
            sleep=sleep,
            watchdog=watchdog,
            log=log,
        )
        done[0] = True
    except GraspLostError as err:
        reason, message, dropped = "dropped", str(err), True
    except StaleFeedbackError as err:
        reason, message = "measurements_stopped", str(err)
        if stale_is_loss:
            reason, dropped = "dropped", True
            message = f"the tool is no longer seen ({err}): it has left the grasp"
    except (CommunicationError, HardwareFault) as err:
        reason, message = "fault", f"{type(err).__name__}: {err}"
    finally:
        if not done[0] and last_command:
            _hold(gripper, last_command[0], hold_tries)
    return _summary(traj, target, reason, message, dropped, saturated[0], params, start)


def _first_pose(source, clock, sleep, max_age: float, period: float):
    """Wait up to ``4 max_age`` for the camera's first fresh pose."""
    t0 = float(clock())
    while True:
        try:
            return source.latest(max_age)
        except StaleFeedbackError:
            if float(clock()) - t0 > 4.0 * max_age:
                raise
            sleep(period)


def _hold(gripper: GripperBoard, separation: float, tries: int) -> None:
    """Re-send the last safe command, ``tries`` times at most (a lost tool needs none)."""
    for _ in range(tries):
        with contextlib.suppress(CommunicationError, HardwareFault):
            gripper.command_separation(separation)
            return


def _summary(traj, target, reason, message, dropped, saturated, params, start) -> PivotEpisode:
    n = len(traj["t"])
    final = rms = worst = None
    if n:
        errors = [th - td for th, td in zip(traj["theta"], traj["theta_d"], strict=True)]
        rms = math.sqrt(sum(e * e for e in errors) / n)
        worst = max(abs(e) for e in errors)
        t_end = traj["t"][-1]
        tail = [
            th for t, th in zip(traj["t"], traj["theta"], strict=True) if t >= t_end - _FINAL_WINDOW
        ]
        final = abs(sum(tail) / len(tail) - target)
    return PivotEpisode(
        final_error=final,
        rms_error=rms,
        max_error=worst,
        dropped=dropped,
        reason=reason,
        message=message,
        saturated_fraction=saturated / n if n else 0.0,
        d_min=params.d_min,
        d_max=params.d_max,
        target=target,
        start=start,
        ticks=n,
        trajectory=traj,
    )
