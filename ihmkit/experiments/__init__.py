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
``DEFAULT_WINDOW``     its default ``(d_min, d_max)``, m
``pivot_tasks`` ...    the paper's three tools as sweep tasks, their runner, their plots
``run_t42_episode``    one T42 visual-servoing episode (regulation or tracking)
``t42_tasks``          the T42 paper's experiments as sweep tasks (``run_t42_task``)
``run_vf_episode``     one VF paper method (planner, servo, hybrid) to one goal
``VFControlOptions``   the VF controllers' parameters
``vf_tasks``           the VF study's tasks (objects x goals x methods x repeats)
``run_vf_task``        one VF study task on a simulated hand (``run_one`` of a sweep)
``vf_table``           the VF study's table, shaped like the paper's Tables 1-4
``plot_vf_episode``    a Fig. 4-style plot of one or more episodes (matplotlib)
``VF_SUBSTEP``         the VF study's simulation substep, s; ``VF_METRICS`` its table's
``VF_HANDS``           the lab's two VF hand geometries by name (the study's true hand
                       and the one its planner is told)
=====================  ================================================================
"""

from ihmkit.experiments._pivot_episode import DEFAULT_WINDOW, PivotEpisode, run_pivot_episode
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
from ihmkit.experiments._t42_control import T42Controller, T42ControlOptions
from ihmkit.experiments._t42_episode import run_t42_episode
from ihmkit.experiments._t42_plots import plot_t42_runs
from ihmkit.experiments._t42_probe import probe_pmp_gains
from ihmkit.experiments._t42_results import SetPointResult, T42EpisodeResult, TrackingReference
from ihmkit.experiments._t42_study import (
    PAPER_ADAPTIVE,
    PAPER_REGULATION,
    PAPER_SETTLING,
    PAPER_TABLE_I,
    SET_POINTS_XTHETA,
    SET_POINTS_XY,
    SET_POINTS_YTHETA,
    T42_CASES,
    TRACKING_POSITIONS,
    run_t42_task,
    t42_tasks,
)
from ihmkit.experiments._vf_episode import METHODS, REASONS, run_vf_episode
from ihmkit.experiments._vf_options import VFControlOptions
from ihmkit.experiments._vf_plot import plot_vf_episode
from ihmkit.experiments._vf_result import VFEpisodeResult
from ihmkit.experiments._vf_setup import planning_model_planner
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
from ihmkit.experiments._vf_study import HANDS as VF_HANDS
from ihmkit.experiments._vf_study import METRICS as VF_METRICS
from ihmkit.experiments._vf_study import SUBSTEP as VF_SUBSTEP

__all__ = [
    "DEFAULT_WINDOW",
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
    "run_t42_episode",
    "probe_pmp_gains",
    "TrackingReference",
    "T42EpisodeResult",
    "SetPointResult",
    "T42ControlOptions",
    "T42Controller",
    "t42_tasks",
    "run_t42_task",
    "plot_t42_runs",
    "T42_CASES",
    "SET_POINTS_XY",
    "SET_POINTS_XTHETA",
    "SET_POINTS_YTHETA",
    "TRACKING_POSITIONS",
    "PAPER_REGULATION",
    "PAPER_SETTLING",
    "PAPER_ADAPTIVE",
    "PAPER_TABLE_I",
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
    "VF_METRICS",
    "VF_SUBSTEP",
    "VF_HANDS",
]
