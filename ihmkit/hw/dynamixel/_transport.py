"""The transport under :class:`~ihmkit.hw.dynamixel.DynamixelBus`: one port, tries, latch.

:class:`Transport` owns the SDK port handler, the lock every transaction runs under,
the number of tries, the disconnect latch, the failed-try counters and the injected
``sleep`` and ``clock``. It knows nothing of registers or protocol versions: it runs
an operation (a callable that talks to the port) with bounded tries, turns what went
wrong into one typed error of :mod:`ihmkit.errors`, and keeps the wire in step.

Keeping the wire in step
------------------------
Dynamixel status packets carry no sequence number: a reply that arrives after its
transaction gave up (a timeout, a ``KeyboardInterrupt`` while the request was in
flight) is indistinguishable from the reply to the next request of the same length.
Flushing at once is not enough: the late reply is usually still on its way. So any
try that does not complete marks the transport *dirty*, and the next try or
transaction starts with a resynchronisation: wait one reply window (twice the latency
allowance, the return delay and the time of the longest status packet, through the
injected ``sleep``), then flush the input. A transaction that completes leaves the
transport clean, so the normal path costs one attribute test.

The limit: a reply later than that window (a servo whose Return Delay Time is set
very high, an adapter that buffers for longer than its latency timer) can still be
taken by the next call. Keep the latency allowance at least the adapter's latency
timer (:func:`~ihmkit.hw.dynamixel.open_port_handler` does by default) and, after a
fault, read back what matters (positions) before commanding from it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from ihmkit.errors import DisconnectedError, IhmkitError, PacketError
from ihmkit.hw.dynamixel._port import _PORT_ERRORS, SDK_LATENCY_MS, _Failure, _make_error

__all__ = ["Transport"]

T = TypeVar("T")

logger = logging.getLogger("ihmkit.hw.dynamixel")

_LONGEST_STATUS_BYTES = 2 * 15  # two 4-byte Protocol 2.0 status packets with stuffing
_RETURN_DELAY_MS = 0.5  # factory Return Delay Time of both series (250 * 2 us)


class Transport:
    """Transactions on one Dynamixel port, with bounded tries (raw packets, no units).

    Parameters
    ----------
    port : dynamixel_sdk.PortHandler
        An open port handler; the transport owns it and closes it.
    names : Mapping[int, str]
        Motor name by id, for the failed-try counters and the error messages.
    tries : int
        Tries of a read or plain write before it raises (at least 1).
    safety_tries : int
        Tries of a safety write (torque off, hold), at least ``tries``.
    clock : callable
        Monotonic time source, s.
    sleep : callable
        Sleep function, s (every wait of the transport goes through it).
    """

    def __init__(
        self,
        port: Any,
        names: Mapping[int, str],
        *,
        tries: int,
        safety_tries: int,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self._port = port
        self._names = dict(names)
        self.tries = tries
        self.safety_tries = safety_tries
        self.clock = clock
        self.sleep = sleep
        self.lock = threading.RLock()
        self.closed = False
        self.dirty = False
        self.resyncs = 0
        self._latched: DisconnectedError | None = None
        self._errors = {name: 0 for name in self._names.values()}

    # --- state --------------------------------------------------------------------------
    @property
    def port(self) -> Any:
        """The SDK port handler."""
        return self._port

    @property
    def port_name(self) -> str:
        return str(getattr(self._port, "port_name", "?"))

    @property
    def baudrate(self) -> int | None:
        """The baud rate the port was opened at (None when the handler does not say)."""
        value = getattr(self._port, "baudrate", None)
        return None if value is None else int(value)

    @property
    def latency_ms(self) -> float:
        return float(getattr(self._port, "latency_ms", SDK_LATENCY_MS))

    @property
    def disconnected(self) -> DisconnectedError | None:
        """The latched disconnect, or None while the port works."""
        return self._latched

    @property
    def error_counts(self) -> dict[str, int]:
        """Failed tries per motor name since the transport was built."""
        with self.lock:
            return dict(self._errors)

    def describe(self, dxl_id: int) -> str:
        name = self._names.get(dxl_id)
        return f"id {dxl_id}" if name is None else f"motor {name!r} (id {dxl_id})"

    def reply_window_s(self) -> float:
        """Longest time a reply can take to arrive, s: two latency allowances, the
        return delay and the longest status packet on the wire."""
        byte_ms = float(getattr(self._port, "tx_time_per_byte", 0.0) or 0.0)
        ms = 2.0 * self.latency_ms + _RETURN_DELAY_MS + byte_ms * _LONGEST_STATUS_BYTES + 2.0
        return ms / 1000.0

    # --- transactions -----------------------------------------------------------------
    def run(self, what: str, ids: tuple[int, ...], op: Callable[[], T], tries: int) -> T:
        """Run ``op`` under the lock, up to ``tries`` times; raise one typed error."""
        if self.closed:
            raise DisconnectedError(f"{what}: the bus on {self.port_name} is closed", ids=ids)
        if self._latched is not None:
            raise DisconnectedError(f"{what}: {self._latched} (call reconnect())", ids=ids)
        last: _Failure | None = None
        attempt = 0
        while attempt < tries:
            attempt += 1
            with self.lock:
                try:
                    return self._guarded(op, ids)
                except _Failure as failure:
                    last = failure
                    # counted under the lock: threads share the bus and its counters
                    for dxl_id in failure.ids or ids:
                        name = self._names.get(dxl_id)
                        if name is not None:
                            self._errors[name] += 1
                    logger.debug(
                        "%s on %s: try %d of %d failed: %s",
                        what,
                        self.port_name,
                        attempt,
                        tries,
                        failure.detail,
                    )
                    if not failure.retry:
                        break
        assert last is not None
        who = ", ".join(self.describe(i) for i in (last.ids or ids))
        plural = "try" if attempt == 1 else "tries"
        message = f"{what} failed for {who} after {attempt} {plural}: {last.detail}"
        raise _make_error(last, message, attempt) from last

    def _guarded(self, op: Callable[[], T], ids: tuple[int, ...]) -> T:
        if self.dirty:
            self.resync()
        self.dirty = True  # whatever escapes from here on leaves the wire unknown
        try:
            out = op()
        except IhmkitError:
            self._flush()
            raise
        except _PORT_ERRORS as err:
            self._latched = DisconnectedError(f"port {self.port_name} vanished ({err})", ids=ids)
            raise DisconnectedError(
                f"port {self.port_name} vanished during a transaction with "
                f"{', '.join(self.describe(i) for i in ids)} ({err})",
                ids=ids,
                tries=1,
            ) from err
        except IndexError as err:  # the SDK indexes into short packets unchecked
            self._flush()
            raise _Failure(PacketError, f"malformed status packet ({err!r})", ids) from err
        except BaseException:  # KeyboardInterrupt, SystemExit, a bug: resync next time
            self._flush()
            raise
        finally:
            # An exception (Ctrl-C included) mid-transaction leaves the SDK's busy flag set.
            self._port.is_using = False
        self.dirty = False
        return out

    def _flush(self) -> None:
        try:
            self._port.clearPort()
        except Exception:  # noqa: BLE001 - the port may be gone; nothing to flush
            pass

    def resync(self) -> None:
        """Wait out one reply window, then flush the input (see the module docstring)."""
        with self.lock:
            self.sleep(self.reply_window_s())
            self._flush()
            self.resyncs += 1
            self.dirty = False

    # --- the port itself ----------------------------------------------------------------
    def replace_port(self, port: Any) -> None:
        """Use a newly opened ``port`` (after a reconnect); the latch is cleared."""
        with self.lock:
            old, self._port = self._port, port
            try:
                old.closePort()
            except Exception:  # noqa: BLE001 - the old port is gone anyway
                pass
            self._latched = None
            self.closed = False
            self.dirty = True  # a fresh port may hold a late reply of the old one's peers
            logger.warning("reconnected on %s", self.port_name)

    def close(self) -> None:
        """Close the port (idempotent); waits briefly for another thread's transaction."""
        if self.closed:
            return
        self.closed = True
        locked = self.lock.acquire(timeout=1.0)
        try:
            self._port.closePort()
        except Exception:  # noqa: BLE001 - closing a vanished port
            pass
        finally:
            if locked:
                self.lock.release()
