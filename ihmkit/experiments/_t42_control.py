"""The T42 visual-servoing controller: one tick of Eq. (16) / (20) through the devices.

:class:`T42Controller` reads the pose source, turns the pose into the paper's image
features, and writes goal positions to the servo bus: the PMP law of Eq. (16) (Eq. (20)
with the adaptive correction), integrated into position goals (the T42's RX servos are
position-only), with the rate saturated, the squeeze ``q_1 + q_2`` kept in its band and
the goals kept in the servos' limits. It never sees the plant: a grasp loss it detects
from the image (the object jumps or leaves the image); a lost camera is a stale pose.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.servo import (
    AdaptiveCorrection,
    PinholeCamera,
    PMPGains,
    Projection,
    feature_error,
    image_velocity,
    limit_squeeze,
    pmp_jacobian,
    pmp_velocity_command,
    saturate_rate,
    unit_hand_velocity,
)
from ihmkit.state import wrap_angle

__all__ = ["T42ControlOptions", "T42Controller"]


@dataclass(frozen=True, slots=True)
class T42ControlOptions:
    """Settings of the T42 controller (defaults for the paper's setup).

    Parameters
    ----------
    projection : Projection or str
        ``"xy"`` (Eq. 12), ``"x-theta"`` (Eq. 13) or ``"y-theta"`` (Eq. 14).
    gain : float
        ``lambda`` of Eq. (16), 1/s.
    rate_hz : float
        Control rate, Hz (the camera's 30 fps by default).
    max_rate : float
        Largest servo rate commanded, rad/s.
    squeeze_band : tuple of float
        Band of ``q_1 + q_2`` around its value at the start, rad (Sec. III.A's limit).
    symmetry_axis_x : float
        Hand-frame x of the hand's symmetry axis, m (the T42: half of 35.56 mm).
    min_axis_distance : float
        Floor of ``|p|`` in Eq. (13), m.
    adapt_rate : float
        Fraction of each tick's direction mismatch the adaptive ``H`` takes up.
    adapt_max_angle : float
        Largest correction angle, rad.
    adapt_min_error_px : float
        ``H`` learns only while the image error is at least this large, px (near a set
        point the motion's direction is mostly noise).
    velocity_window : float
        Image motion over this many seconds gives the present velocity, s.
    min_speed_px : float
        Image speeds below this (measured or desired) leave ``H`` unchanged, px/s.
    max_jump_px : float
        A frame-to-frame jump of the centre point larger than this means the object
        left the grasp, px.
    image_margin_px : float
        The object leaving the image by this margin means it left the grasp, px.
    """

    projection: Projection | str = Projection.XY
    gain: float = 0.6
    rate_hz: float = 30.0
    max_rate: float = 0.25
    squeeze_band: tuple[float, float] = (-0.35, 0.55)
    symmetry_axis_x: float = 0.01778
    min_axis_distance: float = 0.003
    adapt_rate: float = 0.05
    adapt_max_angle: float = math.radians(45.0)
    adapt_min_error_px: float = 10.0
    velocity_window: float = 0.3
    min_speed_px: float = 3.0
    max_jump_px: float = 40.0
    image_margin_px: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "projection", Projection(self.projection))
        for name in ("gain", "rate_hz", "max_rate", "velocity_window", "max_jump_px",
                     "adapt_rate", "adapt_max_angle", "min_axis_distance"):  # fmt: skip
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), positive=True))
        for name in ("adapt_min_error_px", "min_speed_px", "image_margin_px"):
            value = check_scalar(name, getattr(self, name), nonnegative=True)
            object.__setattr__(self, name, value)
        object.__setattr__(
            self, "symmetry_axis_x", check_scalar("symmetry_axis_x", self.symmetry_axis_x)
        )
        if self.adapt_rate > 1.0:
            raise ConfigurationError(
                f"adapt_rate is a fraction of each tick's mismatch: it must be in (0, 1], "
                f"got {self.adapt_rate!r}"
            )
        if self.adapt_max_angle > math.pi:
            raise ConfigurationError(
                f"adapt_max_angle must be in (0, pi] rad, got {self.adapt_max_angle!r}"
            )
        try:
            lo, hi = self.squeeze_band
        except (TypeError, ValueError) as err:
            raise ConfigurationError(
                f"squeeze_band must be (lo, hi) rad, got {self.squeeze_band!r}"
            ) from err
        lo, hi = check_scalar("squeeze_band[0]", lo), check_scalar("squeeze_band[1]", hi)
        if not lo < 0.0 < hi:
            raise ConfigurationError(f"squeeze_band must straddle 0, got {self.squeeze_band!r}")
        object.__setattr__(self, "squeeze_band", (lo, hi))


@dataclass
class _History:
    stamps: deque = field(default_factory=lambda: deque(maxlen=64))
    feats: deque = field(default_factory=lambda: deque(maxlen=64))


class T42Controller:
    """Eq. (16) / (20) at each tick, through a servo bus and a pose source.

    Parameters
    ----------
    bus : ServoBus
        Two position-mode servos, ``names[0]`` is ``q_1``.
    pose_source : PoseSource
        The camera's object pose in the hand frame.
    camera : PinholeCamera
        The camera model that gives the features.
    gains : PMPGains
        The PMP scalars (estimated by probing or given).
    options : T42ControlOptions
    names : tuple of str
        The servos of ``q_1`` and ``q_2``.
    limits : mapping of str to (float, float)
        Goal limits per servo, rad.
    adaptive : bool
        Eq. (20) with the adaptive ``H`` (True) or Eq. (16).
    max_pose_age : float
        Oldest pose accepted, s.
    """

    def __init__(
        self,
        bus,
        pose_source,
        camera: PinholeCamera,
        gains: PMPGains,
        options: T42ControlOptions,
        *,
        names: tuple[str, str],
        limits,
        adaptive: bool,
        max_pose_age: float,
        watchdog=None,
    ) -> None:
        self.bus = bus
        self.pose_source = pose_source
        self.camera = camera
        self.gains = gains
        self.options = options
        self.names = names
        self.limits = {n: (float(limits[n][0]), float(limits[n][1])) for n in names}
        self.adaptive = bool(adaptive)
        self.max_pose_age = float(max_pose_age)
        self.watchdog = watchdog
        self.correction = AdaptiveCorrection(options.adapt_rate, options.adapt_max_angle)
        present = bus.read_positions(list(names))
        self.q = np.array([present[names[0]], present[names[1]]], dtype=float)
        g0 = float(self.q.sum())
        self.squeeze_range = (g0 + options.squeeze_band[0], g0 + options.squeeze_band[1])
        self._idx = list(options.projection.components)
        self._history = _History()
        self.last_stamp: float | None = None
        self.features: np.ndarray | None = None
        self.pose = None
        self.target = np.zeros(3)
        self.target_rate = np.zeros(3)
        self.feedforward = False
        self.holding = False
        self.commands = 0
        self._limited = False
        self._desired: deque = deque(maxlen=64)

    def _window(self, then: float):
        """The desired directions of the velocity window centred on ``then``."""
        half = 0.5 * self.options.velocity_window
        return [x for x in self._desired if then - half <= x[0] <= then + half]

    # ---- measurement -------------------------------------------------------------------
    def measure(self):
        """Read the pose source: the latest features (px, px, rad) and their stamp."""
        stamped = self.pose_source.latest(self.max_pose_age)
        if self.watchdog is not None:
            self.watchdog.feed(stamped.stamp)
        if stamped.stamp == self.last_stamp and self.features is not None:
            return self.features, stamped.stamp
        feats = self.camera.features(stamped.pose)
        if not self.camera.in_image(feats, self.options.image_margin_px):
            raise GraspLostError(
                f"the object left the image at ({feats[0]:.0f}, {feats[1]:.0f}) px: "
                "the grasp is lost"
            )
        if self.features is not None:
            jump = math.hypot(feats[0] - self.features[0], feats[1] - self.features[1])
            if jump > self.options.max_jump_px:
                raise GraspLostError(
                    f"the object jumped {jump:.0f} px between frames: the grasp is lost"
                )
        self._history.stamps.append(stamped.stamp)
        self._history.feats.append(feats)
        self.features = feats
        self.pose = stamped.pose
        self.last_stamp = stamped.stamp
        return feats, stamped.stamp

    def measured_velocity(self) -> np.ndarray | None:
        """Feature velocity over the last ``velocity_window`` s of frames (None: too few)."""
        stamps, feats = self._history.stamps, self._history.feats
        if len(stamps) < 3:
            return None
        newest = stamps[-1]
        k = len(stamps) - 1
        while k > 0 and newest - stamps[k - 1] <= self.options.velocity_window:
            k -= 1
        if len(stamps) - k < 3:
            return None
        return image_velocity(list(stamps)[k:], list(feats)[k:])

    def error(self) -> np.ndarray:
        """``e = s - s*`` of the present features, shape (3,)."""
        return feature_error(self.features, self.target)

    # ---- command -----------------------------------------------------------------------
    def command(self, now: float) -> np.ndarray:
        """One tick of the law: the new goal positions, written to the bus."""
        opts = self.options
        dt = 1.0 / opts.rate_hz
        feats = self.features
        m = self.camera.image_to_hand(feats)
        e = self.error()
        mask = np.zeros(3)
        mask[self._idx] = 1.0
        e = e * mask
        ff = self.target_rate * mask if self.feedforward else None
        p = 0.0
        if opts.projection is Projection.X_THETA:
            p = self.pose.x - opts.symmetry_axis_x
            if abs(p) < opts.min_axis_distance:
                p = math.copysign(opts.min_axis_distance, p if p != 0.0 else 1.0)
        j_pri = pmp_jacobian(opts.projection, self.gains, p)
        h = None
        if self.adaptive:
            floor = opts.min_speed_px * self.camera.metres_per_px
            desired = -opts.gain * e + (ff if ff is not None else 0.0)
            d_now = unit_hand_velocity(m, desired, self._idx, min_norm=floor)
            self._desired.append((now, d_now, self._limited))
            measured = self.measured_velocity()
            if measured is not None:
                # the image motion of the last window answers the commands of about half a
                # window and a frame ago: compare with what was desired then
                then = self.last_stamp - 0.5 * opts.velocity_window
                past = [x for x in self._desired if x[0] <= then]
                far = math.hypot(*e[:2]) >= opts.adapt_min_error_px or 2 in self._idx
                window = self._window(then)
                if far and past and all(x[1] is not None and not x[2] for x in window):
                    c = unit_hand_velocity(m, measured * mask, self._idx, min_norm=floor)
                    self.correction.update(past[-1][1], c)
            h = self.correction.matrix
        qdot = pmp_velocity_command(e, m, j_pri, opts.projection, opts.gain, correction=h,
                                    feedforward=ff)  # fmt: skip
        qdot = saturate_rate(qdot, opts.max_rate)
        limited = limit_squeeze(self.q, qdot, dt, self.squeeze_range)
        self._limited = bool(np.any(np.abs(limited - qdot) > 1e-12))
        q = self.q + limited * dt
        for i, n in enumerate(self.names):
            lo, hi = self.limits[n]
            if not lo <= q[i] <= hi:
                self._limited = True
                q[i] = min(hi, max(lo, q[i]))
        self.bus.write_goal_positions({self.names[0]: float(q[0]), self.names[1]: float(q[1])})
        self.q = q
        self.commands += 1
        return q

    def hold(self) -> None:
        """Keep the present goals (no motion); the adaptive ``H`` is kept."""
        self.bus.write_goal_positions(
            {self.names[0]: float(self.q[0]), self.names[1]: float(self.q[1])}
        )

    def set_target(self, target, rate=None, *, feedforward: bool = False) -> None:
        """The desired features ``s*`` (px, px, rad) and their rate ``sdot*``."""
        self.target = np.asarray(target, dtype=float)
        self.target[2] = wrap_angle(float(self.target[2]))
        self.target_rate = np.zeros(3) if rate is None else np.asarray(rate, dtype=float)
        self.feedforward = feedforward
        if not feedforward:  # a new set point: the past motion answered other commands
            self._desired.clear()
