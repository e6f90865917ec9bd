"""The simulated T42: two RX-like servos, the T42 plant and the paper's camera.

:class:`T42Camera` is the camera of the T42 paper as a pose source: it sees the object
through a :class:`~ihmkit.servo.PinholeCamera` at its frame rate, adds pixel noise to the
centre point and the direction line, delivers each frame one frame late (stamped with its
capture time), and sees nothing once the object has left the fingers or the image.
:func:`t42_hand` assembles a :class:`SimulatedHand` around a
:class:`~ihmkit.sim.plants.T42Plant`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from ihmkit._validation import check_int, check_scalar, check_seed
from ihmkit.errors import ConfigurationError
from ihmkit.hw.fakes import FakeMotor, FakePoseSource, FakeServoBus
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.servo import PAPER_CAMERA, PinholeCamera
from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim._plant import ActuatorState
from ihmkit.sim.plants import T42Object, T42Plant, t42_object
from ihmkit.state import Pose2D

__all__ = ["T42Camera", "t42_hand", "t42_pinch_angle", "T42_SERVOS"]

T42_SERVOS = (("left", 1), ("right", 2))
"""Servo names and ids of the T42 (REFERENCE section 2: ids 1 and 2); ``left`` is ``q_1``."""

_RX_SPEED = 7.0  # rad/s, an RX-28's no-load speed (67 rpm)
_RX_LIMITS = (-1.0, 2.0)  # rad of tendon travel the servos allow


class T42Camera(FakePoseSource):
    """The paper's camera seeing the object: pixel noise, a frame of latency, no object
    once it is gone.

    Parameters
    ----------
    clock : callable
        The hand's clock.
    camera : PinholeCamera
        Where the camera is and how it images.
    pixel_noise : float
        Standard deviation of the centre point's image position, px (each axis).
    angle_noise : float
        Standard deviation of the direction line's image angle, rad.
    latency_frames : int
        Frames between capture and delivery (1: each frame arrives with the next).
    visible : callable, optional
        ``visible() -> bool``: False once the object is gone (a lost grasp); frames are
        then dropped, so the pose goes stale.
    seed : int, optional
        Noise seed.
    """

    def __init__(
        self,
        clock,
        camera: PinholeCamera = PAPER_CAMERA,
        *,
        pixel_noise: float = 0.5,
        angle_noise: float = math.radians(0.5),
        latency_frames: int = 1,
        visible: Callable[[], bool] | None = None,
        seed: int | None = None,
        max_age: float | None = None,
    ) -> None:
        super().__init__(clock, max_age=max_age)
        if not isinstance(camera, PinholeCamera):
            raise ConfigurationError(f"camera must be a PinholeCamera, got {camera!r}")
        self.camera = camera
        self.pixel_noise = check_scalar("pixel_noise", pixel_noise, nonnegative=True)
        self.angle_noise = check_scalar("angle_noise", angle_noise, nonnegative=True)
        if isinstance(latency_frames, bool) or not isinstance(latency_frames, int):
            raise ConfigurationError(f"latency_frames must be an int >= 0, got {latency_frames!r}")
        if latency_frames < 0:
            raise ConfigurationError(f"latency_frames must be >= 0, got {latency_frames}")
        self.latency_frames = latency_frames
        self.visible = visible
        self._noise_rng = np.random.default_rng(check_seed("seed", seed))
        self._frames: deque[tuple[Pose2D, float]] = deque()
        self.frames_seen = 0

    def push(self, pose: Pose2D, stamp: float | None = None) -> None:
        """Capture a frame of ``pose`` at ``stamp``; deliver the one ``latency_frames`` back."""
        if not isinstance(pose, Pose2D):
            raise ConfigurationError(f"pose must be a Pose2D, got {pose!r}")
        if self.stale:
            return
        stamp = float(self.clock()) if stamp is None else check_scalar("stamp", stamp)
        if self.visible is not None and not self.visible():
            self._frames.clear()
            return
        feats = self.camera.features(pose)
        sd = (self.pixel_noise, self.pixel_noise, self.angle_noise)
        feats = feats + self._noise_rng.normal(0.0, 1.0, 3) * sd
        if not self.camera.in_image(feats):
            return
        self._frames.append((self.camera.pose(feats), stamp))
        self.frames_seen += 1
        while len(self._frames) > self.latency_frames:
            seen, at = self._frames.popleft()
            super().push(seen, stamp=at)


def t42_pinch_angle(
    obj: T42Object | str, squeeze: float | None = None, *, grasp_at: float = 0.6, **plant_kwargs
) -> float:
    """The servo angle, rad (both servos), at which the T42 pinches ``obj`` with
    ``squeeze`` newtons of normal force (default the object's) at ``grasp_at`` of its pads."""
    from scipy.optimize import brentq

    obj = t42_object(obj)
    target = check_scalar("squeeze", obj.squeeze if squeeze is None else squeeze, positive=True)

    def excess(q: float) -> float:
        plant = T42Plant(
            obj, grasp_at=grasp_at, creep=0.0, servo_resolution=0.0, mismatch=0.0, **plant_kwargs
        )
        act = ActuatorState(0.0, {"left": q, "right": q}, {}, {}, {})
        try:
            plant.step(0.0, act)
        except ConfigurationError:
            return math.nan
        return plant.contact_forces[0] - target

    grid = np.arange(_RX_LIMITS[0], _RX_LIMITS[1], 0.05)
    values = [excess(float(q)) for q in grid]
    for i in range(len(grid) - 1):
        f0, f1 = values[i], values[i + 1]
        if math.isfinite(f0) and math.isfinite(f1) and f0 <= 0.0 <= f1:
            return float(brentq(excess, grid[i], grid[i + 1], xtol=1e-6))
    raise ConfigurationError(f"{obj.name}: no servo angle pinches it with {target} N")


def t42_hand(
    obj: T42Object | str = "cylinder-3cm",
    *,
    seed: int | None = None,
    squeeze: float | None = None,
    camera: PinholeCamera = PAPER_CAMERA,
    pixel_noise: float = 0.5,
    angle_noise: float = math.radians(0.5),
    latency_frames: int = 1,
    creep: float = 2e-4,
    position_noise: float = 0.0,
    clock: SimClock | None = None,
    max_substep: float = 0.01,
    plant: T42Plant | None = None,
    on_grasp_lost: str = "raise",
) -> SimulatedHand:
    """A simulated T42 pinching ``obj``, seen by the paper's camera.

    Two position-only servos ``left`` (id 1, ``q_1``) and ``right`` (id 2, ``q_2``), as
    the RX servos on Protocol 1.0 (no current mode), start at the pinch angle of
    ``squeeze`` newtons (:func:`t42_pinch_angle`; default the object's
    :attr:`~ihmkit.sim.plants.T42Object.squeeze`); the object is pinched at 0.6 of the
    pads; a :class:`T42Camera` at 30 fps with ``pixel_noise`` px, ``angle_noise`` rad and
    ``latency_frames`` of latency. ``plant`` replaces the T42 plant (any
    :class:`~ihmkit.sim.Plant` driven by servos ``left`` and ``right``); then ``obj``
    and ``squeeze`` only set where the servos start.

    The hand's parts are ``hand.bus``, ``hand.pose_source`` (its ``camera`` is the camera
    model), ``hand.clock`` and ``hand.plant``. ``on_grasp_lost`` is the
    :class:`SimulatedHand`'s: ``"raise"`` (default) raises the plant's
    :class:`~ihmkit.errors.GraspLostError` from the clock advance, ``"observe"`` only
    records it in ``hand.lost``; either way the camera sees no object after the loss.
    """
    clock = clock if clock is not None else SimClock()
    if seed is not None:  # the camera is seeded with seed + 1: an int
        seed = check_int("seed", seed, minimum=0)
    obj = t42_object(obj)
    q0 = t42_pinch_angle(obj, obj.squeeze if squeeze is None else squeeze)
    motors = [
        FakeMotor(
            name,
            ident,
            position_limits=_RX_LIMITS,
            velocity_limit=_RX_SPEED,
            position=q0,
            modes=(OperatingMode.POSITION,),
        )
        for name, ident in T42_SERVOS
    ]
    bus = FakeServoBus(motors, position_noise=position_noise, seed=seed)
    if plant is None:
        plant = T42Plant(obj, creep=creep, seed=seed)
    hand: list[SimulatedHand] = []

    def visible() -> bool:  # the object is gone once the hand (or the T42 plant) lost it
        if hand and hand[0].lost is not None:
            return False
        return not (isinstance(plant, T42Plant) and plant.lost is not None)

    source = T42Camera(
        clock,
        camera,
        pixel_noise=pixel_noise,
        angle_noise=angle_noise,
        latency_frames=latency_frames,
        visible=visible,
        seed=None if seed is None else seed + 1,
    )
    hand.append(
        SimulatedHand(
            bus,
            clock=clock,
            plant=plant,
            pose_source=source,
            max_substep=max_substep,
            pose_period=1.0 / 30.0,
            on_grasp_lost=on_grasp_lost,
        )
    )
    return hand[0]
