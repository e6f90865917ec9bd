"""The private retry layer under :class:`~ihmkit.hw.dynamixel.DynamixelBus`.

:class:`_Transactions` runs each transaction under the bus lock with a bounded
number of tries, checks every status packet (SDK result, id, data length, error
byte), counts failed tries per motor, clears the SDK's busy flag and stale input after
any exception (``KeyboardInterrupt`` included), and raises one typed error from
:mod:`ihmkit.errors` naming the motors and the number of tries. It works in raw
register values; the public layer in :mod:`ihmkit.hw.dynamixel` converts to SI.

The mixin expects these attributes of the bus: ``_port`` (SDK port handler), ``_ph``
(packet handler), ``_lock``, ``_closed``, ``_disconnected``, ``_errors``, ``_by_id``,
``retries``, ``protocol``, ``_sdk_fast_option`` and the ``port_name`` property.
"""

from __future__ import annotations

import inspect
import operator
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

from ihmkit._optional import require
from ihmkit.errors import (
    ChecksumError,
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    IhmkitError,
    PacketError,
    ServoHardwareError,
)
from ihmkit.hw._dxl_port import (
    _COMM_SUCCESS,
    _PORT_ERRORS,
    SDK_LATENCY_MS,
    _comm_failure,
    _Failure,
    _make_error,
)
from ihmkit.hw.control_table import (
    P1_ERROR_BITS,
    X_HARDWARE_ERROR_BITS,
    MotorConfig,
    decode_error_bits,
    to_signed,
    to_unsigned,
)

__all__: list[str] = []

T = TypeVar("T")

_P2_ALERT = 0x80
_P2_ERR_CRC = 3
_P2_CODES = {
    1: "result fail",
    2: "instruction error",
    3: "CRC error",
    4: "data range error",
    5: "data length error",
    6: "data limit error",
    7: "access error",
}
_P1_CHECKSUM_BIT = 0x10


def _takes(fn: Any, parameter: str) -> bool:
    """Whether callable ``fn`` has a parameter called ``parameter``."""
    try:
        return parameter in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


class _Transactions:
    """Retry layer mixed into :class:`~ihmkit.hw.dynamixel.DynamixelBus` (raw values)."""

    def _run(self, what: str, motors: Sequence[MotorConfig], op: Callable[[], T], tries: int) -> T:
        ids = tuple(m.id for m in motors)
        if self._closed:
            raise DisconnectedError(f"{what}: the bus on {self.port_name} is closed", ids=ids)
        if self._disconnected is not None:
            raise DisconnectedError(f"{what}: {self._disconnected} (call reconnect())", ids=ids)
        last: _Failure | None = None
        attempt = 0
        while attempt < tries:
            attempt += 1
            with self._lock:
                try:
                    return self._guarded(op, ids)
                except _Failure as failure:
                    last = failure
                    # counted under the bus lock: threads share the bus and its counters
                    for dxl_id in failure.ids or ids:
                        motor = self._by_id.get(dxl_id)
                        if motor is not None:
                            self._errors[motor.name] += 1
                    if not failure.retry:
                        break
        assert last is not None
        if last.kind is CommTimeoutError:
            self._drain()
        who = ", ".join(self._describe(i) for i in (last.ids or ids))
        plural = "try" if attempt == 1 else "tries"
        message = f"{what} failed for {who} after {attempt} {plural}: {last.detail}"
        raise _make_error(last, message, attempt) from last

    def _guarded(self, op: Callable[[], T], ids: tuple[int, ...]) -> T:
        ok = False
        try:
            out = op()
            ok = True
            return out
        except IhmkitError:
            raise
        except _PORT_ERRORS as err:
            self._disconnected = DisconnectedError(
                f"port {self.port_name} vanished ({err})", ids=ids
            )
            raise DisconnectedError(
                f"port {self.port_name} vanished during a transaction with "
                f"{', '.join(self._describe(i) for i in ids)} ({err})",
                ids=ids,
                tries=1,
            ) from err
        except IndexError as err:  # the SDK indexes into short packets unchecked
            raise _Failure(PacketError, f"malformed status packet ({err!r})", ids) from err
        finally:
            # An exception (Ctrl-C included) mid-transaction leaves the SDK's busy flag set
            # and bytes of a half-read reply in the input buffer: clear both.
            self._port.is_using = False
            if not ok:
                try:
                    self._port.clearPort()
                except Exception:  # noqa: BLE001 - the port may be gone; nothing to flush
                    pass

    def _drain(self) -> None:
        """Wait out a late reply, then flush it.

        Dynamixel packets carry no sequence number: a status packet arriving after its
        transaction gave up would be taken as the answer to the next request of the
        same length. After a transaction fails for good, wait one reply window and
        flush, so the next request starts clean.
        """
        latency = float(getattr(self._port, "latency_ms", SDK_LATENCY_MS))
        time.sleep((2.0 * latency + 2.0) / 1000.0)
        with self._lock:
            try:
                self._port.clearPort()
            except Exception:  # noqa: BLE001 - a vanished port has nothing to flush
                pass

    def _describe(self, dxl_id: int) -> str:
        motor = self._by_id.get(dxl_id)
        return f"id {dxl_id}" if motor is None else f"motor {motor.name!r} (id {dxl_id})"

    def _check_status(
        self, rx: Any, result: int, dxl_id: int, nbytes: int | None, group: Sequence[int] = ()
    ) -> tuple[bytes, int]:
        """Validate one status packet; return ``(data, error byte)``."""
        if result != _COMM_SUCCESS:
            raise _comm_failure(result, (dxl_id,))
        if rx is None or len(rx) < (9 if self.protocol == 2.0 else 6):
            raise _Failure(PacketError, "status packet too short", (dxl_id,))
        if self.protocol == 2.0:
            got_id, length, error, start = rx[4], rx[5] | (rx[6] << 8), rx[8], 9
            nparams = length - 4
        else:
            got_id, length, error, start = rx[2], rx[3], rx[4], 5
            nparams = length - 2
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
        data = bytes(rx[start : start + max(nparams, 0)])
        if len(data) != max(nparams, 0):
            raise _Failure(PacketError, "status packet shorter than its length field", (dxl_id,))
        self._check_error_byte(error, dxl_id)
        return data, error

    def _check_error_byte(self, error: int, dxl_id: int) -> None:
        """Raise for an instruction error; hardware alerts are the caller's business."""
        if self.protocol == 2.0:
            code = error & 0x7F
            if code == _P2_ERR_CRC:
                raise _Failure(ChecksumError, "servo reports a CRC error in our packet", (dxl_id,))
            if code:
                name = _P2_CODES.get(code, f"error {code}")
                raise _Failure(
                    ServoHardwareError,
                    f"servo refused the instruction: {name}",
                    (dxl_id,),
                    retry=False,
                    code=code,
                )
        elif error & _P1_CHECKSUM_BIT:
            raise _Failure(ChecksumError, "servo reports a checksum error in our packet", (dxl_id,))

    def _alert(self, error: int) -> bool:
        if self.protocol == 2.0:
            return bool(error & _P2_ALERT)
        return bool(error & ~_P1_CHECKSUM_BIT & 0x7F)

    def _rx_packet(self) -> tuple[Any, int]:
        """One status packet off the wire (the SDK's rxPacket, any SDK version)."""
        if self._sdk_fast_option:
            return self._ph.rxPacket(self._port, False)
        return self._ph.rxPacket(self._port)

    def _read_raw(self, m: MotorConfig, address: int, size: int) -> tuple[bytes, int]:
        ph, port = self._ph, self._port
        result = ph.readTx(port, m.id, address, size)
        if result != _COMM_SUCCESS:
            raise _comm_failure(result, (m.id,))
        rx, result = self._rx_packet()
        return self._check_status(rx, result, m.id, size)

    def _read(
        self, m: MotorConfig, field: str, *, tries: int | None = None, allow_alert: bool = False
    ) -> int:
        """Read one field of one motor (sign-decoded); a hardware alert raises."""
        fld = m.spec.field(field)
        data, error = self._run(
            f"reading {field}",
            [m],
            lambda: self._read_raw(m, fld.address, fld.size),
            self.retries if tries is None else tries,
        )
        if not allow_alert and self._alert(error):
            self._raise_alert([m])
        raw = int.from_bytes(data, "little")
        return to_signed(raw, fld.size) if fld.signed else raw

    @staticmethod
    def _checked_value(m: MotorConfig, field: str, value: Any) -> int:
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
    def _encode(cls, m: MotorConfig, field: str, value: Any) -> int:
        """The unsigned register value of ``value`` (range-checked) for ``field``."""
        return to_unsigned(cls._checked_value(m, field, value), m.spec.field(field).size)

    def _write(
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
        data = list(self._encode(m, field, value).to_bytes(fld.size, "little"))

        def op() -> int:
            result, error = self._ph.writeTxRx(self._port, m.id, fld.address, fld.size, data)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, (m.id,))
            self._check_error_byte(error, m.id)
            return int(error)

        error = self._run(
            f"writing {field}={value}", [m], op, self.retries if tries is None else tries
        )
        if not allow_alert and self._alert(error):
            self._raise_alert([m])
        return error

    def _read_many(self, motors: Sequence[MotorConfig], field: str) -> dict[int, int]:
        """Read one field of several motors: sync read on 2.0, one by one on 1.0.

        The sync read is sent with the SDK, but each status packet is received and
        checked here (result, id, data length, error byte) rather than through
        ``GroupSyncRead.rxPacket``/``isAvailable``: that path drops each packet's error
        byte (so a hardware alert would go unseen) and accepts a cut-off packet with a
        valid CRC, whose "data" then includes the CRC bytes.
        """
        if self.protocol == 1.0 or len(motors) == 1:
            return {m.id: self._read(m, field) for m in motors}
        fld = motors[0].spec.field(field)
        ids = [m.id for m in motors]

        def op() -> dict[int, tuple[bytes, int]]:
            extra = (False,) if self._sdk_fast_option else ()  # dynamixel-sdk >= 3.8
            result = self._ph.syncReadTx(self._port, fld.address, fld.size, ids, len(ids), *extra)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, tuple(ids))
            out = {}
            for dxl_id in ids:
                rx, result = self._rx_packet()
                out[dxl_id] = self._check_status(rx, result, dxl_id, fld.size, ids)
            return out

        replies = self._run(f"sync-reading {field}", motors, op, self.retries)
        alerted = [self._by_id[i] for i, (_, err) in replies.items() if self._alert(err)]
        if alerted:
            self._raise_alert(alerted)
        values = {}
        for dxl_id, (data, _) in replies.items():
            raw = int.from_bytes(data, "little")
            values[dxl_id] = to_signed(raw, fld.size) if fld.signed else raw
        return values

    def _write_many(self, field: str, values: Mapping[MotorConfig, int]) -> None:
        """Sync write one field of several motors (no status packets on a sync write)."""
        dynamixel_sdk = require("dynamixel_sdk")

        motors = list(values)
        fld = motors[0].spec.field(field)

        params = {}
        for m, value in values.items():
            params[m.id] = list(self._encode(m, field, value).to_bytes(fld.size, "little"))

        def op() -> None:
            group = dynamixel_sdk.GroupSyncWrite(self._port, self._ph, fld.address, fld.size)
            for dxl_id, data in params.items():
                group.addParam(dxl_id, data)
            result = group.txPacket()
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, tuple(m.id for m in motors))

        self._run(f"sync-writing {field}", motors, op, self.retries)

    def _ping(self, motor: MotorConfig) -> int:
        """Model number of the servo of ``motor``."""
        dxl_id = motor.id
        if self.protocol == 1.0:
            fld = motor.spec.field("model_number")
            data, _ = self._run(
                "ping", [motor], lambda: self._read_raw(motor, fld.address, fld.size), self.retries
            )
            return int.from_bytes(data, "little")

        def op() -> int:
            model, result, error = self._ph.ping(self._port, dxl_id)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, (dxl_id,))
            return int(model)

        return self._run("ping", [motor], op, self.retries)

    def _hardware_bits(self, m: MotorConfig) -> int:
        if self.protocol == 2.0:
            return self._read(m, "hardware_error_status", allow_alert=True)
        fld = m.spec.field("present_temperature")
        _, error = self._run(
            "reading the error byte",
            [m],
            lambda: self._read_raw(m, fld.address, fld.size),
            self.retries,
        )
        return error & ~_P1_CHECKSUM_BIT & 0x7F

    def _raise_alert(self, motors: Sequence[MotorConfig]) -> None:
        parts = []
        code = 0
        for m in motors:
            try:
                bits = self._hardware_bits(m)
            except CommunicationError as err:
                parts.append(f"motor {m.name!r} (id {m.id}): hardware alert, status unread ({err})")
                continue
            code |= bits
            table = X_HARDWARE_ERROR_BITS if self.protocol == 2.0 else P1_ERROR_BITS
            names = ", ".join(decode_error_bits(bits, table)) or "unknown"
            parts.append(f"motor {m.name!r} (id {m.id}): {names} (0x{bits:02X})")
        hint = "; call reboot(name)" if self.protocol == 2.0 else "; remove the cause"
        raise ServoHardwareError(
            "hardware error: " + "; ".join(parts) + hint, ids=tuple(m.id for m in motors), code=code
        )
