"""The board line protocol: framing, CRC, typed errors on garbled lines."""

import pytest

from ihmkit.errors import ChecksumError, ConfigurationError, PacketError
from ihmkit.hw.board import protocol as bp
from ihmkit.state import Finger, Friction


def test_crc8_check_value():
    # CRC-8/SMBUS catalogue check value
    assert bp.crc8(b"123456789") == 0xF4
    assert bp.crc8(b"") == 0


def test_documented_example_line():
    assert bp.encode_ping(1) == b"1 PING *F7\n"


@pytest.mark.parametrize(
    ("line", "seq", "word", "args"),
    [
        (bp.encode_identify(7), 7, "ID", ()),
        (bp.encode_set_friction(8, Finger.LEFT, Friction.HIGH), 8, "F", ("L", "H")),
        (bp.encode_set_friction(9, Finger.RIGHT, Friction.LOW), 9, "F", ("R", "L")),
        (bp.encode_read_friction(255), 255, "FQ", ()),
        (bp.encode_command_separation(1, 0.0421), 1, "G", ("42100",)),
        (bp.encode_read_separation(2), 2, "GQ", ()),
        (bp.encode_stop(3), 3, "S", ()),
        (bp.encode_ok(4, 12, -5), 4, "OK", ("12", "-5")),
        (bp.encode_error(5, bp.ErrorCode.RANGE), 5, "ERR", ("4", "RANGE")),
    ],
    ids=["id", "fLH", "fRL", "fq", "g", "gq", "s", "ok", "err"],
)
def test_round_trip(line, seq, word, args):
    assert line.endswith(b"\n") and len(line) <= bp.MAX_LINE
    frame = bp.decode_frame(line)
    assert (frame.seq, frame.word, frame.args) == (seq, word, args)


def test_crlf_accepted():
    line = bp.encode_ping(3)
    assert bp.decode_frame(line[:-1] + b"\r\n") == bp.decode_frame(line)


def test_every_single_bit_flip_is_caught():
    line = bp.encode_ok(17, 42100, -3000)
    for i in range(len(line) - 1):  # all bytes but the terminator
        for bit in range(7):
            bad = bytearray(line)
            bad[i] ^= 1 << bit
            with pytest.raises((ChecksumError, PacketError)):
                bp.decode_frame(bytes(bad))


def test_bad_checksum_is_checksum_error():
    line = bp.encode_ok(3)
    with pytest.raises(ChecksumError):
        bp.decode_frame(line[:-3] + b"00\n" if not line.endswith(b"00\n") else line[:-3] + b"01\n")


@pytest.mark.parametrize(
    "line",
    [b"", b"\n", b"1 OK\n", b"1 OK *ZZ\n", b"1 OK *1\n", b"\xff\xfe *00\n", b"x" * 80 + b"\n"],
    ids=["empty", "newline", "no-trailer", "non-hex", "short-cc", "non-ascii", "too-long"],
)
def test_malformed_is_packet_error(line):
    with pytest.raises(PacketError):
        bp.decode_frame(line)


def _with_crc(body: bytes) -> bytes:
    return body + b" *" + f"{bp.crc8(body):02X}".encode() + b"\n"


@pytest.mark.parametrize(
    "body", [b"OK", b"256 OK", b"-1 OK", b"a OK", b"1  OK", b"1 OK\tX"], ids=str
)
def test_bad_fields_with_good_crc_are_packet_errors(body):
    with pytest.raises(PacketError):
        bp.decode_frame(_with_crc(body))


def test_encode_rejects_bad_input():
    with pytest.raises(ConfigurationError):
        bp.encode_frame(256, "PING")
    with pytest.raises(ConfigurationError):
        bp.encode_frame(1, "OK", "a*b")
    with pytest.raises(ConfigurationError):
        bp.encode_frame(1, "OK", "two words")
    with pytest.raises(ConfigurationError):
        bp.encode_frame(1, "OK", "x" * 70)
    with pytest.raises(ConfigurationError):
        bp.encode_command_separation(1, -0.001)
    with pytest.raises(ConfigurationError):
        bp.encode_command_separation(1, float("nan"))


@pytest.mark.parametrize("seq", [True, False, 1.0, "1", None, -1], ids=repr)
def test_encode_rejects_a_seq_that_is_not_an_int(seq):
    with pytest.raises(ConfigurationError, match="seq"):
        bp.encode_frame(seq, "PING")  # True would be sent as b"True PING ..."


@pytest.mark.parametrize("word", [5, None, b"PING"], ids=repr)
def test_encode_rejects_a_word_that_is_not_a_str(word):
    with pytest.raises(ConfigurationError, match="word"):
        bp.encode_frame(1, word)


@pytest.mark.parametrize("line", ["1 PING *F7\n", None, 11, [49]], ids=repr)
def test_decode_rejects_what_is_not_bytes(line):
    with pytest.raises(ConfigurationError, match="bytes"):
        bp.decode_frame(line)


def test_decode_accepts_bytes_like():
    for line in (bytearray(b"1 PING *F7\n"), memoryview(b"1 PING *F7\n")):
        assert bp.decode_frame(line) == bp.Frame(1, "PING")


def test_tokens_refuse_what_is_not_a_finger_or_friction():
    with pytest.raises(ConfigurationError, match="finger"):
        bp.encode_set_friction(1, "bogus", Friction.LOW)
    with pytest.raises(ConfigurationError, match="friction"):
        bp.encode_set_friction(1, Finger.LEFT, "sticky")
    assert bp.encode_set_friction(1, "left", "low") == bp.encode_frame(1, "F", "L", "L")


def test_retryable_codes():
    assert {c for c in bp.ErrorCode if c.retryable} == {
        bp.ErrorCode.CHECKSUM,
        bp.ErrorCode.OVERFLOW,
    }


def test_next_seq_wraps_and_skips_zero():
    assert bp.next_seq(0) == 1
    assert bp.next_seq(254) == 255
    assert bp.next_seq(255) == 1


def test_parse_replies():
    ident = bp.parse_identity(bp.decode_frame(bp.encode_ok(1, "ihmkit_board", "1.2.0", "A1")))
    assert ident == bp.BoardIdentity("ihmkit_board", "1.2.0", "A1")
    ready = bp.decode_frame(bp.encode_ready(ident))
    assert ready.seq == bp.UNSOLICITED_SEQ and ready.is_ready
    assert bp.parse_identity(ready) == ident

    confirm = bp.decode_frame(bp.encode_ok(2, "F", "R", "L"))
    assert bp.parse_friction_confirm(confirm) == (Finger.RIGHT, Friction.LOW)

    reading = bp.parse_friction_reading(bp.decode_frame(bp.encode_ok(3, "H", "ML")))
    assert reading.surfaces == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.LOW}
    assert reading.moving == frozenset({Finger.RIGHT})

    sep, rate = bp.parse_separation_reading(bp.decode_frame(bp.encode_ok(4, 42100, -2500)))
    assert sep == pytest.approx(0.0421) and rate == pytest.approx(-0.0025)

    err = bp.decode_frame(bp.encode_error(5, bp.ErrorCode.NO_GRIPPER, "no gripper"))
    assert err.is_error and err.error_code() == 5 and err.error_text() == "NO_GRIPPER"


@pytest.mark.parametrize(
    ("parser", "args"),
    [
        (bp.parse_friction_confirm, ("F", "X", "H")),
        (bp.parse_friction_confirm, ("G", "L", "H")),
        (bp.parse_friction_reading, ("H",)),
        (bp.parse_friction_reading, ("H", "Q")),
        (bp.parse_separation_reading, ("1.5", "0")),
        (bp.parse_identity, ("a", "b")),
    ],
    ids=["finger", "word", "count", "token", "float", "identity"],
)
def test_parsers_raise_packet_error(parser, args):
    with pytest.raises(PacketError):
        parser(bp.Frame(1, "OK", args))


def test_error_code_of_non_error_frame():
    with pytest.raises(PacketError):
        bp.Frame(1, "OK").error_code()
    assert bp.ErrorCode.CHECKSUM.retryable and not bp.ErrorCode.RANGE.retryable


def test_find_frame_skips_junk_before_a_line():
    line = bp.encode_ok(17, 42100, -3000)
    for junk in [b"", b"17 OK 4", b"\x00\xff", b"0 READY x", b"x" * 100, b"255 ", b"9", b"1"]:
        assert bp.find_frame(junk + line, seqs={17}) == bp.decode_frame(line)
    ready = bp.encode_ready(bp.BoardIdentity("ihmkit_board", "1.0.0", "EMU00001"))
    assert bp.find_frame(b"\x81\xa0bootloader v2 " + ready, seqs={0}).is_ready
    with pytest.raises(ChecksumError):  # a tail with a seq nobody waits for does not count
        bp.find_frame(b"junk" + line, seqs={16, 0})


def test_find_frame_catches_every_single_bit_flip():
    """Searching for a frame within a line does not weaken the CRC's check."""
    replies = {17: bp.encode_ok(17, 42100, -3000), 203: bp.encode_ok(203, "F", "L", "H")}
    for seq, line in replies.items():
        for i in range(len(line) - 1):
            for bit in range(7):
                bad = bytearray(line)
                bad[i] ^= 1 << bit
                if b"\n" in bad[:-1]:
                    continue  # a flip into a line end makes two lines, each checked alone
                with pytest.raises((ChecksumError, PacketError)):
                    bp.find_frame(bytes(bad), seqs={seq, 0})


def test_find_frame_only_takes_board_words_from_a_tail():
    # "4 0 *CC" would be a well-formed frame with the word "0": not a board word.
    body = b"4 0"
    tail = body + b" *" + f"{bp.crc8(body):02X}".encode() + b"\n"
    with pytest.raises((ChecksumError, PacketError)):
        bp.find_frame(b"12 OK 5000x" + tail, seqs={4})
    assert bp.find_frame(tail, seqs={4}).word == "0"  # a whole line is decoded as it is
    assert bp.find_frame(b"12 OK 5000x" + tail, seqs={4}, words={"0"}).word == "0"


def test_find_frame_reports_like_decode_frame():
    with pytest.raises(ChecksumError):
        bp.find_frame(b"1 PING *00\n", seqs={1})
    with pytest.raises(PacketError, match="exceeds"):
        bp.find_frame(b"x" * 100 + b"\n", seqs={1})
    with pytest.raises(ConfigurationError):
        bp.find_frame("1 PING *F7\n", seqs={1})
