"""The VF paper's study in simulation (Sec. 3, Tables 1-4): objects, goals, sweeps.

* :func:`object_from_spec` - ``square:0.025``, ``rectangle:0.02x0.03``, ``hexagon:0.015``,
  ``octagon:0.01``, ``pentagon:0.02``, ``regular:7:0.012`` (metres).
* :func:`standard_start`, :func:`standard_goals` - one start and the paper's four goals
  for an object, chosen from the kinematics: goal-1 position only, goal-2 one
  clockwise turn, goal-3 one counter-clockwise, goal-4 two clockwise.
* :func:`random_goals` - seeded random goals (Table 2).
* :func:`vf_tasks`, :func:`run_vf_task` - the sweep's tasks and the module-level
  ``run_one`` for :func:`ihmkit.experiments.run_sweep`.
* :func:`vf_table` - the tables, shaped like Tables 1-4.

A task builds the simulated hand around the *true* object (:func:`ihmkit.sim.vf_sim_hand`
with the default imperfections, seeded) and gives the controller a model whose object
is ``1 + model_error`` times the true size (Table 4). Goals are poses of the true
object, so they are physically where the paper's goals were: in the image.

Two hand geometries, as in the lab (:data:`HANDS`): the true hand is the lab's
visual-servoing prototype (``w_p`` 6.2 cm, ``f_w`` 1.8 cm, REFERENCE.md section 1), and
visual servoing and hybrid's tracking are told it; the planner - its plan, and the
finger angles the feedforward commands - is told the lab planner's geometry (``w_p``
5.0 cm, ``f_w`` 1.0 cm), as the lab's planner and its executor (``Motion_plan.py`` of
the hand's public repository, which sends the planned angles to the servos) were,
while its visual-servoing node used 6.2 and 1.8 cm on the same hand. That is the
"inaccuracy of the hand-object model" to which the VF paper (Sec. 2, the hybrid
method) attributes the planner's open-loop error. Hybrid plans with the planner's
geometry from the finger state its tracker measured on the true hand's model, and
tracks the plan's via poses (where the planner believed the object would be).
``planner_hand="same"`` tells the planner the true hand instead. Records carry the
task's states (on the true hand) as ``start_state``/``goal_state`` and the controller
model's as ``model_start_state``/``model_goal_state``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import replace
from types import MappingProxyType
from typing import Any

import numpy as np

from ihmkit.errors import ConfigurationError, ShapeError
from ihmkit.experiments._sweep import summarize, task_seeds
from ihmkit.kinematics import Polygon, VFGrasp, VFHand
from ihmkit.state import Finger, FingerSpaceState

__all__ = [
    "DEFAULT_OBJECTS",
    "GOALS",
    "HANDS",
    "METRICS",
    "object_from_spec",
    "standard_start",
    "standard_goals",
    "random_goals",
    "vf_tasks",
    "run_vf_task",
    "vf_table",
]

DEFAULT_OBJECTS = (
    "square:0.025",
    "rectangle:0.02x0.03",
    "rectangle:0.015x0.025",
    "hexagon:0.015",
    "octagon:0.01",
)
GOALS = ("goal-1", "goal-2", "goal-3", "goal-4")
_FINGER_END = 0.15  # m: the lab executor's finger length (FINGER_END, Motion_plan.py)
HANDS = MappingProxyType(
    {
        "servoing": replace(VFHand.servoing_prototype(), pad_end=_FINGER_END),
        "planner": VFHand(pad_end=_FINGER_END),
    }
)
"""The lab's two VF hand geometries by name (REFERENCE.md section 1): the
visual-servoing prototype (``w_p`` 6.2 cm, ``f_w`` 1.8 cm), the study's true hand by
default, and the planner prototype (5.0 and 1.0 cm), the geometry the lab's planner
was told. Both have the lab's 15 cm fingers (:attr:`VFHand.pad_end`; the kinematics'
contact range stays the planner's 6.5 to 13 cm)."""
TRUE_HAND = "servoing"
PLANNER_HAND = "planner"
METRICS = ("error_m", "switches", "path_length_m", "time_s", "reached", "replans")
_MARGIN = 0.008  # m: starts and goals this far inside the workspace of their face
_RES = 0.001
SUBSTEP = 0.0075
"""Integration step of the study's simulated hand, s. The servos' 50 ms lag and the
30 Hz camera and control are resolved: the 120-run study (with ``--model-error 0.2``)
gives the same table within its noise at 2, 5, 7.5 and 10 ms; 7.5 ms keeps a margin and
runs about 3x faster than :class:`~ihmkit.sim.SimulatedHand`'s 2 ms default."""


def object_from_spec(spec: str, scale: float = 1.0) -> Polygon:
    """A polygon from ``kind:size`` (metres), its size times ``scale``.

    ``square:S``, ``rectangle:WxH``, ``hexagon:S``, ``pentagon:S``, ``octagon:S``,
    ``regular:N:S``.
    The polygon keeps the spec as its name.
    """
    kind, _, size = str(spec).partition(":")
    kind = kind.strip().lower()
    try:
        if kind == "square":
            poly = Polygon.square(float(size) * scale)
        elif kind == "rectangle":
            w, h = size.lower().split("x")
            poly = Polygon.rectangle(float(w) * scale, float(h) * scale)
        elif kind == "hexagon":
            poly = Polygon.hexagon(float(size) * scale)
        elif kind == "pentagon":
            poly = Polygon.regular(5, float(size) * scale)
        elif kind == "octagon":
            poly = Polygon.regular(8, float(size) * scale)
        elif kind == "regular":
            n, s = size.split(":")
            poly = Polygon.regular(int(n), float(s) * scale)
        else:
            raise ShapeError(
                f"object must be square:S, rectangle:WxH, hexagon:S, pentagon:S, octagon:S "
                f"or regular:N:S (m), got {spec!r}"
            )
    except (ValueError, TypeError) as err:
        raise ShapeError(f"bad object size in {spec!r}: {err}") from err
    return Polygon(poly.vertices, name=str(spec))


def _hand(name: str) -> VFHand:
    if not isinstance(name, str) or name not in HANDS:
        raise ConfigurationError(f"hand must be one of {sorted(HANDS)}, got {name!r}")
    return HANDS[name]


@functools.lru_cache(maxsize=32)
def _grasp(spec: str, scale: float, hand: str) -> VFGrasp:
    return VFGrasp(_hand(hand), object_from_spec(spec, scale))


def _inner(grasp: VFGrasp, face: int, margin: float = _MARGIN):
    """Lattice states of ``face`` feasible flat on the left with their whole
    neighbourhood of half-width ``margin``: ``(d, ok)``."""
    lo, hi = grasp.hand.contact_range
    d = np.round(np.arange(lo, hi + 1e-9, _RES), 9)
    dl, dr = np.meshgrid(d, d, indexing="ij")
    ok = (
        grasp.solve(dl, dr, face, Finger.LEFT).feasible
        & grasp.solve(dl, dr, face, Finger.RIGHT).feasible
    )
    cells = int(round(margin / _RES))
    m = len(d)
    out = ok.copy()
    for di in (-cells, 0, cells):
        for dj in (-cells, 0, cells):
            sh = np.zeros_like(ok)
            src = ok[max(0, di) : m + min(0, di), max(0, dj) : m + min(0, dj)]
            sh[max(0, -di) : m + min(0, -di), max(0, -dj) : m + min(0, -dj)] = src
            out &= sh
    return d, out


def _nearest(grasp: VFGrasp, face: int, dl: float, dr: float) -> FingerSpaceState:
    d, ok = _inner(grasp, face)
    ii, jj = np.nonzero(ok)
    if ii.size == 0:
        raise ShapeError(f"{grasp.polygon.name} has no state well inside the workspace")
    k = int(np.argmin((d[ii] - dl) ** 2 + (d[jj] - dr) ** 2))
    return FingerSpaceState(float(d[ii[k]]), float(d[jj[k]]), face)


def _centre(grasp: VFGrasp, face: int) -> tuple[float, float]:
    d, ok = _inner(grasp, face)
    ii, jj = np.nonzero(ok)
    return float(d[ii].mean()), float(d[jj].mean())


def standard_start(grasp: VFGrasp) -> FingerSpaceState:
    """The study's start: face 0 flat on the left finger, at the middle of the states
    well inside the workspace (8 mm from any edge)."""
    return _nearest(grasp, 0, *_centre(grasp, 0))


def standard_goals(grasp: VFGrasp, start: FingerSpaceState) -> dict[str, FingerSpaceState]:
    """The paper's four goals for this object, from the kinematics (all flat on the left):

    * goal-1: the start's face, 1.5 cm up the left finger and 1 cm down the right one;
    * goal-2: one clockwise turn (face ``k - 1``), near the middle of that face's states;
    * goal-3: one counter-clockwise turn (face ``k + 1``), near the middle;
    * goal-4: two clockwise turns (face ``k - 2``), near the middle.

    Each is the state nearest to that place among those 8 mm inside the workspace.
    """
    n, k = grasp.n_faces, start.face
    goals = {"goal-1": _nearest(grasp, k, start.d_left + 0.015, start.d_right - 0.010)}
    for name, face, (ddl, ddr) in (
        ("goal-2", (k - 1) % n, (0.006, 0.004)),
        ("goal-3", (k + 1) % n, (-0.004, 0.006)),
        ("goal-4", (k - 2) % n, (0.004, -0.004)),
    ):
        cl, cr = _centre(grasp, face)
        goals[name] = _nearest(grasp, face, cl + ddl, cr + ddr)
    return goals


def random_goals(grasp: VFGrasp, n: int, seed: int) -> list[FingerSpaceState]:
    """``n`` goals drawn uniformly from the states 8 mm inside the workspace of a random
    face, seeded (Table 2's randomly generated goals)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        face = int(rng.integers(grasp.n_faces))
        d, ok = _inner(grasp, face)
        ii, jj = np.nonzero(ok)
        pick = int(rng.integers(ii.size))
        out.append(FingerSpaceState(float(d[ii[pick]]), float(d[jj[pick]]), face))
    return out


def vf_tasks(
    objects: Sequence[str] = DEFAULT_OBJECTS,
    methods: Sequence[str] = ("planner", "servo", "hybrid"),
    goals: str = "standard",
    *,
    repeat: int = 1,
    model_errors: Sequence[float] = (0.0,),
    seed: int = 0,
    timeout: float = 120.0,
    keep_trajectory: bool = False,
    options: dict[str, Any] | None = None,
    hand: str = TRUE_HAND,
    planner_hand: str = PLANNER_HAND,
) -> list[dict[str, Any]]:
    """The sweep's tasks (picklable dicts), one per object, goal, repeat, model error and
    method. The methods of one (object, goal, repeat, model error) share a seed, so
    they meet the same imperfections; seeds come from :func:`task_seeds`.

    ``goals`` is ``"standard"`` (the four goals), ``"random:N"`` or a goal name
    (``"goal-4"``, Table 3 with ``repeat``). ``hand`` names the true hand and
    ``planner_hand`` the geometry the planner is told (:data:`HANDS`, or ``"same"``:
    the true hand); starts and goals are chosen on the true hand.
    """
    from ihmkit.experiments._vf_episode import METHODS

    _hand(hand)
    if planner_hand != "same":
        _hand(planner_hand)

    for m in methods:
        if m not in METHODS:
            raise ConfigurationError(f"method must be one of {METHODS}, got {m!r}")
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ConfigurationError(f"repeat must be an int >= 1, got {repeat!r}")
    for e in model_errors:
        if not -0.5 < float(e) < 1.0:
            raise ConfigurationError(f"model error must lie in (-0.5, 1), got {e!r}")
    groups = []
    for spec in objects:
        grasp = _grasp(spec, 1.0, hand)
        start = standard_start(grasp)
        if goals == "standard":
            named = list(standard_goals(grasp, start).items())
        elif goals in GOALS:
            named = [(goals, standard_goals(grasp, start)[goals])]
        elif goals.startswith("random:"):
            try:
                count = int(goals.split(":", 1)[1])
            except ValueError as err:
                raise ConfigurationError(f"--goals random:N needs an int N, got {goals!r}") from err
            if count < 1:
                raise ConfigurationError(f"random:N needs N >= 1, got {count}")
            named = [
                (f"random-{i + 1}", g)
                for i, g in enumerate(random_goals(grasp, count, seed + len(groups)))
            ]
        else:
            raise ConfigurationError(
                f"goals must be 'standard', 'random:N' or one of {GOALS}, got {goals!r}"
            )
        for name, goal in named:
            for r in range(repeat):
                for e in model_errors:
                    groups.append((spec, name, goal, r, float(e), start))
    seeds = task_seeds(seed, len(groups))
    tasks = []
    for (spec, name, goal, r, e, start), s in zip(groups, seeds, strict=True):
        for method in methods:
            tasks.append(
                {
                    "object": spec,
                    "goal": name,
                    "goal_state": [goal.d_left, goal.d_right, goal.face],
                    "start_state": [start.d_left, start.d_right, start.face],
                    "method": method,
                    "repeat": r,
                    "model_error": e,
                    "seed": s,
                    "timeout": float(timeout),
                    "keep_trajectory": bool(keep_trajectory),
                    "max_substep": SUBSTEP,
                    "options": dict(options or {}),
                    "hand": hand,
                    "planner_hand": hand if planner_hand == "same" else planner_hand,
                }
            )
    return tasks


@functools.lru_cache(maxsize=16)
def _planner(spec: str, scale: float, hand: str):
    from ihmkit.experiments._vf_setup import planning_model_planner

    return planning_model_planner(_grasp(spec, scale, hand))


def run_vf_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task of :func:`vf_tasks` on a simulated VF hand; its record.

    The record is :meth:`VFEpisodeResult.to_record` with the task's labels, the true
    final error ``true_error_m`` (the plant's pose, which the controller never saw) and,
    when the task keeps it, the trajectory, plan and via points.
    """
    from ihmkit.experiments._vf_episode import run_vf_episode
    from ihmkit.sim import vf_sim_hand

    spec = task["object"]
    scale = 1.0 + float(task["model_error"])
    hand_name, plan_name = task.get("hand"), task.get("planner_hand")
    _hand(hand_name)  # a task of vf_tasks names both hands
    _hand(plan_name)
    truth = _grasp(spec, 1.0, hand_name)
    method = task["method"]
    # the object's size error is every method's; the hand's geometry error the planner's
    model = _grasp(spec, scale, plan_name if method == "planner" else hand_name)
    start = FingerSpaceState(*task["start_state"][:2], int(task["start_state"][2]))
    goal_state = FingerSpaceState(*task["goal_state"][:2], int(task["goal_state"][2]))
    goal = truth.pose(goal_state, Finger.LEFT)
    hand = vf_sim_hand(
        truth, start, seed=int(task["seed"]), max_substep=float(task.get("max_substep", SUBSTEP))
    )
    try:
        result = run_vf_episode(
            hand,
            model,
            goal,
            method,
            planner=None if method == "servo" else _planner(spec, scale, plan_name),
            timeout=float(task["timeout"]),
            log_ticks=False,
            **task.get("options", {}),
        )
        true_pose = hand.true_pose
    finally:
        hand.close()
    record = result.to_record()
    record["goal_pose"] = record.pop("goal")
    # the task's states are on the true hand; the model's (the planner's) may differ
    record["model_start_state"] = record.pop("start_state")
    record["model_goal_state"] = record.pop("goal_state")
    record["start_state"], record["goal_state"] = task["start_state"], task["goal_state"]
    record.update(
        object=spec,
        goal=task["goal"],
        repeat=task["repeat"],
        model_error=task["model_error"],
        seed=task["seed"],
        hand=hand_name,
        planner_hand=None if method == "servo" else plan_name,
    )
    record["true_error_m"] = math.hypot(true_pose.x - goal.x, true_pose.y - goal.y)
    if task.get("keep_trajectory"):
        record["trajectory"] = result.trajectory.tolist()
        record["planned"] = result.planned.tolist()
        record["via"] = result.via_points.tolist()
    return record


def vf_table(runs: Sequence[dict[str, Any]], methods: Sequence[str] | None = None) -> str:
    """A table shaped like the VF paper's Tables 1-3: per method, mean +- std of the
    final error (cm), switching actions, path length (cm) and time (s), with the share
    of goals reached and the replans."""
    summary = summarize(runs, "method", METRICS + ("true_error_m",))
    methods = [m for m in (methods or summary) if m in summary]
    names = {"planner": "Motion Planner", "servo": "Visual Servoing", "hybrid": "Hybrid"}
    head = (
        f"{'':<17}{'Error (cm)':>14}{'Switching':>14}{'Path (cm)':>15}{'Time (s)':>14}"
        f"{'Reached':>9}{'Replans':>11}{'True err (cm)':>15}"
    )
    lines = [head]

    def pm(metric, m, scale=1.0, digits=2):
        mean, std = summary[m][metric]
        if mean is None:
            return "-"
        return f"{mean * scale:.{digits}f} ± {std * scale:.{digits}f}"

    for m in methods:
        reached = summary[m]["reached"][0]
        n = sum(1 for r in runs if r.get("method") == m)
        lines.append(
            f"{names.get(m, m):<17}{pm('error_m', m, 100):>14}{pm('switches', m):>14}"
            f"{pm('path_length_m', m, 100):>15}{pm('time_s', m):>14}"
            f"{'-' if reached is None else f'{reached * 100:.0f} %':>9}"
            f"{pm('replans', m, 1, 1):>11}{pm('true_error_m', m, 100):>15}   n={n}"
        )
    return "\n".join(lines)
