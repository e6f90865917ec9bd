"""The T42 paper's experiments (Sec. IV) as sweep tasks: regulation, tracking, adaptation.

The references are laid out in the workspace of :class:`~ihmkit.sim.plants.T42Plant` the
way Fig. 6 lays them out in the paper's, as pixel offsets from where the object is first
seen (SP 1), in the paper's camera (0.31 mm per px here):

* Fig. 6a, case 1 (x-y): 10 set points, the last three (8-10) near the workspace's edges;
* Fig. 6b, cases 2 (x-theta) and 3 (y-theta): two x lines with two orientations each,
  two y lines with two orientations each. The paper's +-45 / +-60 deg are beyond what a
  rolling cylinder turns in this plant; the angles are scaled to +-8 / +-12 deg;
* Fig. 6c: a line (sine of 60 px in x) and a circle (20 px) at 0.25 Hz at the left,
  centre and right of the workspace (lines 10 px apart, circles 32 px apart), with
  the servo rate limit raised to 1 rad/s (the line's peak speed is 94 px/s) and the gain
  to 2.5 /s.

:func:`t42_tasks` builds the task list; :func:`run_t42_task` runs one task (a module-level
function, so any executor can pickle it).
"""

from __future__ import annotations

import math
from typing import Any

from ihmkit.errors import ConfigurationError

__all__ = [
    "T42_CASES",
    "SET_POINTS_XY",
    "SET_POINTS_XTHETA",
    "SET_POINTS_YTHETA",
    "TRACKING_POSITIONS",
    "PAPER_REGULATION",
    "PAPER_SETTLING",
    "PAPER_ADAPTIVE",
    "PAPER_TABLE_I",
    "t42_tasks",
    "run_t42_task",
]

T42_CASES = ("regulation", "tracking", "adaptive")

SET_POINTS_XY = (
    (0, 0), (27, 0), (27, 12), (-27, 12), (-27, 0), (0, -5), (36, 5), (54, 18), (-54, 18),
    (-42, 19),
)  # fmt: skip
"""Fig. 6a in this plant: ``(du, dv)`` px from SP 1 (v towards the palm). The pattern of
this study's first layout (SPs 8 and 9 at 90 px either side, 30 px towards the palm),
scaled by 0.6. Every cylinder must reach them (as in the paper), so the scale is set by
the largest, whose workspace is the narrowest: with Eq. (16) the 4 cm cylinder holds set
points out to about 65 px either side of SP 1 at 15-18 px towards the palm and loses the
grasp beyond about 68 px; the pattern scaled by 0.65 was reached by every cylinder on 8
seeds, by 0.7 not. 0.6 keeps a step of margin: SPs 8-10 sit at about 85 % of the 4 cm
cylinder's reach and 70 % of the medium's (about 75 px), far past where the releasing
finger's proximal joint comes to rest on its stop (20-26 px out; ``K_x`` falls from
about 38 to 6-25 mm/rad). There the PMP model probed at SP 1 turns the image motion by
about 20-25 deg on average over the directions (up to about 50 deg), against 2-5 deg
within 20 px of SP 1 (finite differences of the plant, :func:`~ihmkit.sim.t42_gain_map`).
"""

SET_POINTS_XTHETA = ((-40, 6.0), (-40, 10.0), (40, -6.0), (40, -10.0))
"""Fig. 6b, green lines: ``(du px, alpha deg)`` (image angle, clockwise positive)."""

SET_POINTS_YTHETA = ((-4, 8.0), (-4, -8.0), (24, 8.0), (24, -8.0))
"""Fig. 6b, red lines: ``(dv px, alpha deg)``; the upper line first."""

TRACKING_POSITIONS = {
    "line": {"left": (-10.0, 0.0), "centre": (0.0, 0.0), "right": (10.0, 0.0)},
    "circle": {"left": (-32.0, 8.0), "centre": (0.0, 4.0), "right": (32.0, 8.0)},
}
"""Fig. 6c: the references' centres, ``(du, dv)`` px from SP 1. The circles follow the
workspace's arc (its v range shifts towards the palm at the sides). A line of the paper's
60 px amplitude spans most of this plant's 2 x 78 px workspace (medium cylinder), so the
side lines can sit only 10 px off the centre; the side circles reach past the stops."""

PAPER_REGULATION = {
    "cylinder-2cm": (110.0, 734.0),
    "cylinder-3cm": (93.0, 669.0),
    "cylinder-4cm": (90.0, 605.0),
}
"""Sec. IV.A: time (s) and pixel travel per cylinder through the 10 set points."""

PAPER_SETTLING = {
    "regulation-x-theta": (10.4, 23.8, 17.4, 26.3),
    "regulation-y-theta": (8.9, 7.2, 17.6, 18.7),
}
"""Sec. IV.A, cases 2 and 3: settling time (s) of each of the four references."""

PAPER_ADAPTIVE = {True: (63.8, 540.2), False: (81.4, 672.3)}
"""Sec. IV.C: mean time (s) and travel (px) of three trials, medium cylinder.

In this plant (seeds 0-2, three trials each, the per-set-point ``heading_deg``,
``distance_px`` and ``approach_s`` of the JSON) Eq. (16)'s paths are already almost
straight: heading errors of 3-10 deg at SPs 2-7, about 32, 12 and 25 deg at SPs 8-10, so
the path is 7 px longer than the straight lines, all at SPs 8-10; ``H`` takes that out
(about 11, 5 and 20 deg), travel falls by about 2 %, to the straight-line length. The
time is 10 s of holds, 7 s of settling (leaving the 3 px tolerance and coming back) and
34 s of approach, within 1.2 s of ``ln(d / 3 px) / lambda`` for straight unsaturated
approaches: over it by 2.3 s at SP 9 (the servo rate saturated, which ``H`` cannot
shorten) and by 0.9 and 0.7 s at SPs 8 and 10 (the heading errors). Adaptation could
save at most about 1.6 s (3 %) and saves none beyond the trials' scatter: 0.5 s at SP 8;
none at SP 10, which starts about 10 px off, where ``H`` stops learning; and the ``H``
learned moving out to SP 8 is 35-45 deg off what moving back from it needs and costs
about 0.3 s of SP 9. The paper's 20 %
shorter travel, if its adaptive paths were straight, needs Eq. (16) paths turned by
about 37 deg (``1 / cos``) all the way in; on a PMP model plant that turns every motion
by 35 deg (five set points, ``tests/experiments/test_t42_episode.py``), ``H`` gives
-17 % time and -22 % travel.
"""

PAPER_TABLE_I = {
    ("cylinder-3cm", "line", "left"): (3.5, 11, 6),
    ("cylinder-3cm", "line", "centre"): (2.6, 8, 3),
    ("cylinder-3cm", "line", "right"): (3.8, 10, 5),
    ("cylinder-3cm", "circle", "left"): (4.5, 4, 13),
    ("cylinder-3cm", "circle", "centre"): (3.2, 2, 2),
    ("cylinder-3cm", "circle", "right"): (4.6, 7, 9),
    ("prism-2x4cm", "circle", "centre"): (4.4, 9, 19),
    ("prism-3x5cm", "circle", "centre"): (5.6, 15, 21),
    ("prism-4x6cm", "circle", "centre"): (4.7, 16, 20),
}
"""Table I: mean error, max x error, max y error, px. Prisms: only the centre circle
could be tracked (the side circles lose them, Fig. 9)."""

_MEDIUM = "cylinder-3cm"
_CYLINDERS = ("cylinder-2cm", "cylinder-3cm", "cylinder-4cm")
_PRISMS = ("prism-2x4cm", "prism-3x5cm", "prism-4x6cm")


def t42_tasks(
    objects, cases, seeds, *, trials: int = 3, keep_trajectory: bool = False
) -> list[dict[str, Any]]:
    """The tasks of the study for ``objects`` and ``cases``, each with a seed.

    Parameters
    ----------
    objects : sequence of str
        Object names (``cylinder-3cm``...). Case (a) runs x-y with each, x-theta and
        y-theta with the medium cylinder; (b) tracks lines and circles with the medium
        cylinder and circles with the prisms; (c) compares adaptation on the medium
        cylinder. Cases whose object is not in ``objects`` are left out.
    cases : sequence of str
        Of :data:`T42_CASES`.
    seeds : callable
        ``seeds(n) -> list of int`` (e.g. ``lambda n: task_seeds(seed, n)``).
    trials : int
        Trials per arm of (c).
    keep_trajectory : bool
        Keep each run's trajectory in its record (for plots).
    """
    unknown = set(cases) - set(T42_CASES)
    if unknown:
        raise ConfigurationError(f"unknown cases {sorted(unknown)}; known: {list(T42_CASES)}")
    from ihmkit.sim.plants import t42_object

    for name in objects:
        t42_object(name)
    tasks: list[dict[str, Any]] = []
    if "regulation" in cases:
        for obj in objects:
            tasks.append({"object": obj, "case": "regulation-xy", "adaptive": False})
        if _MEDIUM in objects:
            for case in ("regulation-x-theta", "regulation-y-theta"):
                tasks.append({"object": _MEDIUM, "case": case, "adaptive": False})
    if "tracking" in cases:
        for obj in objects:
            kinds = ("line", "circle") if obj in _CYLINDERS else ("circle",)
            if obj in _CYLINDERS and obj != _MEDIUM:
                continue  # the paper tracked the medium cylinder and the prisms
            for kind in kinds:
                for where in TRACKING_POSITIONS[kind]:
                    tasks.append(
                        {"object": obj, "case": f"track-{kind}-{where}", "adaptive": False}
                    )
    if "adaptive" in cases and _MEDIUM in objects:
        for adaptive in (False, True):
            for trial in range(trials):
                tasks.append({"object": _MEDIUM, "case": "adaptive", "adaptive": adaptive,
                              "trial": trial + 1})  # fmt: skip
    for task, seed in zip(tasks, seeds(len(tasks)), strict=True):
        task["seed"] = seed
        task["keep_trajectory"] = bool(keep_trajectory)
    # (c) compares the two laws on the same hands: trial k of both arms shares its seed
    plain = {t["trial"]: t["seed"] for t in tasks if t["case"] == "adaptive" and not t["adaptive"]}
    for task in tasks:
        if task["case"] == "adaptive" and task["adaptive"]:
            task["seed"] = plain[task["trial"]]
    return tasks


def run_t42_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task of :func:`t42_tasks` on a simulated T42; return its record."""
    from ihmkit.experiments._t42_episode import run_t42_episode
    from ihmkit.experiments._t42_results import TrackingReference
    from ihmkit.sim import t42_hand

    hand = t42_hand(task["object"], seed=task["seed"])
    hand.step(0.2)  # the camera's first frames
    camera = hand.pose_source.camera
    u0, v0, a0 = camera.features(hand.pose_source.latest().pose)  # measured, as on a real hand
    case = task["case"]
    options: dict[str, Any] = {}
    if case in ("regulation-xy", "adaptive"):
        set_points = [(u0 + du, v0 + dv) for du, dv in SET_POINTS_XY]
    elif case == "regulation-x-theta":
        options["projection"] = "x-theta"
        set_points = [(u0 + du, math.radians(a)) for du, a in SET_POINTS_XTHETA]
    elif case == "regulation-y-theta":
        options["projection"] = "y-theta"
        set_points = [(v0 + dv, math.radians(a)) for dv, a in SET_POINTS_YTHETA]
    elif case.startswith("track-"):
        _, kind, where = case.split("-")
        du, dv = TRACKING_POSITIONS[kind][where]
        amplitude = 60.0 if kind == "line" else 20.0
        set_points = TrackingReference(kind, (u0 + du, v0 + dv), amplitude)
        options.update(max_rate=1.0, gain=2.5)
    else:
        raise ConfigurationError(f"unknown case {case!r}")
    result = run_t42_episode(hand, set_points, adaptive=task["adaptive"], **options)
    record = {
        "object": task["object"],
        "case": case,
        "adaptive": task["adaptive"],
        "seed": task["seed"],
        **({"trial": task["trial"]} if "trial" in task else {}),
        **result.as_record(),
        "sim_time_s": hand.clock(),
    }
    if task.get("keep_trajectory"):
        traj = result.trajectory
        step = 3  # 10 Hz is plenty for a plot
        record["trajectory"] = {
            "t": traj["t"][::step].tolist(),
            "u": traj["features"][::step, 0].tolist(),
            "v": traj["features"][::step, 1].tolist(),
            "u_ref": traj["targets"][::step, 0].tolist(),
            "v_ref": traj["targets"][::step, 1].tolist(),
        }
        if not case.startswith("track-"):
            record["set_points_px"] = [list(sp) for sp in set_points]
    return record
