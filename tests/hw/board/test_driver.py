"""SerialBoard's public layer, the real pyserial driver against the board emulator on a pty."""

import dataclasses
import logging
import threading
import time

import pytest

from ihmkit.errors import (
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    SafetyLimitError,
)
from ihmkit.hw.board import BoardOptions, SerialBoard
from ihmkit.hw.board.emulator import DEFAULT_IDENTITY
from ihmkit.hw.interfaces import FrictionBoard, GripperBoard
from ihmkit.state import Finger, Friction

from .conftest import REPLY, SWITCH
from .helpers import ScriptedPort


def test_implements_interfaces(rig):
    assert isinstance(rig.board, FrictionBoard)
    assert isinstance(rig.board, GripperBoard)


def test_open_handshakes_and_identifies(rig):
    assert rig.board.identity == DEFAULT_IDENTITY
    assert rig.board.identify() == DEFAULT_IDENTITY
    rtt = rig.board.ping()
    assert 0.0 < rtt < REPLY


def test_friction_set_and_confirm(rig):
    board, emu = rig.board, rig.emu
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}
    start = time.monotonic()
    board.set_friction(Finger.LEFT, Friction.LOW)
    # The board only confirms once the servo has travelled.
    assert time.monotonic() - start >= SWITCH * 0.9
    assert emu.friction == {Finger.LEFT: Friction.LOW, Finger.RIGHT: Friction.HIGH}
    board.set_friction(Finger.RIGHT, Friction.LOW)
    board.set_friction(Finger.LEFT, Friction.HIGH)
    assert board.read_friction() == {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.LOW}


@pytest.mark.parametrize("emu", [{"switch_time": 0.5, "manual_clock": True}], indirect=True)
def test_confirmation_waits_for_the_servo(emu, clock):
    # The emulated servos move only when the manual clock advances.
    clock.advance_to(10.0)  # power-up move done
    with SerialBoard.open(
        emu.port, reply_timeout=0.05, switch_timeout=0.05, tries=2, port_lister=list
    ) as b:
        b.set_friction(Finger.LEFT, Friction.HIGH)  # already there: confirmed at once
        with pytest.raises(CommTimeoutError):
            b.set_friction(Finger.LEFT, Friction.LOW)  # servo frozen: never confirmed
        clock.advance_to(10.6)
        b.set_friction(Finger.LEFT, Friction.LOW)  # arrived: confirmed at once
        assert b.read_friction()[Finger.LEFT] is Friction.LOW


@pytest.mark.parametrize("emu", [{"switch_time": 0.15}], indirect=True)
@pytest.mark.parametrize(
    "rig", [{"reply_timeout": 0.06, "switch_timeout": 0.0, "tries": 10}], indirect=True
)
def test_slow_servo_resends_are_confirmed(rig):
    # The host gives up on each try before the servo has moved and re-sends; the
    # board confirms the newest request once the servo arrives.
    b = rig.board
    b.set_friction(Finger.RIGHT, Friction.LOW)
    assert b.error_counts.get("CommTimeoutError", 0) >= 1
    assert "PacketError" not in b.error_counts
    assert b.read_friction()[Finger.RIGHT] is Friction.LOW


@pytest.mark.parametrize(
    "emu", [{"gripper_speed": 0.05, "initial_separation": 0.05, "manual_clock": True}],
    indirect=True,
)  # fmt: skip
def test_gripper_moves_with_speed_limit(rig, clock):
    b = rig.board
    assert b.read_separation() == pytest.approx((0.05, 0.0))
    b.command_separation(0.03)
    clock.advance_to(0.1)
    sep, rate = b.read_separation()
    assert sep == pytest.approx(0.045, abs=1e-6)
    assert rate == pytest.approx(-0.05, abs=1e-6)
    b.stop()
    clock.advance_to(1.0)
    assert b.read_separation() == pytest.approx((0.045, 0.0), abs=1e-6)
    b.command_separation(0.06)
    clock.advance_to(2.0)
    assert b.read_separation() == pytest.approx((0.06, 0.0), abs=1e-6)


def test_gripper_limits(emu):
    with SerialBoard.open(
        emu.port, reply_timeout=REPLY, separation_range=(0.01, 0.08), port_lister=list
    ) as b:
        sent = len(emu.requests)
        with pytest.raises(SafetyLimitError):
            b.command_separation(0.09)  # refused before sending
        with pytest.raises(ConfigurationError):
            b.command_separation(-0.01)
        assert len(emu.requests) == sent
    with SerialBoard.open(emu.port, reply_timeout=REPLY, port_lister=list) as b:
        with pytest.raises(SafetyLimitError, match="ERR 4"):
            b.command_separation(0.2)  # refused by the board


@pytest.mark.parametrize("emu", [{"gripper": False}], indirect=True)
def test_no_gripper_fitted(rig):
    with pytest.raises(ConfigurationError, match="ERR 5"):
        rig.board.read_separation()
    rig.board.ping()  # the port is still usable


@pytest.mark.parametrize(
    ("finger", "friction"),
    [("bogus", Friction.LOW), (Finger.LEFT, "sticky"), (None, None), (1, 2)],
    ids=["finger", "friction", "none", "ints"],
)
def test_bad_surface_is_refused_before_sending(rig, finger, friction):
    sent = len(rig.emu.requests)
    with pytest.raises(ConfigurationError):
        rig.board.set_friction(finger, friction)
    assert len(rig.emu.requests) == sent
    rig.board.set_friction("left", "low")  # the enums' values are accepted
    assert rig.emu.friction[Finger.LEFT] is Friction.LOW


@pytest.mark.parametrize("tries", [True, False, 0, -1, 1.5, "3"])
def test_bad_tries_are_refused(tries):
    with pytest.raises(ConfigurationError, match="tries"):
        SerialBoard(ScriptedPort(lambda frame: b""), tries=tries)
    with pytest.raises(ConfigurationError, match="tries"):
        BoardOptions(tries=tries)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"reply_timeout": 0.0},
        {"reply_timeout": float("nan")},
        {"switch_timeout": -1.0},
        {"separation_range": (0.05, 0.01)},
    ],
    ids=["zero-reply", "nan-reply", "negative-switch", "range-reversed"],
)
def test_bad_options_are_refused(kwargs):
    with pytest.raises(ConfigurationError):
        BoardOptions(**kwargs)
    with pytest.raises(ConfigurationError):
        SerialBoard(ScriptedPort(lambda frame: b""), **kwargs)


def test_options_are_frozen_and_replaced_whole():
    board = SerialBoard(ScriptedPort(lambda frame: b""), tries=2, reply_timeout=0.01)
    assert board.options == BoardOptions(tries=2, reply_timeout=0.01)
    with pytest.raises(dataclasses.FrozenInstanceError):
        board.options.tries = 5
    with pytest.raises(AttributeError):
        board.tries = 5  # no mutable public attribute
    board.options = dataclasses.replace(board.options, tries=1)
    assert board.tries == 1
    with pytest.raises(ConfigurationError, match="BoardOptions"):
        board.options = {"tries": 1}
    with pytest.raises(ConfigurationError, match="not both"):
        SerialBoard(ScriptedPort(lambda frame: b""), options=BoardOptions(), tries=2)


def test_replaced_options_change_the_tries(rig):
    rig.board.options = dataclasses.replace(rig.board.options, tries=1, reply_timeout=0.05)
    rig.emu.drop_replies(1)
    with pytest.raises(CommTimeoutError) as info:
        rig.board.ping()
    assert info.value.tries == 1
    rig.board.ping()


def test_close_is_idempotent(rig):
    rig.board.close()
    rig.board.close()
    with pytest.raises(CommunicationError, match="closed"):
        rig.board.ping()


def test_threads_share_the_board(rig):
    board = rig.board
    errors = []

    def work(call):
        try:
            for _ in range(30):
                call()
        except Exception as err:  # pragma: no cover - reported below
            errors.append(err)

    threads = [
        threading.Thread(target=work, args=(board.ping,)),
        threading.Thread(target=work, args=(board.read_separation,)),
        threading.Thread(target=work, args=(board.read_friction,)),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=20)
    assert not errors
    # Interleaved transactions would show up as garbled or misnumbered replies.
    assert not {"ChecksumError", "PacketError"} & set(board.error_counts)


def test_failed_tries_are_logged_at_debug(rig, caplog):
    caplog.set_level(logging.DEBUG, logger="ihmkit.hw.board")
    rig.emu.drop_replies(2)
    rig.board.ping()
    tries = [r for r in caplog.records if "try" in r.getMessage()]
    assert len(tries) == 2
    assert all(r.levelno == logging.DEBUG for r in tries)
    assert all(rig.emu.port in r.getMessage() for r in tries)
