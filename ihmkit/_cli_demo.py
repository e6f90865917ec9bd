"""``ihmkit demo``: the main job on the simulated VF hand, closed loop.

Runs the hybrid method (the planner's via points tracked by visual servoing, VF paper
Sec. 2) on the simulated hand with the default imperfections, beside the planner's
open-loop execution from the same start with the same seed (each plans from the start
it measures with its model, so the two plans may differ a little), prints both runs'
metrics and writes a Fig. 4-style plot when matplotlib is installed.
Needs numpy only (``pip install .``). The hands are the study's
(:data:`ihmkit.experiments.VF_HANDS`): the true hand is the lab's visual-servoing
prototype, the planner is told the lab planner's geometry, as the lab's was.
"""

from __future__ import annotations

import json
import math

__all__ = ["register", "DEMO"]

# The lab's planner query (REFERENCE.md section 1): a 2 cm square from (7.5, 7.5, -90 deg)
# to (10.7, 11.5, 90 deg), (d_L cm, d_R cm, orientation relative to the left finger).
DEMO = {"object": "square:0.02", "start": (0.075, 0.075, -90.0), "goal": (0.107, 0.115, 90.0)}


def _state(grasp, triple):
    from ihmkit.state import FingerSpaceState

    dl, dr, deg = triple
    return FingerSpaceState(dl, dr, grasp.face_for_orientation(math.radians(deg)))


def _episode(method: str, seed: int, grasp, model, planner, start, goal_pose):
    from ihmkit.experiments import VF_SUBSTEP, run_vf_episode
    from ihmkit.sim import vf_sim_hand

    hand = vf_sim_hand(grasp, start, seed=seed, max_substep=VF_SUBSTEP)
    try:
        result = run_vf_episode(hand, model, goal_pose, method, planner=planner, log_ticks=False)
        true = hand.true_pose.distance_to(goal_pose)
    finally:
        hand.close()
    return result, true


def _fmt(v, scale=1.0, unit="", digits=2):
    return "-" if v is None else f"{v * scale:.{digits}f}{unit}"


def _run_demo(args) -> int:
    import time

    from ihmkit.experiments import VF_HANDS, object_from_spec, planning_model_planner
    from ihmkit.kinematics import VFGrasp
    from ihmkit.state import Finger

    obj = object_from_spec(DEMO["object"])
    grasp = VFGrasp(VF_HANDS["servoing"], obj)  # the true hand
    told = VFGrasp(VF_HANDS["planner"], obj)  # what the lab's planner was told
    plans = planning_model_planner(told)
    start = _state(grasp, DEMO["start"])
    goal_state = _state(grasp, DEMO["goal"])
    goal_pose = grasp.pose(goal_state, Finger.LEFT)
    wall = time.perf_counter()
    hybrid, hybrid_true = _episode("hybrid", args.seed, grasp, grasp, plans, start, goal_pose)
    planner, planner_true = _episode("planner", args.seed, grasp, told, plans, start, goal_pose)
    wall = time.perf_counter() - wall
    if args.json:
        print(
            json.dumps(
                {
                    "hybrid": {**hybrid.to_record(), "true_error_m": hybrid_true},
                    "planner": {**planner.to_record(), "true_error_m": planner_true},
                }
            )
        )
        return 0 if hybrid.reached else 1
    print("ihmkit demo: variable-friction hand (simulated, default imperfections), 2 cm square")

    def geometry(h):
        return f"palm {h.palm_width * 100:.1f} cm, pads {h.pad_thickness * 100:.1f} cm"

    print(
        f"the hand is the lab's visual-servoing prototype ({geometry(grasp.hand)}); the "
        f"planner is told its planner's geometry ({geometry(told.hand)}), as the lab's was"
    )
    print(
        "start d_L 7.5 cm, d_R 7.5 cm, -90 deg  ->  goal d_L 10.7 cm, d_R 11.5 cm, +90 deg "
        "(two turns and slides)"
    )
    for name, run in (("hybrid", hybrid), ("planner", planner)):
        plan = run.extra
        print(
            f"{name}'s plan: {plan.get('plan_steps', '?')} steps, "
            f"{plan.get('plan_switches', '?')} friction switches, object path "
            f"{_fmt(plan.get('plan_path_length_m'), 100, ' cm')}, {len(run.via_points)} via points"
        )
    cm = (100.0, " cm")
    rows = (
        ("outcome", hybrid.reason, planner.reason),
        ("final error (camera)", _fmt(hybrid.error_m, *cm), _fmt(planner.error_m, *cm)),
        ("final error (true)", _fmt(hybrid_true, *cm), _fmt(planner_true, *cm)),
        ("friction switches", str(hybrid.switches), str(planner.switches)),
        ("  of which re-seats", str(hybrid.extra["reseats"]), str(planner.extra["reseats"])),
        ("path length", _fmt(hybrid.path_length_m, *cm), _fmt(planner.path_length_m, *cm)),
        ("time", _fmt(hybrid.time_s, 1, " s", 1), _fmt(planner.time_s, 1, " s", 1)),
        ("replans", str(hybrid.replans), "-"),
    )
    print(f"\n{'':<22}{'hybrid (closed loop)':>22}{'planner (open loop)':>22}")
    for name, a, b in rows:
        print(f"{name:<22}{a:>22}{b:>22}")
    sim = hybrid.time_s + planner.time_s
    print(f"\n{sim:.0f} s of simulated hand time in {wall:.1f} s ({sim / wall:.0f}x real time)")
    if not args.no_plot:
        from ihmkit.errors import MissingDependencyError
        from ihmkit.experiments import plot_vf_episode

        try:
            path = plot_vf_episode(
                [planner, hybrid], args.plot, title="ihmkit demo: planner (open loop) and hybrid"
            )
        except MissingDependencyError:
            print("plot skipped: matplotlib is not installed (pip install 'ihmkit[plot]')")
        else:
            print(f"plot (planned path, executed paths, via points, goal): {path}")
    return 0 if hybrid.reached else 1


def register(sub) -> None:
    d = sub.add_parser(
        "demo",
        help="run the main job on the simulated hand (hybrid vs open-loop planner)",
        description="Move a 2 cm square held in the simulated variable-friction hand from "
        "(7.5 cm, 7.5 cm, -90 deg) to (10.7 cm, 11.5 cm, +90 deg) with the hybrid method "
        "(planner via points tracked by visual servoing), beside the planner's open-loop "
        "execution, and plot both (Fig. 4 of the VF paper).",
    )
    d.add_argument("--seed", type=int, default=0, help="seed of the simulated imperfections")
    d.add_argument("--plot", default="ihmkit-demo.png", help="plot file (default %(default)s)")
    d.add_argument("--no-plot", action="store_true", help="do not write the plot")
    d.add_argument("--json", action="store_true", help="print both runs as JSON")
    d.set_defaults(handler=_run_demo)
