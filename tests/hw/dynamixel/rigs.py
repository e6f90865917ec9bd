"""Devices, markers and helpers shared by the Dynamixel tests (fixtures: conftest.py)."""

import time

import pytest

from ihmkit.hw.dynamixel.control_table import MODELS, MotorConfig

BAUD = 1_000_000
LATENCY_MS = 30.0  # generous reply window for a loaded CI machine
TICK = MODELS["XM430-W350"].rad_per_tick
X_MOTORS = (
    MotorConfig("left", 20, "XM430-W350", position_limits=(-1.0, 1.0), current_limit=1.0),
    MotorConfig(
        "right",
        21,
        "XM430-W350",
        direction=-1,
        offset=0.1,
        position_limits=(-1.0, 1.0),
        current_limit=1.0,
    ),
)
P1_MOTORS = (
    MotorConfig("left", 1, "RX-28", position_limits=(-1.0, 1.0)),
    MotorConfig("right", 2, "MX-28", direction=-1, position_limits=(-1.0, 1.0)),
)
SETUPS = {
    2.0: ({20: "XM430-W350", 21: "XM430-W350"}, X_MOTORS),
    1.0: ({1: "RX-28", 2: "MX-28"}, P1_MOTORS),
}
PROTOCOL_IDS = {2.0: "protocol2", 1.0: "protocol1"}

X_ONLY = pytest.mark.parametrize("rig", [2.0], ids=["protocol2"], indirect=True)
"""Run a test with the ``rig`` fixture on the Protocol 2.0 device only."""
P1_ONLY = pytest.mark.parametrize("rig", [1.0], ids=["protocol1"], indirect=True)
"""Run a test with the ``rig`` fixture on the Protocol 1.0 device only."""


def settle(bus, clock, dt=5.0):
    bus.read_positions()  # the sync write (no reply) is processed before this answers
    clock.advance(dt)


def fault_bound(bus) -> float:
    """Worst case for a read that fails every try: per try 2 * latency + 2 ms plus bytes,
    with half a second of slack for a loaded CI machine (the rigs' resynchronisation
    waits advance the simulated clock, not the wall clock)."""
    return bus.tries * (2 * LATENCY_MS + 2 + 5) / 1000 + 0.5


def real_sleep(dt: float) -> None:
    time.sleep(dt)
