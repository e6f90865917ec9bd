"""The servo model behind :class:`~ihmkit.hw.dynamixel.emulator.DxlEmulator`.

:class:`EmulatedServo` keeps a control table in memory (layouts from
:mod:`ihmkit.hw.dynamixel.control_table`) and moves toward its goal at most at its speed limit
in the time of an injected clock; :class:`ManualClock` is a simulated clock for
deterministic runs. No I/O here: the emulator module speaks the wire protocols.
"""

from __future__ import annotations

import threading
import warnings

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import _wire
from ihmkit.hw.dynamixel.control_table import ModelSpec, to_signed, to_unsigned

__all__ = ["EmulatedServo", "ManualClock"]


class ManualClock:
    """Deprecated: use :class:`ihmkit.sim.SimClock`, the one simulated clock.

    Kept for one release so that code written against the emulator keeps running; it
    warns on construction. Call :meth:`advance` to move time.

    Parameters
    ----------
    start : float
        Initial time, s.
    """

    def __init__(self, start: float = 0.0) -> None:
        warnings.warn(
            "ihmkit.hw.dynamixel.emulator.ManualClock is deprecated; use ihmkit.sim.SimClock",
            DeprecationWarning,
            stacklevel=2,
        )
        self._now = float(start)
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self._now

    def advance(self, dt: float) -> None:
        """Move time forward by ``dt`` seconds."""
        if dt < 0:
            raise ConfigurationError(f"time cannot go backwards (dt={dt})")
        with self._lock:
            self._now += dt


class EmulatedServo:
    """One emulated servo: a control table in memory plus a motion model.

    Not thread-safe by itself; :class:`DxlEmulator` serialises access.

    Parameters
    ----------
    dxl_id : int
        Servo ID.
    spec : ModelSpec
        Model (from :mod:`ihmkit.hw.dynamixel.control_table`).
    now : float
        Clock time at power-on, s.
    position_ticks : int, optional
        Initial position; the centre tick by default.
    """

    def __init__(
        self, dxl_id: int, spec: ModelSpec, now: float, position_ticks: int | None = None
    ) -> None:
        self.id = dxl_id
        self.spec = spec
        self.table = bytearray(spec.table_size)
        self.pos = float(spec.center_ticks if position_ticks is None else position_ticks)
        self.vel_rad_s = 0.0
        self.p1_error = 0
        self.last_comm = now
        self.t = now
        self._power_on_defaults()

    # --- registers -----------------------------------------------------------------
    def get(self, name: str) -> int:
        """Value of a field (sign-decoded where the field is signed)."""
        fld = self.spec.field(name)
        raw = int.from_bytes(self.table[fld.address : fld.address + fld.size], "little")
        return to_signed(raw, fld.size) if fld.signed else raw

    def set(self, name: str, value: int) -> None:
        """Set a field directly (no access checks)."""
        fld = self.spec.field(name)
        raw = to_unsigned(int(value), fld.size) if value < 0 else int(value)
        self.table[fld.address : fld.address + fld.size] = raw.to_bytes(fld.size, "little")

    def _power_on_defaults(self) -> None:
        spec = self.spec
        eeprom = bytes(self.table[: spec.eeprom_end])
        self.table[:] = bytes(spec.table_size)
        if any(eeprom):
            self.table[: spec.eeprom_end] = eeprom
        else:
            self.set("model_number", spec.model_number)
            self.set("id", self.id)
            self.set("return_delay_time", 250)  # 500 us, the factory default of both
            if spec.protocol == 2.0:
                self.set("firmware_version", 48)
                self.set("baud_rate", 1)
                self.set("operating_mode", 3)
                self.set("current_limit", spec.max_current_units)
                self.set("velocity_limit", round(spec.max_velocity / spec.velocity_unit))
                self.set("max_position_limit", spec.max_ticks)
                self.set("min_position_limit", 0)
            else:
                self.set("firmware_version", 30)
                self.set("baud_rate", 34)
                self.set("cw_angle_limit", 0)
                self.set("ccw_angle_limit", spec.max_ticks)
                self.set("max_torque", 1023)
                self.set("alarm_shutdown", 0x24)
        self.set("goal_position", round(self.pos))
        if spec.protocol == 2.0:
            self.set("present_input_voltage", 120)
        else:
            self.set("torque_limit", self.get("max_torque"))
            self.set("present_voltage", 120)
        self.set("present_temperature", 30)
        self._publish()

    # --- motion --------------------------------------------------------------------
    def _speed_limit_rad_s(self) -> float:
        spec = self.spec
        if spec.protocol == 2.0:
            profile = self.get("profile_velocity")
            limit = self.get("velocity_limit")
            units = profile if 0 < profile <= limit or limit == 0 else limit
            return units * spec.velocity_unit if units > 0 else spec.max_velocity
        units = self.get("moving_speed") & 0x3FF
        return units * spec.velocity_unit if units > 0 else spec.max_velocity

    def _mode(self) -> str:
        if self.spec.protocol == 2.0:
            mode = self.get("operating_mode")
            if mode in _wire.X_POSITION_MODE_CODES:
                return "position"
            if mode == _wire.X_VELOCITY_CODE:
                return "velocity"
            return "current"
        wheel = self.get("cw_angle_limit") == 0 and self.get("ccw_angle_limit") == 0
        return "velocity" if wheel else "position"

    def _watchdog_armed_until(self) -> float | None:
        if self.spec.protocol != 2.0 or self._mode() == "position":
            return None
        value = self.table[self.spec.field("bus_watchdog").address]
        if value == 0 or value == _wire.WATCHDOG_TRIPPED or not self.get("torque_enable"):
            return None
        return self.last_comm + value * _wire.WATCHDOG_UNIT_S

    def advance(self, now: float) -> None:
        """Move the servo from its last update to clock time ``now``."""
        deadline = self._watchdog_armed_until()
        if deadline is not None and self.t < deadline <= now:
            self._integrate(deadline)
            self.table[self.spec.field("bus_watchdog").address] = _wire.WATCHDOG_TRIPPED
            self.set("goal_velocity", 0)
            self.set("goal_current", 0)
        self._integrate(now)

    def _integrate(self, now: float) -> None:
        dt = now - self.t
        if dt <= 0.0:
            return
        self.t = now
        spec = self.spec
        vel = 0.0
        if self.get("torque_enable"):
            mode = self._mode()
            vmax = self._speed_limit_rad_s()
            if mode == "position":
                step_max = vmax / spec.rad_per_tick * dt
                error = self.get("goal_position") - self.pos
                step = max(-step_max, min(step_max, error))
                self.pos += step
                arrived = abs(error) <= step_max
                vel = 0.0 if arrived else step * spec.rad_per_tick / dt
            elif mode == "velocity":
                if spec.protocol == 2.0:
                    goal = self.get("goal_velocity") * spec.velocity_unit
                else:
                    raw = self.get("moving_speed")
                    goal = (-1 if raw & 0x400 else 1) * (raw & 0x3FF) * spec.velocity_unit
                vel = max(-vmax, min(vmax, goal))
                self.pos += vel / spec.rad_per_tick * dt
            else:
                limit = max(1, self.get("current_limit"))
                vel = vmax * max(-1.0, min(1.0, self.get("goal_current") / limit))
                self.pos += vel / spec.rad_per_tick * dt
            if not (
                spec.protocol == 2.0
                and self.get("operating_mode") == _wire.X_EXTENDED_POSITION_CODE
            ):
                self.pos = max(0.0, min(float(spec.max_ticks), self.pos))
        self.vel_rad_s = vel
        self._publish()

    def _publish(self) -> None:
        spec = self.spec
        moving = abs(self.vel_rad_s) > 1e-9
        self.set("present_position", round(self.pos))
        self.set("moving", int(moving))
        units = round(self.vel_rad_s / spec.velocity_unit)
        if spec.protocol == 2.0:
            self.set("present_velocity", units)
            current = self.get("goal_current") if self._mode() == "current" else 0
            if self.get("operating_mode") == _wire.X_CURRENT_BASED_POSITION_CODE and moving:
                current = self.get("goal_current") // 4
            self.set("present_current", current if self.get("torque_enable") else 0)
        else:
            units = max(-1023, min(1023, units))
            self.set("present_speed", (-units | 0x400) if units < 0 else units)

    # --- instructions --------------------------------------------------------------
    def hardware_error(self) -> int:
        """Current hardware error bits (Hardware Error Status on 2.0, error byte on 1.0)."""
        if self.spec.protocol == 2.0:
            return self.get("hardware_error_status")
        return self.p1_error

    def status_error(self, code: int = 0) -> int:
        """Error byte of a status packet answering an instruction that produced ``code``."""
        if self.spec.protocol == 2.0:
            return code | (_wire.P2_ALERT if self.get("hardware_error_status") else 0)
        return code | self.p1_error

    def read(self, address: int, length: int) -> bytes | None:
        """Bytes of the table, or None when the range is outside it."""
        if address < 0 or length <= 0 or address + length > len(self.table):
            return None
        return bytes(self.table[address : address + length])

    def write(self, address: int, data: bytes) -> int:
        """Write ``data`` at ``address``; return the instruction's error code (0 = ok)."""
        spec = self.spec
        end = address + len(data)
        if address < 0 or end > len(self.table) or not data:
            return _wire.P2_ERR_ACCESS if spec.protocol == 2.0 else _wire.P1_ERR_INSTRUCTION
        torque_addr = spec.field("torque_enable").address
        torque_on = bool(self.table[torque_addr])
        if spec.protocol == 2.0 and torque_on and address < spec.eeprom_end:
            return _wire.P2_ERR_ACCESS
        goal = spec.field("goal_position")
        new = bytearray(self.table)
        new[address:end] = data
        if address < goal.address + goal.size and end > goal.address:
            value = int.from_bytes(new[goal.address : goal.address + goal.size], "little")
            value = to_signed(value, goal.size) if goal.signed else value
            if spec.protocol == 2.0:
                lo, hi = self.get("min_position_limit"), self.get("max_position_limit")
                if (
                    self.get("operating_mode") != _wire.X_EXTENDED_POSITION_CODE
                    and not lo <= value <= hi
                ):
                    return _wire.P2_ERR_DATA_LIMIT
            else:
                lo, hi = self.get("cw_angle_limit"), self.get("ccw_angle_limit")
                if (lo or hi) and not lo <= value <= hi:
                    return _wire.P1_ERR_ANGLE
        if spec.protocol == 2.0:
            wd = spec.field("bus_watchdog").address
            tripped = self.table[wd] == _wire.WATCHDOG_TRIPPED and not (address <= wd < end)
            touches_goal = address < 108 and end > 102
            if tripped and touches_goal:
                return _wire.P2_ERR_DATA_LIMIT
        if self.hardware_error() and new[torque_addr] and not torque_on:
            new[torque_addr] = 0  # a shut-down servo refuses torque until rebooted
        self.table[:] = new
        if new[torque_addr] and not torque_on:
            self.set("goal_position", round(self.pos))
        self._publish()
        return 0

    def reboot(self, now: float) -> None:
        """Reboot: clear errors, torque off, RAM back to power-on values (EEPROM kept)."""
        self.p1_error = 0
        self.vel_rad_s = 0.0
        self.t = now
        self.last_comm = now
        self._power_on_defaults()

    def shut_down(self, bits: int) -> None:
        """Raise hardware error ``bits`` and drop torque, as the servo's alarm does."""
        if self.spec.protocol == 2.0:
            self.set("hardware_error_status", bits)
        else:
            self.p1_error = bits & _wire.P1_ERROR_MASK
        self.table[self.spec.field("torque_enable").address] = 0
        self.vel_rad_s = 0.0
        self._publish()
