"""Speed of gravity pivoting: one control tick, and simulated seconds per wall second.

The tick is the sliding-mode controller's (Kalman estimate + reference + Eqs. 8-12) on a
ready ``HandState`` (building the state is the loop's cost, not the law's); the aim is
20 us. The simulation runs one paper episode (tool 1, Stribeck plant, 30 fps camera).
"""

from __future__ import annotations

import math
import time

import pytest

from ihmkit.experiments import run_pivot_episode
from ihmkit.sim import PivotPlant, pivot_hand
from ihmkit.sim.plants import paper_tool
from ihmkit.smc import TABLE_II, SlidingModeController, SlidingModeParams
from ihmkit.state import HandState, Pose2D

CONTACT = TABLE_II.contact_separation
PARAMS = SlidingModeParams(CONTACT - 0.006, CONTACT - 0.0005, phi=0.2)
ROUNDS = 3000


def states(period=0.01, frame=1.0 / 30.0):
    """Ticks at 100 Hz of a tool falling at 0.2 rad/s, a camera frame every 1/30 s."""
    out = []
    for k in range(ROUNDS + 1):
        t = k * period
        stamp = math.floor(t / frame) * frame
        pose = Pose2D(0.0, 0.0, math.radians(45.0) - 0.2 * stamp)
        out.append((HandState(t, [CONTACT - 0.001], [0.0], object_pose=pose,
                              names=("gripper",)), stamp))  # fmt: skip
    return out


@pytest.mark.benchmark(group="smc-tick")
def test_sliding_mode_tick(benchmark):
    ctl = SlidingModeController(0.0, PARAMS, period=0.01)
    feed = iter(states())
    ctl.tick(*next(feed))  # builds the reference (python-control) once, outside the timing

    def setup():
        return next(feed), {}

    cmd = benchmark.pedantic(ctl.tick, setup=setup, rounds=ROUNDS, iterations=1)
    assert PARAMS.d_min <= cmd.separation <= PARAMS.d_max
    for state in feed:  # what --benchmark-disable left untimed
        cmd = ctl.tick(*state)
    assert cmd.omega == pytest.approx(-0.2, abs=0.05)  # the estimator follows the fall


@pytest.mark.benchmark(group="smc-sim")
def test_simulated_seconds_per_wall_second(benchmark):
    def episode():
        plant = PivotPlant(paper_tool("tool1"), math.radians(45.0))
        hand = pivot_hand(plant, seed=1, separation=CONTACT - 0.006)
        wall = time.perf_counter()
        ep = run_pivot_episode(hand, 0.0)
        return ep, hand.clock() / (time.perf_counter() - wall)

    ep, speed = benchmark.pedantic(episode, rounds=3, iterations=1)
    benchmark.extra_info["sim_seconds_per_wall_second"] = speed
    assert ep.reason == "completed" and ep.ticks > 900
