"""Simulated hands: fakes and a plant stepped together in simulated time.

:class:`SimulatedHand` holds a :class:`~ihmkit.hw.fakes.FakeServoBus`, an optional
friction board, gripper and pose source, a plant and a :class:`~ihmkit.sim.SimClock`.
Whenever the clock advances - by :meth:`SimulatedHand.step`, by a controller's
``sleep``, or while the friction board waits for a surface - the fakes and the plant
are integrated over the elapsed time in substeps, and the pose source receives camera
frames at its rate. A controller handed ``hand.bus``, ``hand.friction_board``,
``hand.pose_source``, ``hand.clock`` and ``hand.clock.sleep`` cannot tell it from
hardware, and it runs as fast as Python allows.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError, StaleFeedbackError
from ihmkit.hw.fakes import FakeFrictionBoard, FakeGripper, FakeMotor, FakePoseSource, FakeServoBus
from ihmkit.sim._clock import SimClock
from ihmkit.sim._plant import ActuatorState, ImposedMotion, Plant
from ihmkit.sim.plants import RigidObjectPlant
from ihmkit.state import Finger, FrictionMode, HandState, Pose2D

__all__ = ["SimulatedHand"]

_ON_GRASP_LOST = ("raise", "observe")

_MODES = {
    (m.left, m.right): m
    for m in (FrictionMode.SLIDE_ON_RIGHT, FrictionMode.SLIDE_ON_LEFT, FrictionMode.ROTATE)
}


@dataclass(order=True)
class _Event:
    time: float
    order: int
    action: Callable[[], None] = field(compare=False)


class SimulatedHand:
    """Fakes and a plant stepped together in simulated time.

    Parameters
    ----------
    bus : FakeServoBus or None
        The servos; built without a clock (the hand steps it). None for a hand that is a
        gripper alone (a gravity-pivoting gripper: then ``gripper`` is required).
    clock : SimClock, optional
        The simulated clock; a new one at 0 s by default.
    plant : Plant, optional
        The object's physics; without one the hand has no object.
    friction_board : FakeFrictionBoard, optional
        A VF hand's surfaces; build it with ``sleep=clock.sleep``.
    gripper : FakeGripper, optional
        A parallel gripper; built without a clock.
    pose_source : FakePoseSource, optional
        Receives the plant's pose every ``pose_period`` (a camera); build it with
        ``clock``.
    max_substep : float
        Longest integration step, s.
    pose_period : float or None
        Camera frame period, s (30 fps by default); None pushes a pose every substep.
    pose_latency : float
        Camera latency, s: a frame captured at ``t`` reaches the pose source at
        ``t + pose_latency``, stamped with its capture time ``t`` (0: at once).
    on_grasp_lost : {"raise", "observe"}
        What the hand does when the plant loses the object (its ``step`` raises
        :class:`~ihmkit.errors.GraspLostError`). Either way the loss is kept in
        :attr:`lost`, the plant is no longer stepped, the camera captures no more
        frames (the object fell out of its view; frames already in flight still
        arrive) and the fingers move freely (nothing imposes their motion). With
        ``"raise"`` (the default) the error is also raised from the clock advance in
        which it happened - out of a controller's own ``sleep`` - so a runner learns
        of it at once; with ``"observe"`` nothing is raised, as on a real hand, and a
        controller must notice the loss from what it measures (no camera pose, a
        finger swinging freely or at its limit).
    """

    def __init__(
        self,
        bus: FakeServoBus | None,
        *,
        clock: SimClock | None = None,
        plant: Plant | None = None,
        friction_board: FakeFrictionBoard | None = None,
        gripper: FakeGripper | None = None,
        pose_source: FakePoseSource | None = None,
        max_substep: float = 0.002,
        pose_period: float | None = 1.0 / 30.0,
        pose_latency: float = 0.0,
        on_grasp_lost: str = "raise",
    ) -> None:
        if bus is not None and not isinstance(bus, FakeServoBus):
            raise ConfigurationError(f"bus must be a FakeServoBus or None, got {bus!r}")
        if bus is None and gripper is None:
            raise ConfigurationError("a simulated hand needs servos (bus) or a gripper")
        for name, dev in (("bus", bus), ("gripper", gripper)):
            if dev is not None and dev.clock is not None:
                raise ConfigurationError(
                    f"the {name} must be built without a clock: the hand steps it"
                )
        if plant is not None and not isinstance(plant, Plant):
            raise ConfigurationError(f"plant must implement Plant, got {plant!r}")
        if pose_source is not None and plant is None:
            raise ConfigurationError("a pose source needs a plant to observe")
        self.clock = clock if clock is not None else SimClock()
        if pose_source is not None and pose_source.clock is not self.clock:
            raise ConfigurationError("build the pose source with the hand's SimClock")
        if friction_board is not None and friction_board.sleep != self.clock.sleep:
            raise ConfigurationError("build the friction board with sleep=clock.sleep")
        self.bus = bus
        self.plant = plant
        self.friction_board = friction_board
        self.gripper = gripper
        self.pose_source = pose_source
        self.max_substep = check_scalar("max_substep", max_substep, positive=True)
        self.pose_period = (
            None if pose_period is None else check_scalar("pose_period", pose_period, positive=True)
        )
        self.pose_latency = check_scalar("pose_latency", pose_latency, nonnegative=True)
        if on_grasp_lost not in _ON_GRASP_LOST:
            raise ConfigurationError(
                f"on_grasp_lost must be one of {_ON_GRASP_LOST}, got {on_grasp_lost!r}"
            )
        self.on_grasp_lost = on_grasp_lost
        self._in_flight: deque[tuple[float, Pose2D, float]] = deque()
        self.lost: GraspLostError | None = None
        """The plant's :class:`~ihmkit.errors.GraspLostError` once it lost the object
        (None while it holds): raised from the clock advance in which it happened
        unless ``on_grasp_lost="observe"``; later advances run the devices without the
        plant (and the camera sees nothing), so that a controller can still stop the
        hand safely."""
        self._events: list[_Event] = []
        self._order = itertools.count()
        self._next_frame = self.clock()
        if self.plant is not None:
            self._step_plant(0.0, self.clock())
        self._frame(self.clock())
        self.clock.subscribe(self._integrate)

    # ---- time -----------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance the whole simulation by ``dt`` seconds."""
        self.clock.advance(dt)

    def run_for(self, duration: float) -> None:
        """Advance by ``duration`` seconds (the same as :meth:`step`)."""
        self.clock.advance(duration)

    def at(self, time: float, action: Callable[[], None]) -> None:
        """Call ``action()`` once when simulated time reaches ``time`` (fault scripts).

        An action that raises does not stop the integration; its error is raised from
        the clock advance that ran it, once the world has caught up with the clock.
        """
        time = check_scalar("time", time)
        heapq.heappush(self._events, _Event(time, next(self._order), action))

    def _integrate(self, t0: float, t1: float) -> None:
        n = max(1, math.ceil((t1 - t0) / self.max_substep - 1e-9))
        h = (t1 - t0) / n
        t = t0
        failed: BaseException | None = None
        for _ in range(n):
            t += h
            if self.bus is not None:
                self.bus.step(h)
            if self.gripper is not None:
                self.gripper.step(h)
            if self.plant is not None and self.lost is None:
                try:
                    self._step_plant(h, t)
                except GraspLostError as err:  # the object is gone; the devices go on
                    self.lost = err
                    if self.on_grasp_lost == "raise":
                        failed = failed or err
            self._frame(t)
            while self._events and self._events[0].time <= t:
                try:
                    heapq.heappop(self._events).action()
                except Exception as err:  # finish the step so the world matches the clock
                    failed = failed or err
        if failed is not None:
            raise failed

    def _frame(self, t: float) -> None:
        if self.pose_source is None or self.plant is None:
            return
        if self.lost is not None:  # no object to see; frames in flight still arrive
            self._deliver(t)
            return
        if self.pose_period is None:
            self._capture(t)
        elif t + 1e-12 >= self._next_frame:
            self._capture(t)
            while self._next_frame <= t + 1e-12:
                self._next_frame += self.pose_period
        self._deliver(t)

    def _deliver(self, t: float) -> None:
        flight = self._in_flight
        while flight and flight[0][0] <= t + 1e-12:
            _, pose, stamp = flight.popleft()
            self.pose_source.push(pose, stamp=stamp)

    def _capture(self, t: float) -> None:
        if self.pose_latency > 0.0:
            self._in_flight.append((t + self.pose_latency, self.plant.object_pose, t))
        else:
            self.pose_source.push(self.plant.object_pose, stamp=t)

    def actuators(self, time: float | None = None) -> ActuatorState:
        """Ground-truth actuator state (what the plant sees), bypassing faults."""
        if self.bus is None:
            pos, vel, cur, tor, mod = {}, {}, {}, {}, {}
        else:
            pos, vel, cur, tor, mod = self.bus.true_actuators()
        friction = None
        if self.friction_board is not None:
            f = self.friction_board.true_friction()
            key = (f[Finger.LEFT], f[Finger.RIGHT])
            friction = _MODES.get(key) or FrictionMode(*key)
        return ActuatorState(
            time=self.clock() if time is None else time,
            positions=MappingProxyType(pos),
            velocities=MappingProxyType(vel),
            currents=MappingProxyType(cur),
            torque=MappingProxyType(tor),
            friction=friction,
            separation=None if self.gripper is None else self.gripper.true_separation,
            modes=MappingProxyType(mod),
        )

    def _step_plant(self, dt: float, t: float) -> None:
        assert self.plant is not None
        imposed = self.plant.step(dt, self.actuators(t))
        if not imposed or (
            isinstance(imposed, ImposedMotion) and not (imposed.positions or imposed.velocities)
        ):
            return
        if self.bus is None:
            raise ConfigurationError("the plant imposed servo motion on a hand without servos")
        if isinstance(imposed, ImposedMotion):
            if imposed.positions:
                self.bus.set_present_positions(imposed.positions)
            if imposed.velocities:
                self.bus.set_present_velocities(imposed.velocities)
        else:
            self.bus.set_present_positions(imposed)

    # ---- what a controller sees -----------------------------------------------------
    def hand_state(
        self, *, max_pose_age: float | None = None, require_pose: bool = True
    ) -> HandState:
        """Read the hand through its interfaces (faults apply) as a :class:`HandState`.

        The servos come first, then the gripper's separation (m) and rate (m/s) as the
        actuator named ``"gripper"`` when the hand has one.

        Parameters
        ----------
        max_pose_age : float, optional
            Staleness bound for the pose, s.
        require_pose : bool
            When False a stale or missing pose gives ``object_pose=None`` instead of
            raising :class:`~ihmkit.errors.StaleFeedbackError`.
        """
        names = () if self.bus is None else self.bus.motor_names
        positions = {} if self.bus is None else self.bus.read_positions(names)
        velocities = {} if self.bus is None else self.bus.read_velocities(names)
        if self.gripper is not None:
            positions["gripper"], velocities["gripper"] = self.gripper.read_separation()
            names = (*names, "gripper")
        friction = None
        if self.friction_board is not None:
            f = self.friction_board.read_friction()
            friction = FrictionMode(f[Finger.LEFT], f[Finger.RIGHT])
        pose = None
        if self.pose_source is not None:
            try:
                pose = self.pose_source.latest(max_pose_age).pose
            except StaleFeedbackError:
                if require_pose:
                    raise
        return HandState(
            time=self.clock(),
            positions=[positions[n] for n in names],
            velocities=[velocities[n] for n in names],
            object_pose=pose,
            friction=friction,
            names=names,
        )

    def close(self) -> None:
        """Close every device of the hand (idempotent)."""
        for device in (self.pose_source, self.gripper, self.friction_board, self.bus):
            if device is not None:
                device.close()

    @property
    def true_pose(self) -> Pose2D:
        """The plant's object pose (ground truth)."""
        if self.plant is None:
            raise ConfigurationError("this simulated hand has no plant")
        return self.plant.object_pose

    # ---- assembly ---------------------------------------------------------------------
    @classmethod
    def vf_hand(
        cls,
        plant: Plant | None = None,
        *,
        clock: SimClock | None = None,
        seed: int | None = None,
        pose_noise=(0.0, 0.0, 0.0),
        switch_delay: float = 0.5,
        left: FakeMotor | None = None,
        right: FakeMotor | None = None,
        friction: FrictionMode | None = None,
        **kwargs,
    ) -> SimulatedHand:
        """A simulated VF hand: servos ``left`` (id 20) and ``right`` (id 21), a friction
        board and a camera pose source.

        Without a plant the object is a :class:`RigidObjectPlant` that sits between the
        fingertips. ``friction`` is the surfaces' initial mode (both high by default).
        ``kwargs`` go to the constructor (``pose_period``, ``pose_latency``, ...).
        """
        clock = clock if clock is not None else SimClock()
        left = left or FakeMotor(
            "left", 20, position_limits=(0.0, math.pi), position=math.radians(110.0)
        )
        right = right or FakeMotor(
            "right", 21, position_limits=(0.0, math.pi), position=math.radians(70.0)
        )
        bus = FakeServoBus([left, right], seed=seed)
        initial = (
            None if friction is None else {Finger.LEFT: friction.left, Finger.RIGHT: friction.right}
        )
        board = FakeFrictionBoard(clock.sleep, switch_delay=switch_delay, initial=initial)
        source = FakePoseSource(clock, noise=pose_noise, seed=seed)
        if plant is None:
            plant = RigidObjectPlant(_between_fingertips(left.name, right.name))
        return cls(
            bus, clock=clock, plant=plant, friction_board=board, pose_source=source, **kwargs
        )


def _between_fingertips(left: str, right: str, palm: float = 0.05, length: float = 0.1):
    """Pose of an object midway between two fingertips of a two-finger hand, m."""

    def pose_of(act: ActuatorState) -> Pose2D:
        ql, qr = act.positions[left], act.positions[right]
        lx, ly = length * math.cos(ql), length * math.sin(ql)
        rx, ry = palm + length * math.cos(qr), length * math.sin(qr)
        return Pose2D(0.5 * (lx + rx), 0.5 * (ly + ry), math.atan2(ry - ly, rx - lx))

    return pose_of
