"""Deprecated alias of :mod:`ihmkit.hw.board.emulator`; removed in the next release.

The module moved into its device's package (the board firmware on a pty).
``import ihmkit.hw.board_emulator`` and ``from ihmkit.hw.board_emulator import ...`` keep
working for one release and warn (``DeprecationWarning``) naming the new path. This
module *is* the new one (the same object in ``sys.modules``), so every name, private
ones included, is the same. New code imports :mod:`ihmkit.hw.board.emulator`.
"""

import sys
import warnings

from ihmkit.hw.board import emulator as _module

# Warned when this module is first imported (Python caches it); stacklevel 2 names the
# importing line, as the warnings module skips the import machinery's frames.
warnings.warn(
    "ihmkit.hw.board_emulator is deprecated and will be removed in the next release; "
    "import ihmkit.hw.board.emulator",
    DeprecationWarning,
    stacklevel=2,
)
sys.modules[__name__] = _module
