"""ihmkit: within-hand manipulation for simple robot hands.

``import ihmkit`` loads numpy and the small core modules only; the hardware
drivers, filters, plots and vision code import their heavy dependencies lazily.
"""

from ihmkit import errors
from ihmkit.state import (
    Finger,
    FingerSpaceState,
    Friction,
    FrictionMode,
    HandState,
    Pose2D,
    wrap_angle,
)

__version__ = "0.1.0"

__all__ = [
    "errors",
    "Finger",
    "FingerSpaceState",
    "Friction",
    "FrictionMode",
    "HandState",
    "Pose2D",
    "wrap_angle",
    "__version__",
]
