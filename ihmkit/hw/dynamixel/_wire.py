"""Wire-level constants of the two Dynamixel protocols, defined once.

Both the driver's protocol objects (:mod:`._protocol`) and the emulator
(:mod:`.emulator`) read these; nothing here does I/O.

Protocol 2.0 status packet (e-manual, "Protocol 2.0")::

    FF FF FD 00 | ID | LEN_L LEN_H | 0x55 | ERR | PARAM ... | CRC_L CRC_H
    0  1  2  3    4    5     6       7      8     9

``LEN`` counts the instruction byte, the error byte, the parameters and the CRC, so a
packet carries ``LEN - 4`` parameter bytes. Bit 7 of ``ERR`` is the hardware *alert*
(see Hardware Error Status, address 70); bits 0-6 hold an instruction error code.

Protocol 1.0 status packet (e-manual, "Protocol 1.0")::

    FF FF | ID | LEN | ERR | PARAM ... | CHECKSUM
    0  1    2    3     4     5

``LEN`` counts the error byte, the parameters and the checksum (``LEN - 2`` parameter
bytes). ``ERR`` is a bit field (:data:`~.control_table.P1_ERROR_BITS`): bit 4 is a
checksum error in *our* packet, the others are hardware conditions.
"""

from __future__ import annotations

from types import MappingProxyType

__all__: list[str] = []

BROADCAST_ID = 0xFE

# --- instructions (same codes on both protocols where both have them) ----------------
INST_PING = 0x01
INST_READ = 0x02
INST_WRITE = 0x03
INST_REBOOT = 0x08
INST_SYNC_READ = 0x82
INST_SYNC_WRITE = 0x83

# --- Protocol 2.0 ----------------------------------------------------------------------
P2_HEADER = b"\xff\xff\xfd\x00"
P2_STATUS_INSTRUCTION = 0x55
P2_ID = 4
P2_LENGTH_L = 5
P2_LENGTH_H = 6
P2_ERROR = 8
P2_PARAMS = 9
P2_LENGTH_OVERHEAD = 4  # instruction + error + 2 CRC bytes counted in LEN
P2_MIN_STATUS = 11  # header, id, length, instruction, error, CRC
P2_ALERT = 0x80
P2_ERROR_CODE_MASK = 0x7F
P2_ERR_RESULT_FAIL = 1
P2_ERR_INSTRUCTION = 2
P2_ERR_CRC = 3
P2_ERR_DATA_RANGE = 4
P2_ERR_DATA_LENGTH = 5
P2_ERR_DATA_LIMIT = 6
P2_ERR_ACCESS = 7
P2_ERROR_CODES = MappingProxyType(
    {
        P2_ERR_RESULT_FAIL: "result fail",
        P2_ERR_INSTRUCTION: "instruction error",
        P2_ERR_CRC: "CRC error",
        P2_ERR_DATA_RANGE: "data range error",
        P2_ERR_DATA_LENGTH: "data length error",
        P2_ERR_DATA_LIMIT: "data limit error",
        P2_ERR_ACCESS: "access error",
    }
)

# --- Protocol 1.0 ----------------------------------------------------------------------
P1_HEADER = b"\xff\xff"
P1_ID = 2
P1_LENGTH = 3
P1_ERROR = 4
P1_PARAMS = 5
P1_LENGTH_OVERHEAD = 2  # error + checksum counted in LEN
P1_MIN_STATUS = 6
P1_ERR_VOLTAGE = 0x01
P1_ERR_ANGLE = 0x02
P1_ERR_CHECKSUM = 0x10
P1_ERR_INSTRUCTION = 0x40
P1_ERROR_MASK = 0x7F
P1_HARDWARE_MASK = P1_ERROR_MASK & ~P1_ERR_CHECKSUM

# --- X series registers with special values --------------------------------------------
WATCHDOG_UNIT_S = 0.020
"""Bus Watchdog (address 98) unit, s."""
WATCHDOG_TRIPPED = 0xFF
"""Bus Watchdog register value once it has tripped (reads -1 signed)."""
X_POSITION_MODE_CODES = (3, 4, 5)
X_EXTENDED_POSITION_CODE = 4
X_CURRENT_BASED_POSITION_CODE = 5
X_VELOCITY_CODE = 1
SIGN_MAGNITUDE_BIT = 10
"""Sign bit of Protocol 1.0 speed and load registers."""
P1_SPEED_MAX = 1023
