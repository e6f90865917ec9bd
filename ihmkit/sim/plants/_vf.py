"""A variable-friction hand plant that is not the controller's model (issue 8, item 1).

The object is a rigid polygon between two fingers (VF paper, Sec. 2 and Fig. 2):

* **slides** ({high, low} and {low, high}): the object sticks to the high-friction
  finger - it turns rigidly with it about its joint, which is Eq. (2) of the paper and
  its mirror - and the low-friction finger's pad keeps touching it;
* **turns** ({high, high}): the object is pinned at one corner on each pad, and palm,
  fingers and object form a four-bar linkage (:mod:`ihmkit.sim.plants._vf_turn`, the
  kinematics' :func:`~ihmkit.kinematics.sweep_angles`): clockwise it pivots on the
  upper corner of the face on the left finger and the right contact ``V``,
  counter-clockwise on the face's lower corner and the corner above ``V``; the turn
  ends when the next face lies flat on the left finger (within 1e-4 rad), or when the
  surfaces switch to a slide past half the turn. Under the lab's contact model it then
  snaps to the kinematics' end state (:func:`~ihmkit.kinematics.rotate`, both fingers
  at its closure, about a degree of finger angle); under the physical one the face lies
  flat at its pinned corner and the corner that touches the right pad stays pinned
  through the turn (another one reaching the pad takes over);
* {high, high} entered with the object flat on the RIGHT finger (straight from a slide
  on the left one): both pads grip, so nothing moves until a finger drives; then the
  object turns pinned at its two present contacts - the corner on the left pad and
  the corner of its face on the right pad that the motion tips it about
  (:func:`~ihmkit.sim.plants._vf_turn.pin_from_right`) - until a face lies flat on
  the left finger (a face within 0.1 mm of flat counts as flat at once), and the turn
  goes on from there as above. A slide mode before then settles it flat on the
  holding finger about its pin there.

Each substep one finger *drives* - a powered servo in a position (or velocity) mode,
as the controller commands it - and the other, pushing in current mode (or unpowered),
*follows*: the plant computes where the contact puts it and imposes that position and
velocity through the seam (:class:`~ihmkit.sim.ImposedMotion`). A driver the object
jams is imposed back where it was (it reads zero velocity). When both fingers are in a
position mode, the one that moved more drives. When the object would leave the
fingers, pass a finger's limit or leave a pad (its contact corner more than 2 mm below
the hand's contact range, whose ends are the planner's limits, or past the pad's end,
:attr:`~ihmkit.kinematics.VFHand.pad_end`, by default 2 mm above it), :meth:`VFPlant.step`
raises :class:`~ihmkit.errors.GraspLostError` with the reason and refuses every later
step, so the plant never continues from an impossible state.

Speed: plain floats throughout (:mod:`ihmkit.sim.plants._vf_contact`), a few
microseconds a substep (``benchmarks/test_bench_vf_plant.py``).

Decisions where the paper is silent: in {low, low} the object stays flat on the
finger it lies on (a face contact still carries a small object's weight, REFERENCE.md
section 1); entering a slide on the other finger, the object settles flat on the new
holding pad about the corner that touches it (the kinematics' "a friction switch
moves the modelled object by up to a few millimetres"); a turn interrupted by a slide
settles flat on the nearer face; an unpowered finger neither drives nor drops the
object (the run's controller powers the fingers before it moves them).

The imperfections (:class:`VFImperfections`) that act here: the physical corner
contact, slip of the sticking contact, tipping onto a corner, the tracking error of
the position-controlled finger and the calibration offsets; the hand applies the
others (:func:`~ihmkit.sim.vf_sim_hand`).
"""

from __future__ import annotations

import math
import random

from ihmkit.errors import ConfigurationError, GraspLostError, InfeasibleStateError
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.kinematics import VFGrasp
from ihmkit.sim._plant import ActuatorState, ImposedMotion
from ihmkit.sim.plants._vf_contact import follower_angle, holding_angle
from ihmkit.sim.plants._vf_held import HeldObject
from ihmkit.sim.plants._vf_imperfections import VFImperfections
from ihmkit.sim.plants._vf_turn import (
    Linkage,
    left_pad_gaps,
    pin_from_right,
    repin,
    start_linkage,
)
from ihmkit.state import Finger, FingerSpaceState, Friction, Pose2D

__all__ = ["VFPlant"]

_CURRENT = "current"  # OperatingMode.CURRENT.value: a finger that pushes, never drives
_TWO_PI = 2.0 * math.pi
_EPS = 1e-9
_FLAT = 1e-4  # rad: a turn this close to the next face has laid the object flat on it
_FLAT_GAP = 1e-4  # m: a face this close to a pad along its length lies flat on it
_PAD_MARGIN = 0.002  # m: the pads reach this far beyond the contact range (the planner's)
_SLIP_SCALE = 0.01  # m: slip_noise is the slip's standard deviation over this slide
_TURN = "turn"
_HOLDS = {  # surfaces -> does the left finger hold the object (None: stays as it lies)
    (Friction.HIGH, Friction.LOW): True,
    (Friction.LOW, Friction.HIGH): False,
    (Friction.HIGH, Friction.HIGH): _TURN,
    (Friction.LOW, Friction.LOW): None,
}
_APART = "the fingers opened wider than the object during a turn: it would fall"


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % _TWO_PI


def _is_pusher(mode) -> bool:
    return mode is OperatingMode.CURRENT or getattr(mode, "value", mode) == _CURRENT


class VFPlant:
    """A VF hand's object: the three friction modes, contacts imposed on the fingers.

    Parameters
    ----------
    grasp : VFGrasp
        The TRUE hand and object (they may differ from what the controller is told).
    start : FingerSpaceState
        The start on the true grasp: the object lies flat on ``flat_on`` at the model's
        pose of ``start`` (Eq. (1)), the holding finger at its closure angle and the
        other finger where the contact puts it (:attr:`initial_positions` gives the
        servo readings) - the closure's angle under the lab's contact model; under the
        physical one (``corner_contact``) it may differ, and the model, told those
        angles, puts the object up to a face length away.
    flat_on : Finger or str
        The finger the object starts flat on.
    imperfections : VFImperfections, optional
        The default imperfections when None; :meth:`VFImperfections.none` for the
        perfect hand, in which the plant follows the kinematics exactly.
    seed : int, optional
        Seed of the plant's random imperfections (the slip).
    left, right : str
        The servos' names on the bus.
    """

    def __init__(
        self,
        grasp: VFGrasp,
        start: FingerSpaceState,
        *,
        flat_on: Finger | str = Finger.LEFT,
        imperfections: VFImperfections | None = None,
        seed: int | None = None,
        left: str = "left",
        right: str = "right",
    ) -> None:
        if not isinstance(grasp, VFGrasp):
            raise ConfigurationError(f"grasp must be a VFGrasp, got {grasp!r}")
        if not isinstance(start, FingerSpaceState):
            raise ConfigurationError(f"start must be a FingerSpaceState, got {start!r}")
        imp = VFImperfections() if imperfections is None else imperfections
        if not isinstance(imp, VFImperfections):
            raise ConfigurationError(f"imperfections must be VFImperfections, got {imp!r}")
        if not (isinstance(left, str) and isinstance(right, str) and left and left != right):
            raise ConfigurationError(
                f"left and right must be two servo names, got {left!r}, {right!r}"
            )
        try:
            flat_on = Finger(getattr(flat_on, "value", str(flat_on).lower()))
            grasp.require_feasible(start, flat_on)
            th_l, th_r = grasp.finger_angles(start, flat_on)
        except (ValueError, InfeasibleStateError) as err:
            raise ConfigurationError(f"cannot start the VF plant there: {err}") from err
        self.grasp = grasp
        self.imperfections = imp
        self.names = (left, right)
        self._rng = random.Random(seed)
        hand = grasp.hand
        self._w, self._fw = hand.palm_width, hand.pad_thickness
        lo, hi = hand.contact_range  # the pads: from 2 mm below it to pad_end (or 2 mm above)
        self._pads = (lo - _PAD_MARGIN, hi + _PAD_MARGIN if hand.pad_end is None else hand.pad_end)
        self._lim_l, self._lim_r = hand.theta_left_limits, hand.theta_right_limits
        self._off_l, self._off_r = imp.calibration_offsets
        self._corner = imp.corner_contact
        self._tip = imp.tip_angle
        self._mu = imp.low_friction
        self._slip, self._slip_noise = imp.slip_fraction, imp.slip_noise
        self._track = imp.tracking_error
        self._obj = HeldObject(grasp, imp.corner_contact)
        self._th_l, self._th_r = float(th_l), float(th_r)
        self._dev_l = self._dev_r = 0.0
        self.lost: str | None = None
        """Why the grasp was lost, or None while the object is held."""
        self._turn: Linkage | None = None
        self._pinned: Linkage | None = None  # {high, high} entered flat on the right
        self._impose_all = False
        hold_left = flat_on is Finger.LEFT
        self._lay(hold_left, start.face, start.d_left if hold_left else start.d_right)
        why = self._solve_slide(hold_driver=True)
        if why is not None:
            raise ConfigurationError(f"cannot start the VF plant at {start}: {why}")

    # ---- what tests and hands read -----------------------------------------------
    @property
    def initial_positions(self) -> dict[str, float]:
        """The servo readings at the start (true angles plus calibration offsets), rad."""
        return {self.names[0]: self._th_l + self._off_l, self.names[1]: self._th_r + self._off_r}

    @property
    def finger_angles(self) -> tuple[float, float]:
        """True ``(theta_left, theta_right)`` of the fingers' links, rad."""
        return self._th_l, self._th_r

    @property
    def flat_on(self) -> Finger:
        """The finger the object lies on (the left one during a turn)."""
        return Finger.LEFT if self._obj.hold_left else Finger.RIGHT

    @property
    def turning(self) -> float | None:
        """During a turn, how far the object has turned from the face it started on,
        rad (positive clockwise in the lab's naming); None when it lies on a face."""
        if self._pinned is not None:
            return self._pinned.moved
        return None if self._turn is None else self._turn.progress

    @property
    def tilt(self) -> float:
        """How far the object has tipped onto a corner of its holding face, rad."""
        return self._obj.tilt

    @property
    def touching(self) -> tuple[int, float]:
        """``(vertex, distance)``: the object corner on the sliding finger's pad (the
        lab's ``V`` flat on the left, ``P0`` flat on the right, unless the physical
        contact finds another) and its distance along that finger, m."""
        return self._touch, self._d_touch

    @property
    def state(self) -> FingerSpaceState:
        """The true finger-space state in the kinematics' convention: ``d_L`` / ``d_R``
        are the distances along each finger to the model's contact corners (``P0`` of the
        face against the left finger, ``V`` on the right, projected onto the finger when
        it does not touch) and ``face`` the face against the left finger. During a turn,
        the state it started from."""
        if self._turn is not None or self._pinned is not None:
            return self._turn_start
        dl, dr = self._obj.model_distances(self._th_l, self._th_r)
        return FingerSpaceState(dl, dr, self._obj.face)

    @property
    def object_pose(self) -> Pose2D:
        """The object's true pose in the hand frame (centroid, orientation), m and rad."""
        t = self._turn if self._pinned is None else self._pinned
        if t is not None:
            return Pose2D(t.x, t.y, _wrap(t.theta))
        x, y, theta = self._obj.pose(self._th_l, self._th_r)
        return Pose2D(x, y, _wrap(theta))

    # ---- the object on its holding finger ----------------------------------------
    def _lay(self, hold_left: bool, face: int, d_hold: float) -> None:
        """Lay the object flat on the holding finger (:meth:`HeldObject.place_flat`)."""
        self._obj.place_flat(hold_left, face, d_hold)
        self._dists = None

    def _switch_hold(self, hold_left: bool) -> None:
        """Settle the object flat on the other finger about the corner touching it."""
        obj = self._obj
        d = obj.settled(hold_left, self._touch, self._d_touch, self._th_l, self._th_r)
        self._lay(hold_left, obj.face, d)

    def _solve_slide(self, *, hold_driver: bool, angle: float | None = None) -> str | None:
        """Put the fingers where the contact says, the holding finger (``hold_driver``)
        or the sliding one at ``angle`` (default: where it is). Returns why the grasp is
        lost, or None (and then the fingers have moved)."""
        w, fw, hl = self._w, self._fw, self._obj.hold_left
        if hold_driver:
            th_h = (self._th_l if hl else self._th_r) if angle is None else angle
            res = follower_angle(hl, th_h, self._obj.points, w, fw)
            if res is None:
                return "an object corner reached the sliding finger's joint"
            th_f, d_f, i = res
        else:
            th_f = (self._th_r if hl else self._th_l) if angle is None else angle
            res = holding_angle(hl, th_f, self._obj.points, w, fw)
            if res is None:
                side = "right" if hl else "left"
                return f"the {side} finger moved out of the object's reach (the grasp opened)"
            th_h, d_f, i = res
        th_l, th_r = (th_h, th_f) if hl else (th_f, th_h)
        old = self._th_l, self._th_r
        self._th_l, self._th_r = th_l, th_r
        dists = self._obj.model_distances(self._th_l, self._th_r)
        why = self._check(th_l, th_r, dists)
        if why is not None:
            self._th_l, self._th_r = old
            return why
        self._dists = dists
        self._d_touch, self._touch = d_f, self._obj.ids[i]
        return None

    def _check(self, th_l: float, th_r: float, distances) -> str | None:
        (a, b), (c, d), (lo, hi) = self._lim_l, self._lim_r, self._pads
        dl, dr = distances
        if (
            a - _EPS <= th_l <= b + _EPS
            and c - _EPS <= th_r <= d + _EPS
            and lo <= dl <= hi
            and lo <= dr <= hi
        ):
            return None
        for side, th, (lo, hi) in (("left", th_l, self._lim_l), ("right", th_r, self._lim_r)):
            if not lo - _EPS <= th <= hi + _EPS:
                return (
                    f"the {side} finger would pass its limit: {math.degrees(th):.2f} deg "
                    f"outside [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
                )
        lo, hi = self._pads
        for side, d in zip(("left", "right"), distances, strict=True):
            if not lo <= d <= hi:
                return (
                    f"the object would leave the {side} pad: contact at {d * 1e3:.1f} mm, "
                    f"the pad spans [{lo * 1e3:g}, {hi * 1e3:g}] mm"
                )
        return None

    # ---- the seam ------------------------------------------------------------------
    def step(self, dt: float, actuators: ActuatorState) -> ImposedMotion:
        """Advance ``dt`` s with the fingers as ``actuators`` says; returns the finger
        motion the contacts impose. Raises :class:`GraspLostError` when the object would
        be lost (and on every later call)."""
        if self.lost is not None:
            raise GraspLostError(
                f"the VF plant lost the object earlier and cannot go on: {self.lost}"
            )
        ln, rn = self.names
        act = actuators
        try:
            read_l, read_r = act.positions[ln], act.positions[rn]
        except KeyError as err:
            raise ConfigurationError(
                f"the actuators have no servo {err}; the plant drives {self.names}"
            ) from err
        friction = act.friction
        if friction is None:
            raise ConfigurationError("the VF plant needs the friction surfaces (a friction board)")
        torque, modes = act.torque, act.modes
        on_l, on_r = torque.get(ln, False), torque.get(rn, False)
        push_l = on_l and _is_pusher(modes.get(ln))
        push_r = on_r and _is_pusher(modes.get(rn))
        drive_l, drive_r = on_l and not push_l, on_r and not push_r
        old_l, old_r = self._th_l, self._th_r
        raw_l, raw_r = read_l - self._off_l, read_r - self._off_r
        if drive_l and drive_r:  # both position-controlled: the one that moved drives
            ml, mr = abs(raw_l - old_l - self._dev_l), abs(raw_r - old_r - self._dev_r)
            if ml > mr or (ml == mr and self._obj.hold_left):
                drive_r = False
            else:
                drive_l = False
        # the other finger's push deflects the driving finger outward (the left to larger,
        # the right to smaller angles), unseen by its servo: dev = reading - true angle
        self._dev_l = -self._track if drive_l and push_r else 0.0
        self._dev_r = self._track if drive_r and push_l else 0.0
        ql, qr = raw_l - self._dev_l, raw_r - self._dev_r
        blocked = False
        hold = _HOLDS[friction.left, friction.right]
        if hold is _TURN:
            why, blocked = self._step_turn(drive_l, drive_r, ql, qr)
        else:
            why = None
            if self._pinned is not None:
                why = self._end_pinned(hold)
            elif self._turn is not None:
                why = self._end_turn_early()
            if why is None and hold is not None and hold != self._obj.hold_left:
                self._switch_hold(hold)
            if why is None:
                why = self._step_slide(dt, drive_l, drive_r, ql, qr)
        if why is not None:
            self.lost = why
            raise GraspLostError(f"grasp lost at t={act.time:.3f} s: {why}")
        free = not (blocked or self._impose_all)
        self._impose_all = False
        return self._imposed(dt, old_l, old_r, drive_l and free, drive_r and free)

    def _imposed(self, dt, old_l, old_r, free_l, free_r) -> ImposedMotion:
        pos, vel = {}, {}
        if not free_l:
            pos[self.names[0]] = self._th_l + self._off_l + self._dev_l
            vel[self.names[0]] = (self._th_l - old_l) / dt if dt > 0.0 else 0.0
        if not free_r:
            pos[self.names[1]] = self._th_r + self._off_r + self._dev_r
            vel[self.names[1]] = (self._th_r - old_r) / dt if dt > 0.0 else 0.0
        return ImposedMotion(pos, vel)

    def _step_slide(self, dt, drive_l, drive_r, ql, qr) -> str | None:
        hl = self._obj.hold_left
        side = 1 if hl else 0
        before = (
            self._obj.model_distances(self._th_l, self._th_r)
            if self._dists is None
            else self._dists
        )[side]
        if drive_l:
            why = self._solve_slide(hold_driver=hl, angle=ql)
        elif drive_r:
            why = self._solve_slide(hold_driver=not hl, angle=qr)
        else:
            why = self._solve_slide(hold_driver=True)
        if why is not None or dt <= 0.0:
            return why
        slide = self._dists[side] - before
        if slide == 0.0:
            return None
        changed = self._tip > 0.0 and self._obj.tip(
            dt, slide, self._touch, self._th_l, self._th_r, self._tip, self._mu
        )
        if changed:
            self._obj.refresh()
        if self._slip > 0.0 or self._slip_noise > 0.0:
            creep = -self._slip * slide
            if self._slip_noise > 0.0:
                creep += self._slip_noise * math.sqrt(abs(slide) / _SLIP_SCALE) * self._rng.gauss()
            self._obj.shift(creep)
            changed = True
        if changed:  # the next slide is measured from here
            self._dists = self._obj.model_distances(self._th_l, self._th_r)
        return None

    # ---- turns ---------------------------------------------------------------------
    def _step_turn(self, drive_l, drive_r, ql, qr) -> tuple[str | None, bool]:
        """One substep in {high, high}; returns (why lost, whether the driver is blocked)."""
        if not (drive_l or drive_r):
            idle = self._turn is None and self._pinned is None
            return (self._solve_slide(hold_driver=True) if idle else None), False
        angle = ql if drive_l else qr
        if self._pinned is not None or (self._turn is None and not self._obj.hold_left):
            return self._step_pinned(drive_l, angle)
        if self._turn is None:
            if self._obj.tilt != 0.0:
                # a turn starts from the object flat on the left finger, in contact
                self._lay(True, self._obj.face, self._obj.d_flat)
                why = self._solve_slide(hold_driver=drive_l, angle=angle)
                return why, False
            for cw in (True, False):
                turn = start_linkage(
                    self._obj,
                    cw,
                    self._corner,
                    self._touch,
                    self._d_touch,
                    self._th_l,
                    self._th_r,
                    drive_l,
                )
                if turn is None:
                    continue
                out = turn.solve(drive_l, angle)
                if out == "apart":
                    return _APART, False
                if out is not None:  # "inside": this way the linkage jams
                    continue
                if abs(turn.moved) <= 1e-12:  # the driver has not moved: nothing turns
                    return None, True
                if (turn.moved > 0.0) if cw else (turn.moved < 0.0):
                    self._turn_start = self.state
                    return self._accept_turn(turn, drive_l, angle), False
            return None, True  # jammed both ways: the driver is blocked
        turn = self._turn
        out = turn.solve(drive_l, angle)
        if out == "apart":
            return _APART, False
        if out is not None:
            return None, True  # "inside": jammed
        if (turn.moved < 0.0) if turn.cw else (turn.moved > 0.0):
            # back on the face it started from; maybe it turns the other way
            self._turn = None
            self._lay(True, self._obj.face, self._obj.d_flat)
            why = self._solve_slide(hold_driver=True, angle=turn.th_start)
            if why is not None:
                return why, False
            return self._step_turn(drive_l, drive_r, ql, qr)
        return self._accept_turn(turn, drive_l, angle), False

    def _step_pinned(self, left_drives: bool, angle: float) -> tuple[str | None, bool]:
        """{high, high} with the object flat on the right finger: it stays pinned at its
        two contacts (:func:`~ihmkit.sim.plants._vf_turn.pin_from_right`), whatever the
        finger it lay flat on, until a face lies flat on the left finger; from there a
        turn goes on as from any face flat on the left (the next substep)."""
        turn = self._pinned
        if turn is None:
            if abs(angle - (self._th_l if left_drives else self._th_r)) <= 1e-12:
                return None, False  # nothing moves
            start = self.state
            gaps0 = left_pad_gaps(
                self._obj, self._obj.pose(self._th_l, self._th_r), self._th_l, self._touch
            )
            flat = [i for i, g in gaps0 if abs(g) <= _FLAT_GAP]
            if flat:  # the face on the left pad lies flat on it already: turn from there
                here = self._obj.pose(self._th_l, self._th_r)
                return self._settle_left(flat[0], here, self._th_l), False
            turn = pin_from_right(
                self._obj, self._touch, self._d_touch, self._th_l, self._th_r, left_drives, angle
            )
            if turn is None or turn == "apart":
                return (_APART if turn else None), turn is None
            self._turn_start, self._gaps0 = start, dict(gaps0)
        else:
            out = turn.solve(left_drives, angle)
            if out == "apart":
                return _APART, False
            if out is not None:
                return None, True  # jammed
        turn = repin(self._obj, turn, left_drives, angle)  # another corner reaching the pad
        start = self._turn_start  # the contacts are where they were: the slide's check
        why = self._check(turn.th_l, turn.th_r, (start.d_left, start.d_right))
        if why is not None:
            return why, False
        self._th_l, self._th_r = turn.th_l, turn.th_r
        self._pinned = turn
        for i, gap in left_pad_gaps(
            self._obj, (turn.x, turn.y, turn.theta), turn.th_l, self._touch
        ):
            g0 = self._gaps0[i]
            if self._corner:  # the corner reaches the pad, or presses into it: it touches
                landed = gap <= 0.0 and gap < g0
            else:  # the lab's contact may start a corner inside the pad: it presses in
                # further (the face lies flat at once, as above), or it crosses out
                landed = (gap <= 0.0 and gap < g0) or g0 < 0.0 <= gap
            if landed:  # a face lies flat on the left finger
                return self._settle_left(i, (turn.x, turn.y, turn.theta), turn.th_l), False
        return None, False

    def _settle_left(self, corner: int, pose, th_l: float) -> str | None:
        """End a pinned phase: the face between the left pin and ``corner`` lies flat on
        the left finger (the object at ``pose`` = ``(x, y, theta)``, the left finger at
        ``th_l``), the driving finger where it is, the other in contact."""
        obj = self._obj
        self._pinned = None
        pin, n = self._touch, obj.n
        face = pin if corner == (pin + 1) % n else corner  # face k runs from P1 = k to P0
        p0 = (face + 1) % n
        x, y, theta = pose
        c, s = math.cos(theta), math.sin(theta)
        vx, vy = obj.verts[p0]
        px, py = x + c * vx - s * vy, y + s * vx + c * vy
        d = px * math.cos(th_l) + py * math.sin(th_l)
        self._lay(True, face, d)
        return self._solve_slide(hold_driver=True)

    def _end_pinned(self, hold: bool | None) -> str | None:
        """A slide mode during a pinned phase: the object settles flat on the left
        finger about its left pin when the left finger holds; otherwise back flat on its
        face on the right finger about the right pin (the left one if that pin is no
        longer a corner of the face)."""
        turn, obj = self._pinned, self._obj
        gaps = left_pad_gaps(obj, (turn.x, turn.y, turn.theta), turn.th_l, self._touch)
        nearer = min(gaps, key=lambda g: abs(g[1]))[0]
        here = (turn.x, turn.y, turn.theta)
        if hold is True:
            return self._settle_left(nearer, here, turn.th_l)
        v = obj.v_index[obj.face]
        pin_b = turn.pins[1]
        if pin_b not in (v, (v + 1) % obj.n):
            return self._settle_left(nearer, here, turn.th_l)
        self._pinned = None
        d = turn.b_local[0] - (0.0 if pin_b == v else obj.f["above_v"][obj.face])
        self._lay(False, obj.face, d)
        return self._solve_slide(hold_driver=True)

    def _accept_turn(self, turn: Linkage, left_drives: bool, angle: float) -> str | None:
        if self._corner:
            turn = repin(self._obj, turn, left_drives, angle)
        why = self._check(turn.th_l, turn.th_r, (self._turn_start.d_left, self._turn_start.d_right))
        if why is not None:
            return why
        self._th_l, self._th_r = turn.th_l, turn.th_r
        self._turn = turn
        if turn.done(_FLAT):
            return self._finish_turn(left_drives, angle)
        return None

    def _finish_turn(self, left_drives: bool | None, angle: float | None) -> str | None:
        """The next face lies flat on the left finger. The lab's contact model snaps to
        the kinematics' end state (:func:`~ihmkit.kinematics.rotate`), both fingers at
        its closure; the physical one lays the face flat on the left pad at its pinned
        corner, the driving finger where it is."""
        turn, f, k, n = self._turn, self._obj.f, self._obj.face, self._obj.n
        start = self._turn_start
        self._turn = None
        if turn.cw:
            dl, dr, face = (
                start.d_left + f["length"][k],
                start.d_right - f["below_v"][k],
                (k - 1) % n,
            )
        else:
            k1 = (k + 1) % n
            dl, dr, face = start.d_left - f["length"][k1], start.d_right + f["above_v"][k], k1
        if not self._corner:
            if dl <= 0.0 or dr <= 0.0:
                return "a turn moved a contact behind a finger joint"
            try:
                th_l, th_r = self.grasp.finger_angles(FingerSpaceState(dl, dr, face), Finger.LEFT)
            except InfeasibleStateError as err:
                return f"the object cannot lie flat on its next face: {err}"
            why = self._check(th_l, th_r, (dl, dr))
            if why is not None:
                return why
            self._lay(True, face, dl)
            self._th_l, self._th_r = th_l, th_r
            self._d_touch, self._touch = dr, self._obj.v_index[face]
            self._impose_all = True  # the model's snap moves both fingers
            return None
        a_x = turn.a_local[0]  # the pinned corner's place on the left pad
        self._lay(True, face, a_x if turn.cw else a_x - f["length"][face])
        if left_drives is None:
            return self._solve_slide(hold_driver=True)
        return self._solve_slide(hold_driver=left_drives, angle=angle)

    def _end_turn_early(self) -> str | None:
        """A slide mode during a turn: the object settles flat on the nearer face."""
        turn = self._turn
        if abs(turn.progress) < 0.5 * abs(turn.end):
            self._turn = None
            self._lay(True, self._obj.face, self._obj.d_flat)
            return self._solve_slide(hold_driver=True)  # in contact again
        return self._finish_turn(None, None)
