"""Alias of :mod:`ihmkit.hw.dynamixel.calibration` (the servo calibration files).

Kept so that ``import ihmkit.hw.calibration`` and ``from ihmkit.hw.calibration import ...`` keep
working; new code imports :mod:`ihmkit.hw.dynamixel.calibration`. This module *is* that
module (the same object in ``sys.modules``), so every name, private ones included,
is the same.
"""

import sys

from ihmkit.hw.dynamixel import calibration as _module

sys.modules[__name__] = _module
