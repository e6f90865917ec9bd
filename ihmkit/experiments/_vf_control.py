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
:class:`~ihmkit.experiments._vf_options.Command`; it never sees the plant. Each holds
its slides (:class:`~ihmkit.experiments._vf_sliding.Slider`) and its rotations
(:class:`~ihmkit.experiments._vf_turning.Turner`, which owns the rotation's state) as
attributes; what they share here is measuring against the goal.
"""

from __future__ import annotations

import math

import numpy as np

from ihmkit.errors import GraspLostError, InfeasibleStateError, NoPathError
from ihmkit.experiments._vf_io import Measurement, VFHandIO, flat_on, opening_finger
from ihmkit.experiments._vf_options import Command, VFControlOptions
from ihmkit.experiments._vf_sliding import Slider
from ihmkit.experiments._vf_turning import Turner, near_limit, turn_of
from ihmkit.kinematics import VFGrasp
from ihmkit.servo import measured_state, track_slide, turn_directions, turn_drive
from ihmkit.state import Finger, FingerSpaceState, FrictionMode, Pose2D

__all__ = [
    "FeedforwardController",
    "ServoController",
    "HybridController",
    "snap_to_lattice",
]


def _xy(p: Pose2D) -> np.ndarray:
    return np.array([p.x, p.y])


class _Base:
    """What the three controllers share: the model, the goal and measuring against it;
    the slides and the rotations are objects it holds (``slider``, ``turner``)."""

    def __init__(self, model: VFGrasp, goal_state: FingerSpaceState, goal_pose: Pose2D,
                 options: VFControlOptions, dt: float) -> None:  # fmt: skip
        self.model = model
        self.goal_state = goal_state
        self.goal_pose = goal_pose
        self.opt = options
        self.dt = dt
        self._inside = 0
        self.slider = Slider(model, options, dt)
        self.turner = Turner(model, options, dt, self.slider)

    # -- measuring -----------------------------------------------------------------
    def state_of(self, m: Measurement, io: VFHandIO) -> FingerSpaceState:
        state = measured_state(self.model, m.pose, m.theta_left, m.theta_right, flat_on(io.mode))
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


class ServoController(_Base):
    """Visual servoing (VF paper, Sec. 2): rotations first, then position correction."""

    def step(self, m: Measurement, io: VFHandIO) -> Command:
        state = self.state_of(m, io)
        if self.turner.active:
            cmd = self.turner.step(m, io)
            if cmd is not None:
                return cmd
        turns = turn_directions(self.model.n_faces, state.face, self.goal_state.face)
        if turns:
            return self.turner.turn_or_approach(m, io, state, turns[0])
        if self.reached(m, state):
            return Command(io.mode or FrictionMode.ROTATE, done="reached", phase="position")
        return self.slider.servo_towards(m, io, state, self.goal_pose, "position")


class FeedforwardController(_Base):
    """The plan executed open loop: per via point, its mode and the model's finger move."""

    def __init__(self, model, goal_state, goal_pose, options, dt, plan) -> None:
        super().__init__(model, goal_state, goal_pose, options, dt)
        self.plan = plan
        self._i = 0
        self._prev = plan.states[0]
        self._target: float | None = None
        self._segment: tuple | None = None  # (via index, driver, absolute angle or None)

    def _driver_and_angle(self, via) -> tuple[Finger, float | None]:
        """The finger that drives the segment to ``via`` and, for a slide, its angle
        there (the model's, absolute); a turn is driven by the left finger."""
        if via.action.startswith("rotate"):
            return Finger.LEFT, None
        holding = via.mode.holding_finger
        before = self.model.finger_angles(self._prev, holding)
        after = self.model.finger_angles(via.state, holding)
        h = 0 if holding is Finger.LEFT else 1
        driver = opening_finger(via.mode, after[h] - before[h])
        return driver, after[0 if driver is Finger.LEFT else 1]

    def step(self, m: Measurement, io: VFHandIO) -> Command:
        vias = self.plan.via_points
        if self._i >= len(vias):
            state = self.state_of(m, io)
            ok = state.face == self.goal_state.face and self.error(m) <= self.opt.tolerance
            return Command(io.mode or FrictionMode.ROTATE, done="reached" if ok else "completed")
        via = vias[self._i]
        if self._segment is None or self._segment[0] != self._i:
            self._segment = (self._i, *self._driver_and_angle(via))
        _, driver, angle = self._segment
        if io.mode != via.mode or io.driver is not driver:
            return Command(via.mode, driver=driver, phase=via.action)
        self._driver = driver
        rotating = angle is None
        rate = self.opt.turn_rate if rotating else self.opt.max_rate
        if self._target is None:
            self._t0 = m.time
            if rotating:
                target = io.goal + turn_drive(self.model, self._prev, turn_of(via.action))[0]
            else:
                target = angle
            lo, hi = (
                self.model.hand.theta_left_limits
                if self._driver is Finger.LEFT
                else self.model.hand.theta_right_limits
            )
            self._target = min(hi, max(lo, target))  # a limit ends the segment
            self._expected = abs(self._target - io.goal) / rate + 2.0
        stalled = m.time - self._t0 > self._expected
        # a finger near its limit ends the segment: a safety stop, not feedback
        at_limit = near_limit(self.model, self.opt, m, self._target - io.goal)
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
        if self.turner.active:
            cmd = self.turner.step(m, io)
            if cmd is not None:
                return cmd
            self._advance()
        vias = self.plan.via_points
        if self._i >= len(vias):
            return self._servo.step(m, io)
        via = vias[self._i]
        if via.action.startswith("rotate"):
            turn = turn_of(via.action)
            if state.face != self._prev_state.face:  # not the face the plan turns from
                if self._replan(m, state):
                    return Command(io.mode or via.mode, phase="replan")
                self._i = len(vias)  # no plan from here: visual servoing takes over
                return self._servo.step(m, io)
            cmd = self.turner.turn_or_approach(m, io, state, turn)
            if self.turner.active:
                self.turner.forget_locations()
            return cmd
        if self._strayed(m) and self._replan(m, state):
            return Command(io.mode or via.mode, phase="replan")
        sliding_on = via.mode.sliding_finger
        o = self.opt
        w = self.model.hand.palm_width
        st = track_slide(
            m.pose, via.pose, sliding_on, w, gain=o.gain, max_rate=o.max_rate, min_rate=o.min_rate
        )
        if st.along <= o.via_tolerance or self.slider.blocked(st, m, state):
            self._advance()
            return Command(via.mode, phase=via.action)
        return self.slider.command(via.mode, st.rate, state, via.action)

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
