"""Plots of T42 runs like the paper's Figs. 8 (regulation paths) and 10 (tracking)."""

from __future__ import annotations

import os
from typing import Any

from ihmkit._optional import require

__all__ = ["plot_t42_runs"]


def _axes(plt, title: str):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.set_title(title)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.invert_yaxis()  # image rows grow downwards
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    return fig, ax


def plot_t42_runs(runs: list[dict[str, Any]], directory: str) -> list[str]:
    """Write one PNG per regulation or tracking run that kept its trajectory, and one
    overlay of the first adaptive and non-adaptive trials (Fig. 8). Returns the paths."""
    matplotlib = require("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(directory, exist_ok=True)
    written: list[str] = []
    firsts: dict[bool, dict[str, Any]] = {}
    for run in runs:
        traj = run.get("trajectory")
        if not traj:
            continue
        case = run["case"]
        if case == "adaptive":
            firsts.setdefault(bool(run["adaptive"]), run)
            continue
        title = f"{run['object']} {case} ({run.get('reason')})"
        fig, ax = _axes(plt, title)
        if case.startswith("track-"):
            ax.plot(traj["u_ref"], traj["v_ref"], color="green", lw=1.0, label="reference")
            ax.plot(traj["u"], traj["v"], color="red", lw=0.8, label="object")
        else:
            ax.plot(traj["u"], traj["v"], color="red", lw=0.8, label="object")
            if case == "regulation-xy":
                for i, (u, v) in enumerate(run.get("set_points_px", []), start=1):
                    ax.plot(u, v, "k+")
                    ax.annotate(str(i), (u, v), textcoords="offset points", xytext=(4, 4))
        ax.legend(loc="best", fontsize=8)
        path = os.path.join(directory, f"{run['object']}_{case}_{run.get('seed')}.png")
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    if firsts:
        fig, ax = _axes(plt, "regulation with and without adaptation (Fig. 8)")
        for flag, color in ((False, "tab:blue"), (True, "tab:red")):
            run = firsts.get(flag)
            if run is None:
                continue
            traj = run["trajectory"]
            name = "adaptive, Eq. (20)" if flag else "Eq. (16)"
            ax.plot(traj["u"], traj["v"], color=color, lw=0.8, label=name)
            for i, (u, v) in enumerate(run.get("set_points_px", []), start=1):
                ax.plot(u, v, "k+")
                if not flag:
                    ax.annotate(str(i), (u, v), textcoords="offset points", xytext=(4, 4))
        ax.legend(loc="best", fontsize=8)
        path = os.path.join(directory, "adaptive_comparison.png")
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written
