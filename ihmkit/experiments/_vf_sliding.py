"""Sliding on the VF hand: one friction mode and a finger rate per tick (VF paper, Sec. 2).

* :class:`Slider` - the slide commands of a controller: both sliding Jacobians and the
  mode closest to the straight line to a target (:meth:`Slider.servo_towards`), a
  slide refused when it would push a contact off its finger or a finger past its
  limit (:meth:`Slider.blocked`), and a holding-finger rate turned into the command
  of the finger that opens (:meth:`Slider.command`).
* :func:`slide_ratio` - ``d theta_slide / d theta_hold`` from the model's closure.

In every slide the finger that opens is the one position-controlled
(:func:`~ihmkit.experiments._vf_io.opening_finger`); a holding-finger rate becomes the
sliding finger's rate through the model's closure when that finger drives.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ihmkit.errors import InfeasibleStateError
from ihmkit.experiments._vf_io import Measurement, VFHandIO, opening_finger
from ihmkit.experiments._vf_options import Command, VFControlOptions
from ihmkit.kinematics import VFGrasp
from ihmkit.servo import SlideStep, choose_slide
from ihmkit.state import Finger, FingerSpaceState, FrictionMode, Pose2D

__all__ = ["Slider", "slide_ratio"]


class Slider:
    """The slide commands of one controller on ``model`` (stateless between ticks).

    Parameters
    ----------
    model : VFGrasp
        The controller's model of hand and object.
    options : VFControlOptions
        Gains, rates and margins (``gain``, ``max_rate``, ``min_rate``, ``hysteresis``,
        ``keep_distance``, ``split``, ``edge_margin``, ``limit_margin``).
    dt : float
        Control period, s.
    """

    def __init__(self, model: VFGrasp, options: VFControlOptions, dt: float) -> None:
        self.model = model
        self.opt = options
        self.dt = dt

    def blocked(self, step: SlideStep, m: Measurement, state: FingerSpaceState) -> bool:
        """Would this slide push the sliding contact or the holding finger past a limit?"""
        h = self.model.hand
        lo, hi = h.contact_range
        edge = self.opt.edge_margin
        th = m.theta_right if step.sliding_on is Finger.RIGHT else m.theta_left
        along = step.velocity @ np.array([math.cos(th), math.sin(th)])
        d = state.d_right if step.sliding_on is Finger.RIGHT else state.d_left
        if (along > 0.0 and d >= hi - edge) or (along < 0.0 and d <= lo + edge):
            return True
        # Both fingers turn the same way in a slide (they are nearly parallel): a rate
        # towards either finger's limit is blocked when that finger is near it.
        near = self.opt.limit_margin
        for lo_hi, angle in (
            (h.theta_left_limits, m.theta_left),
            (h.theta_right_limits, m.theta_right),
        ):
            if (step.rate > 0.0 and angle >= lo_hi[1] - near) or (
                step.rate < 0.0 and angle <= lo_hi[0] + near
            ):
                return True
        return False

    def servo_towards(
        self, m: Measurement, io: VFHandIO, state: FingerSpaceState, target: Pose2D, phase: str
    ) -> Command:
        """Both sliding Jacobians; the mode closest to the straight line (VF paper)."""
        o = self.opt
        w = self.model.hand.palm_width
        current = None if io.mode is None else io.mode.sliding_finger

        def choose(allowed):
            return choose_slide(
                m.pose, target, w, gain=o.gain, max_rate=o.max_rate, min_rate=o.min_rate,
                current=current, hysteresis=o.hysteresis, keep_distance=o.keep_distance,
                split=o.split, allowed=allowed,
            )  # fmt: skip

        step = choose((Finger.LEFT, Finger.RIGHT))
        if self.blocked(step, m, state):  # that way lies an edge: the other mode, or wait
            other = choose((step.sliding_on.other,))
            if self.blocked(other, m, state):
                return Command(io.mode or step.mode, phase=phase + "_blocked")
            step = other
        return self.command(step.mode, step.rate, state, phase)

    def command(
        self, mode: FrictionMode, holding_rate: float, state: FingerSpaceState, phase: str
    ) -> Command:
        """The command of a slide at ``holding_rate`` rad/s of the holding finger: the
        finger that opens drives; the sliding finger's rate is the holding rate times
        the model's ``d theta_slide / d theta_hold`` at ``state``."""
        driver = opening_finger(mode, holding_rate)
        step = holding_rate * self.dt
        if driver is not mode.holding_finger:
            step *= slide_ratio(self.model, state, mode.holding_finger)
        return Command(mode, driver=driver, step=step, phase=phase)


def slide_ratio(model: VFGrasp, state: FingerSpaceState, holding: Finger) -> float:
    """``d theta_slide / d theta_hold`` along a slide at ``state``, from the model's
    closure (a central difference of 0.1 mm in the sliding contact). Both fingers turn
    the same way, so the ratio is positive; 1 where the model has no closure there
    (the measured state need not be feasible on the model)."""
    h = 0 if holding is Finger.LEFT else 1
    sliding = "d_right" if holding is Finger.LEFT else "d_left"  # the sliding contact
    d, eps = getattr(state, sliding), 1e-4
    try:
        a = model.finger_angles(replace(state, **{sliding: d - eps}), holding)
        b = model.finger_angles(replace(state, **{sliding: d + eps}), holding)
    except InfeasibleStateError:
        return 1.0
    d_hold = b[h] - a[h]
    ratio = (b[1 - h] - a[1 - h]) / d_hold if d_hold != 0.0 else 1.0
    return ratio if math.isfinite(ratio) and ratio > 0.0 else 1.0
