"""An emulator of the ihmkit board firmware on a pseudo-terminal.

:class:`BoardEmulator` opens a pty (``os.openpty``) and serves its master end from a
thread, speaking the line protocol of :mod:`ihmkit.hw.board.protocol` exactly as the
sketch in ``examples/firmware/ihmkit_board`` does. The real driver opens the slave path
(:attr:`BoardEmulator.port`) with the real ``serial.Serial``, so the whole stack down
to the tty runs in tests.

What it models: two friction surfaces whose hobby servos take ``switch_time`` seconds
to move (the ``F`` reply is held back until then, like the firmware's), a parallel
gripper that moves toward its set point at ``gripper_speed``, and a boot period after a
reset during which input is ignored, ended by the ``READY`` banner. Behaviour depends
only on the requests and on the injected clock, so it is deterministic.

Faults on request: :meth:`~BoardEmulator.drop_replies`,
:meth:`~BoardEmulator.corrupt_replies` (bad checksum or a truncated line),
:meth:`~BoardEmulator.wrong_seq_replies`, :meth:`~BoardEmulator.reset` and
:meth:`~BoardEmulator.vanish` (the adapter is unplugged: the pty closes).
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from collections import deque
from collections.abc import Callable

from ihmkit._validation import check_range, check_scalar
from ihmkit.errors import ChecksumError, ConfigurationError, PacketError
from ihmkit.hw.board.protocol import (
    MAX_LINE,
    MAX_SEQ,
    UNSOLICITED_SEQ,
    BoardIdentity,
    ErrorCode,
    Frame,
    decode_frame,
    encode_error,
    encode_frame,
    encode_ok,
    encode_ready,
    finger_token,
    friction_token,
    parse_finger_token,
    parse_friction_token,
)
from ihmkit.state import Finger, Friction

__all__ = ["BoardEmulator", "DEFAULT_IDENTITY"]

DEFAULT_IDENTITY = BoardIdentity("ihmkit_board", "1.0.0", "EMU00001")
"""What an emulator reports to ``ID`` unless told otherwise."""

_CORRUPTIONS = ("checksum", "truncate", "cut")

_IDLE_WAIT = 0.25  # s, longest select() wait when nothing is scheduled (close() wakes it)


class _Gripper:
    """A separation that moves toward its set point at a speed limit (SI units)."""

    def __init__(self, separation: float, speed: float, now: float) -> None:
        self.speed = speed
        self.start = separation
        self.target = separation
        self.t0 = now

    def position(self, now: float) -> float:
        span = self.target - self.start
        reach = self.speed * max(0.0, now - self.t0)
        if abs(span) <= reach:
            return self.target
        return self.start + (reach if span > 0 else -reach)

    def rate(self, now: float) -> float:
        if self.position(now) == self.target:
            return 0.0
        return self.speed if self.target > self.start else -self.speed

    def move_to(self, target: float, now: float) -> None:
        self.start = self.position(now)
        self.target = target
        self.t0 = now


class BoardEmulator:
    """The ihmkit board firmware, emulated on a pty.

    Parameters
    ----------
    switch_time : float
        Seconds a friction surface takes to move (the real hobby servo: about 0.5 s).
    gripper : bool
        Whether a parallel gripper is fitted (if not, ``G``/``GQ``/``S`` get ``ERR 5``).
    gripper_speed : float
        Speed limit of the gripper's separation, m/s.
    gripper_range : tuple of float
        ``(min, max)`` separation the gripper accepts, m.
    initial_separation : float
        Separation after power-up and after each reset, m.
    identity : BoardIdentity
        Firmware name, version and serial number reported by ``ID`` and ``READY``.
    boot_time : float
        Seconds a reset keeps the board deaf before it prints ``READY``.
    baudrate : float, optional
        If given, model the wire: a reply leaves only after the request and the reply
        would have crossed a UART at this rate (8N1, 10 bits a byte), one line after
        another. A pty itself is instantaneous.
    clock : callable
        Monotonic clock, s.

    Notes
    -----
    Both surfaces power up HIGH (an object between the fingers stays held), as in the
    firmware. Use the emulator as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        *,
        switch_time: float = 0.5,
        gripper: bool = True,
        gripper_speed: float = 0.05,
        gripper_range: tuple[float, float] = (0.0, 0.1),
        initial_separation: float = 0.05,
        identity: BoardIdentity = DEFAULT_IDENTITY,
        boot_time: float = 0.0,
        baudrate: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.baudrate = (
            None if baudrate is None else check_scalar("baudrate", baudrate, positive=True)
        )
        self.switch_time = check_scalar("switch_time", switch_time, nonnegative=True)
        self.boot_time = check_scalar("boot_time", boot_time, nonnegative=True)
        self.gripper_fitted = bool(gripper)
        self.gripper_range = check_range("gripper_range", *gripper_range)
        self._initial_separation = check_scalar("initial_separation", initial_separation)
        self._gripper_speed = check_scalar("gripper_speed", gripper_speed, positive=True)
        if not self.gripper_range[0] <= self._initial_separation <= self.gripper_range[1]:
            raise ConfigurationError("initial_separation must lie inside gripper_range")
        self.identity = identity
        self._clock = clock
        self._lock = threading.Lock()
        self._drop = 0
        self._corrupt: list[str] = []
        self._wrong_seq = 0
        self._vanish_requested = False
        self.requests: deque[bytes] = deque(maxlen=10_000)
        """The latest complete lines received, in order (for tests)."""
        self.resets = 0
        self._rx = bytearray()
        # Per finger: (due time, reply) of a surface change not yet confirmed.
        self._pending: dict[Finger, tuple[float, bytes]] = {}
        self._boot_until: float | None = None
        self._outbox: list[tuple[float, bytes]] = []  # (time it has crossed the wire, line)
        self._tx_free = 0.0  # when the modelled UART has sent its last byte
        self._request_bytes = 0  # length of the request being served (wire model)
        self._power_up(self._clock())

        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing before a client configures it
        self.port = os.ttyname(self._slave)
        """Path of the pty slave: open this with ``serial.Serial``."""
        self._wake_r, self._wake_w = os.pipe()
        self._stop = threading.Event()
        self.vanished = threading.Event()
        """Set once the pty is gone (after :meth:`vanish` or :meth:`close`)."""
        self._thread = threading.Thread(target=self._serve, name="BoardEmulator", daemon=True)
        self._thread.start()

    # ----------------------------------------------------------------- state
    def _power_up(self, now: float) -> None:
        # Like setup() in the sketch: both surfaces driven HIGH, which takes a
        # switch_time, and the gripper model restarted at its initial separation.
        self._surface = {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}
        done = now + self.switch_time
        self._moving_until = {Finger.LEFT: done, Finger.RIGHT: done}
        self._gripper = _Gripper(self._initial_separation, self._gripper_speed, now)
        self._pending.clear()
        self._rx.clear()
        self._rx_overflow = False
        self._outbox = []

    @property
    def friction(self) -> dict[Finger, Friction]:
        """The surfaces' set points (what the servos are at or moving to)."""
        with self._lock:
            return dict(self._surface)

    @property
    def separation(self) -> float:
        """The gripper's separation now, m."""
        with self._lock:
            return self._gripper.position(self._clock())

    # ---------------------------------------------------------------- faults
    def drop_replies(self, count: int = 1) -> None:
        """Swallow the next ``count`` replies (the requests are still acted on)."""
        with self._lock:
            self._drop += int(count)

    def corrupt_replies(self, count: int = 1, how: str = "checksum") -> None:
        """Garble the next ``count`` replies: ``"checksum"`` flips the CRC,
        ``"truncate"`` cuts the line before its checksum (the line end is kept),
        ``"cut"`` sends only the first half of the line, without its line end (as when
        a reset or a glitch cuts a reply off)."""
        if how not in _CORRUPTIONS:
            raise ConfigurationError(f"how must be one of {_CORRUPTIONS}, got {how!r}")
        with self._lock:
            self._corrupt.extend([how] * int(count))

    def wrong_seq_replies(self, count: int = 1) -> None:
        """Send the next ``count`` replies with a sequence number the host never used."""
        with self._lock:
            self._wrong_seq += int(count)

    def reset(
        self, boot_time: float | None = None, noise: bytes = b"", noise_delay: float = 0.0
    ) -> None:
        """Reset the board: state back to power-up, deaf for ``boot_time``, then ``READY``.

        ``noise`` is sent ``noise_delay`` s after the reset (before the banner, if
        ``noise_delay < boot_time``), as a bootloader's output would be: any bytes,
        with or without line ends.
        """
        boot = self.boot_time if boot_time is None else check_scalar("boot_time", boot_time)
        delay = check_scalar("noise_delay", noise_delay, nonnegative=True)
        if not isinstance(noise, bytes | bytearray):
            raise ConfigurationError(f"noise must be bytes, got {type(noise).__name__}")
        with self._lock:
            now = self._clock()
            self._power_up(now + boot)
            self._boot_until = now + boot
            self.resets += 1
            if noise:
                self._outbox.append((now + delay, bytes(noise)))
        self._wake()

    def vanish(self, timeout: float = 2.0) -> None:
        """Unplug the board: close the pty so the host's next read or write fails."""
        with self._lock:
            self._vanish_requested = True
        self._wake()
        if not self.vanished.wait(timeout):
            raise RuntimeError("emulator thread did not close the pty in time")

    # ------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Stop the thread and close every fd the emulator opened. Idempotent."""
        self._stop.set()
        self._wake()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        for name in ("_master", "_slave", "_wake_r", "_wake_w"):
            fd = getattr(self, name)
            if fd is not None:
                setattr(self, name, None)
                os.close(fd)
        self.vanished.set()

    def __enter__(self) -> BoardEmulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except (OSError, TypeError):  # closed already
            pass

    # --------------------------------------------------------------- thread
    def _serve(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                if self._vanish_requested:
                    self._close_pty()
                    return
                wait = self._next_wait(self._clock())
            ready, _, _ = select.select([self._master, self._wake_r], [], [], wait)
            if self._wake_r in ready:
                os.read(self._wake_r, 4096)
            data = b""
            if self._master in ready:
                try:
                    data = os.read(self._master, 4096)
                except OSError:  # no slave open right now (EIO): nothing to read
                    data = b""
            with self._lock:
                now = self._clock()
                if data:
                    self._receive(data, now)
                self._run_due(now)

    def _close_pty(self) -> None:
        for name in ("_master", "_slave"):
            fd = getattr(self, name)
            setattr(self, name, None)
            os.close(fd)
        self.vanished.set()

    def _next_wait(self, now: float) -> float:
        due = [t for t, _ in self._pending.values()]
        due.extend(t for t, _ in self._outbox[:1])
        if self._boot_until is not None:
            due.append(self._boot_until)
        if not due:
            return _IDLE_WAIT
        return min(_IDLE_WAIT, max(0.0, min(due) - now))

    def _run_due(self, now: float) -> None:
        if self._boot_until is not None and now >= self._boot_until:
            self._boot_until = None
            self._write(encode_ready(self.identity))
        for finger in (Finger.LEFT, Finger.RIGHT):
            held = self._pending.get(finger)
            if held is not None and held[0] <= now:
                del self._pending[finger]
                self._request_bytes = 0
                self._send_reply(held[1])
        while self._outbox and self._outbox[0][0] <= now:
            self._write(self._outbox.pop(0)[1])

    def _write(self, line: bytes) -> None:
        try:
            os.write(self._master, line)
        except OSError:  # the host is not listening; a real UART would drop it too
            pass

    def _send_reply(self, line: bytes) -> None:
        if self._drop > 0:
            self._drop -= 1
            return
        if self._wrong_seq > 0:
            self._wrong_seq -= 1
            frame = decode_frame(line)
            line = encode_frame((frame.seq + 127) % MAX_SEQ + 1, frame.word, *frame.args)
        if self._corrupt:
            how = self._corrupt.pop(0)
            if how == "truncate":
                line = line[: line.rfind(b" *")] + b"\n"
            elif how == "cut":
                line = line[: len(line) // 2]
            else:
                cc = int(line[-3:-1], 16) ^ 0x5A
                line = line[:-3] + f"{cc:02X}".encode("ascii") + b"\n"
        if self.baudrate is None:
            self._write(line)
            return
        now = self._clock()
        byte_time = 10.0 / self.baudrate
        start = max(now + self._request_bytes * byte_time, self._tx_free)
        self._tx_free = start + len(line) * byte_time
        self._outbox.append((self._tx_free, line))

    def _receive(self, data: bytes, now: float) -> None:
        if self._boot_until is not None:
            return  # the bootloader does not speak our protocol: input is lost
        self._rx += data
        while True:
            nl = self._rx.find(b"\n")
            if nl < 0:
                if len(self._rx) > MAX_LINE - 1:  # the sketch's buffer is full:
                    self._rx.clear()  # drop the rest of this line
                    self._rx_overflow = True
                return
            line = bytes(self._rx[: nl + 1])
            del self._rx[: nl + 1]
            self.requests.append(line)
            self._request_bytes = len(line)
            if self._rx_overflow or len(line) > MAX_LINE:
                self._rx_overflow = False
                self._send_reply(encode_error(UNSOLICITED_SEQ, ErrorCode.OVERFLOW))
                continue
            self._handle_line(line, now)

    def _handle_line(self, line: bytes, now: float) -> None:
        try:
            frame = decode_frame(line)
        except ChecksumError:
            self._send_reply(encode_error(_leading_seq(line), ErrorCode.CHECKSUM))
            return
        except PacketError:
            self._send_reply(encode_error(_leading_seq(line), ErrorCode.ARGS))
            return
        if frame.seq == UNSOLICITED_SEQ:  # seq 0 is the board's, never a request's
            self._send_reply(encode_error(UNSOLICITED_SEQ, ErrorCode.ARGS))
            return
        handler = _HANDLERS.get(frame.word)
        if handler is None:
            self._send_reply(encode_error(frame.seq, ErrorCode.UNKNOWN))
            return
        handler(self, frame, now)

    # ------------------------------------------------------------- commands
    def _cmd_ping(self, frame: Frame, now: float) -> None:
        self._reply_no_args(frame, lambda: encode_ok(frame.seq))

    def _cmd_id(self, frame: Frame, now: float) -> None:
        ident = self.identity
        self._reply_no_args(
            frame, lambda: encode_ok(frame.seq, ident.name, ident.version, ident.serial)
        )

    def _cmd_friction(self, frame: Frame, now: float) -> None:
        try:
            if len(frame.args) != 2:
                raise PacketError("F needs two arguments")
            finger = parse_finger_token(frame.args[0])
            surface = parse_friction_token(frame.args[1])
        except PacketError:
            self._send_reply(encode_error(frame.seq, ErrorCode.ARGS))
            return
        if self._surface[finger] is not surface:
            self._surface[finger] = surface
            self._moving_until[finger] = now + self.switch_time
        reply = encode_ok(frame.seq, "F", finger_token(finger), friction_token(surface))
        due = self._moving_until[finger]
        if due <= now:
            self._pending.pop(finger, None)
            self._send_reply(reply)
        else:
            # A resend replaces the older request's held-back confirmation, as in the sketch.
            self._pending[finger] = (due, reply)

    def _cmd_friction_query(self, frame: Frame, now: float) -> None:
        def tokens():
            out = []
            for finger in (Finger.LEFT, Finger.RIGHT):
                moving = "M" if self._moving_until[finger] > now else ""
                out.append(moving + friction_token(self._surface[finger]))
            return encode_ok(frame.seq, *out)

        self._reply_no_args(frame, tokens)

    def _cmd_gripper(self, frame: Frame, now: float) -> None:
        if not self._gripper_ok(frame):
            return
        if len(frame.args) != 1 or not frame.args[0].isdigit():
            self._send_reply(encode_error(frame.seq, ErrorCode.ARGS))
            return
        um = int(frame.args[0])
        lo, hi = self.gripper_range
        if not round(lo * 1e6) <= um <= round(hi * 1e6):
            self._send_reply(encode_error(frame.seq, ErrorCode.RANGE))
            return
        self._gripper.move_to(um * 1e-6, now)
        self._send_reply(encode_ok(frame.seq, "G", um))

    def _cmd_gripper_query(self, frame: Frame, now: float) -> None:
        if self._gripper_ok(frame):
            sep = round(self._gripper.position(now) * 1e6)
            rate = round(self._gripper.rate(now) * 1e6)
            self._reply_no_args(frame, lambda: encode_ok(frame.seq, sep, rate))

    def _cmd_stop(self, frame: Frame, now: float) -> None:
        if self._gripper_ok(frame):
            self._gripper.move_to(self._gripper.position(now), now)
            self._reply_no_args(frame, lambda: encode_ok(frame.seq))

    def _gripper_ok(self, frame: Frame) -> bool:
        if not self.gripper_fitted:
            self._send_reply(encode_error(frame.seq, ErrorCode.NO_GRIPPER))
        return self.gripper_fitted

    def _reply_no_args(self, frame: Frame, build: Callable[[], bytes]) -> None:
        if frame.args:
            self._send_reply(encode_error(frame.seq, ErrorCode.ARGS))
        else:
            self._send_reply(build())


_HANDLERS = {
    "PING": BoardEmulator._cmd_ping,
    "ID": BoardEmulator._cmd_id,
    "F": BoardEmulator._cmd_friction,
    "FQ": BoardEmulator._cmd_friction_query,
    "G": BoardEmulator._cmd_gripper,
    "GQ": BoardEmulator._cmd_gripper_query,
    "S": BoardEmulator._cmd_stop,
}


def _leading_seq(line: bytes) -> int:
    """The request's seq if its first token is a valid number, else 0 (as the firmware)."""
    head = line.split(b" ", 1)[0]
    if head.isdigit() and 0 < int(head) <= MAX_SEQ:
        return int(head)
    return UNSOLICITED_SEQ
