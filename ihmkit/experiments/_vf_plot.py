"""Fig. 4 of the VF paper: the object's path from start to goal, per method.

Matplotlib is imported inside :func:`plot_vf_episode` (an optional extra); without it
the function raises :class:`~ihmkit.errors.MissingDependencyError`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from ihmkit.errors import ConfigurationError

__all__ = ["plot_vf_episode"]

_STYLE = {"planner": "tab:orange", "servo": "tab:blue", "hybrid": "tab:green"}


def _arrays(run) -> tuple[str, np.ndarray, np.ndarray, np.ndarray, object]:
    """(method, trajectory (n, 4), planned (p, 3), via (v, 3), goal [x, y]) of a result
    or of a study record that kept its trajectory."""
    if isinstance(run, Mapping):
        goal = run.get("goal_pose") or run.get("goal")
        return (
            str(run.get("method")),
            np.asarray(run.get("trajectory", ()), float).reshape(-1, 4),
            np.asarray(run.get("planned", ()), float).reshape(-1, 3),
            np.asarray(run.get("via", ()), float).reshape(-1, 3),
            None if goal is None else goal[:2],
        )
    goal = None if run.goal is None else [run.goal.x, run.goal.y]
    return run.method, run.trajectory, run.planned, run.via_points, goal


def plot_vf_episode(runs: Sequence, path: str | os.PathLike, *, title: str = "") -> str:
    """Draw episodes as the VF paper's Fig. 4 and save the figure to ``path``.

    Each run (a :class:`~ihmkit.experiments.VFEpisodeResult`, or a study record with
    its trajectory) adds its executed path (camera poses); a run with a plan adds the
    planned path and its via points. The start and the goal are marked. Positions in cm.

    Returns the path written.
    """
    from ihmkit._optional import require

    matplotlib = require("matplotlib")

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = list(runs)
    if not runs:
        raise ConfigurationError("plot_vf_episode needs at least one run")
    fig, ax = plt.subplots(figsize=(6.0, 5.5))
    goal = None
    try:
        for run in runs:
            method, traj, planned, via, g = _arrays(run)
            goal = g if g is not None else goal
            colour = _STYLE.get(method, None)
            if len(planned):
                ax.plot(planned[:, 0] * 100, planned[:, 1] * 100, "--", color=colour, lw=1,
                        alpha=0.7, label=f"{method}: planned path")  # fmt: skip
            if len(via):
                ax.plot(via[:, 0] * 100, via[:, 1] * 100, "s", color=colour, ms=4, mfc="none",
                        label=f"{method}: via points")  # fmt: skip
            if len(traj):
                ax.plot(traj[:, 1] * 100, traj[:, 2] * 100, "-", color=colour, lw=1.5,
                        label=f"{method}: executed")  # fmt: skip
                ax.plot(traj[0, 1] * 100, traj[0, 2] * 100, "ko", ms=5)
        if goal is not None:
            ax.plot(goal[0] * 100, goal[1] * 100, "r*", ms=14, label="goal")
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        ax.set_title(title or "object path (start: black dot)", fontsize=9)
        fig.tight_layout()
        try:
            fig.savefig(path, dpi=110)
        except OSError as err:
            raise ConfigurationError(f"cannot write the plot to {str(path)!r}: {err}") from err
    finally:
        plt.close(fig)
    return str(path)
