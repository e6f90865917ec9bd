"""Rotations on the VF hand: where a turn is feasible, going there, turning (VF paper, Sec. 2).

* :class:`Turner` - one controller's rotations. It owns their state: the rotation in
  progress (the left finger's goal, when it started, the face it lands on), the turn
  locations found so far (one per face and direction, so that an approach has one
  target) and the pose of the location being approached.
* :func:`near_limit` - a finger within ``limit_margin`` of the limit it moves towards
  (the safety stop of a turn and of a feedforward segment).
* :func:`turn_of` - the :class:`~ihmkit.kinematics.Turn` of a plan's rotate action.

The paper's rotation rule: turn where the turn is feasible; elsewhere slide to a state
from which it is (computed here from the kinematics, :func:`ihmkit.servo.turn_location`),
turn, and resume. A turn moves the left finger by the model's angle change and stops
once the camera sees the next face flat on the left finger.
"""

from __future__ import annotations

import math

from ihmkit.errors import InfeasibleStateError
from ihmkit.experiments._vf_io import Measurement, VFHandIO
from ihmkit.experiments._vf_options import Command, VFControlOptions
from ihmkit.experiments._vf_sliding import Slider
from ihmkit.kinematics import Turn, VFGrasp, rotation_feasible
from ihmkit.servo import face_tilt, measured_state, turn_drive, turn_feasible_here, turn_location
from ihmkit.state import Finger, FingerSpaceState, FrictionMode

__all__ = ["Turner", "near_limit", "turn_of"]


class Turner:
    """The rotations of one controller on ``model``.

    Parameters
    ----------
    model : VFGrasp
        The controller's model of hand and object.
    options : VFControlOptions
        ``turn_rate``, ``turn_timeout``, ``land_tolerance``, ``limit_margin``,
        ``turn_margin`` and ``location_tolerance`` are used here.
    dt : float
        Control period, s.
    slider : Slider
        The controller's slides, for the approach to a turn location.
    """

    def __init__(
        self, model: VFGrasp, options: VFControlOptions, dt: float, slider: Slider
    ) -> None:
        self.model = model
        self.opt = options
        self.dt = dt
        self.slider = slider
        self._turn: dict | None = None
        self._locations: dict[tuple[int, Turn], FingerSpaceState] = {}
        self._loc_pose: tuple | None = None

    @property
    def active(self) -> bool:
        """A rotation is in progress."""
        return self._turn is not None

    def start(self, m: Measurement, basis: FingerSpaceState, turn: Turn) -> None:
        """Begin a rotation; the left finger turns by the model's angle change from
        ``basis`` (a state from which the turn is feasible)."""
        delta, _, new_face = turn_drive(self.model, basis, turn)
        self._turn = {"delta": delta, "target": None, "t0": m.time, "face": new_face}

    def step(self, m: Measurement, io: VFHandIO) -> Command | None:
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
        if near_limit(self.model, self.opt, m, turn["target"] - io.goal):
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

    def forget_locations(self) -> None:
        """Drop the turn locations found so far (a plan's turn has begun)."""
        self._locations.clear()

    def turn_or_approach(
        self, m: Measurement, io: VFHandIO, state: FingerSpaceState, turn: Turn
    ) -> Command:
        """Turn here if the turn is feasible from the measured state (with margin), or
        near its location; else servo towards the location (the paper's rotation rule,
        with the location computed from the kinematics)."""
        loc = self.location(state, turn)
        if turn_feasible_here(self.model, state, turn, margin=self.opt.turn_margin) or (
            _near(state, loc, self.opt.location_tolerance)
            and rotation_feasible(self.model, state, turn)
        ):
            self.start(m, state, turn)
            cmd = self.step(m, io)
            assert cmd is not None
            return cmd
        key = (loc.d_left, loc.d_right, loc.face)
        if self._loc_pose is None or self._loc_pose[0] != key:
            self._loc_pose = (key, self.model.pose(loc))
        return self.slider.servo_towards(m, io, state, self._loc_pose[1], "to_turn")


def near_limit(model: VFGrasp, options: VFControlOptions, m: Measurement, direction: float) -> bool:
    """Is a finger within ``options.limit_margin`` of the limit it moves towards,
    ``direction`` being the sign of the driven finger's move? (Both fingers turn the
    same way in a slide and in a turn.)"""
    if direction == 0.0:
        return False
    h, near = model.hand, options.limit_margin
    for (lo, hi), angle in (
        (h.theta_left_limits, m.theta_left),
        (h.theta_right_limits, m.theta_right),
    ):
        if (direction > 0.0 and angle >= hi - near) or (direction < 0.0 and angle <= lo + near):
            return True
    return False


def turn_of(action: str) -> Turn:
    """The turn of a plan's ``"rotate_cw"`` or ``"rotate_ccw"`` action."""
    return Turn.CW if action == "rotate_cw" else Turn.CCW


def _near(a: FingerSpaceState, b: FingerSpaceState, tol: float) -> bool:
    """Same face and contacts within ``tol`` m (Euclidean in ``(d_L, d_R)``)."""
    return a.face == b.face and math.hypot(a.d_left - b.d_left, a.d_right - b.d_right) <= tol
