"""The ihmkit board line protocol: pure encode / decode functions, no I/O.

The friction-switch / gripper board (firmware in ``examples/firmware/ihmkit_board``)
speaks ASCII lines at 57600 baud, 8N1. Every line, in both directions, is::

    <seq> <WORD> [<arg> ...] *<CC>\\n

* ``seq`` - decimal sequence number. The host numbers its requests 1..255 (wrapping
  255 -> 1); the board echoes the number of the request in its reply. ``0`` is
  reserved for lines the board sends unprompted (``READY``) and for replies to
  requests whose ``seq`` it could not read.
* ``WORD`` - the command (host -> board) or ``OK`` / ``ERR`` / ``READY`` (board -> host).
* ``args`` - tokens separated by single spaces, printable ASCII without ``*``.
* ``CC`` - CRC-8 (polynomial 0x07, initial value 0x00, no reflection, no final XOR;
  "CRC-8/SMBUS") of every byte before the ``" *"``, two upper-case hex digits.
  ``"1 PING"`` has CRC ``0xF7``, so the line is ``1 PING *F7`` (check value:
  ``crc8(b"123456789") == 0xF4``).
* A line ends with ``\\n``; a ``\\r`` before it is ignored. Lines are at most
  :data:`MAX_LINE` bytes including the terminator.

Commands (host -> board) and their replies:

============================  =====================================  ===============================
request                       reply                                  meaning
============================  =====================================  ===============================
``<s> PING``                  ``<s> OK``                             liveness check
``<s> ID``                    ``<s> OK <name> <version> <serial>``   firmware name, version, serial
``<s> F <L|R> <H|L>``         ``<s> OK F <L|R> <H|L>``               set a finger's surface; the
                                                                     reply is sent only once the
                                                                     hobby servo has moved (~0.5 s)
``<s> FQ``                    ``<s> OK <left> <right>``              surfaces: ``H``, ``L``, or
                                                                     ``MH`` / ``ML`` while moving
``<s> G <um>``                ``<s> OK G <um>``                      command gripper separation, um
``<s> GQ``                    ``<s> OK <um> <um/s>``                 separation and signed rate
``<s> S``                     ``<s> OK``                             stop the gripper where it is
============================  =====================================  ===============================

After a reset the firmware prints ``0 READY <name> <version> <serial> *CC``. A request
the board cannot serve gets ``<s> ERR <code> <text>`` (:class:`ErrorCode`); a request
whose checksum fails gets ``<s> ERR 1 CHECKSUM`` when its ``seq`` is readable. Every
command is idempotent (absolute set points), so the host may resend it with a fresh
``seq`` after a timeout; a late reply to an earlier try is recognised by its ``seq``.

Wire units are integers (micrometres, micrometres per second); the functions that
build or parse them take and return SI units (m, m/s).

Details a peer needs (the sketch is the reference; the emulator matches it byte for byte)
----------------------------------------------------------------------------------------

``MH`` / ``ML``
    name the surface the servo is moving *to* (the set point of the last ``F``), not
    the one it left. ``FQ`` says ``MH`` after power-up until the first move is done.
Setting a surface to its present value
    does not move the servo. If that surface is at rest the ``OK F`` comes at once; if
    it is still travelling to that same value, the reply waits until it arrives.
Resending ``F``
    a board holds at most one unconfirmed ``F`` *per finger*. A resend for the same
    finger replaces that finger's pending confirmation (only the newest ``seq`` is
    answered); an ``F`` for the other finger never touches it: both are confirmed,
    each when its own servo arrives, possibly in the other order.
A garbled request
    gets ``ERR 1 CHECKSUM`` (bad CRC) or ``ERR 3 ARGS`` (no ``" *CC"`` trailer, empty
    tokens), numbered with the request's ``seq`` if its first token is a number
    1..255 followed by a space, else with ``seq`` 0. A request numbered ``0`` gets
    ``0 ERR 3 ARGS``. A line longer than :data:`MAX_LINE` gets ``0 ERR 6 OVERFLOW``.
The line limit
    counts every byte of the line, the optional ``\\r`` included, and the ``\\n``: at
    most 63 bytes before the ``\\n``.
The gripper's range, speed and rate sign
    are compile-time constants of the sketch (``GRIPPER_MIN_UM``, ``GRIPPER_MAX_UM``,
    ``GRIPPER_SPEED_UM_S``; the emulator's ``gripper_range`` and ``gripper_speed``);
    they are not readable over the wire, so give the host the same range
    (``SerialBoard(separation_range=...)``). ``G`` outside the range gets
    ``ERR 4 RANGE``. The rate in ``GQ`` is positive while the separation grows
    (opening), negative while it shrinks, 0 at the set point.

What a host may meet on its input: bytes that are not lines at all (a bootloader's
output before ``READY``, a line cut off by a reset or an unplugged cable). The host
finds a frame *within* a line (:func:`find_frame`), so neither noise before a line nor
an unterminated fragment glued onto the next line hides it.
"""

from __future__ import annotations

import enum
from collections.abc import Collection
from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ChecksumError, ConfigurationError, PacketError
from ihmkit.state import Finger, Friction

__all__ = [
    "DEFAULT_BAUDRATE",
    "MAX_LINE",
    "MAX_SEQ",
    "UNSOLICITED_SEQ",
    "BOARD_WORDS",
    "ErrorCode",
    "Frame",
    "BoardIdentity",
    "FrictionReading",
    "crc8",
    "encode_frame",
    "decode_frame",
    "find_frame",
    "next_seq",
    "encode_ping",
    "encode_identify",
    "encode_set_friction",
    "encode_read_friction",
    "encode_command_separation",
    "encode_read_separation",
    "encode_stop",
    "encode_ok",
    "encode_error",
    "encode_ready",
    "parse_identity",
    "parse_friction_confirm",
    "parse_friction_reading",
    "parse_separation_reading",
    "finger_token",
    "friction_token",
    "parse_finger_token",
    "parse_friction_token",
    "metres_to_um",
]

DEFAULT_BAUDRATE = 57600
"""Line rate of the board, baud (8N1)."""

MAX_LINE = 64
"""Longest line (bytes, terminator included) either side may send."""

MAX_SEQ = 255
"""Largest sequence number; host numbers run 1..MAX_SEQ."""

UNSOLICITED_SEQ = 0
"""The ``seq`` of lines the board sends without a request (``READY``)."""

BOARD_WORDS = frozenset({"OK", "ERR", "READY"})
"""The words a board sends (requests carry command words)."""

_MAX_UM = 10_000_000  # 10 m: far beyond any gripper, keeps the firmware's long safe


class ErrorCode(enum.IntEnum):
    """Codes the board sends in ``ERR <code> <text>``."""

    CHECKSUM = 1
    """The request's checksum failed (the line was garbled on the wire)."""
    UNKNOWN = 2
    """Unknown command word."""
    ARGS = 3
    """Wrong number or form of arguments."""
    RANGE = 4
    """An argument is out of the board's range."""
    NO_GRIPPER = 5
    """The board has no gripper fitted."""
    OVERFLOW = 6
    """The request was longer than :data:`MAX_LINE`."""

    @property
    def retryable(self) -> bool:
        """True for wire faults a resend may cure (the driver resends on exactly these)."""
        return self in (ErrorCode.CHECKSUM, ErrorCode.OVERFLOW)


@dataclass(frozen=True, slots=True)
class Frame:
    """One decoded line: its sequence number, word and argument tokens."""

    seq: int
    word: str
    args: tuple[str, ...] = ()

    @property
    def is_ok(self) -> bool:
        return self.word == "OK"

    @property
    def is_error(self) -> bool:
        return self.word == "ERR"

    @property
    def is_ready(self) -> bool:
        return self.word == "READY"

    def error_code(self) -> int:
        """The numeric code of an ``ERR`` frame; raises :class:`PacketError` otherwise."""
        if not self.is_error or not self.args:
            raise PacketError(f"not an ERR frame with a code: {self}")
        try:
            return int(self.args[0])
        except ValueError as err:
            raise PacketError(f"ERR code is not an integer: {self.args[0]!r}") from err

    def error_text(self) -> str:
        """The human-readable text of an ``ERR`` frame (may be empty)."""
        return " ".join(self.args[1:])


@dataclass(frozen=True, slots=True)
class BoardIdentity:
    """What ``ID`` (and ``READY``) report: firmware name, version and serial number."""

    name: str
    version: str
    serial: str


@dataclass(frozen=True, slots=True)
class FrictionReading:
    """Both surfaces as ``FQ`` reports them; ``moving`` lists fingers still travelling."""

    surfaces: dict[Finger, Friction]
    moving: frozenset[Finger]


def crc8(data: bytes) -> int:
    """CRC-8/SMBUS (poly 0x07, init 0, no reflection) of ``data``, an int 0..255."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def _check_token(token: str) -> str:
    if not token or any(c == "*" or not (33 <= ord(c) <= 126) for c in token):
        raise ConfigurationError(f"protocol token must be printable ASCII without '*': {token!r}")
    return token


def encode_frame(seq: int, word: str, *args: object) -> bytes:
    """Build one line ``b"<seq> <word> <args> *<CC>\\n"``.

    Parameters
    ----------
    seq : int
        Sequence number, 0..:data:`MAX_SEQ` (an int, not a bool).
    word : str
        Command or reply word.
    *args : object
        Argument tokens; each ``str()`` must be printable ASCII without spaces or ``*``.

    Raises
    ------
    ConfigurationError
        If ``seq`` is not an int in range, ``word`` is not a str, a token is
        malformed, or the line exceeds :data:`MAX_LINE`.
    """
    if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= MAX_SEQ:
        raise ConfigurationError(f"seq must be an int in 0..{MAX_SEQ}, got {seq!r}")
    if not isinstance(word, str):
        raise ConfigurationError(f"word must be a str, got {word!r}")
    tokens = [str(seq), _check_token(word), *(_check_token(str(a)) for a in args)]
    body = " ".join(tokens).encode("ascii")
    line = body + b" *" + f"{crc8(body):02X}".encode("ascii") + b"\n"
    if len(line) > MAX_LINE:
        raise ConfigurationError(f"line is {len(line)} bytes, more than MAX_LINE={MAX_LINE}")
    return line


def decode_frame(line: bytes) -> Frame:
    """Parse one line (with or without its terminator) into a :class:`Frame`.

    Parameters
    ----------
    line : bytes, bytearray or memoryview
        The raw line as read from the port.

    Raises
    ------
    ConfigurationError
        If ``line`` is not bytes-like (a ``str`` must be encoded first).
    ChecksumError
        If the line is well formed but its CRC does not match.
    PacketError
        If the line is empty, too long, not ASCII, lacks the ``*CC`` trailer, or its
        ``seq`` is not a number in 0..:data:`MAX_SEQ`.
    """
    if not isinstance(line, bytes | bytearray | memoryview):
        raise ConfigurationError(f"decode_frame needs bytes, got {type(line).__name__}")
    raw = bytes(line)
    if len(raw) > MAX_LINE:
        raise PacketError(f"line of {len(raw)} bytes exceeds MAX_LINE={MAX_LINE}: {raw[:24]!r}...")
    raw = raw.rstrip(b"\n").rstrip(b"\r")
    star = raw.rfind(b" *")
    if star < 0 or len(raw) - star != 4:
        raise PacketError(f"line has no ' *CC' checksum trailer: {raw!r}")
    body, hex_cc = raw[:star], raw[star + 2 :]
    if any(c not in b"0123456789ABCDEF" for c in hex_cc):
        raise PacketError(f"checksum must be two upper-case hex digits: {raw!r}")
    try:
        text = body.decode("ascii")
        sent = int(hex_cc.decode("ascii"), 16)
    except (UnicodeDecodeError, ValueError) as err:
        raise PacketError(f"line is not ASCII or checksum is not hex: {raw!r}") from err
    if not text.isprintable():
        raise PacketError(f"line holds control characters: {raw!r}")
    got = crc8(body)
    if got != sent:
        raise ChecksumError(f"checksum mismatch: line says {sent:02X}, computed {got:02X}: {raw!r}")
    tokens = text.split(" ")
    if len(tokens) < 2 or any(not t for t in tokens):
        raise PacketError(f"line needs '<seq> <WORD>' separated by single spaces: {raw!r}")
    if not tokens[0].isdigit() or not 0 <= int(tokens[0]) <= MAX_SEQ:
        raise PacketError(f"sequence number must be 0..{MAX_SEQ}: {raw!r}")
    return Frame(int(tokens[0]), tokens[1], tuple(tokens[2:]))


def find_frame(
    line: bytes, *, seqs: Collection[int], words: Collection[str] = BOARD_WORDS
) -> Frame:
    """The frame a line ends with, skipping any junk glued in front of it.

    The whole line is decoded first (as :func:`decode_frame`, whatever its ``seq``
    and word). If that fails, each tail of the line's last :data:`MAX_LINE` bytes that
    starts with a digit is tried, longest first; a tail counts only if it decodes,
    its ``seq`` is one of ``seqs`` and its word one of ``words``. Junk in front of a
    line (bootloader noise, an unterminated fragment of a cut-off reply) therefore
    does not hide the line, and a garbled line is not turned into a false frame: a
    tail must carry the number the caller waits for *and* pass the CRC-8, and the
    longest good tail wins, so a frame's own inner tokens never shadow it. (Without
    the ``seqs`` condition, one single-bit error in 300 would pass as a frame with
    another ``seq``: a tail such as ``7 OK ...`` of a garbled ``17 OK ...`` has a
    1-in-256 chance of a matching CRC.)

    Parameters
    ----------
    line : bytes, bytearray or memoryview
        One line as read, terminator included or not, of any length.
    seqs : collection of int
        Sequence numbers a tail may carry (the request's, and 0 for ``READY``).
    words : collection of str
        Words a tail may carry (default :data:`BOARD_WORDS`, what a board sends).

    Raises
    ------
    ChecksumError, PacketError
        Those :func:`decode_frame` raises for the whole line (or, for a line over
        :data:`MAX_LINE` bytes, its length), if no tail qualifies either.
    ConfigurationError
        If ``line`` is not bytes-like.
    """
    if not isinstance(line, bytes | bytearray | memoryview):
        raise ConfigurationError(f"find_frame needs bytes, got {type(line).__name__}")
    raw = bytes(line)
    try:
        return decode_frame(raw)
    except (ChecksumError, PacketError) as err:
        first = err
    tail = raw[-MAX_LINE:]
    starts = {str(seq).encode("ascii") + b" " for seq in seqs}
    for start in range(1, len(tail)):
        if not any(tail.startswith(head, start) for head in starts):
            continue
        try:
            frame = decode_frame(tail[start:])
        except (ChecksumError, PacketError):
            continue
        if frame.word in words and frame.seq in seqs:
            return frame
    raise first


def next_seq(seq: int) -> int:
    """The host's sequence number after ``seq`` (1..MAX_SEQ, wrapping, never 0)."""
    return seq % MAX_SEQ + 1


_FINGER_TOKENS = {Finger.LEFT: "L", Finger.RIGHT: "R"}
_FRICTION_TOKENS = {Friction.HIGH: "H", Friction.LOW: "L"}


def finger_token(finger: Finger) -> str:
    """``"L"`` or ``"R"``; :class:`ConfigurationError` for anything but a finger."""
    try:
        return _FINGER_TOKENS[Finger(finger)]
    except ValueError as err:
        raise ConfigurationError(f"finger must be a Finger, got {finger!r}") from err


def friction_token(friction: Friction) -> str:
    """``"H"`` or ``"L"``; :class:`ConfigurationError` for anything but a friction."""
    try:
        return _FRICTION_TOKENS[Friction(friction)]
    except ValueError as err:
        raise ConfigurationError(f"friction must be a Friction, got {friction!r}") from err


def parse_finger_token(token: str) -> Finger:
    """The finger a wire token names (``"L"``, ``"R"``); :class:`PacketError` otherwise."""
    for finger, tok in _FINGER_TOKENS.items():
        if tok == token:
            return finger
    raise PacketError(f"finger token must be L or R, got {token!r}")


def parse_friction_token(token: str) -> Friction:
    """The surface a wire token names (``"H"``, ``"L"``); :class:`PacketError` otherwise."""
    for friction, tok in _FRICTION_TOKENS.items():
        if tok == token:
            return friction
    raise PacketError(f"friction token must be H or L, got {token!r}")


def metres_to_um(value: float, name: str = "separation") -> int:
    """Convert metres to the wire's integer micrometres (rounded), range-checked."""
    metres = check_scalar(name, value)
    um = round(metres * 1e6)
    if not -_MAX_UM <= um <= _MAX_UM:
        raise ConfigurationError(f"{name} = {metres!r} m is outside the protocol's range")
    return um


def encode_ping(seq: int) -> bytes:
    """``<seq> PING``."""
    return encode_frame(seq, "PING")


def encode_identify(seq: int) -> bytes:
    """``<seq> ID``."""
    return encode_frame(seq, "ID")


def encode_set_friction(seq: int, finger: Finger, friction: Friction) -> bytes:
    """``<seq> F <L|R> <H|L>``."""
    return encode_frame(seq, "F", finger_token(finger), friction_token(friction))


def encode_read_friction(seq: int) -> bytes:
    """``<seq> FQ``."""
    return encode_frame(seq, "FQ")


def encode_command_separation(seq: int, separation: float) -> bytes:
    """``<seq> G <um>`` for a finger separation given in metres."""
    um = metres_to_um(separation)
    if um < 0:
        raise ConfigurationError(f"separation must be >= 0 m, got {separation!r}")
    return encode_frame(seq, "G", um)


def encode_read_separation(seq: int) -> bytes:
    """``<seq> GQ``."""
    return encode_frame(seq, "GQ")


def encode_stop(seq: int) -> bytes:
    """``<seq> S``."""
    return encode_frame(seq, "S")


def encode_ok(seq: int, *args: object) -> bytes:
    """A board reply ``<seq> OK <args>``."""
    return encode_frame(seq, "OK", *args)


def encode_error(seq: int, code: ErrorCode, text: str = "") -> bytes:
    """A board reply ``<seq> ERR <code> <TEXT>`` (text upper-cased, spaces to ``_``)."""
    code = ErrorCode(code)
    words = (text or code.name).upper().replace(" ", "_")
    return encode_frame(seq, "ERR", int(code), words)


def encode_ready(identity: BoardIdentity) -> bytes:
    """The firmware's reset banner ``0 READY <name> <version> <serial>``."""
    return encode_frame(UNSOLICITED_SEQ, "READY", identity.name, identity.version, identity.serial)


def _expect_args(frame: Frame, count: int, what: str) -> tuple[str, ...]:
    if len(frame.args) != count:
        raise PacketError(f"{what} reply needs {count} arguments, got {frame.args!r}")
    return frame.args


def parse_identity(frame: Frame) -> BoardIdentity:
    """Read ``OK <name> <version> <serial>`` (an ``ID`` reply) or a ``READY`` line."""
    if not (frame.is_ok or frame.is_ready):
        raise PacketError(f"expected OK or READY with an identity, got {frame.word!r}")
    name, version, serial = _expect_args(frame, 3, "identity")
    return BoardIdentity(name, version, serial)


def parse_friction_confirm(frame: Frame) -> tuple[Finger, Friction]:
    """Read ``OK F <L|R> <H|L>``, the confirmation of a surface change."""
    args = _expect_args(frame, 3, "friction confirmation")
    if args[0] != "F":
        raise PacketError(f"friction confirmation must start with F, got {args!r}")
    return parse_finger_token(args[1]), parse_friction_token(args[2])


def parse_friction_reading(frame: Frame) -> FrictionReading:
    """Read ``OK <left> <right>``; each ``H``, ``L``, ``MH`` or ``ML`` (moving)."""
    args = _expect_args(frame, 2, "friction state")
    surfaces: dict[Finger, Friction] = {}
    moving: set[Finger] = set()
    for finger, token in zip((Finger.LEFT, Finger.RIGHT), args, strict=True):
        if token.startswith("M") and len(token) == 2:
            moving.add(finger)
            token = token[1:]
        surfaces[finger] = parse_friction_token(token)
    return FrictionReading(surfaces, frozenset(moving))


def parse_separation_reading(frame: Frame) -> tuple[float, float]:
    """Read ``OK <um> <um/s>`` and return ``(separation m, rate m/s)``."""
    args = _expect_args(frame, 2, "separation")
    try:
        um, um_s = int(args[0]), int(args[1])
    except ValueError as err:
        raise PacketError(f"separation reply must hold two integers, got {args!r}") from err
    return um * 1e-6, um_s * 1e-6
