"""Operating modes and EEPROM writes of :class:`~ihmkit.hw.dynamixel.DynamixelBus`.

:class:`_Modes` switches a motor's operating mode (X series: the Operating Mode
register and the Bus Watchdog; Protocol 1.0: joint or wheel mode through the CW/CCW
angle limits) and writes EEPROM fields, each with the torque released for the change
and restored afterwards, every write confirmed by reading it back.

The mixin expects the bus's ``protocol``, ``safety_retries``, ``_modes``, ``_torque``
and ``_watchdog_units`` attributes, and its ``_motor``, ``_read``, ``_write`` and
``_checked_value`` methods.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from ihmkit.errors import ConfigurationError, ServoHardwareError
from ihmkit.hw._dxl_config import _check_mode
from ihmkit.hw.control_table import X_OPERATING_MODES, MotorConfig
from ihmkit.hw.interfaces import OperatingMode

_WATCHDOG_MODES = (OperatingMode.VELOCITY, OperatingMode.CURRENT, OperatingMode.PWM)
_P1_MODES = (OperatingMode.POSITION, OperatingMode.CURRENT_BASED_POSITION, OperatingMode.VELOCITY)
_POSITION_MODES = (
    OperatingMode.POSITION,
    OperatingMode.EXTENDED_POSITION,
    OperatingMode.CURRENT_BASED_POSITION,
)


class _Modes:
    """Modes and EEPROM writes mixed into :class:`~ihmkit.hw.dynamixel.DynamixelBus`."""

    def mode(self, name: str) -> OperatingMode:
        """The operating mode this bus last set on motor ``name``."""
        m = self._motor(name)
        if m.name not in self._modes:
            raise ConfigurationError(
                f"motor {name!r} has no mode set (not connected, or its last mode change failed)"
            )
        return self._modes[m.name]

    def set_operating_mode(self, name: str, mode: OperatingMode, *, force: bool = False) -> None:
        """Set a motor's mode (torque off while the EEPROM changes, then restored).

        The X series Bus Watchdog is armed in velocity, current and PWM modes (so a dead
        host stops the motor) and disarmed in the position modes. On Protocol 1.0 the
        position modes are joint mode with CW/CCW limits from ``position_limits`` and
        velocity is wheel mode.

        Changing into a position mode writes goal position = present position before
        the torque comes back on, so the servo holds where it is instead of moving to
        an old goal; if that write fails the torque stays off.
        """
        m = self._motor(name)
        mode = _check_mode("mode", mode)
        if not force and self._modes.get(m.name) is mode:
            return
        try:
            if self.protocol == 2.0:
                self._set_mode_x(m, mode)
            else:
                self._set_mode_p1(m, mode)
        except BaseException:
            self._modes.pop(m.name, None)  # half changed: its mode is unknown now
            raise
        self._modes[m.name] = mode

    def _set_mode_x(self, m: MotorConfig, mode: OperatingMode) -> None:
        code = X_OPERATING_MODES[mode]
        # Disarmed first: this also clears a tripped watchdog, which refuses goal writes.
        self._write(m, "bus_watchdog", 0)
        if self._read(m, "operating_mode", allow_alert=True) != code:
            with self._torque_released(m, settle_goal=mode in _POSITION_MODES):
                self._write_confirmed(m, "operating_mode", code)
        if mode in _WATCHDOG_MODES:
            self._write(m, "bus_watchdog", self._watchdog_units)

    def _set_mode_p1(self, m: MotorConfig, mode: OperatingMode) -> None:
        if mode not in _P1_MODES:
            raise ConfigurationError(
                f"motor {m.name!r}: Protocol 1.0 servos have no {mode.value} mode"
            )
        if mode is OperatingMode.VELOCITY:
            cw = ccw = 0
        else:
            a, b = (m.joint_to_ticks(v) for v in m.position_limits)
            cw, ccw = min(a, b), max(a, b)
        changes = {
            field: value
            for field, value in (("cw_angle_limit", cw), ("ccw_angle_limit", ccw))
            if self._read(m, field, allow_alert=True) != value
        }
        if changes:
            joint = mode is not OperatingMode.VELOCITY
            with self._torque_released(m, settle_goal=joint, goal_within=(cw, ccw)):
                for field, value in changes.items():
                    self._write_confirmed(m, field, value)

    def write_eeprom(self, name: str, field: str, value: int) -> None:
        """Write an EEPROM field with torque off, confirm it by reading back, then
        restore the torque.

        The value is range-checked before anything is sent. The torque is restored
        (when it was on) also when the write or its read-back fails; only an interrupt
        (``KeyboardInterrupt``) leaves it off.

        Raises
        ------
        ConfigurationError
            ``field`` is not in EEPROM, or ``value`` is not an int in its range.
        ServoHardwareError
            The value read back differs from the one written.
        """
        m = self._motor(name)
        fld = m.spec.field(field)
        if fld.address >= m.spec.eeprom_end:
            raise ConfigurationError(f"{field} is not an EEPROM field of the {m.model}")
        value = self._checked_value(m, field, value)
        with self._torque_released(m):
            self._write_confirmed(m, field, value)

    def _write_confirmed(self, m: MotorConfig, field: str, value: int) -> None:
        """Write one field, then read it back; raise ServoHardwareError on a mismatch."""
        self._write(m, field, value)
        back = self._read(m, field, allow_alert=True)
        if back != value:
            raise ServoHardwareError(
                f"EEPROM write of {field} on motor {m.name!r} (id {m.id}) not confirmed: "
                f"wrote {value}, read back {back}",
                ids=(m.id,),
            )

    @contextlib.contextmanager
    def _torque_released(
        self,
        m: MotorConfig,
        *,
        settle_goal: bool = False,
        goal_within: tuple[int, int] | None = None,
    ) -> Iterator[None]:
        """Torque off for the ``with`` block, then back to what it was.

        The torque is restored after the block also when it raised an
        :class:`Exception` (an interrupt leaves it off). With ``settle_goal``, goal
        position = present position (clipped to ``goal_within`` ticks) is written
        first; if that fails the torque stays off. The torque cache follows every step.
        """
        torque = bool(self._read(m, "torque_enable", allow_alert=True))
        self._torque[m.name] = torque
        if torque:
            self._write(m, "torque_enable", 0, tries=self.safety_retries)
            self._torque[m.name] = False
        try:
            yield
        except Exception as err:
            try:
                self._restore_torque(m, torque, settle_goal, goal_within)
            except Exception as again:  # noqa: BLE001 - the first error is the one to raise
                err.add_note(f"motor {m.name!r}: torque left off ({again})")
            raise
        self._restore_torque(m, torque, settle_goal, goal_within)

    def _restore_torque(
        self,
        m: MotorConfig,
        torque: bool,
        settle_goal: bool,
        goal_within: tuple[int, int] | None,
    ) -> None:
        if settle_goal:
            goal = self._read(m, "present_position", allow_alert=True)
            if goal_within is not None:
                goal = min(max(goal, goal_within[0]), goal_within[1])
            self._write(m, "goal_position", goal)
        if torque:
            self._write(m, "torque_enable", 1, allow_alert=False)
            self._torque[m.name] = True
