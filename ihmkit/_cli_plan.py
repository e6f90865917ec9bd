"""``ihmkit plan``: plan a VF manipulation from the command line (``demo`` is in
:mod:`ihmkit._cli_demo`)."""

from __future__ import annotations

import json
import math
import sys

__all__ = ["register", "parse_object", "parse_state"]

LAB_QUERY = {"object": "square:0.02", "start": "0.075,0.075,-90", "goal": "0.107,0.115,90"}
COMPARE = (
    ("plain A*", 1.0, None),
    ("parent-action", 1.0, "beta"),
    ("weighted", "eps", None),
    ("both", "eps", "beta"),
)


def parse_object(spec: str):
    """``square:S``, ``rectangle:WxH`` or ``hexagon:S`` (metres) -> Polygon."""
    from ihmkit.errors import ShapeError
    from ihmkit.kinematics import Polygon

    kind, _, size = spec.partition(":")
    try:
        if kind == "square":
            return Polygon.square(float(size))
        if kind == "hexagon":
            return Polygon.hexagon(float(size))
        if kind == "rectangle":
            w, h = size.lower().split("x")
            return Polygon.rectangle(float(w), float(h))
    except ValueError as err:
        raise ShapeError(f"bad object size in {spec!r}: {err}") from err
    raise ShapeError(f"object must be square:S, rectangle:WxH or hexagon:S (m), got {spec!r}")


def parse_state(text: str, grasp, label: str):
    """``d_left,d_right,orientation_deg`` -> FingerSpaceState."""
    from ihmkit.errors import InfeasibleStateError
    from ihmkit.state import FingerSpaceState

    try:
        dl, dr, deg = (float(v) for v in text.split(","))
    except ValueError as err:
        raise InfeasibleStateError(
            f"--{label} must be d_left,d_right,orientation_deg (m, m, deg), got {text!r}"
        ) from err
    face = grasp.face_for_orientation(math.radians(deg))
    return FingerSpaceState(dl, dr, face)


def _setup(args):
    from ihmkit.kinematics import VFGrasp, VFHand
    from ihmkit.search import VFPlanner

    grasp = VFGrasp(VFHand(), parse_object(args.object))
    planner = VFPlanner(
        grasp, resolution=args.resolution, snap_rotations=getattr(args, "snap_rotations", False)
    )
    return planner, parse_state(args.start, grasp, "start"), parse_state(args.goal, grasp, "goal")


def _summary(plan) -> str:
    lines = [
        f"plan: {len(plan.actions)} steps, cost {plan.cost:.4f} m, "
        f"{plan.switches} friction switches, "
        f"object path {plan.path_length_m * 100:.2f} cm, {plan.expansions} expansions, "
        f"{plan.plan_time_s * 1e3:.2f} ms",
        "via points:",
    ]
    for v in plan.via_points:
        s = v.state
        lines.append(
            f"  {v.action:<17} x{v.steps:<3} {str(v.mode):<12} -> d_L {s.d_left * 100:6.2f} cm, "
            f"d_R {s.d_right * 100:6.2f} cm, face {s.face}  (object at x {v.pose.x * 100:5.2f}, "
            f"y {v.pose.y * 100:5.2f} cm, {math.degrees(v.pose.theta):7.2f} deg)"
        )
    return "\n".join(lines)


def _run_plan(args) -> int:
    from ihmkit.errors import ConfigurationError, NoPathError

    if args.plot and not args.compare:
        raise ConfigurationError("--plot draws the four searches of --compare; add --compare")
    if args.compare and args.anytime is not None:
        raise ConfigurationError("--compare and --anytime do not combine")
    planner, start, goal = _setup(args)
    if args.compare:
        return _compare(args, planner, start, goal)
    improvements = None
    try:
        if args.anytime is not None:
            plans = planner.plan_anytime(start, goal, beta=args.beta, time_budget=args.anytime)
            improvements = [
                {
                    "epsilon": p.epsilon,
                    "cost": p.cost,
                    "bound": bound,
                    "expansions": p.expansions,
                    "time_s": p.plan_time_s,
                }
                for p, bound in plans
            ]
            plan = plans[-1][0]
        else:
            plan = planner.plan(
                start,
                goal,
                epsilon=args.epsilon,
                beta=args.beta,
                max_expansions=args.max_expansions,
                time_budget=args.time_budget,
            )
    except NoPathError as err:
        if args.json:
            print(
                json.dumps(
                    {
                        "found": False,
                        "reason": err.reason,
                        "error": str(err),
                        "expansions": err.expansions,
                    }
                )
            )
            return 1
        raise
    if args.json:
        out = plan.to_dict()
        if improvements is not None:
            out["improvements"] = improvements
        print(json.dumps(out))
        return 0
    for imp in improvements or ():
        b = "n/a" if imp["bound"] is None else f"{imp['bound']:g}"
        print(
            f"eps {imp['epsilon']:g}: cost {imp['cost']:.4f} m, bound {b}, "
            f"{imp['expansions']} expansions, at {imp['time_s'] * 1e3:.2f} ms"
        )
    print(_summary(plan))
    return 0


def _compare(args, planner, start, goal) -> int:
    rows = []
    for name, eps, beta in COMPARE:
        e = args.epsilon if eps == "eps" else eps
        b = args.beta if beta == "beta" else 1.0
        plan = planner.plan(
            start,
            goal,
            epsilon=e,
            beta=b,
            max_expansions=args.max_expansions,
            time_budget=args.time_budget,
        )
        rows.append((name, e, b, plan))
    if args.json:
        print(json.dumps([{"search": n, **p.to_dict()} for n, _, _, p in rows]))
    else:
        print(
            f"{'search':<15}{'epsilon':>8}{'beta':>6}{'expansions':>12}{'switches':>10}"
            f"{'path (cm)':>11}{'cost (m)':>10}{'time (ms)':>11}"
        )
        for name, e, b, p in rows:
            print(
                f"{name:<15}{e:>8g}{b:>6g}{p.expansions:>12}{p.switches:>10}"
                f"{p.path_length_m * 100:>11.2f}{p.cost:>10.4f}{p.plan_time_s * 1e3:>11.2f}"
            )
    if args.plot:
        _plot(args.plot, rows)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def _plot(path, rows):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - depends on the environment
        from ihmkit.errors import ConfigurationError

        raise ConfigurationError("--plot needs matplotlib: pip install 'ihmkit[plot]'") from err
    fig, axes = plt.subplots(2, 2, figsize=(9, 8), sharex=True, sharey=True)
    for ax, (name, e, b, plan) in zip(axes.ravel(), rows, strict=True):
        dl = [s.d_left * 100 for s in plan.states]
        dr = [s.d_right * 100 for s in plan.states]
        ax.plot(dl, dr, "-", lw=1.5)
        turns = [i for i, a in enumerate(plan.actions) if a.startswith("rotate")]
        ax.plot([dl[i] for i in turns], [dr[i] for i in turns], "o", label="rotation starts")
        ax.plot(dl[0], dr[0], "gs", label="start")
        ax.plot(dl[-1], dr[-1], "r*", ms=12, label="goal")
        ax.set_title(
            f"{name} (eps {e:g}, beta {b:g})\n{plan.expansions} expansions, "
            f"{plan.switches} switches",
            fontsize=9,
        )
        ax.set_xlabel("d_L (cm)")
        ax.set_ylabel("d_R (cm)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=100)
    except OSError as err:
        from ihmkit.errors import ConfigurationError

        raise ConfigurationError(f"cannot write the plot to {path!r}: {err}") from err
    finally:
        plt.close(fig)


def register(sub) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a VF-hand manipulation (weighted A* with the parent-action heuristic)",
        description="Plan friction-mode actions that take a grasped object from a start to a "
        "goal state (lengths in m, orientations in degrees relative to the left finger).",
    )
    p.add_argument(
        "--object",
        default=LAB_QUERY["object"],
        help="square:S, rectangle:WxH or hexagon:S in metres (default %(default)s)",
    )
    p.add_argument(
        "--start", default=LAB_QUERY["start"], help="d_left,d_right,deg (default %(default)s)"
    )
    p.add_argument(
        "--goal", default=LAB_QUERY["goal"], help="d_left,d_right,deg (default %(default)s)"
    )
    p.add_argument("--epsilon", type=float, default=2.0, help="heuristic weight, >= 1 (default 2)")
    p.add_argument(
        "--beta", type=float, default=0.1, help="parent-action discount, (0, 1] (default 0.1)"
    )
    p.add_argument(
        "--resolution", type=float, default=0.001, help="lattice spacing, m (default 0.001)"
    )
    p.add_argument("--max-expansions", type=int, default=None, help="stop after N expansions")
    p.add_argument("--time-budget", type=float, default=None, help="stop after S seconds")
    p.add_argument(
        "--anytime",
        type=float,
        default=None,
        metavar="S",
        help="anytime mode: improve the plan for S seconds and print each improvement",
    )
    p.add_argument(
        "--snap-rotations",
        action="store_true",
        help="round turns that are not multiples of the resolution to the lattice",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--compare",
        action="store_true",
        help="plan four ways (plain, parent-action, weighted, both) as in Fig. 3",
    )
    p.add_argument("--plot", metavar="FILE.png", help="with --compare: draw the four paths")
    p.set_defaults(handler=_run_plan)
