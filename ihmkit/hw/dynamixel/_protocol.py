"""What differs between Dynamixel Protocol 2.0 and 1.0, one object per version.

:class:`Protocol2` (X series) and :class:`Protocol1` (MX / RX series) answer every
question whose answer depends on the protocol: the status packet layout
(:mod:`._wire` names the offsets), which error bits are instruction errors and which
are hardware alerts, how a model number is pinged, how several motors are read (sync
read or one by one), how velocities are encoded, how an operating mode is set, and
whether the servo has a reboot instruction, a Bus Watchdog and current control. They
act on a :class:`~._registers.Registers` handed in; they hold no state of their own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ihmkit.errors import (
    ChecksumError,
    ConfigurationError,
    ServoHardwareError,
)
from ihmkit.hw.dynamixel import _wire
from ihmkit.hw.dynamixel._port import _COMM_SUCCESS, _check_protocol, _comm_failure, _Failure
from ihmkit.hw.dynamixel.control_table import (
    P1_ERROR_BITS,
    X_HARDWARE_ERROR_BITS,
    X_OPERATING_MODES,
    MotorConfig,
    decode_sign_magnitude,
    encode_sign_magnitude,
)
from ihmkit.hw.interfaces import OperatingMode

if TYPE_CHECKING:
    from ihmkit.hw.dynamixel._registers import Registers

__all__ = ["Protocol1", "Protocol2", "protocol_for", "POSITION_MODES", "WATCHDOG_MODES"]

WATCHDOG_MODES = (OperatingMode.VELOCITY, OperatingMode.CURRENT, OperatingMode.PWM)
POSITION_MODES = (
    OperatingMode.POSITION,
    OperatingMode.EXTENDED_POSITION,
    OperatingMode.CURRENT_BASED_POSITION,
)


class _Status:
    """Offsets of one protocol's status packet (names from :mod:`._wire`)."""

    __slots__ = ("min_length", "id", "error", "params", "overhead")

    def __init__(self, min_length: int, id_: int, error: int, params: int, overhead: int):
        self.min_length = min_length
        self.id = id_
        self.error = error
        self.params = params
        self.overhead = overhead


class Protocol2:
    """Dynamixel Protocol 2.0 (X series): CRC-16 packets, sync read, reboot, watchdog."""

    version = 2.0
    # fields are read up to the error byte; the SDK has checked the CRC already
    status = _Status(
        _wire.P2_PARAMS, _wire.P2_ID, _wire.P2_ERROR, _wire.P2_PARAMS, _wire.P2_LENGTH_OVERHEAD
    )
    error_bit_names: Mapping[int, str] = X_HARDWARE_ERROR_BITS
    default_mode = OperatingMode.CURRENT_BASED_POSITION
    modes = tuple(X_OPERATING_MODES)
    has_current_control = True
    has_reboot = True
    has_watchdog = True
    has_sync_read = True
    velocity_field = "goal_velocity"
    present_velocity_field = "present_velocity"
    profile_velocity_field = "profile_velocity"
    reboot_hint = "; call reboot(name)"

    # --- status packets ---------------------------------------------------------------
    @staticmethod
    def status_fields(rx: Any) -> tuple[int, int, int]:
        """``(id, parameter count, error byte)`` of a status packet."""
        length = rx[_wire.P2_LENGTH_L] | (rx[_wire.P2_LENGTH_H] << 8)
        return rx[_wire.P2_ID], length - _wire.P2_LENGTH_OVERHEAD, rx[_wire.P2_ERROR]

    @staticmethod
    def check_error_byte(error: int, dxl_id: int) -> None:
        """Raise for an instruction error; a hardware alert is the caller's business."""
        code = error & _wire.P2_ERROR_CODE_MASK
        if code == _wire.P2_ERR_CRC:
            raise _Failure(ChecksumError, "servo reports a CRC error in our packet", (dxl_id,))
        if code:
            name = _wire.P2_ERROR_CODES.get(code, f"error {code}")
            raise _Failure(
                ServoHardwareError,
                f"servo refused the instruction: {name}",
                (dxl_id,),
                retry=False,
                code=code,
            )

    @staticmethod
    def alert(error: int) -> bool:
        return bool(error & _wire.P2_ALERT)

    # --- transactions -----------------------------------------------------------------
    def ping(self, regs: Registers, m: MotorConfig) -> int:
        def op() -> int:
            model, result, _ = regs.packets.ping(regs.transport.port, m.id)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, (m.id,))
            return int(model)

        return regs.transport.run("ping", (m.id,), op, regs.transport.tries)

    def read_many(self, regs: Registers, motors: Sequence[MotorConfig], field: str) -> dict:
        if len(motors) == 1:
            return {motors[0].id: regs.read(motors[0], field)}
        return regs.sync_read(motors, field)

    def hardware_bits(self, regs: Registers, m: MotorConfig) -> int:
        return regs.read(m, "hardware_error_status", allow_alert=True)

    @staticmethod
    def decode_velocity(raw: int) -> int:
        return raw

    @staticmethod
    def encode_velocity(units: int) -> int:
        return units

    def set_mode(self, regs: Registers, m: MotorConfig, mode: OperatingMode, watchdog: int):
        """Operating Mode register and Bus Watchdog (torque released for the change).

        Entering current-based position mode writes Goal Current = the motor's
        ``current_limit`` before the torque comes back, so the position loop is bounded
        by a stated current and never by a goal left from current mode (a negative one
        would be meaningless: the e-manual gives Goal Current as the *limit* in that
        mode).
        """
        code = X_OPERATING_MODES[mode]
        # Disarmed first: this also clears a tripped watchdog, which refuses goal writes.
        regs.write(m, "bus_watchdog", 0)
        if regs.read(m, "operating_mode", allow_alert=True) != code:
            with regs.torque_released(m, settle_goal=mode in POSITION_MODES):
                regs.write_confirmed(m, "operating_mode", code)
                if mode is OperatingMode.CURRENT_BASED_POSITION:
                    regs.write(m, "goal_current", regs.current_units(m, m.current_limit))
        elif mode is OperatingMode.CURRENT_BASED_POSITION:
            regs.write(m, "goal_current", regs.current_units(m, m.current_limit))
        if mode in WATCHDOG_MODES:
            regs.write(m, "bus_watchdog", watchdog)

    def reboot(self, regs: Registers, m: MotorConfig) -> None:
        def op() -> None:
            result, _ = regs.packets.reboot(regs.transport.port, m.id)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, (m.id,))

        regs.transport.run("reboot", (m.id,), op, regs.transport.safety_tries)


class Protocol1:
    """Dynamixel Protocol 1.0 (MX / RX series): checksum packets, joint and wheel mode."""

    version = 1.0
    status = _Status(
        _wire.P1_MIN_STATUS, _wire.P1_ID, _wire.P1_ERROR, _wire.P1_PARAMS, _wire.P1_LENGTH_OVERHEAD
    )
    error_bit_names: Mapping[int, str] = P1_ERROR_BITS
    default_mode = OperatingMode.POSITION
    has_current_control = False
    has_reboot = False
    has_watchdog = False
    has_sync_read = False
    velocity_field = "moving_speed"
    present_velocity_field = "present_speed"
    profile_velocity_field = "moving_speed"
    reboot_hint = "; remove the cause"
    modes = (
        OperatingMode.POSITION,
        OperatingMode.CURRENT_BASED_POSITION,
        OperatingMode.VELOCITY,
    )

    @staticmethod
    def status_fields(rx: Any) -> tuple[int, int, int]:
        return rx[_wire.P1_ID], rx[_wire.P1_LENGTH] - _wire.P1_LENGTH_OVERHEAD, rx[_wire.P1_ERROR]

    @staticmethod
    def check_error_byte(error: int, dxl_id: int) -> None:
        if error & _wire.P1_ERR_CHECKSUM:
            raise _Failure(ChecksumError, "servo reports a checksum error in our packet", (dxl_id,))

    @staticmethod
    def alert(error: int) -> bool:
        return bool(error & _wire.P1_HARDWARE_MASK)

    def ping(self, regs: Registers, m: MotorConfig) -> int:
        # Protocol 1.0's ping carries no model number: read the Model Number register.
        fld = m.spec.field("model_number")
        data, _ = regs.transport.run(
            "ping",
            (m.id,),
            lambda: regs.read_raw(m, fld.address, fld.size),
            regs.transport.tries,
        )
        return int.from_bytes(data, "little")

    def read_many(self, regs: Registers, motors: Sequence[MotorConfig], field: str) -> dict:
        return {m.id: regs.read(m, field) for m in motors}

    def hardware_bits(self, regs: Registers, m: MotorConfig) -> int:
        # No hardware error register: the error byte of any status packet carries it.
        fld = m.spec.field("present_temperature")
        _, error = regs.transport.run(
            "reading the error byte",
            (m.id,),
            lambda: regs.read_raw(m, fld.address, fld.size),
            regs.transport.tries,
        )
        return error & _wire.P1_HARDWARE_MASK

    @staticmethod
    def decode_velocity(raw: int) -> int:
        return decode_sign_magnitude(raw, _wire.SIGN_MAGNITUDE_BIT)

    @staticmethod
    def encode_velocity(units: int) -> int:
        limit = _wire.P1_SPEED_MAX
        return encode_sign_magnitude(max(-limit, min(limit, units)), _wire.SIGN_MAGNITUDE_BIT)

    def set_mode(self, regs: Registers, m: MotorConfig, mode: OperatingMode, watchdog: int):
        """Joint mode (CW/CCW angle limits from ``position_limits``) or wheel mode (both 0)."""
        if mode not in self.modes:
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
            if regs.read(m, field, allow_alert=True) != value
        }
        if changes:
            joint = mode is not OperatingMode.VELOCITY
            with regs.torque_released(m, settle_goal=joint, goal_within=(cw, ccw)):
                for field, value in changes.items():
                    regs.write_confirmed(m, field, value)

    def reboot(self, regs: Registers, m: MotorConfig) -> None:
        raise ConfigurationError(
            "Protocol 1.0 servos have no reboot instruction; "
            "remove the cause of the error or power-cycle"
        )


Protocol = Protocol1 | Protocol2


def protocol_for(version: float) -> Protocol:
    """The protocol object of ``version`` (1.0 or 2.0), else ConfigurationError."""
    return Protocol2() if _check_protocol(version) == 2.0 else Protocol1()
