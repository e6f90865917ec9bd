"""Finding the servos on a bus: :func:`scan` (broadcast ping on 2.0, per-id ping on 1.0).

Every wait goes through the injected ``sleep``; the latency timer is read through the
injected ``latency_reader``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from ihmkit._optional import require
from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import _wire
from ihmkit.hw.dynamixel._port import (
    _COMM_RX_CORRUPT,
    _COMM_RX_TIMEOUT,
    _COMM_SUCCESS,
    _PORT_ERRORS,
    LatencyReader,
    _check_protocol,
    _comm_result_error,
    _port_error,
    open_port_handler,
    read_latency_timer_ms,
)
from ihmkit.hw.dynamixel.control_table import model_by_number

__all__ = ["scan"]

_LATE_REPLY_WAIT_S = 0.05  # after a per-id sweep: let the last late replies arrive
_PATIENT_LATENCY_MS = 50.0  # re-ping of a slow servo: a 102 ms window per try
_PATIENT_TRIES = 3


def scan(
    port: str,
    baudrate: int,
    protocol: float = 2.0,
    *,
    ids: Sequence[int] | None = None,
    latency_ms: float | None = None,
    exclusive: bool = True,
    latency_reader: LatencyReader = read_latency_timer_ms,
    sleep: Callable[[float], None] = time.sleep,
) -> dict[int, str]:
    """Find the servos on a bus: ``{id: model name}`` (``"model N"`` when unsupported).

    Protocol 2.0 uses one broadcast ping (about 1.4 s at 57600 baud, 0.8 s at 1 Mbps);
    Protocol 1.0 pings each id in turn with a short timeout (about 2 s for all ids),
    then pings again, patiently, any servo whose reply came too late. No latency-timer
    warning is issued here; callers report it (``ihmkit hw doctor`` does).
    """
    dynamixel_sdk = require("dynamixel_sdk")

    protocol = _check_protocol(protocol)
    if latency_ms is None:
        timer = latency_reader(port)
        latency_ms = 2.0 if timer is None else timer + 1.0  # late replies are re-pinged
    handler = open_port_handler(
        port,
        baudrate,
        latency_ms=latency_ms,
        exclusive=exclusive,
        warn_latency=False,
        latency_reader=latency_reader,
    )
    packets = dynamixel_sdk.PacketHandler(protocol)
    found: dict[int, int] = {}
    try:
        if protocol == 2.0 and ids is None:
            data, result = packets.broadcastPing(handler)
            if result not in (_COMM_SUCCESS, _COMM_RX_TIMEOUT, _COMM_RX_CORRUPT):
                raise _comm_result_error(result, "broadcast ping", (), 1)
            found = {int(i): int(v[0]) for i, v in data.items()}
        else:
            found = _ping_each(handler, packets, range(253) if ids is None else ids, sleep)
    except _PORT_ERRORS as err:
        raise _port_error(port, err) from err
    finally:
        try:
            handler.closePort()
        except _PORT_ERRORS:
            pass
    out = {}
    for dxl_id, number in sorted(found.items()):
        try:
            out[dxl_id] = model_by_number(number, protocol).name
        except ConfigurationError:
            out[dxl_id] = f"model {number}"
    return out


def _ping_each(
    handler: Any, packets: Any, ids: Sequence[int], sleep: Callable[[float], None]
) -> dict[int, int]:
    """Ping ids one by one with a short timeout; re-ping any servo that answered late.

    Every byte received during the sweep is tapped (the SDK would discard a reply
    that missed its timeout), so a slow servo's late status packet is still seen, and
    that id is pinged again with a patient timeout.
    """
    found: dict[int, int] = {}

    def ping(dxl_id: int) -> None:
        try:
            model, result, _ = packets.ping(handler, dxl_id)
        except IndexError:
            return
        finally:
            handler.is_using = False
        if result == _COMM_SUCCESS:
            found[dxl_id] = int(model)

    tapping = hasattr(handler, "tap")
    if tapping:
        handler.tap = bytearray()
    try:
        for dxl_id in ids:
            ping(dxl_id)
        if tapping:
            sleep(_LATE_REPLY_WAIT_S)
            handler.clearPort()
            late = bytes(handler.tap)
        else:
            late = b""
    finally:
        if tapping:
            handler.tap = None
    slow = sorted(set(_status_ids(late)) - set(found))
    if slow:
        quick = handler.latency_ms
        handler.latency_ms = max(quick, _PATIENT_LATENCY_MS)
        try:
            for dxl_id in slow:
                for _ in range(_PATIENT_TRIES):  # it answered once: give it every chance
                    ping(dxl_id)
                    if dxl_id in found:
                        break
        finally:
            handler.latency_ms = quick
    return found


def _status_ids(data: bytes) -> list[int]:
    """Ids of the Protocol 1.0 status packets in a byte stream (checksums verified)."""
    ids = []
    i = 0
    header = _wire.P1_HEADER
    while i + _wire.P1_MIN_STATUS <= len(data):
        if data[i : i + 2] == header and data[i + _wire.P1_ID] < _wire.BROADCAST_ID:
            length = data[i + _wire.P1_LENGTH]
            end = i + _wire.P1_LENGTH + 1 + length
            if length >= _wire.P1_LENGTH_OVERHEAD and end <= len(data):
                if (~sum(data[i + _wire.P1_ID : end - 1]) & 0xFF) == data[end - 1]:
                    ids.append(data[i + _wire.P1_ID])
                    i = end
                    continue
        i += 1
    return ids
