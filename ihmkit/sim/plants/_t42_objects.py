"""The T42 hand's geometry and the T42 paper's objects (Fig. 5), as frozen data."""

from __future__ import annotations

from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = ["T42Geometry", "T42Object", "T42_OBJECTS", "t42_object"]


@dataclass(frozen=True, slots=True)
class T42Geometry:
    """The hand: dimensions, tendon routing, springs, pads.

    Parameters
    ----------
    palm : float
        Distance between the proximal joints, m.
    proximal, distal : float
        Proximal link length (joint to joint) and distal pad length past its joint, m.
    pad : float
        Offset of the pad surface from the distal link's axis, m.
    r1, r2 : float
        Tendon moment arms at the proximal and distal joints, m.
    rho : float
        Servo pulley radius, m (tendon travel per servo rad).
    k1, k2 : float
        Joint spring stiffnesses, N m/rad.
    phi_rest : tuple of float
        Spring rest angles ``(proximal, distal)``, rad (closing positive).
    proximal_limits, distal_limits : tuple of float
        Joint ranges, rad, between hard stops: the T42's 0-3 rad from the finger's open
        posture, which is 0.35 rad outward at the proximal joint (where its spring
        rests) and straight at the distal one.
    stop_stiffness : float
        Stiffness of a joint's hard stops, N m/rad: stiff (a hundred times the proximal
        spring) but not rigid, as a printed finger pressed onto a printed stop flexes.
    stop_give : float
        Largest flex into a stop, rad, that the stiff-stop model stands for; pressed
        further (far beyond what the controller's squeeze band asks), the finger is
        taken to jam against the object and the grasp is reported lost.
    friction : float
        Pad friction coefficient.
    min_squeeze : float
        Smallest normal force at which a pad still holds the object, N.
    """

    palm: float = 0.03556
    proximal: float = 0.0625
    distal: float = 0.048
    pad: float = 0.0045
    r1: float = 0.008
    r2: float = 0.005
    rho: float = 0.004
    k1: float = 0.06
    k2: float = 0.04
    phi_rest: tuple[float, float] = (-0.35, 0.0)
    proximal_limits: tuple[float, float] = (-0.35, 2.65)
    distal_limits: tuple[float, float] = (0.0, 3.0)
    friction: float = 1.5
    min_squeeze: float = 0.05
    stop_stiffness: float = 6.0
    stop_give: float = 0.3


@dataclass(frozen=True, slots=True)
class T42Object:
    """An object of the T42 paper's Fig. 5.

    Parameters
    ----------
    name : str
        ``"cylinder-3cm"``, ``"prism-3x5cm"``.
    shape : str
        ``"cylinder"`` or ``"prism"``.
    width : float
        Size across the pinch, m (a cylinder's diameter; a prism's short side plus its
        rubber coat on both faces).
    length : float
        A prism's face length along the pads, m (its long side; the cylinder's diameter).
    rubber_stiffness : float
        A prism's rubber coat as a bed of springs, N/m^2 (force per face length per
        metre of compression). A face of length ``l`` (at most the pad's) then rocks
        with stiffness ``rubber_stiffness * l^3 / 12`` and its edge lifts off - the
        prism rolls onto a corner - once the rocking moment exceeds ``N l / 6``.
    squeeze : float
        Normal force of the first pinch, N (a wider, heavier prism is pinched harder).
    """

    name: str
    shape: str
    width: float
    length: float
    rubber_stiffness: float = 0.0
    squeeze: float = 0.7

    def __post_init__(self) -> None:
        if self.shape not in ("cylinder", "prism"):
            raise ConfigurationError(f"shape must be 'cylinder' or 'prism', got {self.shape!r}")
        for name in ("width", "length"):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), positive=True))
        k = check_scalar("rubber_stiffness", self.rubber_stiffness, nonnegative=True)
        if self.shape == "prism" and k == 0.0:
            raise ConfigurationError("a prism needs a rubber_stiffness > 0")
        object.__setattr__(self, "rubber_stiffness", k)
        object.__setattr__(self, "squeeze", check_scalar("squeeze", self.squeeze, positive=True))


_RUBBER = 0.005  # m, the prisms' rubber coat (Fig. 5)
_ROCK = 1500.0  # N/m^2: a 4 cm face at 0.6 N lifts an edge at about 29 deg of rocking

T42_OBJECTS: dict[str, T42Object] = {
    "cylinder-2cm": T42Object("cylinder-2cm", "cylinder", 0.02, 0.02),
    "cylinder-3cm": T42Object("cylinder-3cm", "cylinder", 0.03, 0.03),
    "cylinder-4cm": T42Object("cylinder-4cm", "cylinder", 0.04, 0.04),
    "prism-2x4cm": T42Object("prism-2x4cm", "prism", 0.02 + 2 * _RUBBER, 0.04, _ROCK),
    "prism-3x5cm": T42Object("prism-3x5cm", "prism", 0.03 + 2 * _RUBBER, 0.05, _ROCK, 0.9),
    "prism-4x6cm": T42Object("prism-4x6cm", "prism", 0.04 + 2 * _RUBBER, 0.06, _ROCK, 1.0),
}
"""The paper's six objects (Fig. 5): cylinders of 2, 3, 4 cm; prisms 2x4, 3x5, 4x6 cm."""


def t42_object(name: str | T42Object) -> T42Object:
    """An object of :data:`T42_OBJECTS` by name (or the object itself)."""
    if isinstance(name, T42Object):
        return name
    try:
        return T42_OBJECTS[name]
    except (KeyError, TypeError) as err:
        known = ", ".join(T42_OBJECTS)
        raise ConfigurationError(f"unknown T42 object {name!r}; known: {known}") from err
