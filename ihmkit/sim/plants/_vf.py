"""A variable-friction hand plant that is not the controller's model (issue 8, item 1).

The object is a rigid polygon between two fingers (VF paper, Sec. 2 and Fig. 2):

* **slides** ({high, low} and {low, high}): the object sticks to the high-friction
  finger - it turns rigidly with it about its joint, which is Eq. (2) of the paper and
  its mirror - and the low-friction finger's pad keeps touching it;
* **turns** ({high, high}): the object is pinned at one corner on each pad and the
  palm, both fingers and the object form a four-bar linkage (the kinematics'
  :func:`~ihmkit.kinematics.sweep_angles`); clockwise it pivots on the upper corner
  of the face on the left finger, counter-clockwise on the lower one, and the turn
  ends when the next face lies flat on the left finger.

Each substep one finger *drives* - a servo in a position mode, as the controller
commands it - and the other, pushing in current mode (or unpowered), *follows*:
the plant computes where the contact puts it and imposes that position and velocity
through the seam (:class:`~ihmkit.sim.ImposedMotion`). A driver the object jams is
imposed back where it was (it reads zero velocity). When both fingers are in a
position mode, the one that moved drives. When the object would leave the fingers,
pass a finger's limit or leave a pad, :meth:`VFPlant.step` raises
:class:`~ihmkit.errors.GraspLostError` with the reason, and refuses every later step.

Friction modes outside the paper's three: in {low, low} the object stays flat on the
finger it lies on (a face contact still carries a small object's weight,
REFERENCE.md section 1). Entering a slide on the other finger, the object settles
flat on the new holding finger about its contact corner there (the kinematics'
"a friction switch moves the modelled object by up to a few millimetres"). A turn
interrupted by a switch to a slide settles back flat on the nearer face.
"""

from __future__ import annotations

import math
import random

from ihmkit.errors import ConfigurationError, GraspLostError, InfeasibleStateError
from ihmkit.kinematics import VFGrasp
from ihmkit.sim._plant import ActuatorState, ImposedMotion
from ihmkit.sim.plants._vf_contact import circle_meet, follower_angle, holding_angle
from ihmkit.sim.plants._vf_imperfections import VFImperfections
from ihmkit.state import Finger, FingerSpaceState, Friction, Pose2D

__all__ = ["VFPlant"]

_CURRENT = "current"  # OperatingMode.CURRENT.value: a finger that pushes, never drives
_TWO_PI = 2.0 * math.pi
_EPS = 1e-9
_APART = "the fingers opened wider than the object during a turn: it would fall"
_FLAT = 1e-4  # rad: a turn within this of the next face has laid the object flat on it


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % _TWO_PI


def _is_pusher(mode) -> bool:
    return getattr(mode, "value", mode) == _CURRENT


class VFPlant:
    """A VF hand's object: the three friction modes, contacts imposed on the fingers.

    Parameters
    ----------
    grasp : VFGrasp
        The TRUE hand and object (they may differ from what the controller is told).
    start : FingerSpaceState
        Where the object starts; the fingers start at the closure of ``start`` on the
        true grasp (:meth:`VFGrasp.finger_angles`), which :attr:`initial_positions`
        gives as servo readings.
    flat_on : Finger or str
        The finger the object starts flat on.
    imperfections : VFImperfections, optional
        The default imperfections when None; :meth:`VFImperfections.none` for the
        perfect hand.
    seed : int, optional
        Seed of the plant's random imperfections.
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
        self._range = hand.contact_range
        self._lim_l, self._lim_r = hand.theta_left_limits, hand.theta_right_limits
        self._off_l, self._off_r = imp.calibration_offsets
        self._verts = [(float(x), float(y)) for x, y in grasp.polygon.vertices]
        self._n = len(self._verts)
        f = grasp.faces
        self._f = {
            key: [float(v) for v in getattr(f, key)]
            for key in (
                "length", "t_v", "n_v", "b_left", "a_left", "alpha", "b_right", "a_right",
                "right_angle", "below_v", "above_v", "exterior_at_p1",
            )
        }  # fmt: skip
        self._v_index = [int(j) for j in f.v_index]
        self._th_l, self._th_r = float(th_l), float(th_r)
        self.lost: str | None = None
        """Why the grasp was lost, or None while the object is held."""
        self._turn: _Turn | None = None
        self._impose_all = False
        self._pose_cache: Pose2D | None = None
        self._last_reading: tuple[float, float] | None = None
        self._place_flat(
            flat_on is Finger.LEFT,
            start.face,
            start.d_left if flat_on is Finger.LEFT else start.d_right,
        )
        res = self._solve_slide(hold_driver=True)
        if isinstance(res, str):
            raise ConfigurationError(f"cannot start the VF plant at {start}: {res}")

    # ---- what tests and hands read -----------------------------------------------
    @property
    def initial_positions(self) -> dict[str, float]:
        """The servo readings at the start (true angles plus calibration offsets), rad."""
        return {self.names[0]: self._th_l + self._off_l, self.names[1]: self._th_r + self._off_r}

    @property
    def finger_angles(self) -> tuple[float, float]:
        """True ``(theta_left, theta_right)``, rad (what the servos read minus offsets)."""
        return self._th_l, self._th_r

    @property
    def flat_on(self) -> Finger:
        """The finger the object lies flat on (the left one during a turn)."""
        return Finger.LEFT if self._hold_left else Finger.RIGHT

    @property
    def turning(self) -> float | None:
        """During a turn, how far the object has turned from the face it started on, rad
        (positive clockwise in the lab's naming); None when it lies flat."""
        return None if self._turn is None else self._turn.progress

    @property
    def state(self) -> FingerSpaceState:
        """The true finger-space state: ``d_L``, ``d_R`` to the contact corners and the
        face against the left finger (during a turn: the face it started from, with the
        contact distances of the pins)."""
        if self._turn is not None:
            t = self._turn
            return FingerSpaceState(t.d_left, t.d_right, self._face)
        if self._hold_left:
            return FingerSpaceState(self._d_hold, self._d_slide, self._face)
        return FingerSpaceState(self._d_slide, self._d_hold, self._face)

    @property
    def object_pose(self) -> Pose2D:
        """The object's true pose in the hand frame (centroid, orientation), m and rad."""
        if self._pose_cache is None:
            if self._turn is not None:
                t = self._turn
                self._pose_cache = Pose2D(t.x, t.y, _wrap(t.theta))
            else:
                lx, ly = self._lpos
                if self._hold_left:
                    th, ox = self._th_l, 0.0
                else:
                    th, ox = self._th_r, self._w
                c, s = math.cos(th), math.sin(th)
                self._pose_cache = Pose2D(
                    ox + c * lx - s * ly, s * lx + c * ly, _wrap(th + self._lth)
                )
        return self._pose_cache

    # ---- the object on its holding finger ----------------------------------------
    def _place_flat(self, hold_left: bool, face: int, d_hold: float) -> None:
        """Put the object flat on the holding finger with its contact corner at
        ``d_hold`` (Eq. (1) of the VF paper and its mirror)."""
        f, fw = self._f, self._fw
        self._hold_left, self._face, self._d_hold = hold_left, face, d_hold
        if hold_left:
            self._lpos = (d_hold + f["b_left"][face], -(fw + f["a_left"][face]))
            self._lth = f["alpha"][face]
            ids = [self._v_index[face]]  # the lab's contact corner V on the right pad
        else:
            self._lpos = (d_hold + f["b_right"][face], fw + f["a_right"][face])
            self._lth = -f["right_angle"][face]
            ids = [(face + 1) % self._n]  # the lower corner P0 of the face on the left pad
        self._point_ids = ids
        self._points = [self._local(i) for i in ids]
        self._pose_cache = None

    def _local(self, i: int) -> tuple[float, float]:
        """Vertex ``i`` in the holding finger's frame."""
        vx, vy = self._verts[i]
        c, s = math.cos(self._lth), math.sin(self._lth)
        lx, ly = self._lpos
        return lx + c * vx - s * vy, ly + s * vx + c * vy

    def _solve_slide(self, *, hold_driver: bool, angle: float | None = None) -> str | None:
        """Put the fingers where the contact says, the holding finger (``hold_driver``)
        or the sliding one at ``angle`` (default: where it is). Returns why the grasp is
        lost, or None."""
        w, fw, hl = self._w, self._fw, self._hold_left
        if hold_driver:
            th_h = (self._th_l if hl else self._th_r) if angle is None else angle
            res = follower_angle(hl, th_h, self._points, w, fw)
            if res is None:
                return "an object corner reached the sliding finger's joint"
            th_f, d_f, _ = res
        else:
            th_f = (self._th_r if hl else self._th_l) if angle is None else angle
            res = holding_angle(hl, th_f, self._points, w, fw)
            if res is None:
                side = "right" if hl else "left"
                return f"the {side} finger moved out of the object's reach (the grasp opened)"
            th_h, d_f, _ = res
        th_l, th_r = (th_h, th_f) if hl else (th_f, th_h)
        why = self._check(
            th_l,
            th_r,
            (("left", self._d_hold), ("right", d_f))
            if hl
            else (("left", d_f), ("right", self._d_hold)),
        )
        if why is not None:
            return why
        self._th_l, self._th_r, self._d_slide = th_l, th_r, d_f
        self._pose_cache = None
        return None

    def _check(self, th_l: float, th_r: float, contacts) -> str | None:
        for side, th, (lo, hi) in (("left", th_l, self._lim_l), ("right", th_r, self._lim_r)):
            if not lo - _EPS <= th <= hi + _EPS:
                return (
                    f"the {side} finger would pass its limit: {math.degrees(th):.2f} deg "
                    f"outside [{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
                )
        lo, hi = self._range
        for side, d in contacts:
            if not lo - _EPS <= d <= hi + _EPS:
                return (
                    f"the object would leave the {side} pad: contact at {d * 1e3:.1f} mm "
                    f"outside [{lo * 1e3:g}, {hi * 1e3:g}] mm"
                )
        return None

    def _switch_hold(self, hold_left: bool) -> str | None:
        """Settle the object flat on the other finger about its contact corner there."""
        self._place_flat(hold_left, self._face, self._d_slide)
        return None

    # ---- the seam ------------------------------------------------------------------
    def step(self, dt: float, actuators: ActuatorState) -> ImposedMotion:
        """Advance ``dt`` s with the fingers as ``actuators`` says; returns the finger
        motion the contacts impose. Raises :class:`GraspLostError` when the object
        would be lost (and on every later call)."""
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
        ql, qr = read_l - self._off_l, read_r - self._off_r
        old_l, old_r = self._th_l, self._th_r
        # who drives: a powered servo in a position (or velocity) mode
        drive_l = act.torque.get(ln, False) and not _is_pusher(act.modes.get(ln))
        drive_r = act.torque.get(rn, False) and not _is_pusher(act.modes.get(rn))
        if drive_l and drive_r:
            if abs(ql - old_l) > abs(qr - old_r):
                drive_r = False
            elif abs(qr - old_r) > abs(ql - old_l):
                drive_l = False
            elif self._hold_left or friction.left is friction.right:
                drive_r = False
            else:
                drive_l = False
        blocked = False
        why = None
        if friction.left is Friction.HIGH and friction.right is Friction.HIGH:
            why, blocked = self._step_turn(drive_l, drive_r, ql, qr)
        else:
            if self._turn is not None:
                self._end_turn_early()
            hold = friction.holding_finger
            if hold is not None and (hold is Finger.LEFT) != self._hold_left:
                self._switch_hold(hold is Finger.LEFT)
            why = self._step_slide(drive_l, drive_r, ql, qr)
        if why is not None:
            self.lost = why
            raise GraspLostError(f"grasp lost at t={act.time:.3f} s: {why}")
        free = not (blocked or self._impose_all)
        self._impose_all = False
        return self._imposed(dt, old_l, old_r, drive_l and free, drive_r and free)

    def _step_slide(self, drive_l: bool, drive_r: bool, ql: float, qr: float) -> str | None:
        hl = self._hold_left
        if drive_l:
            return self._solve_slide(hold_driver=hl, angle=ql)
        if drive_r:
            return self._solve_slide(hold_driver=not hl, angle=qr)
        return self._solve_slide(hold_driver=True)

    def _imposed(self, dt, old_l, old_r, free_l, free_r) -> ImposedMotion:
        ln, rn = self.names
        pos, vel = {}, {}
        for name, th, old, off, free in (
            (ln, self._th_l, old_l, self._off_l, free_l),
            (rn, self._th_r, old_r, self._off_r, free_r),
        ):
            if not free:
                pos[name] = th + off
                vel[name] = (th - old) / dt if dt > 0.0 else 0.0
        return ImposedMotion(pos, vel)

    # ---- turns ---------------------------------------------------------------------
    def _step_turn(self, drive_l, drive_r, ql, qr) -> tuple[str | None, bool]:
        """One substep in {high, high}; returns (why lost, whether the driver is blocked)."""
        if not (drive_l or drive_r):
            return (self._solve_slide(hold_driver=True) if self._turn is None else None), False
        angle = ql if drive_l else qr
        if self._turn is None:
            if not self._hold_left:
                self._switch_hold(True)
            for cw in (True, False):
                turn = self._start_turn(cw, drive_l)
                if turn is None:
                    continue
                out = turn.solve(drive_l, angle)
                if out == "apart":
                    return _APART, False
                if out is not None:  # "inside": this way the linkage jams
                    continue
                moved = turn.progress - turn.p0
                if abs(moved) <= 1e-12:  # the driver has not moved: the object lies still
                    return None, True
                if (moved > 0.0) if cw else (moved < 0.0):
                    return self._accept_turn(turn), False
            return None, True  # jammed both ways: the driver is blocked
        turn = self._turn
        out = turn.solve(drive_l, angle)
        if out == "apart":
            return _APART, False
        if out is not None:
            return None, True  # "inside": jammed
        moved = turn.progress - turn.p0
        if (moved < 0.0) if turn.cw else (moved > 0.0):
            # back flat on the face it started from; maybe it turns the other way
            self._turn = None
            self._place_flat(True, self._face, self._d_hold)
            why = self._solve_slide(hold_driver=True, angle=turn.th_start)
            if why is not None:
                return why, False
            return self._step_turn(drive_l, drive_r, ql, qr)
        return self._accept_turn(turn), False

    def _start_turn(self, cw: bool, left_drives: bool) -> _Turn | None:
        """The four-bar of a turn from the object flat on the left finger (the kinematics'
        linkage, :func:`~ihmkit.kinematics.sweep_angles`): clockwise it pivots on the
        face's upper corner ``P1`` and the right contact ``V``; counter-clockwise on its
        lower corner ``P0`` and the corner above ``V`` (the exact inverse of the
        clockwise turn that ends here). Placed at the fingers' present angles."""
        k, n, f = self._face, self._n, self._f
        j = self._v_index[k]
        if cw:
            pin_a, pin_b, b_x = k, j, self._d_slide
            end = f["exterior_at_p1"][k]
        else:
            pin_a, pin_b, b_x = (k + 1) % n, (j + 1) % n, self._d_slide + f["above_v"][k]
            end = -f["exterior_at_p1"][(k + 1) % n]
        turn = _Turn(self, cw, pin_a, self._local(pin_a), pin_b, (b_x, self._fw), end)
        if turn.solve(left_drives, self._th_l if left_drives else self._th_r) is not None:
            return None
        turn.p0 = turn.progress
        turn.th_start = self._th_l
        return turn

    def _accept_turn(self, turn: _Turn) -> str | None:
        why = self._check(turn.th_l, turn.th_r, ())
        if why is not None:
            return why
        self._th_l, self._th_r = turn.th_l, turn.th_r
        self._pose_cache = None
        if (turn.progress >= turn.end - _FLAT) if turn.cw else (turn.progress <= turn.end + _FLAT):
            return self._finish_turn(turn)
        self._turn = turn
        return None

    def _finish_turn(self, turn: _Turn) -> str | None:
        """The next face lies flat on the left finger: the kinematics' end state
        (:func:`~ihmkit.kinematics.rotate`), both fingers at its closure."""
        f, k, n = self._f, self._face, self._n
        if turn.cw:
            new = (self._d_hold + f["length"][k], self._d_slide - f["below_v"][k], (k - 1) % n)
        else:
            k1 = (k + 1) % n
            new = (self._d_hold - f["length"][k1], self._d_slide + f["above_v"][k], k1)
        self._turn = None
        dl, dr, face = new
        if dl <= 0.0 or dr <= 0.0:
            return "a turn moved a contact behind a finger joint"
        try:
            th_l, th_r = self.grasp.finger_angles(FingerSpaceState(dl, dr, face), Finger.LEFT)
        except InfeasibleStateError as err:
            return f"the object cannot lie flat on its next face: {err}"
        why = self._check(th_l, th_r, (("left", dl), ("right", dr)))
        if why is not None:
            return why
        self._place_flat(True, face, dl)
        self._th_l, self._th_r, self._d_slide = th_l, th_r, dr
        self._impose_all = True  # the model's snap moves both fingers
        return None

    def _end_turn_early(self) -> None:
        """A slide mode during a turn: the object settles flat on the nearer face."""
        turn = self._turn
        self._turn = None
        if abs(turn.progress) < 0.5 * abs(turn.end):
            self._place_flat(True, self._face, self._d_hold)
        else:
            self._finish_turn(turn)
        self._pose_cache = None


class _Turn:
    """A four-bar linkage: pin ``a`` on the left pad, pin ``b`` on the right pad."""

    __slots__ = (
        "plant", "cw", "a_local", "la", "a_off", "b_local", "lb", "b_off", "c", "body",
        "lth0", "end", "progress", "th_l", "th_r", "x", "y", "theta", "ax", "ay", "bx", "by",
        "d_left", "d_right", "p0", "th_start",
    )  # fmt: skip

    def __init__(self, plant: VFPlant, cw, pin_a, a_local, pin_b, b_local, end) -> None:
        self.plant, self.cw, self.end = plant, cw, end
        self.a_local, self.b_local = a_local, b_local
        self.la, self.a_off = math.hypot(*a_local), math.atan2(a_local[1], a_local[0])
        self.lb, self.b_off = math.hypot(*b_local), math.atan2(b_local[1], b_local[0])
        (vax, vay), (vbx, vby) = plant._verts[pin_a], plant._verts[pin_b]
        self.c = math.hypot(vbx - vax, vby - vay)
        self.body = (vax, vay, math.atan2(vby - vay, vbx - vax))
        self.lth0 = plant._lth
        self.progress = self.p0 = 0.0
        self.th_start = plant._th_l
        w = plant._w
        cl, sl = math.cos(plant._th_l), math.sin(plant._th_l)
        cr, sr = math.cos(plant._th_r), math.sin(plant._th_r)
        self.ax, self.ay = cl * a_local[0] - sl * a_local[1], sl * a_local[0] + cl * a_local[1]
        self.bx, self.by = w + cr * b_local[0] - sr * b_local[1], sr * b_local[0] + cr * b_local[1]
        self.th_l, self.th_r = plant._th_l, plant._th_r
        self.d_left, self.d_right = plant._d_hold, plant._d_slide

    def solve(self, left_drives: bool, angle: float):
        """Place the linkage with the driving finger at ``angle``; None when placed,
        ``"apart"`` / ``"inside"`` when it cannot close."""
        w = self.plant._w
        if left_drives:
            ax = self.la * math.cos(angle + self.a_off)
            ay = self.la * math.sin(angle + self.a_off)
            b = circle_meet(ax, ay, self.c, w, 0.0, self.lb, self.bx, self.by)
            if isinstance(b, str):
                return b
            bx, by = b
            th_l, th_r = angle, math.atan2(by, bx - w) - self.b_off
        else:
            bx = w + self.lb * math.cos(angle + self.b_off)
            by = self.lb * math.sin(angle + self.b_off)
            a = circle_meet(0.0, 0.0, self.la, bx, by, self.c, self.ax, self.ay)
            if isinstance(a, str):
                return a
            ax, ay = a
            th_l, th_r = math.atan2(ay, ax) - self.a_off, angle
        vax, vay, body_ab = self.body
        theta = math.atan2(by - ay, bx - ax) - body_ab
        c, s = math.cos(theta), math.sin(theta)
        self.x, self.y, self.theta = ax - (c * vax - s * vay), ay - (s * vax + c * vay), theta
        self.ax, self.ay, self.bx, self.by = ax, ay, bx, by
        self.th_l, self.th_r = th_l, th_r
        self.progress = _wrap(theta - th_l - self.lth0)
        return None
