"""Servoing: pure control math over arrays and state types (no devices).

VF hand visual servoing (VF paper, Sec. 2):

* :func:`measured_state` - finger space from the camera pose and the finger angles.
* :func:`choose_slide`, :func:`track_slide`, :class:`SlideStep` - both sliding
  Jacobians (Eq. (2) and its mirror) and the mode closest to the straight line.
* :func:`turn_directions`, :func:`turn_region`, :func:`turn_location`,
  :func:`turn_feasible_here`, :func:`turn_drive` - where and how far to rotate,
  computed from the kinematics for the object at hand.
"""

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
