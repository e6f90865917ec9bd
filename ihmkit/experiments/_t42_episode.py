"""One T42 visual-servoing episode: probe the PMP gains, then regulate or track.

:func:`run_t42_episode` runs the T42 paper's experiments on any hand given as its
devices - a servo bus with two position-mode servos, a pose source, a clock and a
sleep - simulated (:func:`ihmkit.sim.t42_hand`, or a :class:`~ihmkit.sim.SimulatedHand`
around any plant) or real (two RX servos through :class:`~ihmkit.hw.DynamixelBus`, a
camera). It measures; it never reads a plant. It ends safely: on a lost grasp (seen in
the image, or reported by the hand) it opens the fingers and releases the servos; on
stale feedback, a hardware fault, a timeout or at the end it holds the last goals.
"""

from __future__ import annotations

import math

import numpy as np

from ihmkit._validation import check_array, check_range, check_scalar
from ihmkit.errors import (
    CommunicationError,
    ConfigurationError,
    GraspLostError,
    HardwareFault,
    StaleFeedbackError,
)
from ihmkit.experiments._t42_control import T42Controller, T42ControlOptions
from ihmkit.experiments._t42_probe import _first_pose, probe_pmp_gains
from ihmkit.experiments._t42_results import (
    SetPointResult,
    T42EpisodeResult,
    TrackingReference,
    _distance,
    _segment,
    _travel,
)
from ihmkit.hw.interfaces import OperatingMode, PoseSource, ServoBus
from ihmkit.hw.loop import run_loop
from ihmkit.hw.safety import EndPolicy, Watchdog, apply_end_policy
from ihmkit.servo import PAPER_CAMERA, PinholeCamera, PMPGains, Projection

__all__ = ["run_t42_episode"]

_CONTROL_FIELDS = set(T42ControlOptions.__dataclass_fields__)


def _stop_safely(bus, names, reason: str, open_positions, log, clock, sleep) -> str:
    """Release on a lost grasp (open, then torque off), else hold the present goals.

    Returns a note for the result's message when the hold failed and the servos were
    released (torque off) instead, else ``""``; the run log records either end state.
    """
    if reason == "grasp_lost":
        steps: list[dict] = []
        failed = apply_end_policy(bus, EndPolicy.PARK_THEN_RELEASE, park_positions=open_positions,
                                  clock=clock, sleep=sleep, report=steps.append)  # fmt: skip
        if log is not None:
            log.event("safe_state", policy="park_then_release", reason=reason, steps=steps,
                      failed=sorted(failed))  # fmt: skip
        return ""
    try:
        present = bus.read_positions(list(names))
        bus.write_goal_positions(present)
    except Exception as err:  # noqa: BLE001 - the bus is failing: make the servos limp instead
        error = f"{type(err).__name__}: {err}"
        failed = apply_end_policy(bus, EndPolicy.TORQUE_OFF, clock=clock, sleep=sleep)
        if log is not None:
            log.event("safe_state", policy="torque_off", reason=reason,
                      fallback_from="hold_position", error=error,
                      failed=sorted(failed))  # fmt: skip
        if failed:
            return (f"holding the last goals failed ({error}); releasing the servos (torque "
                    f"off) failed too for {sorted(failed)}")  # fmt: skip
        return f"holding the last goals failed ({error}); the servos were released (torque off)"
    if log is not None:
        log.event("safe_state", policy="hold_position", reason=reason, positions=present)
    return ""


def _devices(hand):
    """The hand's servo bus, pose source, clock and sleep, or a ConfigurationError."""
    try:
        bus, source, clock = hand.bus, hand.pose_source, hand.clock
    except AttributeError as err:
        raise ConfigurationError(
            f"hand must have bus, pose_source, clock and sleep (or clock.sleep), got {hand!r}"
        ) from err
    if not isinstance(bus, ServoBus):
        raise ConfigurationError(f"hand.bus must be a ServoBus, got {bus!r}")
    if not isinstance(source, PoseSource):
        raise ConfigurationError(f"hand.pose_source must be a PoseSource, got {source!r}")
    if not callable(clock):
        raise ConfigurationError(f"hand.clock must be a callable, got {clock!r}")
    sleep = getattr(hand, "sleep", None)
    if sleep is None:
        sleep = getattr(clock, "sleep", None)
    if not callable(sleep):
        raise ConfigurationError(
            "hand must have a sleep callable (or a clock with a sleep method, as a SimClock); "
            "there is no wall-clock fallback: time.sleep would never advance a simulated clock"
        )
    return bus, source, clock, sleep


def _options(options: dict, bus) -> dict:
    """The runner's own options, validated (ConfigurationError naming the bad one)."""
    names = options.get("names", ("left", "right"))
    if isinstance(names, str):
        raise ConfigurationError(f"names must be two servo names, got the string {names!r}")
    try:
        names = tuple(names)
    except TypeError as err:
        raise ConfigurationError(f"names must be two servo names, got {names!r}") from err
    if len(names) != 2 or names[0] == names[1]:
        raise ConfigurationError(f"names must be two different servo names, got {names!r}")
    on_bus = tuple(bus.motor_names)
    if any(n not in on_bus for n in names):
        raise ConfigurationError(f"names {names!r} must be servos on the bus, which has {on_bus}")
    out = {
        "names": names,
        "tolerance_px": check_scalar("tolerance_px", options.get("tolerance_px", 3.0),
                                     positive=True),
        "angle_tolerance": check_scalar("angle_tolerance",
                                        options.get("angle_tolerance", math.radians(2.0)),
                                        positive=True),
        "hold_s": check_scalar("hold_s", options.get("hold_s", 1.0), nonnegative=True),
        "timeout_s": check_scalar("timeout_s", options.get("timeout_s", 40.0), positive=True),
        "max_pose_age": check_scalar("max_pose_age", options.get("max_pose_age", 0.25),
                                     positive=True),
        "acquire_s": check_scalar("acquire_s", options.get("acquire_s", 8.0), positive=True),
        "open_by": check_scalar("open_by", options.get("open_by", 0.3), nonnegative=True),
    }  # fmt: skip
    stale_is_loss = options.get("stale_is_loss", False)
    if not isinstance(stale_is_loss, bool):
        raise ConfigurationError(f"stale_is_loss must be a bool, got {stale_is_loss!r}")
    out["stale_is_loss"] = stale_is_loss
    gains = options.get("gains")
    if gains is not None and not isinstance(gains, PMPGains):
        raise ConfigurationError(f"gains must be PMPGains or None (probe them), got {gains!r}")
    out["gains"] = gains
    probe = options.get("probe", (0.2, 0.12))
    try:
        pmp1, pmp2 = probe
    except (TypeError, ValueError) as err:
        raise ConfigurationError(f"probe must be (pmp1, pmp2) in rad, got {probe!r}") from err
    out["probe"] = (check_scalar("probe[0] (pmp1)", pmp1, positive=True),
                    check_scalar("probe[1] (pmp2)", pmp2, positive=True))  # fmt: skip
    limits = options.get("limits")
    if limits:
        try:
            missing = [n for n in names if n not in limits]
        except TypeError as err:
            raise ConfigurationError(
                f"limits must map each servo name to (lo, hi) rad, got {limits!r}"
            ) from err
        if missing:
            raise ConfigurationError(
                f"limits has no (lo, hi) for servo(s) {missing}; it must have one for each of "
                f"{list(names)}"
            )
        checked = {}
        for n in names:
            try:
                lo, hi = limits[n]
            except (TypeError, ValueError) as err:
                raise ConfigurationError(
                    f"limits[{n!r}] must be (lo, hi) rad, got {limits[n]!r}"
                ) from err
            checked[n] = check_range(f"limits[{n!r}]", lo, hi)
        limits = checked
    out["limits"] = limits or None
    return out


def run_t42_episode(
    hand,
    set_points,
    *,
    camera: PinholeCamera | None = None,
    adaptive: bool = True,
    **options,
) -> T42EpisodeResult:
    """Run one T42 visual-servoing episode through the hand's devices.

    Parameters
    ----------
    hand : object
        ``hand.bus`` (a ServoBus whose servos ``names`` pull the tendons of ``q_1`` and
        ``q_2``, position mode), ``hand.pose_source`` (the object's pose in the hand
        frame), ``hand.clock`` and ``hand.sleep`` (or, without one, ``hand.clock.sleep``:
        a :class:`~ihmkit.sim.SimulatedHand`'s sleep is its clock's). There is no
        wall-clock fallback: a hand with neither raises
        :class:`~ihmkit.errors.ConfigurationError`.
    set_points : sequence of (float, float), or TrackingReference
        Regulation: the set points in turn, each the projection's two features (``xy``:
        ``(u, v)`` px; ``x-theta``: ``(u px, alpha rad)``; ``y-theta``: ``(v px, alpha
        rad)``) of ``camera``, each accepted when the error stays within ``tolerance_px``
        (and ``angle_tolerance``) for ``hold_s``. Tracking: a :class:`TrackingReference`.
    camera : PinholeCamera, optional
        The camera model (default :data:`~ihmkit.servo.PAPER_CAMERA`; the hand's own
        when its pose source carries one as ``camera``).
    adaptive : bool
        Eq. (20) with the adaptive correction, or Eq. (16).
    **options
        Any field of :class:`T42ControlOptions`, and: ``gains`` (PMPGains; probed when
        None), ``probe`` (``(pmp1, pmp2)`` rad, default ``(0.2, 0.12)``), ``names``
        (``("left", "right")``),
        ``limits`` (per servo ``(lo, hi)`` rad; default 1 rad either side of the start),
        ``tolerance_px`` (3), ``angle_tolerance`` (2 deg, rad), ``hold_s`` (1),
        ``timeout_s`` (per set point, 40 s), ``max_pose_age`` (0.25 s), ``log`` (a RunLog),
        ``open_by`` (rad the fingers open by on a lost grasp, 0.3), ``acquire_s`` (tracking:
        the reference starts once the object has held its start for 0.5 s, or after this
        long from wherever the object got, 8 s), ``stale_is_loss`` (False: a pose older
        than ``max_pose_age`` once the object has been seen means the object is gone - a
        camera that runs but no longer finds it - so the run ends ``grasp_lost`` and
        opens and releases the fingers, instead of ``stale_feedback`` holding them; for a
        camera that keeps running, as a tracker whose object fell out of view).

    Returns
    -------
    T42EpisodeResult
        If holding the last goals fails at the end, the servos are released (torque
        off) instead; the run log's ``safe_state`` event and the result's ``message``
        say so and give the error.

    Raises
    ------
    ConfigurationError
        A hand without its devices, or an option that is malformed or out of range
        (``tolerance_px``, ``angle_tolerance``, ``timeout_s``, ``max_pose_age``,
        ``acquire_s`` > 0; ``hold_s``, ``open_by`` >= 0; ``probe`` two values > 0;
        ``limits`` a ``(lo, hi)`` with ``lo < hi`` for each of ``names``).
    """
    unknown = set(options) - _CONTROL_FIELDS - {
        "gains", "probe", "names", "limits", "tolerance_px", "angle_tolerance", "hold_s",
        "timeout_s", "max_pose_age", "log", "open_by", "acquire_s", "stale_is_loss",
    }  # fmt: skip
    if unknown:
        raise ConfigurationError(f"unknown options {sorted(unknown)}")
    bus, source, clock, sleep = _devices(hand)
    ctl_opts = T42ControlOptions(**{k: v for k, v in options.items() if k in _CONTROL_FIELDS})
    if camera is None:
        camera = getattr(source, "camera", None) or PAPER_CAMERA
    if not isinstance(camera, PinholeCamera):
        raise ConfigurationError(f"camera must be a PinholeCamera, got {camera!r}")
    opts = _options(options, bus)
    names = opts["names"]
    tol = opts["tolerance_px"]
    angle_tol = opts["angle_tolerance"]
    hold_s = opts["hold_s"]
    timeout = opts["timeout_s"]
    max_age = opts["max_pose_age"]
    acquire_s = opts["acquire_s"]
    log = options.get("log")
    projection = ctl_opts.projection
    idx = list(projection.components)
    tracking = isinstance(set_points, TrackingReference)
    if not tracking:
        try:
            arr = check_array("set_points", set_points, (None, 2))
        except ConfigurationError as err:
            raise ConfigurationError(
                f"set_points must be finite pairs of the projection's features (or a "
                f"TrackingReference): {err}"
            ) from err
        if len(arr) == 0:
            raise ConfigurationError("set_points must be finite pairs of the projection's "
                                     "features, got none")  # fmt: skip
        targets = [(float(a), float(b)) for a, b in arr]

    start = bus.read_positions(list(names))
    limits = opts["limits"] or {n: (start[n] - 1.0, start[n] + 1.0) for n in names}
    open_by = opts["open_by"]
    open_positions = {n: max(limits[n][0], start[n] - open_by) for n in names}
    t0 = clock()
    gains = opts["gains"]
    probe_time = 0.0
    reason, message = "reached_all", ""
    results: list[SetPointResult] = []
    traj_t: list[float] = []
    traj_s: list[np.ndarray] = []
    traj_r: list[np.ndarray] = []
    ctl = None
    state = {"k": 0, "since": None, "sp_start": None, "done": False, "reg_start": None,
             "first_in": None,
             "track_start": None, "acquired": False}  # fmt: skip
    watchdog = Watchdog(max_age, clock=clock, name="object pose")
    try:
        for n in names:
            bus.set_operating_mode(n, OperatingMode.POSITION)
        bus.write_goal_positions(start)
        bus.set_torque(True, list(names))
        _first_pose(source, clock, sleep, max_age)
        if gains is None:
            pmp1, pmp2 = opts["probe"]
            gains = probe_pmp_gains(bus, source, clock=clock, sleep=sleep, names=names,
                                    pmp1=pmp1, pmp2=pmp2, max_pose_age=max_age,
                                    symmetry_axis_x=ctl_opts.symmetry_axis_x)  # fmt: skip
            probe_time = clock() - t0
        if log is not None:
            log.event("t42_gains", k_x=gains.k_x, k_y=gains.k_y, k_theta_x=gains.k_theta_x,
                      k_theta_y=gains.k_theta_y, probe_time_s=probe_time)  # fmt: skip
        watchdog.reset()
        ctl = T42Controller(bus, source, camera, gains, ctl_opts, names=names, limits=limits,
                            adaptive=adaptive, max_pose_age=max_age, watchdog=watchdog)  # fmt: skip
        ctl.measure()
        if tracking:
            first, _ = set_points.at(0.0)
            ctl.set_target(first)
        else:
            ctl.set_target(_full(projection, targets[0], ctl.features))

        def within(now: float) -> bool:
            e = ctl.error()
            px = [i for i in idx if i < 2]
            ok = math.hypot(*[e[i] for i in px]) < tol if len(px) == 2 else abs(e[px[0]]) < tol
            if 2 in idx:
                ok = ok and abs(e[2]) < angle_tol
            return ok

        def tick(now: float):
            if state["done"]:  # the rest of this chunk of the loop: keep still
                return None
            feats, stamp = ctl.measure()
            if state["reg_start"] is None:
                state["reg_start"] = now
                state["sp_start"] = now
            if tracking and state["acquired"]:
                # the error at the frame's capture time; the reference's rate now
                s, _ = set_points.at(stamp - state["track_start"])
                _, r = set_points.at(now - state["track_start"])
                ctl.set_target(s, r, feedforward=True)
            traj_t.append(stamp)
            traj_s.append(feats.copy())
            traj_r.append(ctl.target.copy())
            if tracking:
                if not state["acquired"]:
                    if within(now):
                        state["since"] = now if state["since"] is None else state["since"]
                        if now - state["since"] >= 0.5:
                            state["acquired"] = True
                            state["track_start"] = now
                    else:
                        state["since"] = None
                    if not state["acquired"] and now - state["sp_start"] > acquire_s:
                        state["acquired"] = True  # track from wherever the object got
                        state["track_start"] = now
                        state["late_start"] = True
                elif now - state["track_start"] >= set_points.duration:
                    state["done"] = "tracked"
            else:
                if within(now):
                    if state["since"] is None:
                        state["since"] = now
                    if state["first_in"] is None:
                        state["first_in"] = now - state["sp_start"]
                    if now - state["since"] >= hold_s:
                        k = state["k"]
                        results.append(_set_point(k, targets[k], True, traj_t, traj_s,
                                                  state, now, idx))  # fmt: skip
                        state["k"] = k + 1
                        state["since"] = None
                        state["first_in"] = None
                        state["sp_start"] = now
                        if state["k"] == len(targets):
                            state["done"] = "reached_all"
                        else:
                            ctl.set_target(_full(projection, targets[state["k"]], feats))
                else:
                    state["since"] = None
                if not state["done"] and now - state["sp_start"] > timeout:
                    state["done"] = "timeout"
            if state["done"]:
                ctl.hold()
                return None
            ctl.command(now)
            return None

        limit = timeout * (1 if tracking else len(targets)) + (
            set_points.duration if tracking else 0.0
        )
        guard = _UntilDone(watchdog, state)
        while not state["done"]:
            run_loop(tick, rate_hz=ctl_opts.rate_hz, duration=0.5, clock=clock, sleep=sleep,
                     watchdog=guard, log=log, log_ticks=False)  # fmt: skip
            if state["reg_start"] is not None and clock() - state["reg_start"] > limit + 5.0:
                state["done"] = "timeout"
        reason = state["done"]
        if reason == "timeout":
            message = "a set point was not reached in time"
        if state.get("late_start"):
            message = f"the start was not reached in {acquire_s:g} s; tracked from where it got"
    except GraspLostError as err:
        reason, message = "grasp_lost", str(err)
    except StaleFeedbackError as err:
        reason, message = "stale_feedback", str(err)
        if opts["stale_is_loss"] and ctl is not None and ctl.features is not None:
            reason = "grasp_lost"
            message = f"the object is no longer seen ({err}): the grasp is lost"
    except (CommunicationError, HardwareFault) as err:
        reason, message = "hardware_fault", f"{type(err).__name__}: {err}"
    except BaseException:
        _stop_safely(bus, names, "interrupted", open_positions, log, clock, sleep)
        raise
    note = _stop_safely(bus, names, reason, open_positions, log, clock, sleep)
    if note:
        message = f"{message}; {note}" if message else note

    times = np.array(traj_t)
    feats = np.array(traj_s).reshape(-1, 3)
    refs = np.array(traj_r).reshape(-1, 3)
    if not tracking and reason not in ("reached_all",) and state["sp_start"] is not None:
        k = state["k"]
        if k < len(targets):
            end = float(times[-1]) if len(times) else state["sp_start"]
            results.append(_set_point(k, targets[k], False, traj_t, traj_s, state, end, idx))
    reg_start = state["reg_start"]
    end_t = float(times[-1]) if len(times) else t0
    if not tracking and reason == "reached_all":
        end_t = reg_start + sum(r.time_s for r in results)
    keep = times <= end_t + 1e-9 if len(times) else np.zeros(0, dtype=bool)
    travel = _travel(times[keep], feats[keep], [i for i in idx if i < 2] or [0])
    mean_e = max_x = max_y = None
    if tracking and state["track_start"] is not None:
        t_meas = state["track_start"] + set_points.settle_cycles / set_points.frequency_hz
        sel = times >= t_meas
        if np.any(sel):
            err = feats[sel, :2] - refs[sel, :2]
            mean_e = float(np.mean(np.hypot(err[:, 0], err[:, 1])))
            max_x = float(np.max(np.abs(err[:, 0])))
            max_y = float(np.max(np.abs(err[:, 1])))
    return T42EpisodeResult(
        reached_all=reason in ("reached_all", "tracked"),
        time_s=0.0 if reg_start is None else float(end_t - reg_start),
        travel_px=travel,
        reason=reason,
        message=message,
        set_points=tuple(results),
        gains=gains,
        probe_time_s=probe_time,
        mean_error_px=mean_e,
        max_error_x_px=max_x,
        max_error_y_px=max_y,
        correction_deg=0.0 if ctl is None else math.degrees(ctl.correction.angle),
        trajectory={"t": times, "features": feats, "targets": refs},
    )


def _set_point(k, target, reached, traj_t, traj_s, state, end, idx) -> SetPointResult:
    """The result of set point ``k`` (0-based), applied at ``state["sp_start"]``, at ``end``."""
    start = state["sp_start"]
    travel, heading = _segment(traj_t, traj_s, start, end, idx, target)
    return SetPointResult(k + 1, target, reached, end - start, travel, heading,
                          _distance(traj_t, traj_s, start, target, idx),
                          state["first_in"])  # fmt: skip


class _UntilDone:
    """The pose watchdog while the episode runs; nothing to watch once it is done."""

    def __init__(self, watchdog: Watchdog, state: dict) -> None:
        self.watchdog = watchdog
        self.state = state

    def check(self, now: float | None = None) -> None:
        if not self.state["done"]:
            self.watchdog.check(now)


def _full(projection: Projection, target, present) -> np.ndarray:
    """A projection's two-feature target completed with the present third feature."""
    out = np.array(present, dtype=float)
    for i, v in zip(projection.components, target, strict=True):
        out[i] = v
    return out
