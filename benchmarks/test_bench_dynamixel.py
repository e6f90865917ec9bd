"""Throughput of the real DynamixelBus + dynamixel_sdk through the pty emulator:
one read-positions + write-positions cycle of two servos."""

from __future__ import annotations

import pytest

from ihmkit.hw.dynamixel import DynamixelBus
from ihmkit.hw.dynamixel.control_table import MotorConfig
from ihmkit.hw.dynamixel.emulator import DxlEmulator
from ihmkit.sim import SimClock

pytest.importorskip("dynamixel_sdk")

MOTORS = {
    2.0: (
        {20: "XM430-W350", 21: "XM430-W350"},
        (MotorConfig("left", 20, "XM430-W350"), MotorConfig("right", 21, "XM430-W350")),
    ),
    1.0: (
        {1: "MX-28", 2: "MX-28"},
        (MotorConfig("left", 1, "MX-28"), MotorConfig("right", 2, "MX-28")),
    ),
}


@pytest.fixture(params=[2.0, 1.0], ids=["protocol2", "protocol1"])
def rig(request):
    servos, motors = MOTORS[request.param]
    clock = SimClock()  # frozen time: the servos hold still, so every read is exact
    with DxlEmulator(servos, protocol=request.param, clock=clock) as emu:
        bus = DynamixelBus.open(
            emu.port, 1_000_000, motors, protocol=request.param, latency_ms=16.0, clock=clock
        )
        try:
            bus.set_torque(True)
            goals = {"left": 0.1, "right": -0.2}
            bus.write_goal_positions(goals)
            bus.read_positions()
            clock.advance(5.0)
            yield emu, bus, goals
        finally:
            bus.close()


@pytest.mark.benchmark(group="hw-cycle-two-servos")
def test_dynamixel_pty_read_write_cycle(benchmark, rig):
    emu, bus, goals = rig
    tick = bus.motors["left"].spec.rad_per_tick

    def cycle():
        positions = bus.read_positions()
        bus.write_goal_positions(goals)
        return positions

    positions = benchmark(cycle)
    assert positions == pytest.approx(goals, abs=tick)
    assert emu.register(bus.motors["left"].id, "goal_position") == bus.motors[
        "left"
    ].joint_to_ticks(0.1)
    # On a loaded machine a reply can miss its window and be retried (counted in
    # bus.error_counts); the values read must be right regardless.
