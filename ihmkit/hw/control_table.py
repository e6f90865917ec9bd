"""Alias of :mod:`ihmkit.hw.dynamixel.control_table` (the Dynamixel control tables and MotorConfig).

Kept so that ``import ihmkit.hw.control_table`` and ``from ihmkit.hw.control_table import ...`` keep
working; new code imports :mod:`ihmkit.hw.dynamixel.control_table`. This module *is* that
module (the same object in ``sys.modules``), so every name, private ones included,
is the same.
"""

import sys

from ihmkit.hw.dynamixel import control_table as _module

sys.modules[__name__] = _module
