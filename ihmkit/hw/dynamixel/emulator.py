"""A Dynamixel device emulator that answers real packets on a pseudo-terminal.

:class:`DxlEmulator` opens a pty with :func:`os.openpty` and serves its master end
from a background thread; the real ``dynamixel_sdk`` (and so the real
:class:`~ihmkit.hw.dynamixel.DynamixelBus`) opens the slave path
(:attr:`DxlEmulator.port`) exactly as it would open ``/dev/ttyUSB0``.

Wire protocols
--------------
* Protocol 2.0: header ``FF FF FD 00``, CRC-16 (polynomial 0x8005), byte stuffing;
  ping (unicast and broadcast), read, write, reboot, sync read, sync write.
* Protocol 1.0: header ``FF FF``, one's-complement checksum; ping, read, write,
  sync write.

Servo model
-----------
Control tables live in memory (layouts from :mod:`ihmkit.hw.dynamixel.control_table`). With
torque on, the position moves toward the goal at most at the speed limit (Profile
Velocity or Velocity Limit on the X series, Moving Speed on Protocol 1.0), in the
time of the injected ``clock`` (wall time by default; pass a simulated clock for
deterministic tests). Velocity and current modes move at the commanded rate. The X
series Bus Watchdog (address 98) stops a servo in velocity or current mode when no
packet reached it in time, and then refuses goal writes until it is cleared.
EEPROM writes with torque on are refused with an access error.

Faults on request
-----------------
:meth:`DxlEmulator.drop_replies`, :meth:`~DxlEmulator.corrupt_replies`,
:meth:`~DxlEmulator.truncate_replies`, :meth:`~DxlEmulator.misaddress_replies`,
:meth:`~DxlEmulator.set_hardware_error`,
:meth:`~DxlEmulator.disconnect` (the pty closes, so the port vanishes) and
:meth:`~DxlEmulator.reconnect` (a new pty, servos keep their state).
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from collections.abc import Callable, Mapping

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import _wire
from ihmkit.hw.dynamixel._emulated_servo import EmulatedServo, ManualClock
from ihmkit.hw.dynamixel.control_table import model_spec

__all__ = ["DxlEmulator", "EmulatedServo", "crc16", "ManualClock"]  # servo model: _emulated_servo


def _make_crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
        table.append(crc)
    return tuple(table)


_CRC_TABLE = _make_crc_table()


def crc16(data: bytes | bytearray) -> int:
    """Protocol 2.0 CRC-16 (polynomial 0x8005, initial value 0, not reflected)."""
    crc = 0
    for byte in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ byte) & 0xFF]) & 0xFFFF
    return crc


def _stuff(body: bytes) -> bytes:
    out = bytearray()
    for byte in body:
        out.append(byte)
        if byte == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def _unstuff(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    n = len(body)
    while i < n:
        byte = body[i]
        out.append(byte)
        if (
            byte == 0xFD
            and i + 1 < n
            and body[i + 1] == 0xFD
            and len(out) >= 3
            and out[-3] == 0xFF
            and out[-2] == 0xFF
        ):
            i += 1  # skip the stuffing byte
        i += 1
    return bytes(out)


class DxlEmulator:
    """Dynamixel servos on a pseudo-terminal, answering real Protocol 2.0 or 1.0 packets.

    Parameters
    ----------
    servos : Mapping[int, str]
        Servo ID to model name (``{20: "XM430-W350", 21: "XM430-W350"}``). Every model
        must speak ``protocol``.
    protocol : float
        ``2.0`` or ``1.0``.
    clock : callable, optional
        Time source for the motion model, s (``time.monotonic`` by default; a
        :class:`ihmkit.sim.SimClock` for simulated time).
    positions : Mapping[int, int], optional
        Initial position ticks per ID (centre tick by default).
    reply_delay : float
        Wall-time delay before replies are written, s (default none); also settable
        later through the attribute of the same name.

    Examples
    --------
    >>> with DxlEmulator({20: "XM430-W350"}) as emu:   # doctest: +SKIP
    ...     bus = DynamixelBus.open(emu.port, 57600, motors)
    """

    def __init__(
        self,
        servos: Mapping[int, str],
        *,
        protocol: float = 2.0,
        clock: Callable[[], float] = time.monotonic,
        positions: Mapping[int, int] | None = None,
        reply_delay: float = 0.0,
    ) -> None:
        protocol = float(protocol)
        if protocol not in (1.0, 2.0):
            raise ConfigurationError(f"protocol must be 1.0 or 2.0, got {protocol}")
        self.protocol = protocol
        self._clock = clock
        self._lock = threading.Lock()
        now = clock()
        self._servos: dict[int, EmulatedServo] = {}
        positions = dict(positions or {})
        for dxl_id, model in sorted(servos.items()):
            spec = model_spec(model)
            if spec.protocol != protocol:
                raise ConfigurationError(
                    f"{spec.name} speaks protocol {spec.protocol}, not {protocol}"
                )
            if not 0 <= dxl_id <= 252:
                raise ConfigurationError(f"servo id {dxl_id} not in 0..252")
            self._servos[dxl_id] = EmulatedServo(dxl_id, spec, now, positions.get(dxl_id))
        self._drop = 0
        self._corrupt = 0
        self._truncate = 0
        self._misaddress = 0
        self.packets_received = 0
        """Instruction packets parsed so far (valid checksum), for tests."""
        self.reply_delay = float(reply_delay)
        """Wall-time delay before each batch of replies, s (a slow servo or adapter)."""
        self._master = -1
        self._slave = -1
        self._wake_r = -1
        self._wake_w = -1
        self._thread: threading.Thread | None = None
        self._port = ""
        self._closed = False
        self._start()

    # --- lifecycle -----------------------------------------------------------------
    @property
    def port(self) -> str:
        """Path of the pty slave that a serial client opens (changes on reconnect)."""
        return self._port

    @property
    def connected(self) -> bool:
        """True while the pty exists."""
        return self._thread is not None

    def _start(self) -> None:
        master, slave = os.openpty()
        try:
            tty.setraw(slave)
            wake_r, wake_w = os.pipe()
        except BaseException:
            os.close(master)
            os.close(slave)
            raise
        self._master, self._slave = master, slave
        self._wake_r, self._wake_w = wake_r, wake_w
        self._port = os.ttyname(slave)
        self._thread = threading.Thread(target=self._serve, name="dxl-emulator", daemon=True)
        self._thread.start()

    def _stop(self) -> None:
        thread = self._thread
        if thread is None:
            return
        os.write(self._wake_w, b"x")
        thread.join(timeout=5.0)
        self._thread = None
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._master = self._slave = self._wake_r = self._wake_w = -1

    def disconnect(self) -> None:
        """Close the pty, as an unplugged adapter: the port vanishes, servos keep state."""
        self._stop()

    def reconnect(self) -> str:
        """Plug back in on a new pty; return its path (also :attr:`port`)."""
        if self._closed:
            raise ConfigurationError("emulator is closed")
        if self._thread is None:
            with self._lock:
                self._drop = self._corrupt = self._truncate = self._misaddress = 0
            self._start()
        return self._port

    def close(self) -> None:
        """Stop the server thread and close every file descriptor (idempotent)."""
        self._closed = True
        self._stop()

    def __enter__(self) -> DxlEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- inspection and faults (thread-safe) ---------------------------------------
    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(self._servos)

    def register(self, dxl_id: int, name: str) -> int:
        """Value of control-table field ``name`` of servo ``dxl_id``, at the current time."""
        with self._lock:
            servo = self._servos[dxl_id]
            servo.advance(self._clock())
            return servo.get(name)

    def set_register(self, dxl_id: int, name: str, value: int) -> None:
        """Set a field directly, bypassing access checks (test setup)."""
        with self._lock:
            servo = self._servos[dxl_id]
            servo.advance(self._clock())
            servo.set(name, value)
            if name == "present_position":
                servo.pos = float(value)

    def drop_replies(self, n: int) -> None:
        """Send no status packet for the next ``n`` replies."""
        with self._lock:
            self._drop = int(n)

    def corrupt_replies(self, n: int = 1) -> None:
        """Spoil the checksum/CRC of the next ``n`` replies."""
        with self._lock:
            self._corrupt = int(n)

    def truncate_replies(self, n: int = 1) -> None:
        """Cut the data of the next ``n`` replies that carry data short (half of it),
        with a valid checksum.

        Status packets without data (write acks, errors) are sent whole and do not
        count toward ``n``.
        """
        with self._lock:
            self._truncate = int(n)

    def misaddress_replies(self, n: int = 1) -> None:
        """Send the next ``n`` replies from a wrong id (valid checksum), as crosstalk."""
        with self._lock:
            self._misaddress = int(n)

    def set_hardware_error(self, dxl_id: int, bits: int = 0x20) -> None:
        """Raise hardware error ``bits`` on a servo (default overload) and drop its torque."""
        with self._lock:
            self._servos[dxl_id].shut_down(bits)

    def clear_hardware_error(self, dxl_id: int) -> None:
        """Clear a servo's hardware error without a reboot (the cause went away)."""
        with self._lock:
            servo = self._servos[dxl_id]
            if servo.spec.protocol == 2.0:
                servo.set("hardware_error_status", 0)
            servo.p1_error = 0

    def clear_faults(self) -> None:
        """Cancel pending drop / corrupt / truncate / misaddress requests."""
        with self._lock:
            self._drop = self._corrupt = self._truncate = self._misaddress = 0

    # --- server --------------------------------------------------------------------
    def _serve(self) -> None:
        buf = bytearray()
        master, wake = self._master, self._wake_r
        while True:
            try:
                ready, _, _ = select.select([master, wake], [], [])
            except (OSError, ValueError):
                return
            if wake in ready:
                return
            try:
                chunk = os.read(master, 4096)
            except OSError:
                # EIO while no client holds the slave open; wait for the next event.
                if select.select([wake], [], [], 0.01)[0]:
                    return
                continue
            buf += chunk
            replies = bytearray()
            with self._lock:
                if self.protocol == 2.0:
                    self._parse_p2(buf, replies)
                else:
                    self._parse_p1(buf, replies)
            if replies and self.reply_delay > 0.0:
                if select.select([wake], [], [], self.reply_delay)[0]:
                    return
            if replies:
                try:
                    os.write(master, bytes(replies))
                except OSError:
                    return

    def _emit(self, packet: bytearray, replies: bytearray, has_data: bool) -> None:
        if self._drop > 0:
            self._drop -= 1
            return
        if self._truncate > 0 and has_data:
            self._truncate -= 1
            packet = self._shorten(packet)
        if self._misaddress > 0:
            self._misaddress -= 1
            packet = self._readdress(packet)
        if self._corrupt > 0:
            self._corrupt -= 1
            packet[-1] ^= 0x5A
        replies += packet

    def _shorten(self, packet: bytearray) -> bytearray:
        if self.protocol == 2.0:
            body = _unstuff(bytes(packet[7:-2]))
            params = body[2:]
            return self._p2_packet(packet[4], body[1], params[: len(params) // 2])
        params = bytes(packet[5:-1])
        return self._p1_packet(packet[2], packet[4], params[: len(params) // 2])

    def _readdress(self, packet: bytearray) -> bytearray:
        if self.protocol == 2.0:
            body = _unstuff(bytes(packet[7:-2]))
            return self._p2_packet((packet[4] + 100) % 253, body[1], body[2:])
        return self._p1_packet((packet[2] + 100) % 253, packet[4], bytes(packet[5:-1]))

    def _touch(self, now: float, dxl_id: int, inst: int) -> None:
        for servo in self._servos.values():
            servo.advance(now)
        # A unicast packet reaches its servo; of a broadcast, sync read / sync write
        # reach only the ids they list (their handlers mark those), ping / write all.
        if dxl_id == _wire.BROADCAST_ID:
            if inst in (_wire.INST_PING, _wire.INST_WRITE):
                for servo in self._servos.values():
                    servo.last_comm = now
        elif dxl_id in self._servos:
            self._servos[dxl_id].last_comm = now

    # --- Protocol 2.0 --------------------------------------------------------------
    @staticmethod
    def _p2_packet(dxl_id: int, error: int, params: bytes) -> bytearray:
        body = _stuff(bytes([_wire.P2_STATUS_INSTRUCTION, error]) + bytes(params))
        length = len(body) + 2
        packet = bytearray(_wire.P2_HEADER)
        packet += bytes([dxl_id, length & 0xFF, length >> 8])
        packet += body
        crc = crc16(packet)
        packet += bytes([crc & 0xFF, crc >> 8])
        return packet

    def _reply_p2(
        self, replies: bytearray, servo: EmulatedServo, code: int, params: bytes = b""
    ) -> None:
        packet = self._p2_packet(servo.id, servo.status_error(code), params)
        self._emit(packet, replies, bool(params))

    def _parse_p2(self, buf: bytearray, replies: bytearray) -> None:
        while True:
            start = buf.find(_wire.P2_HEADER)
            if start < 0:
                del buf[: max(0, len(buf) - 3)]
                return
            del buf[:start]
            if len(buf) < 7:
                return
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > 1024:
                del buf[:4]
                continue
            total = 7 + length
            if len(buf) < total:
                return
            packet = bytes(buf[:total])
            if crc16(packet[:-2]) != (packet[-2] | (packet[-1] << 8)):
                del buf[:4]
                continue
            del buf[:total]
            payload = _unstuff(packet[7:-2])
            self.packets_received += 1
            self._handle_p2(packet[4], payload[0], payload[1:], replies)

    def _handle_p2(self, dxl_id: int, inst: int, params: bytes, replies: bytearray) -> None:
        now = self._clock()
        self._touch(now, dxl_id, inst)
        servo = self._servos.get(dxl_id)
        if inst == _wire.INST_PING:
            targets = list(self._servos.values()) if dxl_id == _wire.BROADCAST_ID else [servo]
            for target in targets:
                if target is not None:
                    model = target.get("model_number")
                    fw = target.get("firmware_version")
                    self._reply_p2(replies, target, 0, bytes([model & 0xFF, model >> 8, fw]))
        elif inst == _wire.INST_READ and servo is not None and len(params) == 4:
            address = params[0] | (params[1] << 8)
            data = servo.read(address, params[2] | (params[3] << 8))
            if data is None:
                self._reply_p2(replies, servo, _wire.P2_ERR_ACCESS)
            else:
                self._reply_p2(replies, servo, 0, data)
        elif inst == _wire.INST_WRITE and len(params) > 2:
            address = params[0] | (params[1] << 8)
            targets = list(self._servos.values()) if dxl_id == _wire.BROADCAST_ID else [servo]
            for target in targets:
                if target is not None:
                    code = target.write(address, params[2:])
                    if dxl_id != _wire.BROADCAST_ID:
                        self._reply_p2(replies, target, code)
        elif inst == _wire.INST_REBOOT and servo is not None:
            self._reply_p2(replies, servo, 0)
            servo.reboot(now)
        elif inst == _wire.INST_SYNC_READ and dxl_id == _wire.BROADCAST_ID and len(params) >= 5:
            address = params[0] | (params[1] << 8)
            length = params[2] | (params[3] << 8)
            for target_id in params[4:]:
                target = self._servos.get(target_id)
                if target is None:
                    continue
                target.last_comm = now
                data = target.read(address, length)
                if data is None:
                    self._reply_p2(replies, target, _wire.P2_ERR_ACCESS)
                else:
                    self._reply_p2(replies, target, 0, data)
        elif inst == _wire.INST_SYNC_WRITE and dxl_id == _wire.BROADCAST_ID and len(params) > 4:
            address = params[0] | (params[1] << 8)
            length = params[2] | (params[3] << 8)
            chunk = 1 + length
            body = params[4:]
            for i in range(0, len(body) - chunk + 1, chunk):
                target = self._servos.get(body[i])
                if target is not None:
                    target.last_comm = now
                    target.write(address, body[i + 1 : i + chunk])
        elif servo is not None:
            self._reply_p2(replies, servo, _wire.P2_ERR_INSTRUCTION)

    # --- Protocol 1.0 --------------------------------------------------------------
    @staticmethod
    def _p1_packet(dxl_id: int, error: int, params: bytes) -> bytearray:
        packet = bytearray(b"\xff\xff")
        packet += bytes([dxl_id, len(params) + 2, error])
        packet += params
        packet.append(~sum(packet[2:]) & 0xFF)
        return packet

    def _reply_p1(
        self, replies: bytearray, servo: EmulatedServo, code: int, params: bytes = b""
    ) -> None:
        packet = self._p1_packet(servo.id, servo.status_error(code), params)
        self._emit(packet, replies, bool(params))

    def _parse_p1(self, buf: bytearray, replies: bytearray) -> None:
        while True:
            start = buf.find(b"\xff\xff")
            if start < 0:
                del buf[: max(0, len(buf) - 1)]
                return
            del buf[:start]
            if len(buf) < 4:
                return
            if buf[2] == 0xFF:
                del buf[:1]
                continue
            length = buf[3]
            if length < 2:
                del buf[:2]
                continue
            total = 4 + length
            if len(buf) < total:
                return
            packet = bytes(buf[:total])
            if (~sum(packet[2:-1]) & 0xFF) != packet[-1]:
                del buf[:2]
                continue
            del buf[:total]
            self.packets_received += 1
            self._handle_p1(packet[2], packet[4], packet[5:-1], replies)

    def _handle_p1(self, dxl_id: int, inst: int, params: bytes, replies: bytearray) -> None:
        now = self._clock()
        self._touch(now, dxl_id, inst)
        servo = self._servos.get(dxl_id)
        if inst == _wire.INST_PING and servo is not None:
            self._reply_p1(replies, servo, 0)
        elif inst == _wire.INST_READ and servo is not None and len(params) == 2:
            data = servo.read(params[0], params[1])
            if data is None:
                self._reply_p1(replies, servo, _wire.P1_ERR_INSTRUCTION)
            else:
                self._reply_p1(replies, servo, 0, data)
        elif inst == _wire.INST_WRITE and len(params) > 1:
            targets = list(self._servos.values()) if dxl_id == _wire.BROADCAST_ID else [servo]
            for target in targets:
                if target is not None:
                    code = target.write(params[0], params[1:])
                    if dxl_id != _wire.BROADCAST_ID:
                        self._reply_p1(replies, target, code)
        elif inst == _wire.INST_SYNC_WRITE and dxl_id == _wire.BROADCAST_ID and len(params) > 2:
            address, length = params[0], params[1]
            chunk = 1 + length
            body = params[2:]
            for i in range(0, len(body) - chunk + 1, chunk):
                target = self._servos.get(body[i])
                if target is not None:
                    target.last_comm = now
                    target.write(address, body[i + 1 : i + chunk])
        elif servo is not None:
            self._reply_p1(replies, servo, _wire.P1_ERR_INSTRUCTION)
