"""``ihmkit experiment smc``: gravity pivoting of the paper's three tools in simulation."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["register"]

_METRICS = (
    "final_error_deg", "rms_error_deg", "max_error_deg", "saturated_fraction", "reached",
    "dropped",
)  # fmt: skip


def register(studies: argparse._SubParsersAction) -> None:
    parser = studies.add_parser(
        "smc",
        help="gravity pivoting with sliding-mode control (the paper's Table I tools)",
        description="Turn each of the paper's three tools (Table I) from 45 deg to the "
        "horizontal by opening a parallel gripper, with the Table II sliding-mode controller "
        "(or the PI baseline), on a simulated pinch grasp with stiction, the Stribeck effect "
        "and a 30 fps camera with noise and latency.",
    )
    parser.add_argument("--friction", choices=("coulomb", "stribeck"), default="stribeck",
                        help="the plant's friction (default %(default)s)")  # fmt: skip
    parser.add_argument("--mass-scale", type=float, default=1.0, metavar="S",
                        help="scale every tool's mass and inertia by S (default 1)")  # fmt: skip
    parser.add_argument("--window-mm", type=float, default=5.5, metavar="W",
                        help="d_max - d_min, mm (default 5.5, the paper's)")  # fmt: skip
    parser.add_argument("--controller", choices=("smc", "pi"), default="smc",
                        help="sliding mode or the PI baseline (default %(default)s)")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    parser.add_argument("--seeds", type=int, default=1, metavar="N",
                        help="runs per tool, each with its own task seed drawn from --seed; "
                        "the table and the JSON's summary give each tool's mean and std over "
                        "them (default 1)")  # fmt: skip
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="worker processes (default 1)")  # fmt: skip
    parser.add_argument("--json", metavar="FILE", help='write {"runs": [...]} to FILE')
    parser.add_argument("--plot", metavar="DIR", help="write Figs. 4-9 per tool to DIR")
    parser.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from ihmkit.experiments import (
        local_executor,
        pivot_tasks,
        plot_pivot_run,
        run_pivot_task,
        run_sweep,
        summarize,
    )

    tasks = pivot_tasks(
        friction=args.friction,
        mass_scale=args.mass_scale,
        window_mm=args.window_mm,
        controller=args.controller,
        seed=args.seed,
        keep_trajectory=args.plot is not None,
        seeds=args.seeds,
    )
    executor = local_executor(args.jobs)
    try:
        result = run_sweep(run_pivot_task, tasks, executor=executor, desc="smc")
    finally:
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    runs = result.runs
    print(
        f"gravity pivoting: {args.controller}, {args.friction} friction, "
        f"mass x{args.mass_scale:g}, window {args.window_mm:g} mm, seed {args.seed}"
        + (f", {args.seeds} seeds per tool" if args.seeds > 1 else "")
    )
    print(f"{'tool':6} {'final':>7} {'rms':>7} {'max':>7} {'paper':>6} {'sat':>5}  outcome")
    for run in runs:
        print(_line(run))
    clean = [{k: v for k, v in run.items() if k != "trajectory"} for run in runs]
    summary = summarize(clean, "tool", _METRICS)
    if args.seeds > 1:
        _print_summary(summary, clean)
    if args.plot is not None:
        out = Path(args.plot)
        out.mkdir(parents=True, exist_ok=True)
        for run in runs:
            if "trajectory" in run:
                suffix = f"_{run['repeat']}" if args.seeds > 1 else ""
                plot_pivot_run(run, out / f"smc_{run['tool']}{suffix}.png")
        print(f"plots in {out}")
    if args.json is not None:
        doc = {"runs": clean, "summary": summary}
        Path(args.json).write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    if result.interrupted:
        print(f"interrupted: {result.not_run} runs not run", file=sys.stderr)
        return 130
    return 1 if result.failed else 0


def _print_summary(summary: dict, runs: list[dict]) -> None:
    """Per tool: mean +- std of the errors over the seeds, median final, reached/dropped."""
    print(f"{'tool':6} {'final mean+-std':>16} {'median':>7} {'rms mean+-std':>15} "
          f"{'max mean':>9} {'paper':>6}  reached dropped")  # fmt: skip
    for tool, stats in summary.items():
        mine = [r for r in runs if str(r.get("tool")) == tool and r.get("reason") != "error"]
        finals = sorted(r["final_error_deg"] for r in mine if r["final_error_deg"] is not None)
        median = finals[len(finals) // 2] if len(finals) % 2 else (
            sum(finals[len(finals) // 2 - 1 : len(finals) // 2 + 1]) / 2 if finals else None
        )  # fmt: skip
        fm, fs = stats["final_error_deg"]
        rm, rs = stats["rms_error_deg"]
        paper = mine[0]["paper_final_error_deg"] if mine else float("nan")
        print(
            f"{tool:6} {_fmt(fm):>8}+-{_fmt(fs):<6} {_fmt(median):>7} {_fmt(rm):>7}+-{_fmt(rs):<6} "
            f"{_fmt(stats['max_error_deg'][0]):>9} {paper:>6.1f}  "
            f"{sum(bool(r['reached']) for r in mine):>3}/{len(mine):<3} "
            f"{sum(bool(r['dropped']) for r in mine):>3}/{len(mine)}"
        )


def _fmt(value) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.2f}"


def _line(run: dict) -> str:
    if run.get("reason") == "error":
        return f"{run.get('tool', '?'):6} error: {run['error']['type']}: {run['error']['message']}"
    if run["dropped"]:
        outcome = "DROPPED"
    elif run["reason"] == "completed":
        outcome = "reached" if run["reached"] else "completed, not within 1 deg"
    else:
        outcome = run["reason"]
    return (
        f"{run['tool']:6} {_fmt(run['final_error_deg']):>7} {_fmt(run['rms_error_deg']):>7} "
        f"{_fmt(run['max_error_deg']):>7} {run['paper_final_error_deg']:>6.1f} "
        f"{run['saturated_fraction']:>5.2f}  {outcome}"
    )
