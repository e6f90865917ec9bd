"""``ihmkit experiment t42``: the T42 paper's experiments on the simulated T42 (Sec. IV).

(a) regulation through the set points of Fig. 6a (x-y, every object; x-theta and y-theta,
medium cylinder), (b) tracking of the line and circle references of Fig. 6c, (c) regulation
with and without the adaptive correction, three trials each. Prints tables like the
paper's beside its figures; ``--json`` writes ``{"runs": [...]}``, ``--plot DIR`` draws
trajectories like Figs. 8 and 10.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["register"]

_OBJECTS = (
    "cylinder-2cm", "cylinder-3cm", "cylinder-4cm", "prism-2x4cm", "prism-3x5cm",
    "prism-4x6cm",
)  # fmt: skip


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def register(studies: argparse._SubParsersAction) -> None:
    parser = studies.add_parser(
        "t42",
        help="T42 PMP visual servoing: regulation, tracking, adaptation (T42 paper, Sec. IV)",
        description="The T42 paper's experiments (Sec. IV) on the simulated T42: (a) "
        "regulation through the set points of Fig. 6a (x-y with every object; x-theta and "
        "y-theta with the medium cylinder), (b) tracking of the line and circle references "
        "of Fig. 6c, (c) regulation with and without the adaptive correction. Prints tables "
        "beside the paper's figures.",
    )
    parser.add_argument(
        "--objects",
        type=_csv,
        default=list(_OBJECTS),
        help="comma-separated objects (default: all six: " + ", ".join(_OBJECTS) + ")",
    )
    parser.add_argument(
        "--cases",
        type=_csv,
        default=["regulation", "tracking", "adaptive"],
        help="comma-separated of regulation, tracking, adaptive (default all)",
    )
    parser.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    parser.add_argument("--trials", type=int, default=3, help="trials per arm of (c), default 3")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--json", metavar="FILE", help='write {"runs": [...]} to FILE')
    parser.add_argument("--plot", metavar="DIR", help="write trajectory plots to DIR")
    parser.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None, help="progress bar"
    )
    parser.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from ihmkit.errors import ConfigurationError
    from ihmkit.experiments import local_executor, run_sweep, run_t42_task, t42_tasks, task_seeds

    if args.trials < 1:
        raise ConfigurationError(f"--trials must be >= 1, got {args.trials}")
    tasks = t42_tasks(
        args.objects,
        args.cases,
        lambda n: task_seeds(args.seed, n),
        trials=args.trials,
        keep_trajectory=bool(args.plot),
    )
    if not tasks:
        raise ConfigurationError("no runs: check --objects and --cases")
    executor = local_executor(args.jobs)
    try:
        sweep = run_sweep(run_t42_task, tasks, executor=executor, progress=args.progress,
                          desc="t42")  # fmt: skip
    finally:
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    runs = sweep.runs
    _print_tables(runs)
    if sweep.interrupted:
        print(f"interrupted: {sweep.not_run} runs not run", file=sys.stderr)
    if args.json:
        plain = [{k: v for k, v in r.items() if k != "trajectory"} for r in runs]
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"runs": plain}, fh, indent=1)
        print(f"wrote {args.json} ({len(plain)} runs)")
    if args.plot:
        from ihmkit.experiments import plot_t42_runs

        written = plot_t42_runs(runs, args.plot)
        print(f"wrote {len(written)} plots to {args.plot}")
    return 1 if sweep.failed or sweep.interrupted else 0


def _fmt(value: Any, spec: str = ".1f") -> str:
    return "-" if value is None else format(value, spec)


def _print_tables(runs: list[dict[str, Any]]) -> None:
    from ihmkit.experiments import (
        PAPER_ADAPTIVE,
        PAPER_REGULATION,
        PAPER_SETTLING,
        PAPER_TABLE_I,
        summarize,
    )

    reg = [r for r in runs if r.get("case", "").startswith("regulation")]
    if reg:
        print("Regulation (Sec. IV.A, Fig. 6a/b): set points reached, time and image travel")
        print(f"{'object':14} {'case':20} {'reached':>8} {'time s':>8} {'travel px':>10}"
              f"  {'paper s / px':>14}  reason")  # fmt: skip
        for r in reg:
            paper = PAPER_REGULATION.get(r["object"]) if r["case"] == "regulation-xy" else None
            paper_text = "-" if paper is None else f"{paper[0]:.0f} / {paper[1]:.0f}"
            n = len(r.get("set_points", [])) if r.get("reason") != "error" else 0
            print(f"{r['object']:14} {r['case']:20} {r.get('set_points_reached', 0):>3}/{n:<4}"
                  f" {_fmt(r.get('time_s')):>8} {_fmt(r.get('travel_px'), '.0f'):>10}"
                  f"  {paper_text:>14}  {r.get('reason')}")  # fmt: skip
        for r in reg:
            paper = PAPER_SETTLING.get(r["case"])
            if paper is None or r.get("reason") == "error":
                continue
            ours = ", ".join(
                f"{sp['time_s'] - 1.0:.1f}" if sp["reached"] else "-" for sp in r["set_points"]
            )
            print(f"  {r['case']} settling s (time to the 1 s hold): {ours}"
                  f"  | paper {', '.join(f'{p:.1f}' for p in paper)}")  # fmt: skip
        print()
    track = [r for r in runs if r.get("case", "").startswith("track-")]
    if track:
        print("Tracking (Sec. IV.B, Table I): errors in px, ours | paper")
        print(f"{'object':14} {'reference':16} {'mean':>6} {'max x':>6} {'max y':>6}"
              f"  {'paper mean/x/y':>15}  reason")  # fmt: skip
        for r in track:
            _, kind, where = r["case"].split("-")
            paper = PAPER_TABLE_I.get((r["object"], kind, where))
            ptxt = "-" if paper is None else f"{paper[0]:.1f}/{paper[1]}/{paper[2]}"
            errors = (
                f"{_fmt(r.get('mean_error_px')):>6} {_fmt(r.get('max_error_x_px'), '.0f'):>6}"
                f" {_fmt(r.get('max_error_y_px'), '.0f'):>6}"
            )
            label = f"{kind} {where}"
            print(f"{r['object']:14} {label:16} {errors}  {ptxt:>15}  {r.get('reason')}")
        print()
    adapt = [r for r in runs if r.get("case") == "adaptive"]
    if adapt:
        summary = summarize(adapt, "adaptive", ["time_s", "travel_px", "reached_all"])
        print("Adaptation (Sec. IV.C): medium cylinder, 10 set points, mean +- std of trials")
        print(f"{'method':12} {'trials':>6} {'reached':>8} {'time s':>14} {'travel px':>16}"
              f"  {'paper s / px':>14}")  # fmt: skip
        for flag in (False, True):
            s = summary.get(str(flag))
            if s is None:
                continue
            n = sum(1 for r in adapt if r.get("adaptive") is flag)
            t, p = s["time_s"], s["travel_px"]
            ok = s["reached_all"][0]
            paper = PAPER_ADAPTIVE[flag]
            name = "adaptive" if flag else "Eq. (16)"
            print(f"{name:12} {n:>6} {_fmt(None if ok is None else ok * 100, '.0f'):>7}%"
                  f" {_fmt(t[0]):>7} +- {_fmt(t[1]):<4} {_fmt(p[0], '.0f'):>8} +- "
                  f"{_fmt(p[1], '.0f'):<5}  {paper[0]:>6} / {paper[1]:<6}")  # fmt: skip
        plain = {r.get("trial"): r for r in adapt if r.get("adaptive") is False}
        pairs = [
            (r, plain[r.get("trial")])
            for r in adapt
            if r.get("adaptive") is True and r.get("trial") in plain
            and r.get("reached_all") and plain[r.get("trial")].get("reached_all")
        ]  # fmt: skip
        if pairs:
            faster = sum(a["time_s"] < b["time_s"] for a, b in pairs)
            shorter = sum(a["travel_px"] < b["travel_px"] for a, b in pairs)
            print(f"paired (the same hand both ways): adaptation faster in {faster}/{len(pairs)},"
                  f" shorter in {shorter}/{len(pairs)}")  # fmt: skip
        _print_per_set_point(adapt)
        print()


def _per_set_point(runs: list[dict[str, Any]], key: str) -> list[float | None]:
    """The mean of ``key`` at each set point over ``runs`` (None where no run has one)."""
    n = max((len(r.get("set_points", [])) for r in runs), default=0)
    out: list[float | None] = []
    for k in range(n):
        vals = [r["set_points"][k].get(key) for r in runs if len(r.get("set_points", [])) > k]
        vals = [v for v in vals if v is not None]
        out.append(sum(vals) / len(vals) if vals else None)
    return out


def _print_per_set_point(adapt: list[dict[str, Any]]) -> None:
    """Per set point, each method's mean time and heading error (where adaptation acts)."""
    for flag in (False, True):
        runs = [r for r in adapt if r.get("adaptive") is flag and r.get("set_points")]
        if not runs:
            continue
        name = "adaptive" if flag else "Eq. (16)"
        times = " ".join(_fmt(v) for v in _per_set_point(runs, "time_s"))
        approach = " ".join(_fmt(v) for v in _per_set_point(runs, "approach_s"))
        heads = " ".join(_fmt(v, ".0f") for v in _per_set_point(runs, "heading_deg"))
        print(f"  {name:9} per set point: time s {times}")
        print(f"  {'':9}                to within tolerance s {approach}")
        print(f"  {'':9}                heading deg {heads}")
