"""``ihmkit experiment vf``: the VF paper's study in simulation (Sec. 3, Tables 1-4)."""

from __future__ import annotations

import json
import sys

__all__ = ["register"]

_STANDARD = "square:0.025,rectangle:0.02x0.03,rectangle:0.015x0.025,hexagon:0.015,octagon:0.01"


def _methods(text: str) -> list[str]:
    from ihmkit.errors import ConfigurationError
    from ihmkit.experiments import METHODS

    out = [m.strip() for m in text.split(",") if m.strip()]
    bad = [m for m in out if m not in METHODS]
    if bad or not out:
        raise ConfigurationError(f"--methods takes a comma list of {METHODS}, got {text!r}")
    return out


def _run(args) -> int:
    from ihmkit.errors import ConfigurationError
    from ihmkit.experiments import VF_METRICS as METRICS
    from ihmkit.experiments import (
        local_executor,
        object_from_spec,
        run_sweep,
        run_vf_task,
        summarize,
        vf_table,
        vf_tasks,
    )

    objects = [o.strip() for o in args.objects.split(",") if o.strip()]
    if not objects:
        raise ConfigurationError("--objects needs at least one object spec")
    for spec in objects:
        object_from_spec(spec)
    methods = _methods(args.methods)
    if args.jobs < 1:
        raise ConfigurationError(f"--jobs must be >= 1, got {args.jobs}")
    errors = [0.0] if args.model_error == 0.0 else [0.0, args.model_error]
    tasks = vf_tasks(
        objects,
        methods,
        args.goals,
        repeat=args.repeat,
        model_errors=errors,
        seed=args.seed,
        timeout=args.timeout,
        keep_trajectory=bool(args.plot),
        options={"reseat_before_turn": True} if args.reseat else None,
        hand=args.hand,
        planner_hand=args.planner_hand,
    )
    executor = local_executor(args.jobs)
    try:
        sweep = run_sweep(run_vf_task, tasks, executor=executor, desc="vf runs")
    finally:
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    runs = sweep.runs
    metrics = METRICS + ("true_error_m",)
    main = [r for r in runs if r.get("model_error", 0.0) == errors[-1]]
    out = {
        "runs": [
            {k: v for k, v in r.items() if k not in ("trajectory", "planned", "via")} for r in runs
        ],  # fmt: skip
        "summary": summarize(main, "method", metrics),
        "interrupted": sweep.interrupted,
        "not_run": sweep.not_run,
        "failed": sweep.failed,
        "model_error": args.model_error,
        "seed": args.seed,
        "hand": args.hand,
        "planner_hand": args.hand if args.planner_hand == "same" else args.planner_hand,
    }
    if len(errors) > 1:
        out["summary_correct_model"] = summarize(
            [r for r in runs if r.get("model_error", 0.0) == 0.0], "method", metrics
        )
    if args.json == "-":
        print(json.dumps(out))
    else:
        _print_tables(args, runs, errors, methods, vf_table)
        if args.json:
            try:
                with open(args.json, "w", encoding="utf-8") as fh:
                    json.dump(out, fh)
            except OSError as err:
                raise ConfigurationError(f"cannot write {args.json!r}: {err}") from err
            print(f"wrote {args.json}", file=sys.stderr)
    if args.plot:
        _plots(args.plot, runs)
    if sweep.interrupted:
        print(f"interrupted: {len(runs)} runs kept, {sweep.not_run} not run", file=sys.stderr)
        return 130
    return 0


def _print_tables(args, runs, errors, methods, vf_table) -> None:
    from ihmkit.experiments import VF_HANDS

    def geometry(name):
        h = VF_HANDS[name]
        return f"{name} prototype (w_p {h.palm_width * 100:g} cm, f_w {h.pad_thickness * 100:g} cm)"

    told = "the true hand" if args.planner_hand == "same" else f"the {geometry(args.planner_hand)}"
    print(
        f"ihmkit experiment vf: {len(runs)} runs (goals {args.goals}, repeat {args.repeat}, "
        f"seed {args.seed}), simulated VF hand with the default imperfections\n"
        f"true hand: the {geometry(args.hand)}; the planner is told {told}"
    )
    for e in errors:
        label = "correct object size" if e == 0.0 else f"object size {e * 100:+g} % in the model"
        subset = [r for r in runs if r.get("model_error", 0.0) == e]
        print(f"\n{label} (mean ± std over runs; error measured by the camera, as the paper):")
        print(vf_table(subset, methods))
    failed = [r for r in runs if r.get("reason") not in ("reached",)]
    if failed:
        print("\nruns that did not reach their goal:")
        for r in failed:
            msg = r.get("message") or (r.get("error") or {}).get("message", "")
            err = r.get("error_m")
            err_txt = "-" if err is None else f"{err * 100:.2f} cm"
            print(
                f"  {r.get('object')} {r.get('goal')} {r.get('method')} "
                f"(model error {r.get('model_error', 0.0):g}): {r.get('reason')}, "
                f"error {err_txt} {msg[:100]}"
            )


def _plots(directory, runs) -> None:
    import os

    from ihmkit.errors import MissingDependencyError
    from ihmkit.experiments import plot_vf_episode

    os.makedirs(directory, exist_ok=True)
    groups: dict[tuple, list] = {}
    for r in runs:
        if "trajectory" in r:
            groups.setdefault(
                (r["object"], r["goal"], r.get("repeat", 0), r.get("model_error", 0.0)), []
            ).append(r)  # noqa: E501
    written = 0
    try:
        for (obj, goal, rep, err), group in groups.items():
            name = f"{obj}_{goal}_r{rep}_e{err:g}".replace(":", "-").replace("/", "-")
            plot_vf_episode(group, os.path.join(directory, name + ".png"), title=f"{obj} {goal}")
            written += 1
    except MissingDependencyError as err:
        print(f"no plots: {err}", file=sys.stderr)
        return
    print(f"wrote {written} plots to {directory}", file=sys.stderr)


def register(sub) -> None:
    p = sub.add_parser(
        "vf",
        help="the VF paper's study: planner, visual servoing, hybrid (Tables 1-4)",
        description="Run the VF paper's three methods on the simulated VF hand (default "
        "imperfections) over objects and goals, and print tables shaped like its Tables "
        "1-4. The standard study is 5 objects x 4 goals x 3 methods = 60 runs.",
    )
    p.add_argument(
        "--objects",
        default=_STANDARD,
        help="comma list of square:S, rectangle:WxH, hexagon:S, octagon:S, pentagon:S, "
        "regular:N:S in m (default: the five standard objects)",
    )
    p.add_argument("--methods", default="planner,servo,hybrid", help="default %(default)s")
    p.add_argument(
        "--goals",
        default="standard",
        help="standard (goal-1..4), random:N, or one of goal-1..goal-4 (default %(default)s)",
    )
    p.add_argument("--repeat", type=int, default=1, help="runs per goal (Table 3: 10)")
    p.add_argument(
        "--model-error",
        type=float,
        default=0.0,
        help="also run with the model's object this much too big, e.g. 0.2 (Table 4)",
    )
    p.add_argument(
        "--hand",
        choices=("servoing", "planner"),
        default="servoing",
        help="the true hand: the lab's visual-servoing prototype (w_p 6.2, f_w 1.8 cm) or "
        "its planner prototype (5.0, 1.0 cm) (default %(default)s)",
    )
    p.add_argument(
        "--planner-hand",
        choices=("planner", "servoing", "same"),
        default="planner",
        help="the geometry the planner and its open-loop commands are told; the lab's "
        "planner used the planner prototype's on the servoing hand (default %(default)s; "
        "'same': the true hand)",
    )
    p.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--timeout", type=float, default=120.0, help="per run, s (default 120)")
    p.add_argument(
        "--reseat",
        action="store_true",
        help="re-seat the object on the left finger through {high, low} before a turn "
        "entered from a slide on the left finger (off by default)",
    )
    p.add_argument("--json", metavar="FILE", help="write runs and summary as JSON ('-': stdout)")
    p.add_argument("--plot", metavar="DIR", help="write a Fig. 4-style plot per goal to DIR")
    p.set_defaults(handler=_run)
