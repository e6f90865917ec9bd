"""Hardware layer: interfaces, real drivers (lazy imports) and fakes."""

from ihmkit.hw.interfaces import (
    Clock,
    FrictionBoard,
    GripperBoard,
    OperatingMode,
    PoseSource,
    ServoBus,
    StampedPose,
)

__all__ = [
    "Clock",
    "FrictionBoard",
    "GripperBoard",
    "OperatingMode",
    "PoseSource",
    "ServoBus",
    "StampedPose",
]
