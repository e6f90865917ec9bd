"""Alias of :mod:`ihmkit.hw.dynamixel.emulator` (the Dynamixel servo emulator (DxlEmulator)).

Kept so that ``import ihmkit.hw.dxl_emulator`` and ``from ihmkit.hw.dxl_emulator import ...`` keep
working; new code imports :mod:`ihmkit.hw.dynamixel.emulator`. This module *is* that
module (the same object in ``sys.modules``), so every name, private ones included,
is the same.
"""

import sys

from ihmkit.hw.dynamixel import emulator as _module

sys.modules[__name__] = _module
