"""Experiment runners: one episode of a method on a hand, and sweeps of episodes.

The runners take a hand as its devices (servo bus, boards, pose source, clock, sleep),
so that one episode runs on :class:`ihmkit.sim.SimulatedHand` with any plant, or on a
real hand, unchanged. Sweeps run on any :class:`concurrent.futures.Executor`.

=====================  ================================================================
``run_sweep``          tasks on any executor, records in task order, nothing lost
``task_seeds``         one independent seed per task from a study's seed
``summarize``          mean and std of metrics per group (the papers' tables)
``local_executor``     a process pool for ``--jobs N``
``run_vf_episode``     one VF paper method (planner, servo, hybrid) to one goal
``VFControlOptions``   the VF controllers' parameters
``vf_tasks``           the VF study's tasks (objects x goals x methods x repeats)
``run_vf_task``        one VF study task on a simulated hand (``run_one`` of a sweep)
``vf_table``           the VF study's table, shaped like the paper's Tables 1-4
``plot_vf_episode``    a Fig. 4-style plot of one or more episodes (matplotlib)
=====================  ================================================================
"""

from ihmkit.experiments._sweep import (
    SweepResult,
    local_executor,
    run_sweep,
    summarize,
    task_seeds,
)
from ihmkit.experiments._vf_control import VFControlOptions
from ihmkit.experiments._vf_episode import (
    METHODS,
    REASONS,
    VFEpisodeResult,
    planning_model_planner,
    run_vf_episode,
)
from ihmkit.experiments._vf_plot import plot_vf_episode
from ihmkit.experiments._vf_study import (
    DEFAULT_OBJECTS,
    object_from_spec,
    random_goals,
    run_vf_task,
    standard_goals,
    standard_start,
    vf_table,
    vf_tasks,
)

__all__ = [
    "SweepResult",
    "run_sweep",
    "task_seeds",
    "summarize",
    "local_executor",
    "METHODS",
    "REASONS",
    "VFControlOptions",
    "VFEpisodeResult",
    "planning_model_planner",
    "run_vf_episode",
    "plot_vf_episode",
    "DEFAULT_OBJECTS",
    "object_from_spec",
    "random_goals",
    "run_vf_task",
    "standard_goals",
    "standard_start",
    "vf_table",
    "vf_tasks",
]
