"""Rigs for the Dynamixel tests: the real DynamixelBus + dynamixel_sdk against the pty
emulator, one fixture parametrised over the two devices (Protocol 2.0 X series and
Protocol 1.0 MX/RX series); tests on one device only mark it with ``X_ONLY`` or
``P1_ONLY`` (``rigs.py``)."""

import pytest

from ihmkit.hw.dynamixel import DynamixelBus
from ihmkit.hw.dynamixel.emulator import DxlEmulator
from ihmkit.sim import SimClock

from .rigs import BAUD, LATENCY_MS, SETUPS


@pytest.fixture
def clock():
    return SimClock()


@pytest.fixture
def make_rig(clock):
    """``make_rig(protocol, **bus_kwargs) -> (emulator, bus)``, both closed afterwards.

    The bus runs in the emulator's simulated time (``clock``) and sleeps by advancing
    it, unless ``sleep=`` says otherwise.
    """
    opened = []

    def make(protocol, *, servos=None, motors=None, positions=None, **kwargs):
        default_servos, default_motors = SETUPS[protocol]
        emu = DxlEmulator(
            servos or default_servos, protocol=protocol, clock=clock, positions=positions
        )
        opened.append(emu)
        kwargs.setdefault("latency_ms", LATENCY_MS)
        kwargs.setdefault("clock", clock)
        kwargs.setdefault("sleep", clock.advance)
        bus = DynamixelBus.open(
            emu.port, BAUD, motors or default_motors, protocol=protocol, **kwargs
        )
        opened.append(bus)
        return emu, bus

    yield make
    for thing in reversed(opened):
        thing.close()


@pytest.fixture(params=[2.0, 1.0], ids=["protocol2", "protocol1"])
def rig(request, make_rig):
    """``(emulator, bus)`` of one device; both protocols unless X_ONLY / P1_ONLY."""
    return make_rig(request.param)
