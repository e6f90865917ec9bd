"""``ihmkit plan``: plan a VF manipulation from the command line (``demo`` is in
:mod:`ihmkit._cli_demo`).

Outcomes and exit codes (:data:`ihmkit._cli_report.EXIT_CODES`): 0 a plan, 1 no plan
exists, 2 bad input, 3 a search limit stopped the search. With ``--json`` every
outcome is one JSON object on stdout with ``found`` and ``error`` (``null``, or an
object with ``type`` and ``message``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap

from ihmkit._cli_report import (
    COST,
    EXIT_CODES,
    EXIT_FOUND,
    ROTATION_NAMES,
    Target,
    error_record,
    exit_code_for,
    fmt,
    plan_lines,
    plan_record,
    query_lines,
)

__all__ = ["register", "parse_object", "parse_state", "COMMA_LIST_OPTIONS"]

LAB_QUERY = {"object": "square:0.02", "start": "0.075,0.075,-90", "goal": "0.107,0.115,90"}
DEFAULT_EPSILON = 2.0
ANYTIME_EPSILONS = (5.0, 3.0, 2.0, 1.5, 1.2, 1.0)
COMMA_LIST_OPTIONS = ("--start", "--goal")
"""Options whose value is a comma list that may start with a minus sign."""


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


def _parse_numbers(text: str, label: str) -> tuple[float, float, float]:
    from ihmkit.errors import InfeasibleStateError

    try:
        dl, dr, deg = (float(v) for v in text.split(","))
    except ValueError as err:
        raise InfeasibleStateError(
            f"--{label} must be d_left,d_right,orientation_deg (m, m, deg), got {text!r}"
        ) from err
    if not all(math.isfinite(v) for v in (dl, dr, deg)):
        raise InfeasibleStateError(f"--{label} values must be finite, got {text!r}")
    return dl, dr, deg


def _face(grasp, deg: float, label: str) -> int:
    from ihmkit.errors import InfeasibleStateError

    alphas = [math.degrees(a) for a in grasp.faces.alpha]
    diff = [abs((a - deg + 180.0) % 360.0 - 180.0) for a in alphas]
    face = min(range(len(alphas)), key=diff.__getitem__)
    if diff[face] > 1.0:
        have = ", ".join(fmt(a, 6).rstrip("0").rstrip(".") for a in alphas)
        raise InfeasibleStateError(
            f"--{label}: no face of {grasp.polygon.name} has orientation "
            f"{fmt(deg, 6).rstrip('0').rstrip('.')} deg relative to the left finger; "
            f"its faces have {have} deg"
        )
    return face


def parse_state(text: str, grasp, label: str):
    """``d_left,d_right,orientation_deg`` -> FingerSpaceState."""
    from ihmkit.errors import ConfigurationError, InfeasibleStateError
    from ihmkit.state import FingerSpaceState

    dl, dr, deg = _parse_numbers(text, label)
    face = _face(grasp, deg, label)
    try:
        return FingerSpaceState(dl, dr, face)
    except ConfigurationError as err:
        raise InfeasibleStateError(f"--{label} {text}: {err}") from err


def _target(args, planner, label: str) -> Target:
    """The start or goal the user gave (or the default), checked against the lattice."""
    from ihmkit.errors import ConfigurationError, InfeasibleStateError

    typed = getattr(args, label)
    default = typed is None
    text = LAB_QUERY[label] if default else typed
    try:
        state = parse_state(text, planner.grasp, label)
        planner.node(state, label)
    except (InfeasibleStateError, ConfigurationError) as err:
        if not default:
            raise
        raise type(err)(
            f"{err} [--{label} was not given: its default {text} is the lab's query for "
            f"{LAB_QUERY['object']}; pass --{label} d_left,d_right,orientation_deg for "
            f"{args.object}]"
        ) from err
    typed_deg = _parse_numbers(text, label)[2]
    return Target(label, text, default, state, planner.grasp.orientation(state.face), typed_deg)


def _check_turns_fit(grasp, resolution: float) -> None:
    """Refuse, in the command line's words, turns that do not fit the lattice."""
    from ihmkit.errors import ConfigurationError
    from ihmkit.search import MAX_NODES, VFLattice

    error = VFLattice.turn_snap_error(grasp, resolution)
    if error <= 1e-6 * resolution:
        return
    travel = sorted({round(float(v) * 1e3, 6) for v in (*grasp.faces.length, *grasp.faces.below_v)})
    lo, hi = grasp.hand.contact_range
    fits = [
        resolution / n
        for n in range(2, 11)
        if VFLattice.turn_snap_error(grasp, resolution / n) <= 1e-6 * resolution / n
        and grasp.n_faces * ((hi - lo) * n / resolution + 1) ** 2 <= MAX_NODES
    ]
    hint = f" (e.g. --resolution {fits[0]:g})" if fits else ""
    raise ConfigurationError(
        f"{grasp.polygon.name} turns move the contacts by {travel} mm, not multiples of "
        f"--resolution {resolution:g} m; pass --snap-rotations to round the turns to the "
        f"lattice (contacts then land up to {error * 1e3:.3g} mm off), or a --resolution "
        f"that divides them{hint}"
    )


def _setup(args):
    from ihmkit.kinematics import VFGrasp, VFHand
    from ihmkit.search import VFPlanner

    grasp = VFGrasp(VFHand(), parse_object(args.object))
    snap = getattr(args, "snap_rotations", False)
    if not snap:
        _check_turns_fit(grasp, args.resolution)
    planner = VFPlanner(grasp, resolution=args.resolution, snap_rotations=snap)
    return planner, _target(args, planner, "start"), _target(args, planner, "goal")


def _limit_message(err, args) -> str:
    """A search limit or an unreachable goal, said with the command line's options."""
    if err.reason == "max_expansions":
        what = f"--max-expansions {args.max_expansions} reached"
    elif err.reason == "time_budget" and getattr(args, "anytime", None) is not None:
        what = f"--anytime {args.anytime:g} s passed before a first plan"
    elif err.reason == "time_budget":
        what = (
            f"--time-budget {args.time_budget:g} s spent (the clock is read every 256 expansions)"
        )
    else:
        defaults = [f"--{x}" for x in ("start", "goal") if getattr(args, x, "") is None]
        note = (
            f" [{' and '.join(defaults)} {'was' if len(defaults) == 1 else 'were'} not given: "
            f"the defaults are the lab's query for {LAB_QUERY['object']}, not for "
            f"{args.object}]"
            if defaults and args.object != LAB_QUERY["object"]
            else ""
        )
        return (
            f"no plan: the goal is unreachable from the start (all {err.expansions} states "
            f"reachable from the start were searched){note}"
        )
    return f"no plan: {what} after {err.expansions} expansions"


def _run_plan(args) -> int:
    from ihmkit.errors import IhmkitError, NoPathError

    try:
        return _plan(args)
    except IhmkitError as err:
        code = exit_code_for(err)
        if isinstance(err, NoPathError):
            message, extra = _limit_message(err, args), {"reason": err.reason}
            record = {"expansions": err.expansions}
        else:
            message, extra, record = str(err), {}, {}
        if args.json:
            print(
                json.dumps(
                    error_record(type(err).__name__, message, code, error_extra=extra, **record)
                )
            )
        else:
            print(f"ihmkit plan: error: {message}", file=sys.stderr)
        return code


def _plan(args) -> int:
    from ihmkit.errors import ConfigurationError

    if args.plot and not args.compare:
        raise ConfigurationError("--plot draws the searches of --compare; add --compare")
    if args.compare and args.anytime is not None:
        raise ConfigurationError("--compare and --anytime do not combine")
    if args.anytime is not None and args.time_budget is not None:
        raise ConfigurationError(
            "--anytime S is the time budget of the whole anytime search; drop --time-budget"
        )
    planner, start, goal = _setup(args)
    epsilon = DEFAULT_EPSILON if args.epsilon is None else args.epsilon
    query = {
        "object": args.object,
        "start": start.record(),
        "goal": goal.record(),
        "resolution_m": planner.lattice.resolution,
        "epsilon": epsilon,
        "beta": args.beta,
    }
    if not args.json:
        print("\n".join(query_lines(args.object, start, goal)))
    if args.compare:
        from ihmkit._cli_compare import run_compare

        return run_compare(args, planner, start, goal, epsilon, query)
    heuristic = args.heuristic or "turns"
    query["heuristic"] = heuristic
    if args.anytime is not None:
        return _anytime(args, planner, start, goal, heuristic, query)
    plan = planner.plan(
        start.state,
        goal.state,
        epsilon=epsilon,
        beta=args.beta,
        max_expansions=args.max_expansions,
        time_budget=args.time_budget,
        heuristic=heuristic,
    )
    if args.json:
        print(json.dumps(plan_record(plan, planner, query=query)))
    else:
        print("\n".join(plan_lines(plan, planner)))
    return EXIT_FOUND


def _anytime(args, planner, start, goal, heuristic, query) -> int:
    if args.epsilon is None:
        schedule = ANYTIME_EPSILONS
        how = "the default schedule; --epsilon E starts it at E"
    else:
        schedule = (args.epsilon, *(e for e in ANYTIME_EPSILONS if e < args.epsilon))
        how = f"from --epsilon {args.epsilon:g}"
    plans = planner.plan_anytime(
        start.state,
        goal.state,
        epsilons=schedule,
        beta=args.beta,
        time_budget=args.anytime,
        max_expansions=args.max_expansions,
        heuristic=heuristic,
    )
    improvements = [
        {
            "epsilon": p.epsilon,
            "cost_m": p.cost,
            "bound": bound,
            "expansions": p.expansions,
            "time_s": p.plan_time_s,
        }
        for p, bound in plans
    ]
    plan = plans[-1][0]
    if args.json:
        query["anytime_s"] = args.anytime
        query["epsilons"] = list(schedule)
        print(json.dumps(plan_record(plan, planner, query=query, improvements=improvements)))
        return EXIT_FOUND
    print(
        f"anytime: weighted A* with epsilon {', '.join(f'{e:g}' for e in schedule)} in turn "
        f"({how}), each search pruned by the best plan so far, for up to {args.anytime:g} s"
    )
    if args.beta < 1.0:
        print(f"  (beta {args.beta:g} < 1 voids the suboptimality bound; --beta 1 keeps it)")
    for imp in improvements:
        b = "n/a" if imp["bound"] is None else f"{imp['bound']:g}"
        print(
            f"  epsilon {imp['epsilon']:g}: cost {fmt(imp['cost_m'] * 1e3)} mm, bound {b}, "
            f"{imp['expansions']} expansions, at {imp['time_s'] * 1e3:.2f} ms"
        )
    print("\n".join(plan_lines(plan, planner)))
    return EXIT_FOUND


_EPILOG_TEXT = f"""\
frames: --start and --goal give the object's orientation relative to the left finger
(deg; one value per face, e.g. -180, 90, 0, -90 for a square; values are read modulo
360 and the understood state is echoed). Via points print it beside the object's pose
in the hand frame (left finger joint at the origin, x towards the right joint, angles
counter-clockwise positive).

rotations: {ROTATION_NAMES}

cost: {COST}.

switching offset: the same (d_L, d_R, face) gives two poses, flat on the left and flat
on the right finger, so the modelled object jumps at a friction switch (up to about
3.5 mm for a 2 cm square, 7.0 mm for 2.5 cm and 14.3 mm for 3.3 cm on the 1 mm
lattice); each plan reports its jumps, which its path length leaves out.

heuristics: turns (default) = the turns' cost the cheaper way round the faces plus the
slides left after their displacement, exact on most nodes, so epsilon has little to
save; manhattan = the VF paper's |d_L - g_L| + |d_R - g_R|, which ignores turns, so
epsilon and beta show Fig. 3's effects. Both are admissible.

output: lengths in mm and angles in deg (text); SI units with --json (m, rad, s).

exit codes: {"; ".join(f"{k} {v}" for k, v in EXIT_CODES.items())}.

With --json every outcome is one JSON object on stdout with "found" and "error"
(null, or {{"type", "message"}}).
"""
_EPILOG = "\n\n".join(
    textwrap.fill(" ".join(paragraph.split()), 88) for paragraph in _EPILOG_TEXT.split("\n\n")
)


def register(sub) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a VF-hand manipulation (weighted A* with the parent-action heuristic)",
        description="Plan friction-mode actions that take a grasped object from a start to a\n"
        "goal state (input lengths in m, orientations in deg relative to the left finger).",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--object",
        default=LAB_QUERY["object"],
        help="square:S, rectangle:WxH or hexagon:S in metres (default %(default)s)",
    )
    p.add_argument(
        "--start",
        default=None,
        help=f"d_left,d_right,deg: m, m, deg relative to the left finger (default "
        f"{LAB_QUERY['start']}, the lab's query for {LAB_QUERY['object']}); a leading "
        "minus sign is fine (--start -0.1,...)",
    )
    p.add_argument(
        "--goal",
        default=None,
        help=f"d_left,d_right,deg as --start (default {LAB_QUERY['goal']})",
    )
    p.add_argument(
        "--epsilon",
        type=float,
        default=None,
        help="heuristic weight, >= 1 (Eq. 6; default 2); with --anytime the first weight "
        "of the schedule",
    )
    p.add_argument(
        "--beta", type=float, default=0.1, help="parent-action discount, (0, 1] (default 0.1)"
    )
    p.add_argument(
        "--heuristic",
        choices=("turns", "manhattan"),
        default=None,
        help="turns (default) or manhattan (the paper's); --compare runs both unless given",
    )
    p.add_argument(
        "--resolution", type=float, default=0.001, help="lattice spacing, m (default 0.001)"
    )
    p.add_argument(
        "--max-expansions",
        type=int,
        default=None,
        help="stop after N expansions (with --anytime: N per search)",
    )
    p.add_argument(
        "--time-budget",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds; the clock is read every 256 expansions, so a search "
        "may overrun S by up to 256 expansions",
    )
    p.add_argument(
        "--anytime",
        type=float,
        default=None,
        metavar="S",
        help="anytime mode: weighted A* with epsilon 5, 3, 2, 1.5, 1.2, 1 in turn (from "
        "--epsilon if given), each pruned by the best plan so far, for up to S seconds; "
        "prints each improvement",
    )
    p.add_argument(
        "--snap-rotations",
        action="store_true",
        help="round turns that are not multiples of the resolution to the lattice",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument(
        "--compare",
        action="store_true",
        help="plan four ways (plain, parent-action, weighted, both) as in Fig. 3, with each "
        "heuristic",
    )
    p.add_argument("--plot", metavar="FILE.png", help="with --compare: draw the paths")
    p.set_defaults(handler=_run_plan)
