"""Geometry of a variable-friction (VF) hand, in SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ihmkit._validation import check_range, check_scalar
from ihmkit.errors import ConfigurationError

__all__ = ["VFHand"]


@dataclass(frozen=True, slots=True)
class VFHand:
    """Geometry of a two-finger VF hand (VF paper, Sec. 2 and Fig. 2).

    The hand frame has the left finger joint at the origin and the right finger joint
    at ``(palm_width, 0)``; finger angles are measured from the palm's +x axis and the
    fingers point up (+y). The defaults are the lab's planner prototype (``w_p`` 5 cm,
    ``f_w`` 1 cm, contacts 6.5 to 13 cm, left angle at most 142.5 deg, right angle at
    least 37.5 deg).

    Parameters
    ----------
    palm_width : float
        Distance between the two finger joints ``w_p``, m (default 0.05).
    pad_thickness : float
        Finger pad thickness ``f_w``, m (default 0.01).
    contact_range : tuple of float
        Closed range of contact distances ``d_L``, ``d_R`` along a finger, m
        (default 0.065 to 0.13).
    theta_left_limits, theta_right_limits : tuple of float
        Closed ranges of the finger angles, rad. The lab constrained only the left
        maximum (142.5 deg) and the right minimum (37.5 deg); the other ends default
        to 0 and pi, which the closure (object above the palm) already implies.
    max_penetration : float or None
        When set, a state is feasible only if no object vertex lies deeper than this
        inside the other finger's pad, m. None (the default) is the lab's model,
        which checks only the two contact corners; another corner may then lie a few
        mm inside the other pad (up to 3.1 mm for a 2 cm square on this hand).
    pad_end : float or None
        How far each pad reaches along its finger from the joint, m: where a simulated
        object leaves the pad (:class:`~ihmkit.sim.plants.VFPlant`); the kinematics do
        not use it. None (the default): 2 mm past the contact range's upper end. The
        lab's executor gave its fingers 15 cm (``FINGER_END`` of ``Motion_plan.py`` in
        the hand's public repository). At least the contact range's upper end (a pad
        that ends exactly there is 2 mm shorter than the default).
    """

    palm_width: float = 0.05
    pad_thickness: float = 0.01
    contact_range: tuple[float, float] = (0.065, 0.13)
    theta_left_limits: tuple[float, float] = (0.0, math.radians(142.5))
    theta_right_limits: tuple[float, float] = (math.radians(37.5), math.pi)
    max_penetration: float | None = None
    pad_end: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "palm_width", check_scalar("palm_width", self.palm_width, positive=True)
        )
        object.__setattr__(
            self,
            "pad_thickness",
            check_scalar("pad_thickness", self.pad_thickness, nonnegative=True),
        )
        lo, hi = check_range("contact_range", *_pair("contact_range", self.contact_range))
        if lo <= 0.0:
            raise ConfigurationError(f"contact_range must be positive, got ({lo!r}, {hi!r})")
        object.__setattr__(self, "contact_range", (lo, hi))
        for name in ("theta_left_limits", "theta_right_limits"):
            lo, hi = check_range(name, *_pair(name, getattr(self, name)))
            if lo < 0.0 or hi > math.pi:
                raise ConfigurationError(
                    f"{name} must lie within [0, pi] rad, got ({lo!r}, {hi!r})"
                )
            object.__setattr__(self, name, (lo, hi))
        if self.max_penetration is not None:
            object.__setattr__(
                self,
                "max_penetration",
                check_scalar("max_penetration", self.max_penetration, nonnegative=True),
            )
        if self.pad_end is not None:
            if isinstance(self.pad_end, bool):
                raise ConfigurationError(f"pad_end must be a length in m, got {self.pad_end!r}")
            end = check_scalar("pad_end", self.pad_end, positive=True)
            if end < self.contact_range[1]:
                raise ConfigurationError(
                    f"pad_end ({end!r} m) must reach at least the contact range's upper end "
                    f"({self.contact_range[1]!r} m)"
                )
            object.__setattr__(self, "pad_end", end)

    @classmethod
    def servoing_prototype(cls) -> VFHand:
        """The lab's visual-servoing prototype: ``w_p`` = 6.2 cm, ``f_w`` = 1.8 cm."""
        return cls(palm_width=0.062, pad_thickness=0.018)


def _pair(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = value
    except (TypeError, ValueError) as err:
        raise ConfigurationError(f"{name} must be a pair (lo, hi), got {value!r}") from err
    return lo, hi
