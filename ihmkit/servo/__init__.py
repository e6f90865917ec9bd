"""Visual servoing: pure math over arrays, no devices.

T42 hand (the T42 paper, Sec. III): the precision manipulation primitives and their
Jacobians (Eqs. 1-6, 12-14), the estimation of their gains from probing motions, the
camera's features, interaction matrix and camera-to-hand transform (Eqs. 7-8, 11), the
law of Eq. (16) with its squeeze limit, and the adaptive correction of Eqs. (17)-(20).
"""

# --- T42 PMP visual servoing (t42) ---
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

__all__ = [
    # --- T42 PMP visual servoing (t42) ---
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
    # --- end T42 ---
]
