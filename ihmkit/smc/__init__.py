"""Gravity pivoting with boundary-layer sliding-mode control (the gravity-pivoting paper).

A parallel gripper pinches a tool so that it can only turn about the grasp axis, and
opens or closes by fractions of a millimetre so that gravity turns it along a reference.
Pure math: no devices; ``control`` and ``filterpy`` are imported when a reference or an
estimator is built.

=============================  ==========================================================
``PivotModel``, ``TABLE_II``   the model of Eqs. (3), (5), (7); Table II; ``TABLE_I`` tools
``reference_trajectory``       trapezoidal velocity through a critically damped filter
``AngleVelocityEstimator``     Kalman velocity from 30 fps angles (filterpy gain)
``sliding_mode_separation``    Eqs. (8)-(11) with the boundary layer of Eq. (10)
``SlidingModeController``      estimator + law + the gripper loop of Eq. (12), per tick
``PIController``               the PI baseline with the same window
=============================  ==========================================================
"""

from ihmkit.smc._controller import (
    PIController,
    PIParams,
    PivotCommand,
    ReferenceDesign,
    SlidingModeController,
)
from ihmkit.smc._estimator import AngleVelocityEstimator, steady_state_gain
from ihmkit.smc._law import (
    SlidingModeParams,
    boundary_layer_bound,
    gripper_velocity,
    sat,
    sliding_mode_separation,
    sliding_surface,
)
from ihmkit.smc._model import (
    TABLE_I,
    TABLE_II,
    PivotModel,
    drift,
    input_gain,
    normal_force,
    pivot_acceleration,
)
from ihmkit.smc._reference import ReferenceTrajectory, reference_trajectory, trapezoidal_velocity

__all__ = [
    "PivotModel",
    "TABLE_I",
    "TABLE_II",
    "normal_force",
    "pivot_acceleration",
    "drift",
    "input_gain",
    "ReferenceTrajectory",
    "reference_trajectory",
    "trapezoidal_velocity",
    "AngleVelocityEstimator",
    "steady_state_gain",
    "SlidingModeParams",
    "sat",
    "sliding_surface",
    "sliding_mode_separation",
    "gripper_velocity",
    "boundary_layer_bound",
    "PivotCommand",
    "ReferenceDesign",
    "SlidingModeController",
    "PIParams",
    "PIController",
]
