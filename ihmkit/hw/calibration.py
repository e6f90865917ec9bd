"""Deprecated alias of :mod:`ihmkit.hw.dynamixel.calibration`; removed in the next release.

The module moved into its device's package (the servo calibration files).
``import ihmkit.hw.calibration`` and ``from ihmkit.hw.calibration import ...`` keep
working for one release and warn (``DeprecationWarning``) naming the new path. This
module *is* the new one (the same object in ``sys.modules``), so every name, private
ones included, is the same. New code imports :mod:`ihmkit.hw.dynamixel.calibration`.
"""

import sys
import warnings

from ihmkit.hw.dynamixel import calibration as _module

# Warned when this module is first imported (Python caches it); stacklevel 2 names the
# importing line, as the warnings module skips the import machinery's frames.
warnings.warn(
    "ihmkit.hw.calibration is deprecated and will be removed in the next release; "
    "import ihmkit.hw.dynamixel.calibration",
    DeprecationWarning,
    stacklevel=2,
)
sys.modules[__name__] = _module
