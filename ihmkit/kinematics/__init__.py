"""Kinematics of the variable-friction hand (VF paper, Sec. 2, Eqs. 1-2 and Fig. 2).

The hand frame has the left finger joint at the origin and the right one at
``(w_p, 0)``; finger angles ``theta_L``, ``theta_R`` are measured from the palm's +x
axis and the fingers point up (+y). The friction modes ``{left, right}`` of the
paper: ``{high, low}`` slides the object along the right finger (it sticks to the
left, ``d_R`` changes), ``{low, high}`` slides it along the left finger (``d_L``
changes), ``{high, high}`` rotates it between the fingers (the face changes).

* :class:`VFHand` - hand geometry (SI units).
* :class:`Polygon` - convex object shapes; :class:`FaceTable` - their contact geometry.
* :class:`VFGrasp` - the closure (law of cosines, closed form, vectorised), the pose map
  of Eq. (1) and its inverse, feasibility.
* :func:`sliding_jacobian`, :func:`finger_rate` - Eq. (2), its mirror, and the finger
  rate per unit slide.
* :func:`rotate`, :func:`rotation_feasible`, :func:`sweep_angles`, :class:`Turn` - the
  high/high rotation, a four-bar linkage.

The contact model: with a face flat on the holding finger, only two corners touch
the pads, that face's lower corner and the corner farthest from it (the lab's model
for a square, generalised to any convex polygon, :class:`FaceTable`). Two
consequences are kept because the lab's planner and servoing were built on them:
where the fingers close towards their tips, another corner lies inside the far pad
(for a 2 cm square on the default hand, up to 3.1 mm; 2.7 mm at the lab's start state
``d_L = d_R = 7.5 cm``), which :attr:`VFHand.max_penetration` rejects if set; and the
same ``(d_L, d_R, face)`` gives slightly different poses flat on the left and flat on
the right, so a friction switch moves the modelled object (for that square, by up to
3.8 mm, 2.8 mm in the median over the workspace); the closed loop absorbs both.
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
