"""Alias of :mod:`ihmkit.hw.board.emulator` (the board firmware on a pty), kept for old imports.

``import ihmkit.hw.board_emulator`` gives the very module object of
:mod:`ihmkit.hw.board.emulator`; new code imports that path.
"""

import sys

from ihmkit.hw.board import emulator as _emulator

sys.modules[__name__] = _emulator
