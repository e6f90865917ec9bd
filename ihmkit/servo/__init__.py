"""Servoing: pure control math over arrays and state types, no devices.

T42 hand (the T42 paper, Sec. III): the precision manipulation primitives and their
Jacobians (Eqs. 1-6, 12-14), the estimation of their gains from probing motions, the
camera's features, interaction matrix and camera-to-hand transform (Eqs. 7-8, 11), the
law of Eq. (16) with its squeeze limit, and the adaptive correction of Eqs. (17)-(20).

VF hand visual servoing (VF paper, Sec. 2):

* :func:`measured_state` - finger space from the camera pose and the finger angles.
* :func:`choose_slide`, :func:`track_slide`, :class:`SlideStep` - both sliding
  Jacobians (Eq. (2) and its mirror) and the mode closest to the straight line.
* :func:`turn_directions`, :func:`turn_region`, :func:`turn_location`,
  :func:`turn_feasible_here`, :func:`turn_drive` - where and how far to rotate,
  computed from the kinematics for the object at hand.
"""

from ihmkit.servo._adaptive import (
    AdaptiveCorrection,
    adaptive_correction,
    image_velocity,
    unit_hand_velocity,
)
from ihmkit.servo._camera import PAPER_CAMERA, PinholeCamera, feature_error
from ihmkit.servo._pmp import (
    PMPGains,
    Projection,
    estimate_pmp_gains,
    jacobian_xtheta,
    jacobian_xy,
    jacobian_ytheta,
    pmp_components,
    pmp_jacobian,
)
from ihmkit.servo._pmp_law import limit_squeeze, pmp_velocity_command, saturate_rate
from ihmkit.servo._vf_servo import (
    SlideStep,
    choose_slide,
    face_tilt,
    measured_state,
    nearest_state,
    pad_contact,
    slide_mode,
    split_slides,
    track_slide,
)
from ihmkit.servo._vf_turns import (
    turn_directions,
    turn_drive,
    turn_feasible_here,
    turn_location,
    turn_region,
)

__all__ = [
    "Projection",
    "PMPGains",
    "jacobian_xy",
    "jacobian_xtheta",
    "jacobian_ytheta",
    "pmp_jacobian",
    "pmp_components",
    "estimate_pmp_gains",
    "PinholeCamera",
    "PAPER_CAMERA",
    "feature_error",
    "pmp_velocity_command",
    "limit_squeeze",
    "saturate_rate",
    "adaptive_correction",
    "unit_hand_velocity",
    "image_velocity",
    "AdaptiveCorrection",
    "SlideStep",
    "choose_slide",
    "face_tilt",
    "measured_state",
    "nearest_state",
    "pad_contact",
    "slide_mode",
    "split_slides",
    "track_slide",
    "turn_directions",
    "turn_drive",
    "turn_feasible_here",
    "turn_location",
    "turn_region",
]
