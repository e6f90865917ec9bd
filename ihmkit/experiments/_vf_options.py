"""The VF controllers' parameters and their per-tick decision (VF paper, Sec. 2).

* :class:`VFControlOptions` - gains, tolerances, rates and margins of the three
  controllers of :mod:`ihmkit.experiments._vf_control`, SI units, validated once.
* :class:`Command` - what a controller decides each tick: the friction mode, the
  finger to position-control and how far its goal moves; or the end of the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.state import Finger, FrictionMode

__all__ = ["Command", "VFControlOptions"]


@dataclass(frozen=True, slots=True)
class VFControlOptions:
    """Parameters of the VF controllers (SI units; defaults near the lab's).

    Parameters
    ----------
    gain : float
        Visual-servoing gain, 1/s (the lab used 0.25 to 0.5).
    tolerance : float
        Stop when the measured position is this close to the goal, m (lab: 0.3-0.5 cm).
    max_rate, turn_rate : float
        Largest driven-finger rate while sliding and while turning, rad/s.
    min_rate : float
        Slowest rate while tracking a via point, rad/s (keeps a segment moving).
    hysteresis : float
        Cosine by which the other sliding mode must beat the present one to switch.
    split : bool
        Rate each sliding mode by its share of the error split over both Jacobians
        (:func:`ihmkit.servo.split_slides`) instead of its projection (the paper's).
    keep_distance : float
        With ``split``: keep the present sliding mode until its share is below this, m.
    turn_margin : float
        Neighbourhood that must turn too before a measured state turns, m.
    location_tolerance : float
        How close to a turn location counts as there, m of contact distance.
    via_tolerance : float
        A via point is passed when the error along its mode is below this, m.
    replan_bound : float
        Hybrid: replan when the object strays this far from the planned segment, m.
    max_replans : int
        Hybrid: after this many replans, servo to the goal instead.
    settle_ticks : int
        Ticks within ``tolerance`` before the goal counts as reached.
    edge_margin : float
        Keep the sliding contact this far inside the contact range, m.
    limit_margin : float
        No slide moves a finger closer than this to its angle limit, rad.
    lost_margin : float
        A contact measured this far outside the contact range means the grasp is lost, m.
    turn_timeout : float
        Longest rotation, s (a turn that does not finish is a fault).
    land_tolerance : float
        A rotation has finished when the camera sees the next face within this of
        flat on the left finger, rad.
    lost_wait : float
        When the camera has no fresh pose, how long the runner holds the driven finger
        and watches the pushing one to tell a lost grasp from a camera fault, s.
    free_angle : float
        A pushing finger that closes this far while the other is held (or comes this
        close to the limit it closes towards) pushes against nothing: the grasp is
        lost, rad.
    reseat_before_turn : bool
        Going from a slide on the left finger (object flat on the right one) into a
        turn, first re-seat the object flat on the left finger through {high, low}
        (the hand I/O of :func:`run_vf_episode`; one more switching action, about
        0.5 s). Off by default: in {high, high} the object stays pinned at its two
        contacts and turns from where it is. On where the turn should start exactly as
        the model's rotation does (flat on the left finger, the start of
        :func:`~ihmkit.kinematics.rotate`), e.g. a hand whose left pad grips a corner
        poorly.
    """

    gain: float = 0.5
    tolerance: float = 0.003
    max_rate: float = 0.15
    turn_rate: float = 0.3
    min_rate: float = 0.02
    hysteresis: float = 0.1
    split: bool = True
    keep_distance: float = 0.001
    turn_margin: float = 0.003
    location_tolerance: float = 0.004
    via_tolerance: float = 0.002
    replan_bound: float = 0.015
    max_replans: int = 5
    settle_ticks: int = 5
    edge_margin: float = 0.008
    limit_margin: float = math.radians(4.0)
    lost_margin: float = 0.015
    turn_timeout: float = 15.0
    land_tolerance: float = math.radians(1.5)
    lost_wait: float = 0.2
    free_angle: float = math.radians(1.0)
    reseat_before_turn: bool = False

    def __post_init__(self) -> None:
        for name in (
            "gain",
            "tolerance",
            "max_rate",
            "turn_rate",
            "min_rate",
            "location_tolerance",
            "via_tolerance",
            "replan_bound",
            "lost_margin",
            "limit_margin",
            "turn_timeout",
            "land_tolerance",
            "lost_wait",
            "free_angle",
        ):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), positive=True))
        for name in ("hysteresis", "keep_distance", "turn_margin", "edge_margin"):
            object.__setattr__(
                self, name, check_scalar(name, getattr(self, name), nonnegative=True)
            )
        for name in ("max_replans", "settle_ticks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigurationError(f"{name} must be an int >= 0, got {v!r}")
        for name in ("split", "reseat_before_turn"):
            v = getattr(self, name)
            if not isinstance(v, bool | np.bool_):
                raise ConfigurationError(f"{name} must be a bool, got {v!r}")
            object.__setattr__(self, name, bool(v))


@dataclass(frozen=True, slots=True)
class Command:
    """One tick's decision.

    ``mode`` is the friction mode to be in, ``driver`` the finger to position-control
    in it (None: :func:`~ihmkit.experiments._vf_io.driver_of`'s); the driven finger's
    goal then moves by ``step`` rad, or towards ``target`` rad by at most
    ``max_step``. ``done`` ends the episode with that reason.
    """

    mode: FrictionMode
    driver: Finger | None = None
    step: float = 0.0
    target: float | None = None
    max_step: float = 0.0
    done: str | None = None
    phase: str = ""
