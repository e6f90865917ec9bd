"""Experiment runners: one episode of a method on a hand, and sweeps of episodes.

The runners take a hand as its devices (servo bus, boards, pose source, clock, sleep),
so that one episode runs on :class:`ihmkit.sim.SimulatedHand` with any plant, or on a
real hand, unchanged. Sweeps run on any :class:`concurrent.futures.Executor`.

=====================  ================================================================
``run_sweep``          tasks on any executor, records in task order, nothing lost
``task_seeds``         one independent seed per task from a study's seed
``summarize``          mean and std of metrics per group (the papers' tables)
``local_executor``     a process pool for ``--jobs N``
``run_pivot_episode``  one gravity-pivoting episode (sliding mode or PI) on any hand
``pivot_tasks`` ...    the paper's three tools as sweep tasks, their runner, their plots
=====================  ================================================================
"""

from ihmkit.experiments._pivot_episode import PivotEpisode, run_pivot_episode
from ihmkit.experiments._pivot_study import (
    PAPER_FINAL_ERROR_DEG,
    pivot_tasks,
    plot_pivot_run,
    run_pivot_task,
)
from ihmkit.experiments._sweep import (
    SweepResult,
    local_executor,
    run_sweep,
    summarize,
    task_seeds,
)

__all__ = [
    "SweepResult",
    "run_sweep",
    "task_seeds",
    "summarize",
    "local_executor",
    "PivotEpisode",
    "run_pivot_episode",
    "PAPER_FINAL_ERROR_DEG",
    "pivot_tasks",
    "run_pivot_task",
    "plot_pivot_run",
]
