"""One VF-hand episode: a method, a goal, a hand given as its devices (VF paper, Sec. 3).

:func:`run_vf_episode` measures the start, refuses an unreachable goal before any
motion, runs the chosen controller through :func:`ihmkit.hw.loop.run_loop` (watchdog on
the camera, the end policy applied however the run ends, the run log) and returns a
:class:`~ihmkit.experiments._vf_result.VFEpisodeResult` with the paper's metrics. The
hand is anything with ``bus``, ``friction_board``, ``pose_source``, ``clock`` and
``sleep``: :class:`ihmkit.sim.SimulatedHand` with any plant, or a real hand's devices.
What is settled before any motion (goal, options, planner, controller) is in
:mod:`ihmkit.experiments._vf_setup`; the result and its builders in
:mod:`ihmkit.experiments._vf_result`.
"""

from __future__ import annotations

import contextlib
import os
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.errors import (
    CommunicationError,
    ConfigurationError,
    GraspLostError,
    HardwareFault,
    IhmkitError,
    InfeasibleStateError,
    NoPathError,
    StaleFeedbackError,
)
from ihmkit.experiments._vf_io import VFHandIO, check_vf_hand, flat_on, hand_sleep
from ihmkit.experiments._vf_options import Command, VFControlOptions
from ihmkit.experiments._vf_result import VFEpisodeResult, episode_result, refused_result
from ihmkit.experiments._vf_setup import (
    control_options,
    goal_of,
    make_controller,
)
from ihmkit.hw.loop import run_loop
from ihmkit.hw.safety import EndPolicy, RunLog, SafeStateGuard, Watchdog
from ihmkit.kinematics import VFGrasp
from ihmkit.servo import measured_state
from ihmkit.state import Finger, FrictionMode, Pose2D

__all__ = ["METHODS", "REASONS", "run_vf_episode"]

METHODS = ("planner", "servo", "hybrid")
REASONS = ("reached", "completed", "timeout", "lost_grasp", "unreachable", "fault")


def _open_log(log) -> tuple[RunLog | None, bool]:
    if log is None or isinstance(log, RunLog):
        return log, False
    if isinstance(log, str | os.PathLike):
        return RunLog(log), True
    raise ConfigurationError(f"log must be a path, a RunLog or None, got {log!r}")


def run_vf_episode(
    hand,
    model: VFGrasp,
    goal,
    method: str = "hybrid",
    *,
    options: VFControlOptions | None = None,
    planner=None,
    rate_hz: float = 30.0,
    timeout: float = 120.0,
    max_pose_age: float = 0.25,
    push_current: float = 0.48,
    epsilon: float = 2.0,
    beta: float = 0.1,
    end_policy: EndPolicy | str = EndPolicy.HOLD,
    hold_current: float | None = 0.5,
    log=None,
    log_ticks: bool = True,
    left: str = "left",
    right: str = "right",
    start_wait: float = 1.0,
    plan_margin: float = 0.003,
    settle: float = 0.3,
    **control,
) -> VFEpisodeResult:
    """Run one VF paper method to one goal on a hand given as its devices.

    Parameters
    ----------
    hand : object
        Has ``bus``, ``friction_board``, ``pose_source``, ``clock`` and ``sleep``
        (:class:`ihmkit.sim.SimulatedHand`, or a real hand's bundle).
    model : VFGrasp
        The controller's model of hand and object (it may differ from the hand).
    goal : Pose2D or FingerSpaceState
        Where the object should end.
    method : str
        ``"planner"`` (feedforward), ``"servo"`` (visual servoing) or ``"hybrid"``.
    options : VFControlOptions, optional
        Controller parameters; single ones may be given as keywords instead
        (``gain=0.4, tolerance=0.004``).
    planner : VFPlanner, optional
        A planner to reuse (by default one is built on ``model`` shrunk by
        ``plan_margin``, :func:`~ihmkit.experiments.planning_model_planner`).
    rate_hz : float
        Control rate, Hz (the camera gives 30 frames per second).
    timeout : float
        Longest episode, s of the hand's clock.
    max_pose_age : float
        Oldest camera pose accepted; the watchdog trips at twice this, s.
    push_current : float
        Current of the finger that follows in current mode, A.
    epsilon, beta : float
        Planner weights (Eqs. 4-6 of the VF paper).
    end_policy, hold_current
        The hand's end state (:class:`~ihmkit.hw.safety.EndPolicy`), however the run ends.
    log : str, path or RunLog, optional
        Run log (JSON lines): config, start, every tick, the end policy, the result.
    log_ticks : bool
        Log every tick (True) or only the episode's events.
    left, right : str
        The fingers' servo names.
    start_wait : float
        How long to wait for the camera's first pose before giving up (a fault), s.
    settle : float
        After the run, the hand holds still this long before the final camera poses
        are taken for the error, s (0: the last ticks' poses).
    plan_margin : float
        Plans keep this far inside the workspace's edges, m
        (:func:`~ihmkit.experiments.planning_model_planner`; ignored when ``planner`` is given).

    Returns
    -------
    VFEpisodeResult
        Always, with a ``reason``; only ``KeyboardInterrupt`` and programming errors
        propagate (after the end policy and the log).

    Notes
    -----
    A lost grasp (``reason="lost_grasp"``) is found from the measurements, as on a real
    hand, where nothing raises: the measured contacts more than ``lost_margin`` outside
    the contact range; the finger pushing in current mode at the limit it closes
    towards; or no fresh camera pose (older than ``max_pose_age``) while that finger,
    the driven one held, closes by more than ``free_angle`` within ``lost_wait`` (a
    held object would stop it). No fresh pose with the fingers still holding is a
    camera ``fault``; the watchdog (twice ``max_pose_age``) is the backstop. A hand
    that raises :class:`~ihmkit.errors.GraspLostError` from its clock (the default
    :class:`~ihmkit.sim.SimulatedHand`) ends the run with that reason at once.
    """
    if method not in METHODS:
        raise ConfigurationError(f"method must be one of {METHODS}, got {method!r}")
    if not isinstance(model, VFGrasp):
        raise ConfigurationError(f"model must be a VFGrasp, got {model!r}")
    check_vf_hand(hand)
    opts = control_options(options, control)
    rate_hz = check_scalar("rate_hz", rate_hz, positive=True)
    timeout = check_scalar("timeout", timeout, positive=True)
    max_pose_age = check_scalar("max_pose_age", max_pose_age, positive=True)
    start_wait = check_scalar("start_wait", start_wait, nonnegative=True)
    settle = check_scalar("settle", settle, nonnegative=True)
    epsilon = check_scalar("epsilon", epsilon)  # its range: the planner's (Eq. 6)
    beta = check_scalar("beta", beta)  # its range: the planner's (Eq. 5)
    plan_margin = check_scalar("plan_margin", plan_margin, nonnegative=True)
    if hold_current is not None:
        hold_current = check_scalar("hold_current", hold_current, nonnegative=True)
    if not isinstance(log_ticks, bool):
        raise ConfigurationError(f"log_ticks must be a bool, got {log_ticks!r}")
    if planner is not None:
        from ihmkit.search import VFPlanner

        if not isinstance(planner, VFPlanner):
            raise ConfigurationError(f"planner must be a VFPlanner or None, got {planner!r}")
    policy = EndPolicy(end_policy)
    clock, sleep = hand.clock, hand_sleep(hand)
    run_log, owned = _open_log(log)
    watchdog = Watchdog(2.0 * max_pose_age, clock=clock, name="object pose")
    io = VFHandIO(
        hand,
        model.hand,
        watchdog,
        left=left,
        right=right,
        push_current=push_current,
        max_pose_age=max_pose_age,
        reseat_before_turn=opts.reseat_before_turn,
    )
    dt = 1.0 / rate_hz
    traj: list[tuple[float, float, float, float]] = []
    phases: list[str] = []
    info: dict[str, Any] = {"reason": None, "message": "", "plan": None, "controller": None}

    def write(record: dict) -> None:
        if run_log is not None and not run_log.closed:
            run_log.write(record)

    guard = SafeStateGuard(
        hand.bus, policy, log=run_log, hold_current=hold_current, clock=clock, sleep=sleep
    )
    start_pose = start_state = goal_state = goal_pose = None
    t_start = float(clock())
    ticks = 0
    try:
        write(
            {
                "event": "config",
                "method": method,
                "object": model.polygon.name,
                "goal": goal,
                "rate_hz": rate_hz,
                "timeout": timeout,
                "options": opts,
            }
        )
        # -- the goal and the start, before any motion ----------------------------------
        try:
            goal_state, goal_pose = goal_of(model, goal)
        except InfeasibleStateError as err:
            return refused_result(
                method, str(err), write, goal if isinstance(goal, Pose2D) else None
            )
        try:
            m0 = _first_measurement(io, sleep, start_wait)
            surfaces = hand.friction_board.read_friction()
        except IhmkitError as err:
            message = f"{type(err).__name__}: {err}"
            write({"event": "fault", "message": message})
            result = refused_result(method, message, write, goal_pose, reason="fault")
            return result
        flat = flat_on(FrictionMode(surfaces[Finger.LEFT], surfaces[Finger.RIGHT]))
        start_pose = m0.pose
        start_state = measured_state(model, m0.pose, m0.theta_left, m0.theta_right, flat)
        write({"event": "start", "pose": start_pose, "state": start_state, "goal_pose": goal_pose})
        try:
            controller = make_controller(
                method, model, goal_state, goal_pose, opts, dt, start_state, planner, epsilon,
                beta, plan_margin,
            )  # fmt: skip
        except (NoPathError, InfeasibleStateError) as err:
            return refused_result(
                method, str(err), write, goal_pose, start_pose, start_state, goal_state
            )
        info["controller"] = controller
        info["plan"] = getattr(controller, "plan", None)
        t_start = float(clock())

        def measure():
            """A measurement; a lost grasp when the readings say so (no fresh camera
            pose and a pushing finger closing on nothing, or that finger at its limit)."""
            try:
                m = io.measure()
            except StaleFeedbackError as err:
                found = io.diagnose_stale(err, sleep, opts.lost_wait, opts.free_angle)
                if found is err:
                    raise
                raise found from err
            why = io.lost_by_fingers(m, opts.free_angle)
            if why is not None:
                raise GraspLostError(why)
            return m

        def tick(now: float) -> dict:
            m = measure()
            cmd: Command = controller.step(m, io)
            if io.mode != cmd.mode or (cmd.driver is not None and cmd.driver is not io.driver):
                io.set_mode(cmd.mode, cmd.driver)
                m = measure()  # the switch took time: feed the watchdog again
            if cmd.done is None:
                if cmd.target is not None:
                    io.drive_towards(cmd.target, cmd.max_step)
                elif cmd.step:
                    io.drive(cmd.step)
            else:
                info["reason"] = cmd.done
            traj.append((m.time, m.pose.x, m.pose.y, m.pose.theta))
            phases.append(cmd.phase)
            return {
                "pose": m.pose,
                "fingers": [m.theta_left, m.theta_right],
                "mode": str(io.mode),
                "driver": io.driver.value,
                "goal_angle": io.goal,
                "phase": cmd.phase,
            }

        try:
            try:
                # goals at the present angles first: torque must not pull a finger anywhere
                hand.bus.write_goal_positions({left: m0.theta_left, right: m0.theta_right})
                hand.bus.set_torque(True, [left, right])
            except BaseException as err:
                write({"event": "fault", "error_type": type(err).__name__, "message": str(err)})
                with contextlib.suppress(Exception):
                    guard.apply("enabling torque failed")
                raise
            loop = run_loop(
                tick,
                rate_hz=rate_hz,
                duration=timeout,
                clock=clock,
                sleep=sleep,
                watchdog=watchdog,
                guard=guard,
                log=run_log,
                log_ticks=log_ticks,
                stop=lambda: info["reason"] is not None,
            )
            ticks = loop.ticks
            if info["reason"] is None:
                info["reason"] = "timeout"
                info["message"] = f"not reached within {timeout:g} s"
        except GraspLostError as err:
            info["reason"], info["message"] = "lost_grasp", f"{type(err).__name__}: {err}"
        except (HardwareFault, CommunicationError, IhmkitError) as err:
            info["reason"], info["message"] = "fault", f"{type(err).__name__}: {err}"
        ticks = ticks or len(traj)
        time_s = float(clock()) - t_start
        final = _settled_poses(io, sleep, settle) if info["reason"] != "fault" else []
        if final:
            write({"event": "final", "poses": final})
        result = episode_result(
            method, info, traj, model, goal_pose, goal_state, start_pose, start_state,
            time_s, io, ticks, final,
        )  # fmt: skip
        write({"event": "result", **result.to_record()})
        return result
    finally:
        if owned and run_log is not None:
            with contextlib.suppress(Exception):
                run_log.close()


def _first_measurement(io: VFHandIO, sleep, wait: float):
    """The first fresh camera pose and finger angles, waiting up to ``wait`` s for the
    camera's first frame (its latency); raises what the last try raised."""
    deadline = float(io.clock()) + wait
    while True:
        try:
            return io.measure()
        except StaleFeedbackError:
            if float(io.clock()) >= deadline:
                raise
            sleep(0.01)


def _settled_poses(io: VFHandIO, sleep, settle: float, frames: int = 5) -> list:
    """``[t, x, y, theta]`` of a few camera poses once the hand has held still for
    ``settle`` s after the run (the end policy holds it); empty when the camera or the
    servos no longer answer (the error then comes from the last ticks)."""
    if settle <= 0.0:
        return []
    out = []
    try:
        sleep(settle)
        for _ in range(frames):
            m = io.measure()
            out.append([m.stamp, m.pose.x, m.pose.y, m.pose.theta])
            sleep(1.0 / 30.0)
    except Exception:  # noqa: BLE001 - a dead camera after the run: use the run's poses
        return []
    return out
