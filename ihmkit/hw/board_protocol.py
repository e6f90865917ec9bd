"""Alias of :mod:`ihmkit.hw.board.protocol` (the board's line protocol), kept for old imports.

``import ihmkit.hw.board_protocol`` gives the very module object of
:mod:`ihmkit.hw.board.protocol`; new code imports that path.
"""

import sys

from ihmkit.hw.board import protocol as _protocol

sys.modules[__name__] = _protocol
