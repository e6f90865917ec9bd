"""A VF hand seen through its hardware interfaces: measure, switch modes, drive a finger.

:class:`VFHandIO` is the only place the VF controllers touch devices. It reads the
finger angles (servo bus, rad) and the object pose (pose source), feeds the watchdog
with the camera's time stamps, switches the friction surfaces (raising before
lowering, so the object is never on {low, low}) and the servo modes the lab used
(REFERENCE.md section 1: one finger position-controlled and moving, the other pushing
in current mode to keep contact), and moves the driven finger's goal.

Which finger is position-controlled in a slide is the one that opens
(:func:`opening_finger`): both fingers turn the same way in a slide, one opening and
one closing, and a finger pushing in current mode can follow only by closing. Moving
the object up the sliding finger, the holding finger opens and drives; moving it down,
the sliding finger opens and drives while the holding finger pushes the object after
it. This is what the lab's hand did (its public controller, ``Motion_plan.py`` of the
VF hand's repository: "slide ... up" commands the holding finger's angle, "slide ...
down" the sliding finger's). It matters open loop: a holding finger carries the object
rigidly, but where a sliding finger's angle puts the object follows from the contact
(the closure, and the physical corner that touches), so down-slides carry the model's
contact error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError, StaleFeedbackError
from ihmkit.hw.interfaces import FrictionBoard, OperatingMode, PoseSource, ServoBus
from ihmkit.hw.safety import Watchdog
from ihmkit.kinematics import VFHand
from ihmkit.state import Finger, Friction, FrictionMode, Pose2D

__all__ = ["Measurement", "VFHandIO", "driver_of", "flat_on", "hand_sleep", "opening_finger"]


@dataclass(frozen=True, slots=True)
class Measurement:
    """What a VF controller measures at one tick (never the plant's truth).

    Parameters
    ----------
    time : float
        Clock time of the tick, s.
    pose : Pose2D
        The camera's latest object pose in the hand frame.
    stamp : float
        When the camera saw it, s.
    theta_left, theta_right : float
        Finger angles read from the servos, rad.
    """

    time: float
    pose: Pose2D
    stamp: float
    theta_left: float
    theta_right: float


def check_vf_hand(hand) -> None:
    """Raise :class:`~ihmkit.errors.ConfigurationError` unless ``hand`` has the VF hand's
    devices: ``bus`` (a ServoBus), ``friction_board`` (a FrictionBoard), ``pose_source``
    (a PoseSource), a callable ``clock`` and a ``sleep`` (or ``clock.sleep``)."""
    wanted = "bus, friction_board, pose_source, clock and sleep (or clock.sleep)"
    for attr, kind in (("bus", ServoBus), ("friction_board", FrictionBoard),
                       ("pose_source", PoseSource)):  # fmt: skip
        device = getattr(hand, attr, None)
        if device is None:
            raise ConfigurationError(f"the hand needs a {attr!r} (it must have {wanted}), "
                                     f"got {hand!r}")  # fmt: skip
        if not isinstance(device, kind):
            raise ConfigurationError(f"hand.{attr} must be a {kind.__name__}, got {device!r}")
    if not callable(getattr(hand, "clock", None)):
        raise ConfigurationError(f"the hand needs a callable 'clock' (it must have {wanted})")
    hand_sleep(hand)


def hand_sleep(hand):
    """The hand's ``sleep``; a hand without one may carry it on its clock (``SimClock``)."""
    sleep = getattr(hand, "sleep", None) or getattr(getattr(hand, "clock", None), "sleep", None)
    if not callable(sleep):
        raise ConfigurationError("the hand needs a 'sleep' (or a clock with a sleep method)")
    return sleep


def flat_on(mode: FrictionMode | None) -> Finger:
    """The finger the object lies on in ``mode``: its holding finger; the left one while
    rotating and before any mode is set (the reference finger of
    :func:`ihmkit.servo.measured_state`)."""
    holding = None if mode is None else mode.holding_finger
    return Finger.LEFT if holding is None else holding


def driver_of(mode: FrictionMode) -> Finger:
    """The position-controlled finger a mode starts with: the finger the object lies on
    (:func:`flat_on`), the holding finger while sliding, the left one while rotating."""
    return flat_on(mode)


def opening_finger(mode: FrictionMode, holding_rate: float) -> Finger:
    """The finger that opens when the holding finger turns at ``holding_rate`` rad/s in
    a slide of ``mode``: the one to position-control (see the module's docstring).

    The left finger opens turning counter-clockwise (its angle grows), the right one
    turning clockwise. In a slide both turn the same way, so a holding finger that
    closes means the sliding finger opens. A rotation, and a rate of zero, keep
    :func:`driver_of`'s finger.
    """
    holding = mode.holding_finger
    if holding is None or holding_rate == 0.0:
        return driver_of(mode)
    opens = holding_rate > 0.0 if holding is Finger.LEFT else holding_rate < 0.0
    return holding if opens else holding.other


class VFHandIO:
    """Measurements and commands of a VF hand through its devices.

    Parameters
    ----------
    hand : object
        Has ``bus`` (:class:`~ihmkit.hw.interfaces.ServoBus`), ``friction_board``,
        ``pose_source``, ``clock`` and ``sleep``.
    geometry : VFHand
        The model's hand geometry (finger limits for the driven finger's goals).
    watchdog : Watchdog
        Fed with each fresh camera stamp.
    left, right : str
        Servo names of the two fingers.
    push_current : float
        Current of the finger that follows in current mode, A (the lab pushed with
        about 15 % of the current limit, 0.48 A on an XM430-W350).
    max_pose_age : float
        Oldest camera pose accepted, s.
    reseat_before_turn : bool
        Going from a slide on the left finger (object flat on the right one) into a
        turn, pass through {high, low} first so the object lies flat on the left finger
        when the turn starts, as the kinematics' rotation assumes (costs one surface
        move, about 0.5 s, and one more switching action). Off by default: in
        {high, high} both pads grip, so the object turns about its two contacts from
        where it lies (:class:`~ihmkit.sim.VFPlant` does the same).
    """

    def __init__(
        self,
        hand,
        geometry: VFHand,
        watchdog: Watchdog,
        *,
        left: str = "left",
        right: str = "right",
        push_current: float = 0.48,
        max_pose_age: float = 0.25,
        reseat_before_turn: bool = False,
    ) -> None:
        check_vf_hand(hand)
        if left not in hand.bus.motor_names or right not in hand.bus.motor_names:
            raise ConfigurationError(
                f"servos {left!r} and {right!r} must be on the bus, which has "
                f"{list(hand.bus.motor_names)}"
            )
        self.hand = hand
        self.bus = hand.bus
        self.board = hand.friction_board
        self.source = hand.pose_source
        self.clock = hand.clock
        self.geometry = geometry
        self.watchdog = watchdog
        self.names = {Finger.LEFT: left, Finger.RIGHT: right}
        self.push_current = check_scalar("push_current", push_current, positive=True)
        self.max_pose_age = check_scalar("max_pose_age", max_pose_age, positive=True)
        self.mode: FrictionMode | None = None
        self.switches = 0  # friction-mode changes after the first mode was set
        self.reseats = 0  # of which re-seats before a turn
        self.driver = Finger.LEFT  # the position-controlled finger (once a mode is set)
        self.goal: float | None = None  # the driven finger's goal, rad
        self.last: Measurement | None = None
        self._frame: tuple | None = None  # (new stamp, pushing finger, its angle then)
        self.reseat = bool(reseat_before_turn)

    # -- measuring ---------------------------------------------------------------------
    def measure(self) -> Measurement:
        """Read both finger angles and the latest camera pose; feed the watchdog."""
        names = self.names
        positions = self.bus.read_positions([names[Finger.LEFT], names[Finger.RIGHT]])
        stamped = self.source.latest(self.max_pose_age)
        self.watchdog.feed(stamped.stamp)
        self.last = Measurement(
            float(self.clock()),
            stamped.pose,
            float(stamped.stamp),
            float(positions[names[Finger.LEFT]]),
            float(positions[names[Finger.RIGHT]]),
        )
        if self.mode is not None and (self._frame is None or self._frame[0] != self.last.stamp):
            pusher = self.driver.other
            self._frame = (self.last.stamp, pusher, self.angle(pusher))
        return self.last

    # -- a lost grasp, from the measurements alone --------------------------------------
    def _closing(self, finger: Finger, angle: float) -> tuple[float, float]:
        """``(limit, how far past it)``: the limit a finger closes towards (the left one
        turns clockwise, to smaller angles; the right one to larger) and how far
        ``angle`` lies beyond it, rad (negative: short of it)."""
        lo, hi = self._limits(finger)
        return (lo, lo - angle) if finger is Finger.LEFT else (hi, angle - hi)

    def lost_by_fingers(self, m: Measurement, tolerance: float) -> str | None:
        """Why the finger readings say the object has left the grasp, or None: the
        finger pushing in current mode reads within ``tolerance`` rad of (or past) the
        limit it closes towards, so nothing between the fingers stops it."""
        if self.mode is None:
            return None
        pusher = self.driver.other
        angle = self.angle(pusher, m)
        limit, past = self._closing(pusher, angle)
        if past < -tolerance:
            return None
        return (
            f"the {pusher.value} finger, pushing in current mode, reads "
            f"{math.degrees(angle):.1f} deg, at its limit {math.degrees(limit):.1f} deg: "
            "nothing between the fingers stops it, the object left the grasp"
        )

    def diagnose_stale(self, err: StaleFeedbackError, sleep, wait: float, free_angle: float):
        """No fresh camera pose: tell a lost grasp from a camera fault by the fingers.

        Holds the driven finger where it is and watches the finger pushing in current
        mode for up to ``wait`` s: a held object stops it, so if it closes by more than
        ``free_angle`` rad (or reaches its limit) nothing is between the fingers any
        more. Returns the :class:`~ihmkit.errors.GraspLostError` that says so, or
        ``err`` itself (a camera fault: the fingers still hold something).
        """
        if self.mode is None:
            return err
        driver = self.driver
        pusher = driver.other
        dn, pn = self.names[driver], self.names[pusher]
        here = self.bus.read_positions([dn, pn])
        self.goal = float(here[dn])
        self.bus.write_goal_positions({dn: self.goal})
        t0, start = float(self.clock()), float(here[pn])
        sign = -1.0 if pusher is Finger.LEFT else 1.0
        frame = self._frame if self._frame is not None and self._frame[1] is pusher else None
        while True:
            angle = float(self.bus.read_positions([pn])[pn])
            closed = sign * (angle - start)
            _, past = self._closing(pusher, angle)
            if closed > free_angle or past >= -free_angle:
                since = (
                    ""
                    if frame is None
                    else f", {math.degrees(sign * (angle - frame[2])):.1f} deg since the "
                    f"camera's last frame at {frame[0]:.2f} s"
                )
                return GraspLostError(
                    f"no fresh camera pose ({err}) and the {pusher.value} finger, pushing in "
                    f"current mode with the {driver.value} one held, closed "
                    f"{math.degrees(closed):.1f} deg in {float(self.clock()) - t0:.2f} s"
                    f"{since}, to {math.degrees(angle):.1f} deg: nothing holds it back, the "
                    "object left the grasp"
                )
            if float(self.clock()) - t0 >= wait:
                return err
            sleep(0.01)

    def angle(self, finger: Finger, m: Measurement | None = None) -> float:
        m = m if m is not None else self.last
        assert m is not None
        return m.theta_left if finger is Finger.LEFT else m.theta_right

    # -- commanding --------------------------------------------------------------------
    def set_mode(self, mode: FrictionMode, driver: Finger | None = None) -> None:
        """Switch the surfaces (high before low), then the servo modes of ``mode``.

        While the surfaces move both fingers hold their angles in position control;
        then ``driver`` (by default :func:`driver_of`'s finger) stays there in position
        control and the other finger pushes towards the object in current mode. Called
        with the present mode and the other driver, it only swaps the two fingers'
        servo modes (no surface moves, no switching action).
        """
        if not mode.is_useful:
            raise ConfigurationError(f"{mode} holds nothing; use one of the three VF modes")
        driver = driver_of(mode) if driver is None else Finger(driver)
        if mode == FrictionMode.ROTATE and driver is not Finger.LEFT:
            raise ConfigurationError("a rotation is driven by the left finger")
        follower = driver.other
        dn, fn = self.names[driver], self.names[follower]
        if mode != self.mode or driver is not self.driver:
            # Both fingers hold where they are while the surfaces move, so the transient
            # {high, high} of a switch does not turn the object.
            here = self.bus.read_positions([dn, fn])
            for name in (dn, fn):
                self.bus.write_goal_positions({name: here[name]})
                self.bus.set_operating_mode(name, OperatingMode.POSITION)
                self.bus.write_goal_positions({name: here[name]})
        if mode != self.mode:
            steps = [mode]
            if (
                self.reseat
                and mode == FrictionMode.ROTATE
                and self.mode == FrictionMode.SLIDE_ON_LEFT
            ):
                # A turn starts from the object flat on the left finger (the kinematics'
                # rotation); coming from a slide on the left finger it lies flat on the
                # right one, so it is first re-seated on the left by {high, low}.
                steps.insert(0, FrictionMode.SLIDE_ON_RIGHT)
                self.switches += 1  # a mode change of its own
                self.reseats += 1
            for step in steps:
                wanted = {Finger.LEFT: step.left, Finger.RIGHT: step.right}
                for finger in sorted(wanted, key=lambda f: wanted[f] is not Friction.HIGH):
                    self.board.set_friction(finger, wanted[finger])
        here = self.bus.read_positions([dn])[dn]
        self.bus.write_goal_positions({dn: here})
        self.bus.set_operating_mode(fn, OperatingMode.CURRENT)
        # Inward: the left finger closes by turning clockwise (angle down), the right one
        # counter-clockwise (angle up).
        push = -self.push_current if follower is Finger.LEFT else self.push_current
        self.bus.write_goal_currents({fn: push})
        if self.mode is not None and mode != self.mode:
            self.switches += 1
        self.mode = mode
        self.driver = driver
        self.goal = float(here)

    def _limits(self, finger: Finger) -> tuple[float, float]:
        h = self.geometry
        return h.theta_left_limits if finger is Finger.LEFT else h.theta_right_limits

    def drive(self, step: float) -> float:
        """Move the driven finger's goal by ``step`` rad (within the finger's limits)."""
        assert self.mode is not None and self.goal is not None
        finger = self.driver
        lo, hi = self._limits(finger)
        self.goal = min(hi, max(lo, self.goal + step))
        name = self.names[finger]
        self.bus.write_goal_positions({name: self.goal})
        return self.goal

    def drive_towards(self, target: float, max_step: float) -> float:
        """Move the driven finger's goal towards ``target`` rad by at most ``max_step``."""
        assert self.goal is not None
        step = max(-max_step, min(max_step, target - self.goal))
        return self.drive(step)

    def at_goal(self, tol: float = math.radians(0.5)) -> bool:
        """True when the driven finger reads within ``tol`` rad of its goal."""
        if self.mode is None or self.goal is None or self.last is None:
            return False
        return abs(self.angle(self.driver) - self.goal) <= tol
