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
    tracking_error : float
        How far the position-controlled finger's link sits from where its servo reads
        while the other finger pushes, rad (default 0.1 deg): the push of the
        current-mode finger (about 15 % of its current limit, REFERENCE.md section 1)
        deflects the holding servo's gears and finger outward, unseen by its encoder.
        0.1 deg is 1.6-4.7 mm of object position on the lab's hand.
    slip_fraction : float
        Creep of the sticking contact: during a slide the object slips along the
        high-friction finger by this fraction of the slide, against it (the sliding
        pad's friction drags it back), dimensionless (default 0.02: 2 mm per 10 cm;
        the paper's planner ends 1.2 cm off after paths of about 25 cm, Table 1).
    slip_noise : float
        Random part of that slip: its standard deviation over a 1 cm slide, m (default
        0.2 mm); it grows with the square root of the slide (a random walk), so it does
        not depend on the substep. Seeded.
    corner_contact : bool
        The physical contact (default True): the sliding finger's pad touches whichever
        corner of the object it reaches first. The lab's model (False) has the far
        *lower* corner touch it always, which, where the fingers converge towards their
        tips, puts the far *upper* corner inside the pad; for the same finger angles the
        object then sits up to about a face length from where the model puts it (an
        independent physics model of the lab's hand measured 15-27 mm, REFERENCE.md
        section 1; the plant's tests report its own figures).
    tip_angle : float
        How far the object tips onto a corner of its holding face when the sliding
        pad's force, tilted by the friction angle ``atan(low_friction)`` against the
        slide, points outside that face, rad (default 3.5 deg: "may tip 3-4 deg onto a
        corner", REFERENCE.md section 1). It tips at 1 rad/s and settles back flat at
        the same rate when the force points inside the face again.
    low_friction : float
        Friction coefficient of a low-friction pad (default 0.08, the physics model's
        pads mu 1.0 / 0.08, REFERENCE.md section 1); it sets the tipping rule's
        friction angle.
    """

    switch_delay: float = 0.5
    camera_noise: tuple[float, float, float] = (0.0005, 0.0005, math.radians(0.5))
    camera_latency: float = 0.05
    camera_fps: float = 30.0
    calibration_offsets: tuple[float, float] = (math.radians(0.2), math.radians(-0.15))
    servo_max_speed: float = 4.8
    servo_time_constant: float = 0.05
    tracking_error: float = math.radians(0.1)
    slip_fraction: float = 0.02
    slip_noise: float = 0.0002
    corner_contact: bool = True
    tip_angle: float = math.radians(3.5)
    low_friction: float = 0.08

    def __post_init__(self) -> None:
        for name in (
            "switch_delay",
            "camera_latency",
            "tracking_error",
            "slip_fraction",
            "slip_noise",
            "tip_angle",
            "low_friction",
        ):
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
        if not isinstance(self.corner_contact, bool):
            raise ConfigurationError(
                f"VFImperfections.corner_contact must be a bool, got {self.corner_contact!r}"
            )
        if self.tip_angle > math.radians(20.0):
            raise ConfigurationError(
                "VFImperfections.tip_angle must be a few degrees (at most 20 deg), got "
                f"{math.degrees(self.tip_angle):g} deg"
            )
        _set(self, "camera_noise", _floats("camera_noise", self.camera_noise, 3, nonnegative=True))
        _set(
            self, "calibration_offsets", _floats("calibration_offsets", self.calibration_offsets, 2)
        )

    @classmethod
    def none(cls) -> VFImperfections:
        """The perfect hand, in which the plant is the kinematics' model: no noise, no
        latency, no offsets, no slip, no tracking error, no tipping, the lab's contact
        model, instant surface switches.

        The servos keep their first-order lag and speed limit (a servo is never
        instantaneous).
        """
        return cls(
            switch_delay=0.0,
            camera_noise=(0.0, 0.0, 0.0),
            camera_latency=0.0,
            calibration_offsets=(0.0, 0.0),
            tracking_error=0.0,
            slip_fraction=0.0,
            slip_noise=0.0,
            corner_contact=False,
            tip_angle=0.0,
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
