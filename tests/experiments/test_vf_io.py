"""Which finger a VF slide position-controls, and swapping it through the devices."""

import math

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.experiments import standard_start
from ihmkit.experiments._vf_io import VFHandIO, opening_finger
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.safety import Watchdog
from ihmkit.kinematics import Polygon, VFGrasp, VFHand
from ihmkit.sim import vf_sim_hand
from ihmkit.sim.plants import VFImperfections
from ihmkit.state import Finger, FrictionMode

L, R = Finger.LEFT, Finger.RIGHT
ON_LEFT, ON_RIGHT = FrictionMode.SLIDE_ON_LEFT, FrictionMode.SLIDE_ON_RIGHT


@pytest.mark.parametrize(
    ("mode", "rate", "expected"),
    [
        # sliding on the right, the left finger holds: it opens turning counter-clockwise
        (ON_RIGHT, +0.1, L),  # object up the right finger: the holding finger drives
        (ON_RIGHT, -0.1, R),  # down: the right finger opens (clockwise) and drives
        # sliding on the left, the right finger holds: it opens turning clockwise
        (ON_LEFT, -0.1, R),  # up the left finger: the holding finger drives
        (ON_LEFT, +0.1, L),  # down: the left finger opens (counter-clockwise)
        (ON_RIGHT, 0.0, L),  # no motion: the mode's default
        (FrictionMode.ROTATE, -0.1, L),  # a turn is the left finger's
    ],
    ids=["right-up", "right-down", "left-up", "left-down", "at-rest", "turn"],
)
def test_the_finger_that_opens_drives(mode, rate, expected):
    assert opening_finger(mode, rate) is expected


@pytest.fixture()
def rig():
    grasp = VFGrasp(VFHand(), Polygon.square(0.025))
    hand = vf_sim_hand(grasp, standard_start(grasp), imperfections=VFImperfections.none(), seed=0)
    io = VFHandIO(hand, grasp.hand, Watchdog(0.5, clock=hand.clock))
    yield hand, io
    hand.close()


def _modes(hand):
    return {n: hand.bus.true_state(n)["mode"] for n in ("left", "right")}


def test_swapping_the_driver_swaps_the_servo_modes_and_moves_no_surface(rig):
    hand, io = rig
    io.set_mode(ON_RIGHT)
    assert io.driver is L
    assert _modes(hand) == {"left": OperatingMode.POSITION, "right": OperatingMode.CURRENT}
    moved = hand.friction_board.switches
    io.set_mode(ON_RIGHT, R)
    assert io.driver is R and io.mode is ON_RIGHT
    assert _modes(hand) == {"left": OperatingMode.CURRENT, "right": OperatingMode.POSITION}
    assert hand.bus.true_state("left")["goal_current"] < 0.0  # the left finger pushes inward
    assert hand.friction_board.switches == moved and io.switches == 0
    here = hand.bus.read_positions(["right"])["right"]
    assert io.goal == pytest.approx(here)
    io.drive(-math.radians(0.5))  # the right finger opens; the left one follows
    assert io.goal == pytest.approx(here - math.radians(0.5))


def test_a_turn_driven_by_the_right_finger_is_refused(rig):
    _, io = rig
    with pytest.raises(ConfigurationError, match="left finger"):
        io.set_mode(FrictionMode.ROTATE, R)
