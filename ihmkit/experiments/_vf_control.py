"""The VF paper's three controllers, as decisions from measurements (VF paper, Sec. 2).

* :class:`FeedforwardController` - the "motion planner" method: the plan's via points
  turned into finger commands and friction switches, executed open loop, as the lab
  executed them: each slide sends the finger that opens (the holding finger moving the
  object up the sliding one, the sliding finger moving it down) to the model's angle
  at the via point; each turn moves the left finger by the model's angle change.
* :class:`ServoController` - visual servoing: rotations first (go where the turn is
  feasible, computed from the kinematics; turn; resume), then both sliding Jacobians
  each tick and the mode closest to the straight line to the goal.
* :class:`HybridController` - the plan's via points tracked by visual servoing; beyond
  the paper it replans from the measured state when the object strays more than
  ``replan_bound`` from the planned segment, and counts the replans.

A controller gets a :class:`~ihmkit.experiments._vf_io.Measurement` (camera pose and
finger angles) and the hand's I/O state (mode, driven finger's goal), and returns a
:class:`Command`; it never sees the plant. In every slide the finger that opens is the
one position-controlled (:func:`~ihmkit.experiments._vf_io.opening_finger`); a
holding-finger rate from the sliding Jacobians becomes the sliding finger's rate
through the model's closure when that finger drives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError, InfeasibleStateError, NoPathError
from ihmkit.experiments._vf_io import Measurement, VFHandIO, opening_finger
from ihmkit.kinematics import Turn, VFGrasp, rotation_feasible
from ihmkit.servo import (
    SlideStep,
    choose_slide,
    face_tilt,
    measured_state,
    track_slide,
    turn_directions,
    turn_drive,
    turn_feasible_here,
    turn_location,
)
from ihmkit.state import Finger, FingerSpaceState, FrictionMode, Pose2D

__all__ = [
    "Command",
    "VFControlOptions",
    "FeedforwardController",
    "ServoController",
    "HybridController",
]


@dataclass(frozen=True, slots=True)
class VFControlOptions:
    """Parameters of the VF controllers (SI units; defaults near the lab's).

    Parameters
    ----------
    gain : float
        Visual-servoing gain, 1/s (the lab used 0.25 to 0.5).
    tolerance : float
        Stop when the measured position is this close to the goal, m (lab: 0.3-0.5 cm).
    max_rate, turn_rate : float
        Largest driven-finger rate while sliding and while turning, rad/s.
    min_rate : float
        Slowest rate while tracking a via point, rad/s (keeps a segment moving).
    hysteresis : float
        Cosine by which the other sliding mode must beat the present one to switch.
    split : bool
        Rate each sliding mode by its share of the error split over both Jacobians
        (:func:`ihmkit.servo.split_slides`) instead of its projection (the paper's).
    keep_distance : float
        With ``split``: keep the present sliding mode until its share is below this, m.
    turn_margin : float
        Neighbourhood that must turn too before a measured state turns, m.
    location_tolerance : float
        How close to a turn location counts as there, m of contact distance.
    via_tolerance : float
        A via point is passed when the error along its mode is below this, m.
    replan_bound : float
        Hybrid: replan when the object strays this far from the planned segment, m.
    max_replans : int
        Hybrid: after this many replans, servo to the goal instead.
    settle_ticks : int
        Ticks within ``tolerance`` before the goal counts as reached.
    edge_margin : float
        Keep the sliding contact this far inside the contact range, m.
    limit_margin : float
        No slide moves a finger closer than this to its angle limit, rad.
    lost_margin : float
        A contact measured this far outside the contact range means the grasp is lost, m.
    turn_timeout : float
        Longest rotation, s (a turn that does not finish is a fault).
    land_tolerance : float
        A rotation has finished when the camera sees the next face within this of
        flat on the left finger, rad.
    lost_wait : float
        When the camera has no fresh pose, how long the runner holds the driven finger
        and watches the pushing one to tell a lost grasp from a camera fault, s.
    free_angle : float
        A pushing finger that closes this far while the other is held (or comes this
        close to the limit it closes towards) pushes against nothing: the grasp is
        lost, rad.
    reseat_before_turn : bool
        Going from a slide on the left finger (object flat on the right one) into a
        turn, first re-seat the object flat on the left finger through {high, low}
        (the hand I/O of :func:`run_vf_episode`; one more switching action, about
        0.5 s). Off by default: in {high, high} the object stays pinned at its two
        contacts and turns from where it is. On where the turn should start exactly as
        the model's rotation does (flat on the left finger, the start of
        :func:`~ihmkit.kinematics.rotate`), e.g. a hand whose left pad grips a corner
        poorly.
    """

    gain: float = 0.5
    tolerance: float = 0.003
    max_rate: float = 0.15
    turn_rate: float = 0.3
    min_rate: float = 0.02
    hysteresis: float = 0.1
    split: bool = True
    keep_distance: float = 0.001
    turn_margin: float = 0.003
    location_tolerance: float = 0.004
    via_tolerance: float = 0.002
    replan_bound: float = 0.015
    max_replans: int = 5
    settle_ticks: int = 5
    edge_margin: float = 0.008
    limit_margin: float = math.radians(4.0)
    lost_margin: float = 0.015
    turn_timeout: float = 15.0
    land_tolerance: float = math.radians(1.5)
    lost_wait: float = 0.2
    free_angle: float = math.radians(1.0)
    reseat_before_turn: bool = False

    def __post_init__(self) -> None:
        for name in (
            "gain",
            "tolerance",
            "max_rate",
            "turn_rate",
            "min_rate",
            "location_tolerance",
            "via_tolerance",
            "replan_bound",
            "lost_margin",
            "limit_margin",
            "turn_timeout",
            "land_tolerance",
            "lost_wait",
            "free_angle",
        ):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), positive=True))
        for name in ("hysteresis", "keep_distance", "turn_margin", "edge_margin"):
            object.__setattr__(
                self, name, check_scalar(name, getattr(self, name), nonnegative=True)
            )
        for name in ("max_replans", "settle_ticks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigurationError(f"{name} must be an int >= 0, got {v!r}")
        for name in ("split", "reseat_before_turn"):
            v = getattr(self, name)
            if not isinstance(v, bool | np.bool_):
                raise ConfigurationError(f"{name} must be a bool, got {v!r}")
            object.__setattr__(self, name, bool(v))


@dataclass(frozen=True, slots=True)
class Command:
    """One tick's decision.

    ``mode`` is the friction mode to be in, ``driver`` the finger to position-control
    in it (None: :func:`~ihmkit.experiments._vf_io.driver_of`'s); the driven finger's
    goal then moves by ``step`` rad, or towards ``target`` rad by at most
    ``max_step``. ``done`` ends the episode with that reason.
    """

    mode: FrictionMode
    driver: Finger | None = None
    step: float = 0.0
    target: float | None = None
    max_step: float = 0.0
    done: str | None = None
    phase: str = ""


def _flat_on(io: VFHandIO) -> Finger:
    holding = None if io.mode is None else io.mode.holding_finger
    return Finger.LEFT if holding is None else holding


def _xy(p: Pose2D) -> np.ndarray:
    return np.array([p.x, p.y])


class _Base:
    """What the three controllers share: the model, the goal, measuring, turning."""

    def __init__(self, model: VFGrasp, goal_state: FingerSpaceState, goal_pose: Pose2D,
                 options: VFControlOptions, dt: float) -> None:  # fmt: skip
        self.model = model
        self.goal_state = goal_state
        self.goal_pose = goal_pose
        self.opt = options
        self.dt = dt
        self._turn: dict | None = None
        self._inside = 0
        self._locations: dict[tuple[int, Turn], FingerSpaceState] = {}
        self._loc_pose: tuple | None = None

    # -- measuring -----------------------------------------------------------------
    def state_of(self, m: Measurement, io: VFHandIO) -> FingerSpaceState:
        state = measured_state(self.model, m.pose, m.theta_left, m.theta_right, _flat_on(io))
        lo, hi = self.model.hand.contact_range
        lost = self.opt.lost_margin
        for name, d in (("d_left", state.d_left), ("d_right", state.d_right)):
            if not lo - lost <= d <= hi + lost:
                raise GraspLostError(
                    f"measured {name} = {d * 100:.2f} cm is more than {lost * 100:g} cm outside "
                    f"the contact range [{lo * 100:g}, {hi * 100:g}] cm: the object left the grasp"
                )
        return state

    def error(self, m: Measurement) -> float:
        return m.pose.distance_to(self.goal_pose)

    def reached(self, m: Measurement, state: FingerSpaceState) -> bool:
        if state.face == self.goal_state.face and self.error(m) <= self.opt.tolerance:
            self._inside += 1
        else:
            self._inside = 0
        return self._inside >= max(1, self.opt.settle_ticks)

    # -- rotating --------------------------------------------------------------------
    @property
    def turning(self) -> bool:
        return self._turn is not None

    def start_turn(self, m: Measurement, io: VFHandIO, basis: FingerSpaceState, turn: Turn):
        """Begin a rotation; the left finger turns by the model's angle change from
        ``basis`` (a state from which the turn is feasible)."""
        delta, _, new_face = turn_drive(self.model, basis, turn)
        self._turn = {"delta": delta, "target": None, "t0": m.time, "face": new_face}

    def turn_step(self, m: Measurement, io: VFHandIO) -> Command | None:
        """The rotation's command, or None once it has finished."""
        turn = self._turn
        assert turn is not None
        if io.mode != FrictionMode.ROTATE:
            return Command(FrictionMode.ROTATE, phase="turn")
        if turn["target"] is None:
            turn["target"] = io.goal + turn["delta"]
            turn["t0"] = m.time
        if m.time - turn["t0"] > self.opt.turn_timeout:
            raise InfeasibleStateError(
                f"the rotation did not finish within {self.opt.turn_timeout:g} s "
                f"(left finger at {math.degrees(m.theta_left):.1f} deg, goal "
                f"{math.degrees(turn['target']):.1f} deg)"
            )
        if self.near_limit(m, turn["target"] - io.goal):
            self._turn = None  # a finger at its limit: stop here rather than lose the object
            return None
        if not turn.get("landed") and m.time > turn["t0"]:
            flat = Finger.LEFT
            state = measured_state(self.model, m.pose, m.theta_left, m.theta_right, flat)
            tilt = face_tilt(self.model, m.pose, m.theta_left, m.theta_right, flat)
            if state.face == turn["face"] and abs(tilt) <= self.opt.land_tolerance:
                # The camera sees the next face (nearly) flat: drive a little further so
                # that it lies flat, then stop, whatever the model's angle said.
                turn["landed"] = True
                turn["target"] = io.goal + math.copysign(self.opt.land_tolerance, turn["delta"])
        if abs(io.goal - turn["target"]) < 1e-9 and io.at_goal(math.radians(1.0)):
            self._turn = None
            return None
        return Command(
            FrictionMode.ROTATE,
            target=turn["target"],
            max_step=self.opt.turn_rate * self.dt,
            phase="turn",
        )

    def near_limit(self, m: Measurement, direction: float) -> bool:
        """Is a finger within ``limit_margin`` of the limit it moves towards? (Both
        fingers turn the same way in a slide and in a turn.)"""
        if direction == 0.0:
            return False
        h, near = self.model.hand, self.opt.limit_margin
        for (lo, hi), angle in (
            (h.theta_left_limits, m.theta_left),
            (h.theta_right_limits, m.theta_right),
        ):
            if (direction > 0.0 and angle >= hi - near) or (direction < 0.0 and angle <= lo + near):
                return True
        return False

    def location(self, state: FingerSpaceState, turn: Turn) -> FingerSpaceState:
        """Where this turn is feasible, nearest to where the object first asked (kept
        per face and direction, so the approach has one target)."""
        key = (state.face, turn)
        if key not in self._locations:
            margins = (2.0 * self.opt.turn_margin, self.opt.turn_margin, 0.0)
            for i, margin in enumerate(margins):  # as far inside as this object allows
                try:
                    self._locations[key] = turn_location(self.model, state, turn, margin=margin)
                    break
                except InfeasibleStateError:
                    if i + 1 == len(margins):
                        raise
        return self._locations[key]

    def turn_or_approach(self, m, io, state: FingerSpaceState, turn: Turn) -> Command:
        """Turn here if the turn is feasible from the measured state (with margin), or
        near its location; else servo towards the location (the paper's rotation rule,
        with the location computed from the kinematics)."""
        loc = self.location(state, turn)
        if turn_feasible_here(self.model, state, turn, margin=self.opt.turn_margin) or (
            _near(state, loc, self.opt.location_tolerance)
            and rotation_feasible(self.model, state, turn)
        ):
            self.start_turn(m, io, state, turn)
            cmd = self.turn_step(m, io)
            assert cmd is not None
            return cmd
        key = (loc.d_left, loc.d_right, loc.face)
        if self._loc_pose is None or self._loc_pose[0] != key:
            self._loc_pose = (key, self.model.pose(loc))
        return self.servo_towards(m, io, state, self._loc_pose[1], "to_turn")

    # -- sliding ---------------------------------------------------------------------
    def _blocked(self, step: SlideStep, m: Measurement, state: FingerSpaceState) -> bool:
        """Would this slide push the sliding contact or the holding finger past a limit?"""
        h = self.model.hand
        lo, hi = h.contact_range
        edge = self.opt.edge_margin
        th = m.theta_right if step.sliding_on is Finger.RIGHT else m.theta_left
        along = step.velocity @ np.array([math.cos(th), math.sin(th)])
        d = state.d_right if step.sliding_on is Finger.RIGHT else state.d_left
        if (along > 0.0 and d >= hi - edge) or (along < 0.0 and d <= lo + edge):
            return True
        # Both fingers turn the same way in a slide (they are nearly parallel): a rate
        # towards either finger's limit is blocked when that finger is near it.
        near = self.opt.limit_margin
        for lo_hi, angle in (
            (h.theta_left_limits, m.theta_left),
            (h.theta_right_limits, m.theta_right),
        ):
            if (step.rate > 0.0 and angle >= lo_hi[1] - near) or (
                step.rate < 0.0 and angle <= lo_hi[0] + near
            ):
                return True
        return False

    def servo_towards(self, m, io, state, target: Pose2D, phase: str) -> Command:
        """Both sliding Jacobians; the mode closest to the straight line (VF paper)."""
        o = self.opt
        w = self.model.hand.palm_width
        current = None if io.mode is None else io.mode.sliding_finger

        def choose(allowed):
            return choose_slide(
                m.pose, target, w, gain=o.gain, max_rate=o.max_rate, min_rate=o.min_rate,
                current=current, hysteresis=o.hysteresis, keep_distance=o.keep_distance,
                split=o.split, allowed=allowed,
            )  # fmt: skip

        step = choose((Finger.LEFT, Finger.RIGHT))
        if self._blocked(step, m, state):  # that way lies an edge: the other mode, or wait
            other = choose((step.sliding_on.other,))
            if self._blocked(other, m, state):
                return Command(io.mode or step.mode, phase=phase + "_blocked")
            step = other
        return self.slide_command(step.mode, step.rate, state, phase)

    def slide_command(
        self, mode: FrictionMode, holding_rate: float, state: FingerSpaceState, phase: str
    ) -> Command:
        """The command of a slide at ``holding_rate`` rad/s of the holding finger: the
        finger that opens drives; the sliding finger's rate is the holding rate times
        the model's ``d theta_slide / d theta_hold`` at ``state``."""
        driver = opening_finger(mode, holding_rate)
        step = holding_rate * self.dt
        if driver is not mode.holding_finger:
            step *= slide_ratio(self.model, state, mode.holding_finger)
        return Command(mode, driver=driver, step=step, phase=phase)


class ServoController(_Base):
    """Visual servoing (VF paper, Sec. 2): rotations first, then position correction."""

    def step(self, m: Measurement, io: VFHandIO) -> Command:
        state = self.state_of(m, io)
        if self.turning:
            cmd = self.turn_step(m, io)
            if cmd is not None:
                return cmd
        turns = turn_directions(self.model.n_faces, state.face, self.goal_state.face)
        if turns:
            return self.turn_or_approach(m, io, state, turns[0])
        if self.reached(m, state):
            return Command(io.mode or FrictionMode.ROTATE, done="reached", phase="position")
        return self.servo_towards(m, io, state, self.goal_pose, "position")


def _near(a: FingerSpaceState, b: FingerSpaceState, tol: float) -> bool:
    """Same face and contacts within ``tol`` m (Euclidean in ``(d_L, d_R)``)."""
    return a.face == b.face and math.hypot(a.d_left - b.d_left, a.d_right - b.d_right) <= tol


def _turn_of(action: str) -> Turn:
    return Turn.CW if action == "rotate_cw" else Turn.CCW


class FeedforwardController(_Base):
    """The plan executed open loop: per via point, its mode and the model's finger move."""

    def __init__(self, model, goal_state, goal_pose, options, dt, plan) -> None:
        super().__init__(model, goal_state, goal_pose, options, dt)
        self.plan = plan
        self._i = 0
        self._prev = plan.states[0]
        self._target: float | None = None

    def step(self, m: Measurement, io: VFHandIO) -> Command:
        vias = self.plan.via_points
        if self._i >= len(vias):
            state = self.state_of(m, io)
            ok = state.face == self.goal_state.face and self.error(m) <= self.opt.tolerance
            return Command(io.mode or FrictionMode.ROTATE, done="reached" if ok else "completed")
        via = vias[self._i]
        if io.mode != via.mode:
            return Command(via.mode, phase=via.action)
        rotating = via.action.startswith("rotate")
        rate = self.opt.turn_rate if rotating else self.opt.max_rate
        if self._target is None:
            self._t0 = m.time
            if rotating:
                self._driver = Finger.LEFT
                delta = turn_drive(self.model, self._prev, _turn_of(via.action))[0]
                target = io.goal + delta
            else:
                holding = via.mode.holding_finger
                before = self.model.finger_angles(self._prev, holding)
                after = self.model.finger_angles(via.state, holding)
                h = 0 if holding is Finger.LEFT else 1
                self._driver = opening_finger(via.mode, after[h] - before[h])
                target = after[0 if self._driver is Finger.LEFT else 1]
            if io.driver is not self._driver:
                return Command(via.mode, driver=self._driver, phase=via.action)
            lo, hi = (
                self.model.hand.theta_left_limits
                if self._driver is Finger.LEFT
                else self.model.hand.theta_right_limits
            )
            self._target = min(hi, max(lo, target))  # a limit ends the segment
            self._expected = abs(self._target - io.goal) / rate + 2.0
        stalled = m.time - self._t0 > self._expected
        at_limit = self.near_limit(m, self._target - io.goal)  # a safety stop, not feedback
        if (
            stalled
            or at_limit
            or (abs(io.goal - self._target) < 1e-9 and io.at_goal(math.radians(0.3)))
        ):
            self._i += 1
            self._prev = via.state
            self._target = None
            return Command(via.mode, driver=self._driver, phase=via.action)
        return Command(
            via.mode,
            driver=self._driver,
            target=self._target,
            max_step=rate * self.dt,
            phase=via.action,
        )


class HybridController(_Base):
    """The plan's via points tracked by visual servoing, replanning when the object strays."""

    def __init__(self, model, goal_state, goal_pose, options, dt, plan, planner) -> None:
        super().__init__(model, goal_state, goal_pose, options, dt)
        self.planner = planner
        self.replans = 0
        self.plans = [plan]
        self._servo = ServoController(model, goal_state, goal_pose, options, dt)
        self._use(plan, plan.poses[0])

    def _use(self, plan, from_pose: Pose2D) -> None:
        self.plan = plan
        self._i = 0
        self._prev_pose = from_pose
        self._prev_state = plan.states[0]

    def _replan(self, m: Measurement, state: FingerSpaceState) -> bool:
        """Plan again from the measured state; False when that is not possible."""
        if self.replans >= self.opt.max_replans:
            return False
        self.replans += 1
        try:
            start = snap_to_lattice(self.planner, state)
            plan = self.planner.plan(start, self.goal_state)
        except (NoPathError, InfeasibleStateError):
            return False
        self.plans.append(plan)
        self._use(plan, m.pose)
        return True

    def step(self, m: Measurement, io: VFHandIO) -> Command:
        state = self.state_of(m, io)
        if self.turning:
            cmd = self.turn_step(m, io)
            if cmd is not None:
                return cmd
            self._advance()
        vias = self.plan.via_points
        if self._i >= len(vias):
            return self._servo.step(m, io)
        via = vias[self._i]
        if via.action.startswith("rotate"):
            turn = _turn_of(via.action)
            if state.face != self._prev_state.face:  # not the face the plan turns from
                if self._replan(m, state):
                    return Command(io.mode or via.mode, phase="replan")
                self._i = len(vias)  # no plan from here: visual servoing takes over
                return self._servo.step(m, io)
            cmd = self.turn_or_approach(m, io, state, turn)
            if self.turning:
                self._locations.clear()
            return cmd
        if self._strayed(m) and self._replan(m, state):
            return Command(io.mode or via.mode, phase="replan")
        sliding_on = via.mode.sliding_finger
        o = self.opt
        w = self.model.hand.palm_width
        st = track_slide(
            m.pose, via.pose, sliding_on, w, gain=o.gain, max_rate=o.max_rate, min_rate=o.min_rate
        )
        if st.along <= o.via_tolerance or self._blocked(st, m, state):
            self._advance()
            return Command(via.mode, phase=via.action)
        return self.slide_command(via.mode, st.rate, state, via.action)

    def _advance(self) -> None:
        via = self.plan.via_points[self._i]
        self._prev_pose = via.pose
        self._prev_state = via.state
        self._i += 1

    def _strayed(self, m: Measurement) -> bool:
        """Distance from the measured position to the planned segment exceeds the bound."""
        a = _xy(self._prev_pose)
        b = _xy(self.plan.via_points[self._i].pose)
        p = _xy(m.pose)
        ab = b - a
        denom = float(ab @ ab)
        t = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
        return float(np.hypot(*(p - (a + t * ab)))) > self.opt.replan_bound


def slide_ratio(model: VFGrasp, state: FingerSpaceState, holding: Finger) -> float:
    """``d theta_slide / d theta_hold`` along a slide at ``state``, from the model's
    closure (a central difference of 0.1 mm in the sliding contact). Both fingers turn
    the same way, so the ratio is positive; 1 where the model has no closure there
    (the measured state need not be feasible on the model)."""
    h = 0 if holding is Finger.LEFT else 1
    eps = 1e-4
    try:
        if holding is Finger.LEFT:
            a = model.finger_angles(replace(state, d_right=state.d_right - eps), holding)
            b = model.finger_angles(replace(state, d_right=state.d_right + eps), holding)
        else:
            a = model.finger_angles(replace(state, d_left=state.d_left - eps), holding)
            b = model.finger_angles(replace(state, d_left=state.d_left + eps), holding)
    except InfeasibleStateError:
        return 1.0
    d_hold = b[h] - a[h]
    ratio = (b[1 - h] - a[1 - h]) / d_hold if d_hold != 0.0 else 1.0
    return ratio if math.isfinite(ratio) and ratio > 0.0 else 1.0


def snap_to_lattice(planner, state: FingerSpaceState) -> FingerSpaceState:
    """The planner's feasible lattice state nearest to ``state`` (same face).

    Raises :class:`InfeasibleStateError` when the face has no feasible state.
    """
    lat = planner.lattice
    face = state.face
    ii, jj = np.nonzero(lat.feasible[face])
    if ii.size == 0:
        raise InfeasibleStateError(f"face {face} has no feasible state in the workspace")
    dist = (lat.d[ii] - state.d_left) ** 2 + (lat.d[jj] - state.d_right) ** 2
    k = int(np.argmin(dist))
    return FingerSpaceState(float(lat.d[ii[k]]), float(lat.d[jj[k]]), face)
