"""The operating mode of each motor, as this bus last set it, and how it is changed.

:class:`Modes` keeps the mode cache that goal writes consult (goal velocities need
``VELOCITY``, a negative goal current needs ``CURRENT``) and switches modes through the
protocol object, forgetting a motor's mode when a change fails half way (so that a
motor half in joint mode is never sent a velocity of 0, which Protocol 1.0 reads as
full speed). EEPROM writes go here too: they share the torque release of a mode change.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel._options import _check_enum
from ihmkit.hw.dynamixel._protocol import Protocol
from ihmkit.hw.dynamixel._registers import Registers
from ihmkit.hw.dynamixel.control_table import MotorConfig
from ihmkit.hw.interfaces import OperatingMode

__all__ = ["Modes"]


class Modes:
    """Mode cache and mode switching of the motors of one bus."""

    def __init__(self, registers: Registers, protocol: Protocol) -> None:
        self._regs = registers
        self._protocol = protocol
        self._modes: dict[str, OperatingMode] = {}
        self.current: Mapping[str, OperatingMode] = MappingProxyType(self._modes)
        """Read-only view of the cache (motor name -> mode)."""

    def of(self, m: MotorConfig) -> OperatingMode:
        """The mode last set on ``m``, or ConfigurationError when it is unknown."""
        if m.name not in self._modes:
            raise ConfigurationError(
                f"motor {m.name!r} has no mode set (not connected, or its last mode change failed)"
            )
        return self._modes[m.name]

    def set(self, m: MotorConfig, mode: OperatingMode, *, watchdog: int, force: bool) -> None:
        """Switch ``m`` to ``mode`` (a no-op when the cache says it is there already)."""
        mode = _check_enum(mode, OperatingMode, "mode")
        if not force and self._modes.get(m.name) is mode:
            return
        try:
            self._protocol.set_mode(self._regs, m, mode, watchdog)
        except BaseException:
            self._modes.pop(m.name, None)  # half changed: its mode is unknown now
            raise
        self._modes[m.name] = mode

    def forget(self, name: str) -> OperatingMode | None:
        """Drop the cached mode of motor ``name``; return what it was."""
        return self._modes.pop(name, None)

    def forget_all(self) -> dict[str, OperatingMode]:
        """Drop every cached mode (a reconnect); return what they were."""
        modes = dict(self._modes)
        self._modes.clear()
        return modes

    def write_eeprom(self, m: MotorConfig, field: str, value: int) -> None:
        """Range-check, write with torque off, confirm by reading back, restore torque."""
        fld = m.spec.field(field)
        if fld.address >= m.spec.eeprom_end:
            raise ConfigurationError(f"{field} is not an EEPROM field of the {m.model}")
        value = self._regs.checked_value(m, field, value)
        with self._regs.torque_released(m):
            self._regs.write_confirmed(m, field, value)
