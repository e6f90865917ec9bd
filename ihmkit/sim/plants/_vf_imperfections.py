"""What makes the simulated VF hand differ from the controller's model."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = ["VFImperfections"]


@dataclass(frozen=True, slots=True)
class VFImperfections:
    """Imperfections of a simulated VF hand, each with its physical meaning and source.

    The defaults are the "default imperfections" of issue 8: what makes open-loop
    execution of a plan drift on the lab's hand (VF paper, Sec. 3: the planner ends
    1.2 cm from its goals, Table 1). :meth:`none` is the perfect hand, in which the
    plant follows the kinematics' model exactly. Geometry error (a true object or
    hand that differs from the controller's) is not a field: the plant takes its own
    true :class:`~ihmkit.kinematics.VFGrasp`.

    Parameters
    ----------
    switch_delay : float
        Time a friction surface takes to switch, s (default 0.5: "friction switch
        takes about 0.5 s", REFERENCE.md section 1). Applied by the hand's
        :class:`~ihmkit.hw.fakes.FakeFrictionBoard`; the world moves meanwhile.
    camera_noise : tuple of float
        Standard deviations of the camera's ``(x, y, theta)`` noise, m, m, rad
        (default 0.5 mm, 0.5 mm, 0.5 deg: an ArUco marker seen by a 640x480 USB camera,
        VF paper Sec. 3 and REFERENCE.md section 2). Seeded.
    camera_latency : float
        Time from a frame's capture to its delivery, s (default 0.05: a USB camera and
        marker detection); poses are stamped with their capture time.
    camera_fps : float
        Camera frame rate, Hz (default 30, REFERENCE.md sections 2 and 3).
    calibration_offsets : tuple of float
        ``(left, right)``: what each servo reads minus the finger's true angle, rad
        (default +0.2 deg and -0.15 deg: the closure amplifies 0.1 deg of finger angle
        into 1.6-4.7 mm of object position, REFERENCE.md section 1). The servos'
        limits are the hand's finger limits shifted by the same offsets, so that they
        stop the finger at its true limits.
    servo_max_speed : float
        The servos' speed limit, rad/s (default 4.8: the XM430-W350's no-load speed).
    servo_time_constant : float
        First-order time constant of a servo's position loop, s (default 0.05).
    """

    switch_delay: float = 0.5
    camera_noise: tuple[float, float, float] = (0.0005, 0.0005, math.radians(0.5))
    camera_latency: float = 0.05
    camera_fps: float = 30.0
    calibration_offsets: tuple[float, float] = (math.radians(0.2), math.radians(-0.15))
    servo_max_speed: float = 4.8
    servo_time_constant: float = 0.05

    def __post_init__(self) -> None:
        for name in ("switch_delay", "camera_latency"):
            _set(
                self,
                name,
                check_scalar(f"VFImperfections.{name}", getattr(self, name), nonnegative=True),
            )
        for name in ("camera_fps", "servo_max_speed", "servo_time_constant"):
            _set(
                self,
                name,
                check_scalar(f"VFImperfections.{name}", getattr(self, name), positive=True),
            )
        _set(self, "camera_noise", _floats("camera_noise", self.camera_noise, 3, nonnegative=True))
        _set(
            self, "calibration_offsets", _floats("calibration_offsets", self.calibration_offsets, 2)
        )

    @classmethod
    def none(cls) -> VFImperfections:
        """The perfect hand: no noise, no latency, no offsets, instant surface switches.

        The servos keep their first-order lag and speed limit (a servo is never
        instantaneous).
        """
        return cls(
            switch_delay=0.0,
            camera_noise=(0.0, 0.0, 0.0),
            camera_latency=0.0,
            calibration_offsets=(0.0, 0.0),
        )

    def describe(self) -> dict[str, object]:
        """The fields as a plain dict (for run logs and reports)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _set(obj, name, value) -> None:
    object.__setattr__(obj, name, value)


def _floats(name, value, n, *, nonnegative=False) -> tuple[float, ...]:
    try:
        items = tuple(value)
    except TypeError as err:
        raise ConfigurationError(
            f"VFImperfections.{name} must be {n} numbers, got {value!r}"
        ) from err
    if len(items) != n:
        raise ConfigurationError(f"VFImperfections.{name} must be {n} numbers, got {value!r}")
    return tuple(
        check_scalar(f"VFImperfections.{name}[{i}]", v, nonnegative=nonnegative)
        for i, v in enumerate(items)
    )
