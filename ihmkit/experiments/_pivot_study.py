"""The gravity-pivoting study: the paper's three tools (Table I) under one controller.

:func:`pivot_tasks` lists one task per tool (picklable dicts, one seed each);
:func:`run_pivot_task` runs one on :func:`ihmkit.sim.pivot_hand` and returns the
record the CLI writes; :func:`plot_pivot_run` draws Figs. 4-9 of the gravity-pivoting
paper for one record. Run them with :func:`ihmkit.experiments.run_sweep`.
"""

from __future__ import annotations

import math
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.experiments._pivot_episode import run_pivot_episode
from ihmkit.experiments._sweep import task_seeds
from ihmkit.smc import TABLE_I, TABLE_II

__all__ = ["PAPER_FINAL_ERROR_DEG", "pivot_tasks", "run_pivot_task", "plot_pivot_run"]

PAPER_FINAL_ERROR_DEG = {"tool1": 0.5, "tool2": 1.0, "tool3": 0.5}
"""The paper's reported final errors (Sec. V; experiment 3 with the narrowed window)."""

REACH_TOLERANCE_DEG = 1.0  # "reached": within the paper's worst final error, not dropped
START_DEG = 45.0  # the tool's start, deg above the horizontal (the paper gives none)
D_MIN_BELOW_CONTACT = 0.0061  # m: d_min sits 6.1 mm inside Table II's zero-force separation


def pivot_tasks(
    *,
    friction: str = "stribeck",
    mass_scale: float = 1.0,
    window_mm: float = 5.5,
    controller: str = "smc",
    seed: int = 0,
    tools: tuple[str, ...] = tuple(TABLE_I),
    keep_trajectory: bool = False,
    seeds: int = 1,
) -> list[dict[str, Any]]:
    """One task per tool and repetition: the paper's experiments with the given options.

    ``seeds`` repetitions of every tool, each with its own task seed (the shared sweep
    runner's :func:`~ihmkit.experiments.task_seeds` of ``seed``; with ``seeds=1`` the
    tasks are those of one study, tool by tool), so that one sweep gives the per-tool
    spread over the camera noise.

    The window is ``[d_min, d_min + window_mm]`` with ``d_min`` 6.1 mm inside the
    separation at which Table II's model loses contact (``f0 / k``), so the paper's
    5.5 mm window ends 0.6 mm inside it (just inside where tool 3 slips out) and a
    narrower one further in (the paper's experiment 3: ``d_max`` lowered 0.5 mm).
    """
    if friction not in ("stribeck", "coulomb"):
        raise ConfigurationError(f"friction must be 'stribeck' or 'coulomb', got {friction!r}")
    if controller not in ("smc", "pi"):
        raise ConfigurationError(f"controller must be 'smc' or 'pi', got {controller!r}")
    scale = check_scalar("mass_scale", mass_scale, positive=True)
    window = check_scalar("window_mm", window_mm, positive=True)
    if window > 1e3 * D_MIN_BELOW_CONTACT + 1.0:
        raise ConfigurationError(
            f"window_mm = {window} would open the fingers 1 mm past first contact; at most "
            f"{1e3 * D_MIN_BELOW_CONTACT + 1.0:.1f} mm"
        )
    unknown = [t for t in tools if t not in TABLE_I]
    if unknown:
        raise ConfigurationError(f"unknown tools {unknown}; the paper's are {sorted(TABLE_I)}")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigurationError(f"seeds must be an int >= 1, got {seeds!r}")
    seed_list = task_seeds(seed, seeds * len(tools))
    return [
        {
            "tool": tool,
            "repeat": i // len(tools),
            "friction": friction,
            "mass_scale": scale,
            "window_mm": window,
            "controller": controller,
            "seed": s,
            "keep_trajectory": keep_trajectory,
        }
        for i, (tool, s) in enumerate(zip(tools * seeds, seed_list, strict=True))
    ]


def run_pivot_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task on a simulated pivoting hand; the record of the CLI's JSON.

    ``reached`` is True when the tool ended within 1 deg of the target (the paper's
    worst final error) without dropping; ``reason`` says how the run ended.
    """
    from ihmkit.sim import PivotPlant, pivot_hand
    from ihmkit.sim.plants import paper_tool

    params = paper_tool(task["tool"], mass_scale=task["mass_scale"], friction=task["friction"])
    d_min = TABLE_II.contact_separation - D_MIN_BELOW_CONTACT
    d_max = d_min + task["window_mm"] * 1e-3
    plant = PivotPlant(params, math.radians(START_DEG))
    hand = pivot_hand(plant, seed=task["seed"], separation=d_min)
    episode = run_pivot_episode(hand, 0.0, controller=task["controller"], d_min=d_min, d_max=d_max)
    record: dict[str, Any] = {
        "tool": task["tool"],
        "controller": task["controller"],
        "friction": task["friction"],
        "mass_scale": task["mass_scale"],
        "window_mm": task["window_mm"],
        "seed": task["seed"],
        "repeat": task.get("repeat", 0),
        "inertia_kg_m2": params.inertia,
        "mass_kg": params.mass,
        **episode.errors_deg(),
        "d_min_m": episode.d_min,
        "d_max_m": episode.d_max,
        "saturated_fraction": episode.saturated_fraction,
        "dropped": episode.dropped,
        "reached": (
            not episode.dropped
            and episode.final_error is not None
            and math.degrees(episode.final_error) <= REACH_TOLERANCE_DEG
        ),
        "reason": episode.reason,
        "message": episode.message,
        "paper_final_error_deg": PAPER_FINAL_ERROR_DEG[task["tool"]],
    }
    if task.get("keep_trajectory"):
        record["trajectory"] = episode.trajectory
    return record


def plot_pivot_run(record: dict[str, Any], path) -> None:
    """Figs. 4-9 of the paper for one run: the angle and its reference (top), the
    command ``u_d`` and the finger separation ``d`` (bottom); saved to ``path``."""
    from ihmkit._optional import require

    matplotlib = require("matplotlib")
    matplotlib.use("Agg")
    plt = require("matplotlib.pyplot")
    traj = record.get("trajectory")
    if not traj:
        raise ConfigurationError("the record has no trajectory (run with keep_trajectory)")
    t = traj["t"]
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 6.0))
    top.plot(t, [math.degrees(v) for v in traj["theta"]], label=r"$\theta$ (measured)")
    top.plot(t, [math.degrees(v) for v in traj["theta_d"]], "--", label=r"$\theta_d$")
    top.set_ylabel("angle [deg]")
    end = "dropped" if record["dropped"] else f"final error {record['final_error_deg']:.2f} deg"
    top.set_title(
        f"{record['tool']} ({record['controller']}, {record['friction']}, "
        f"window {record['window_mm']:.1f} mm): {end}"
    )
    top.legend()
    bottom.plot(t, [1e3 * v for v in traj["u_d"]], label=r"$u_d$")
    bottom.plot(t, [1e3 * v for v in traj["separation"]], label=r"$d$ (measured)")
    for bound in (record["d_min_m"], record["d_max_m"]):
        bottom.axhline(1e3 * bound, color="grey", lw=0.8, ls=":")
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("finger separation [mm]")
    bottom.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
