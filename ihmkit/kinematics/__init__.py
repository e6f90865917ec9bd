"""Kinematics of the variable-friction hand (VF paper, Eqs. 1-2 and Fig. 2).

* :class:`VFHand` - hand geometry (SI units).
* :class:`Polygon` - convex object shapes.
* :class:`VFGrasp` - closure (law of cosines, vectorised), pose maps, feasibility.
* :func:`sliding_jacobian`, :func:`finger_rate` - Eq. (2) and its mirror.
* :func:`rotate`, :func:`rotation_feasible`, :class:`Turn` - the high/high rotation.
"""

from ihmkit.kinematics._closure import Closure
from ihmkit.kinematics._faces import FaceTable
from ihmkit.kinematics._grasp import VFGrasp
from ihmkit.kinematics._hand import VFHand
from ihmkit.kinematics._jacobians import finger_rate, sliding_jacobian
from ihmkit.kinematics._polygon import Polygon
from ihmkit.kinematics._rotation import (
    Turn,
    rotate,
    rotation_feasible,
    sweep_angles,
    sweep_feasible,
)

__all__ = [
    "Closure",
    "FaceTable",
    "Polygon",
    "Turn",
    "VFGrasp",
    "VFHand",
    "finger_rate",
    "rotate",
    "rotation_feasible",
    "sliding_jacobian",
    "sweep_angles",
    "sweep_feasible",
]
