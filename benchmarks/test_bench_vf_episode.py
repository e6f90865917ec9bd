"""Speed of one VF episode: simulated seconds of hand time per wall second.

The whole closed loop: the controller at 30 Hz through the hardware interfaces, the
simulated hand (servos, friction board, camera, VF plant with the default
imperfections) at the study's 7.5 ms step. The issue asks for at least 50x real time and
aims at 200x. ``extra_info["sim_per_wall"]`` is the figure (pytest-benchmark's own
times are per episode). The 60-run sweep's wall time is measured by the documented
command, not here (README, ``ihmkit experiment vf --jobs 2``).
"""

from __future__ import annotations

import time

import pytest

from ihmkit.experiments import run_vf_episode, standard_goals, standard_start
from ihmkit.experiments._vf_study import PLANNER_HAND, SUBSTEP, TRUE_HAND, _grasp, _planner
from ihmkit.sim import vf_sim_hand
from ihmkit.state import Finger

SPEC = "square:0.025"


@pytest.mark.parametrize("method", ["planner", "servo", "hybrid"])
@pytest.mark.benchmark(group="vf-episode")
def test_episode_sim_seconds_per_wall_second(benchmark, method):
    grasp = _grasp(SPEC, 1.0, TRUE_HAND)  # the study's hands: truth, and the planner's
    model = _grasp(SPEC, 1.0, PLANNER_HAND) if method == "planner" else grasp
    start = standard_start(grasp)
    goal = grasp.pose(standard_goals(grasp, start)["goal-2"], Finger.LEFT)
    planner = None if method == "servo" else _planner(SPEC, 1.0, PLANNER_HAND)
    sims, walls = [], []

    def episode():
        hand = vf_sim_hand(grasp, start, seed=2, max_substep=SUBSTEP)
        t0 = time.perf_counter()
        result = run_vf_episode(hand, model, goal, method, planner=planner, log_ticks=False)
        walls.append(time.perf_counter() - t0)
        sims.append(result.time_s)
        return result

    result = benchmark.pedantic(episode, rounds=3, iterations=1, warmup_rounds=1)
    assert result.reason in ("reached", "completed")
    if method != "planner":
        assert result.reached and result.error_m <= 0.003 + 1e-12
    ratio = sum(sims) / sum(walls)
    benchmark.extra_info["sim_seconds"] = result.time_s
    benchmark.extra_info["sim_per_wall"] = round(ratio, 1)
    assert ratio > 1.0  # faster than real time (the figure itself is reported, not asserted)
