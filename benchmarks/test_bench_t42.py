"""Speed of the T42 stack: one controller tick, one plant step (a fresh equilibrium
solve), and simulated seconds per wall second of a regulation episode (>= 20x real time
is the target)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from ihmkit.experiments import T42Controller, T42ControlOptions, run_t42_episode
from ihmkit.servo import PMPGains
from ihmkit.sim import ActuatorState, t42_hand, t42_pinch_angle
from ihmkit.sim.plants import T42Plant

GAINS = PMPGains(0.039, -0.024, -0.44, -17.0)


@pytest.mark.benchmark(group="t42")
def test_controller_tick(benchmark):
    hand = t42_hand("cylinder-3cm", seed=1)
    hand.bus.set_torque(True)
    hand.step(0.2)
    start = hand.bus.read_positions()
    limits = {n: (start[n] - 0.8, start[n] + 0.8) for n in start}
    ctl = T42Controller(hand.bus, hand.pose_source, hand.pose_source.camera, GAINS,
                        T42ControlOptions(), names=("left", "right"), limits=limits,
                        adaptive=True, max_pose_age=1.0)  # fmt: skip
    ctl.measure()
    u, v, a = ctl.features
    ctl.set_target([u + 30.0, v + 10.0, a])

    def tick():
        ctl.measure()
        return ctl.command(hand.clock())

    q = benchmark(tick)
    assert np.all(np.isfinite(q))
    assert q[0] > start["left"] and q[1] < start["right"]  # PMP1 towards +u


@pytest.mark.benchmark(group="t42")
def test_plant_step_with_a_fresh_solve(benchmark):
    q0 = t42_pinch_angle("cylinder-3cm")
    plant = T42Plant("cylinder-3cm", creep=0.0, servo_resolution=0.0, seed=1)
    plant.step(0.0, ActuatorState(0.0, {"left": q0, "right": q0}, {}, {}, {}))
    k = [0]

    def step():  # a 3 mrad servo step each call (an RX tick is 5 mrad): a fresh solve
        k[0] += 1
        d = 0.003 * (k[0] % 2) + 0.05
        plant.step(0.005, ActuatorState(0.0, {"left": q0 + d, "right": q0 - d}, {}, {}, {}))
        return plant.object_pose

    solves = plant.solves
    pose = benchmark(step)
    assert plant.lost is None and math.isfinite(pose.x)
    assert plant.solves - solves >= k[0]  # it really solved at every call


@pytest.mark.benchmark(group="t42")
def test_simulated_seconds_per_wall_second(benchmark):
    result = {}

    def episode():
        hand = t42_hand("cylinder-3cm", seed=3)
        hand.step(0.2)
        u, v, _ = hand.pose_source.camera.features(hand.pose_source.latest().pose)
        wall = time.perf_counter()
        out = run_t42_episode(hand, [(u, v), (u + 45, v), (u + 45, v + 20), (u - 45, v + 20)],
                              adaptive=True)  # fmt: skip
        result["ratio"] = hand.clock() / (time.perf_counter() - wall)
        return out

    out = benchmark.pedantic(episode, rounds=3, iterations=1)
    assert out.reached_all, out.message
    benchmark.extra_info["sim_s_per_wall_s"] = round(result["ratio"], 1)
    print(f"\nsimulated s per wall s: {result['ratio']:.1f}")
