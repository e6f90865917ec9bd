"""Control-table reads and writes in raw register values, over a transport and a protocol.

:class:`Registers` sends each read or write with the SDK through a
:class:`~._transport.Transport` (which owns the tries), checks every status packet
(result, id, data length, error byte) with the offsets of its
:class:`~._protocol.Protocol1` / :class:`~._protocol.Protocol2`, range-checks every
value before it is sent, and keeps the torque state this bus last set or read. The
public layer (:mod:`._bus`) converts to SI units.
"""

from __future__ import annotations

import contextlib
import inspect
import operator
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from ihmkit._optional import require
from ihmkit.errors import (
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    PacketError,
    ServoHardwareError,
)
from ihmkit.hw.dynamixel._port import _COMM_SUCCESS, _comm_failure, _Failure
from ihmkit.hw.dynamixel._protocol import Protocol
from ihmkit.hw.dynamixel._transport import Transport
from ihmkit.hw.dynamixel.control_table import (
    MotorConfig,
    amps_to_current,
    decode_error_bits,
    to_signed,
    to_unsigned,
)

__all__ = ["Registers"]


def _takes(fn: Any, parameter: str) -> bool:
    """Whether callable ``fn`` has a parameter called ``parameter``."""
    try:
        return parameter in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


class Registers:
    """Raw control-table access to the motors of one bus.

    Parameters
    ----------
    transport : Transport
        Runs each transaction with bounded tries.
    protocol : Protocol1 or Protocol2
        Status layout, error bits and the reads that differ by version.
    packets : dynamixel_sdk packet handler
        Builds and parses the packets.
    motors : Sequence[MotorConfig]
        The motors (for the alert messages and the torque cache).
    """

    def __init__(
        self,
        transport: Transport,
        protocol: Protocol,
        packets: Any,
        motors: Sequence[MotorConfig],
    ) -> None:
        self.transport = transport
        self.protocol = protocol
        self.packets = packets
        self.by_id: dict[int, MotorConfig] = {m.id: m for m in motors}
        self.torque: dict[str, bool] = {}
        # dynamixel-sdk 3.8+ added a fast_option argument to the Protocol 2.0 rxPacket
        # and syncReadTx; older releases (3.7.x) take one argument fewer.
        self._fast_option = _takes(getattr(packets, "rxPacket", None), "fast_option")

    # --- status packets ---------------------------------------------------------------
    def check_status(
        self, rx: Any, result: int, dxl_id: int, nbytes: int | None, group: Sequence[int] = ()
    ) -> tuple[bytes, int]:
        """Validate one status packet; return ``(data, error byte)``."""
        if result != _COMM_SUCCESS:
            raise _comm_failure(result, (dxl_id,))
        layout = self.protocol.status
        if rx is None or len(rx) < layout.min_length:
            raise _Failure(PacketError, "status packet too short", (dxl_id,))
        got_id, nparams, error = self.protocol.status_fields(rx)
        if got_id != dxl_id and got_id in group:
            raise _Failure(
                CommTimeoutError, f"no status packet (id {got_id} answered in its place)", (dxl_id,)
            )
        if got_id != dxl_id:
            raise _Failure(
                PacketError, f"status packet from id {got_id}, expected {dxl_id}", (dxl_id,)
            )
        if nbytes is not None and nparams != nbytes:
            raise _Failure(
                PacketError,
                f"status packet carries {nparams} data byte(s), expected {nbytes}",
                (dxl_id,),
            )
        start = layout.params
        data = bytes(rx[start : start + max(nparams, 0)])
        if len(data) != max(nparams, 0):
            raise _Failure(PacketError, "status packet shorter than its length field", (dxl_id,))
        self.protocol.check_error_byte(error, dxl_id)
        return data, error

    def _rx_packet(self) -> tuple[Any, int]:
        """One status packet off the wire (the SDK's rxPacket, any SDK version)."""
        if self._fast_option:
            return self.packets.rxPacket(self.transport.port, False)
        return self.packets.rxPacket(self.transport.port)

    # --- values -----------------------------------------------------------------------
    @staticmethod
    def checked_value(m: MotorConfig, field: str, value: Any) -> int:
        """``value`` as an int in the range of ``field``, or raise ConfigurationError."""
        lo, hi = m.spec.field(field).value_range
        try:
            number = operator.index(value)
        except TypeError:
            number = None
        if isinstance(value, bool) or number is None or not lo <= number <= hi:
            raise ConfigurationError(
                f"{field}={value!r} for motor {m.name!r} (id {m.id}) is out of range: the "
                f"{m.model}'s {field} takes an int in {lo}..{hi}; nothing sent"
            )
        return number

    @classmethod
    def encode(cls, m: MotorConfig, field: str, value: Any) -> int:
        """The unsigned register value of ``value`` (range-checked) for ``field``."""
        return to_unsigned(cls.checked_value(m, field, value), m.spec.field(field).size)

    @staticmethod
    def current_units(m: MotorConfig, amps: float) -> int:
        return amps_to_current(amps, m.spec)

    # --- reads and writes -------------------------------------------------------------
    def read_raw(self, m: MotorConfig, address: int, size: int) -> tuple[bytes, int]:
        """One read transaction (no tries): ``(data, error byte)``."""
        result = self.packets.readTx(self.transport.port, m.id, address, size)
        if result != _COMM_SUCCESS:
            raise _comm_failure(result, (m.id,))
        rx, result = self._rx_packet()
        return self.check_status(rx, result, m.id, size)

    def read(
        self, m: MotorConfig, field: str, *, tries: int | None = None, allow_alert: bool = False
    ) -> int:
        """Read one field of one motor (sign-decoded); a hardware alert raises."""
        fld = m.spec.field(field)
        data, error = self.transport.run(
            f"reading {field}",
            (m.id,),
            lambda: self.read_raw(m, fld.address, fld.size),
            self.transport.tries if tries is None else tries,
        )
        if not allow_alert and self.protocol.alert(error):
            self.raise_alert([m])
        raw = int.from_bytes(data, "little")
        return to_signed(raw, fld.size) if fld.signed else raw

    def write(
        self,
        m: MotorConfig,
        field: str,
        value: int,
        *,
        tries: int | None = None,
        allow_alert: bool = True,
    ) -> int:
        """Write one field of one motor and check its status; return the error byte."""
        fld = m.spec.field(field)
        data = list(self.encode(m, field, value).to_bytes(fld.size, "little"))

        def op() -> int:
            result, error = self.packets.writeTxRx(
                self.transport.port, m.id, fld.address, fld.size, data
            )
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, (m.id,))
            self.protocol.check_error_byte(error, m.id)
            return int(error)

        error = self.transport.run(
            f"writing {field}={value}",
            (m.id,),
            op,
            self.transport.tries if tries is None else tries,
        )
        if not allow_alert and self.protocol.alert(error):
            self.raise_alert([m])
        return error

    def read_many(self, motors: Sequence[MotorConfig], field: str) -> dict[int, int]:
        """Read one field of several motors, as the protocol does it best."""
        return self.protocol.read_many(self, motors, field)

    def sync_read(self, motors: Sequence[MotorConfig], field: str) -> dict[int, int]:
        """Protocol 2.0 sync read of one field of several motors.

        The request is sent with the SDK, but each status packet is received and
        checked here (result, id, data length, error byte) rather than through
        ``GroupSyncRead.rxPacket``/``isAvailable``: that path drops each packet's error
        byte (so a hardware alert would go unseen) and accepts a cut-off packet with a
        valid CRC, whose "data" then includes the CRC bytes.
        """
        fld = motors[0].spec.field(field)
        ids = [m.id for m in motors]
        port = self.transport.port
        extra = (False,) if self._fast_option else ()  # dynamixel-sdk >= 3.8

        def op() -> dict[int, tuple[bytes, int]]:
            result = self.packets.syncReadTx(port, fld.address, fld.size, ids, len(ids), *extra)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, tuple(ids))
            out = {}
            for dxl_id in ids:
                rx, result = self._rx_packet()
                out[dxl_id] = self.check_status(rx, result, dxl_id, fld.size, ids)
            return out

        replies = self.transport.run(f"sync-reading {field}", tuple(ids), op, self.transport.tries)
        alerted = [self.by_id[i] for i, (_, err) in replies.items() if self.protocol.alert(err)]
        if alerted:
            self.raise_alert(alerted)
        values = {}
        for dxl_id, (data, _) in replies.items():
            raw = int.from_bytes(data, "little")
            values[dxl_id] = to_signed(raw, fld.size) if fld.signed else raw
        return values

    def write_many(self, field: str, values: Mapping[MotorConfig, int]) -> None:
        """Sync write one field of several motors (no status packets on a sync write)."""
        dynamixel_sdk = require("dynamixel_sdk")

        motors = list(values)
        fld = motors[0].spec.field(field)
        params = {}
        for m, value in values.items():
            params[m.id] = list(self.encode(m, field, value).to_bytes(fld.size, "little"))
        ids = tuple(m.id for m in motors)

        def op() -> None:
            group = dynamixel_sdk.GroupSyncWrite(
                self.transport.port, self.packets, fld.address, fld.size
            )
            for dxl_id, data in params.items():
                group.addParam(dxl_id, data)
            result = group.txPacket()
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, ids)

        self.transport.run(f"sync-writing {field}", ids, op, self.transport.tries)

    def ping(self, m: MotorConfig) -> int:
        """Model number of the servo of ``m``."""
        return self.protocol.ping(self, m)

    # --- hardware errors --------------------------------------------------------------
    def hardware_bits(self, m: MotorConfig) -> int:
        return self.protocol.hardware_bits(self, m)

    def raise_alert(self, motors: Sequence[MotorConfig]) -> None:
        """Raise ServoHardwareError naming the hardware error bits of ``motors``."""
        parts = []
        code = 0
        for m in motors:
            try:
                bits = self.hardware_bits(m)
            except CommunicationError as err:
                parts.append(f"motor {m.name!r} (id {m.id}): hardware alert, status unread ({err})")
                continue
            code |= bits
            names = ", ".join(decode_error_bits(bits, self.protocol.error_bit_names)) or "unknown"
            parts.append(f"motor {m.name!r} (id {m.id}): {names} (0x{bits:02X})")
        raise ServoHardwareError(
            "hardware error: " + "; ".join(parts) + self.protocol.reboot_hint,
            ids=tuple(m.id for m in motors),
            code=code,
        )

    # --- EEPROM and torque ------------------------------------------------------------
    def write_confirmed(self, m: MotorConfig, field: str, value: int) -> None:
        """Write one field, then read it back; raise ServoHardwareError on a mismatch."""
        self.write(m, field, value)
        back = self.read(m, field, allow_alert=True)
        if back != value:
            raise ServoHardwareError(
                f"EEPROM write of {field} on motor {m.name!r} (id {m.id}) not confirmed: "
                f"wrote {value}, read back {back}",
                ids=(m.id,),
            )

    @contextlib.contextmanager
    def torque_released(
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
        torque = bool(self.read(m, "torque_enable", allow_alert=True))
        self.torque[m.name] = torque
        if torque:
            self.write(m, "torque_enable", 0, tries=self.transport.safety_tries)
            self.torque[m.name] = False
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
            goal = self.read(m, "present_position", allow_alert=True)
            if goal_within is not None:
                goal = min(max(goal, goal_within[0]), goal_within[1])
            self.write(m, "goal_position", goal)
        if torque:
            self.write(m, "torque_enable", 1, allow_alert=False)
            self.torque[m.name] = True
