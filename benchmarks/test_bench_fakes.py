"""Throughput of the in-memory servo fake: one read + write cycle of two servos."""

from __future__ import annotations

import pytest

from ihmkit.hw.fakes import FakeMotor, FakeServoBus


@pytest.fixture
def bus():
    b = FakeServoBus([FakeMotor("left", 20, position=0.1), FakeMotor("right", 21, position=-0.2)])
    b.set_torque(True)
    return b


@pytest.mark.benchmark(group="hw-cycle-two-servos")
def test_fake_bus_read_write_cycle(benchmark, bus):
    goals = {"left": 0.1, "right": -0.2}

    def cycle():
        positions = bus.read_positions()
        bus.write_goal_positions(goals)
        return positions

    positions = benchmark(cycle)
    assert positions == pytest.approx({"left": 0.1, "right": -0.2})
    assert bus.true_state("left")["goal_position"] == 0.1
    assert bus.true_state("right")["goal_position"] == -0.2
