"""Cost of the VF plant: one plant step in a slide and in a turn, and the simulated hand
around it (servos, board, camera and plant at a 2 ms substep) driven by a 30 Hz tick."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ihmkit.hw.interfaces import OperatingMode
from ihmkit.kinematics import Polygon, VFGrasp, VFHand, rotation_feasible
from ihmkit.sim import ActuatorState, VFImperfections, VFPlant, vf_sim_hand
from ihmkit.state import Finger, FingerSpaceState, FrictionMode

GRASP = VFGrasp(VFHand(), Polygon.square(0.02))
START = FingerSpaceState(0.09, 0.09, 0)


def _actuators(plant, friction, dl=0.0, dr=0.0, t=0.0):
    pos = plant.initial_positions
    names = plant.names
    return ActuatorState(
        t,
        {names[0]: pos[names[0]] + dl, names[1]: pos[names[1]] + dr},
        {},
        {},
        {names[0]: True, names[1]: True},
        friction=friction,
        modes={names[0]: OperatingMode.POSITION, names[1]: OperatingMode.CURRENT},
    )


@pytest.mark.parametrize(
    "imp", [VFImperfections.none(), VFImperfections()], ids=["none", "default"]
)
@pytest.mark.benchmark(group="vf-plant-step")
def test_plant_step_slide(benchmark, imp):
    plant = VFPlant(GRASP, START, imperfections=imp, seed=1)
    acts = [
        _actuators(plant, FrictionMode.SLIDE_ON_RIGHT, dl=-1e-4 * k, t=0.002 * k)
        for k in range(1, 200)
    ]
    it = iter(acts * 1000)

    def step():
        return plant.step(0.002, next(it))

    out = benchmark(step)
    assert plant.lost is None
    assert set(out.positions) == {"right"}  # the follower is imposed, the driver free
    assert plant.state.d_left == pytest.approx(START.d_left, abs=2e-3)


@pytest.mark.benchmark(group="vf-plant-step")
def test_plant_step_turn(benchmark):
    d = np.arange(0.066, 0.13, 0.004)
    cands = [
        FingerSpaceState(float(a), float(b), 0)
        for a in d
        for b in d
        if rotation_feasible(GRASP, FingerSpaceState(float(a), float(b), 0), "cw")
    ]
    start = cands[len(cands) // 2]
    plant = VFPlant(GRASP, start, imperfections=VFImperfections.none(), seed=1)
    # back and forth inside the turn, so that it never ends
    acts = [
        _actuators(plant, FrictionMode.ROTATE, dl=-1e-3 * (k if k < 100 else 200 - k))
        for k in range(1, 200)
    ]
    it = iter(acts * 1000)

    def step():
        return plant.step(0.002, next(it))

    benchmark(step)
    assert plant.lost is None
    assert plant.turning is not None and plant.turning > 0.0


def _episode(hand, seconds, tick=1.0 / 30.0):
    """A slide back and forth at the controller's tick, read through the interfaces."""
    bus = hand.bus
    bus.set_operating_mode("right", OperatingMode.CURRENT)
    bus.write_goal_currents({"right": 0.48})
    bus.set_torque(True)
    hand.step(0.1)  # the first camera frame arrives after the latency
    start = bus.read_positions()["left"]
    n = int(round(seconds / tick))
    for k in range(n):
        state = hand.hand_state(max_pose_age=0.5)
        phase = (k % 90) / 90.0
        goal = start - 0.1 * (phase if phase < 0.5 else 1.0 - phase)
        bus.write_goal_positions({"left": goal})
        hand.clock.sleep(tick)
    return state


@pytest.mark.benchmark(group="vf-hand-episode")
def test_simulated_seconds_per_wall_second(benchmark):
    """20 simulated seconds of the whole hand (default imperfections), 2 ms substeps."""

    def run():
        hand = vf_sim_hand(GRASP, START, seed=2, flat_on=Finger.LEFT)
        t0 = time.perf_counter()
        state = _episode(hand, 20.0)
        wall = time.perf_counter() - t0
        return hand, state, wall

    hand, state, wall = benchmark.pedantic(run, rounds=3, iterations=1)
    assert hand.plant.lost is None
    assert hand.clock() == pytest.approx(20.1)
    assert state.object_pose is not None
    benchmark.extra_info["real_time_factor"] = 20.0 / wall
