"""How the command line says a VF plan: text in mm and degrees, JSON in SI.

Shared by ``ihmkit plan`` and ``ihmkit demo`` (and any command that prints a
:class:`ihmkit.search.Plan`): :func:`plan_lines` for people, :func:`plan_record` and
:func:`error_record` for scripts, :data:`CONVENTIONS` for both.

Two frames, each named wherever an angle is printed:

* **orientation relative to the left finger** (``alpha`` of the VF paper): what
  ``--start`` and ``--goal`` take, one value per face of the object;
* **hand frame**: left finger joint at the origin, ``x`` towards the right joint,
  ``y`` along the fingers; angles counter-clockwise positive. The object's pose
  ``(x, y, angle)`` is given in it.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

__all__ = [
    "CONVENTIONS",
    "EXIT_CODES",
    "EXIT_FOUND",
    "EXIT_INPUT",
    "EXIT_LIMIT",
    "EXIT_UNREACHABLE",
    "ROTATION_NAMES",
    "Target",
    "clean",
    "error_record",
    "exit_code_for",
    "fmt",
    "plan_lines",
    "plan_record",
    "query_lines",
]

EXIT_FOUND, EXIT_UNREACHABLE, EXIT_INPUT, EXIT_LIMIT = 0, 1, 2, 3
EXIT_CODES = {
    EXIT_FOUND: "a plan was found",
    EXIT_UNREACHABLE: "no plan exists: the goal is unreachable from the start",
    EXIT_INPUT: "bad input (an option, object, state or setting); nothing was searched",
    EXIT_LIMIT: "a search limit (--max-expansions, --time-budget, --anytime) stopped the "
    "search before it found a plan",
}

ROTATION_NAMES = (
    "rotate_cw and rotate_ccw are the lab's names. rotate_cw puts the next face down on "
    "the left finger: the orientation relative to the left finger rises by one face "
    "(+90 deg for a square), and in the hand frame (counter-clockwise positive) the "
    "object turns counter-clockwise. rotate_ccw is the inverse: the orientation "
    "relative to the left finger falls by one face, a clockwise turn in the hand frame."
)

COST = (
    "contact travel: a slide costs the distance its contact slides, a turn the travel "
    "of both contacts (|dd_L| + |dd_R|: 40 mm for a 2 cm square)"
)

CONVENTIONS = {
    "units": "lengths in m, angles in rad, times in s",
    "orientation_rad": "the object's orientation relative to the left finger (alpha of "
    "the VF paper), the angle --start and --goal take (in deg); one per face",
    "theta_rad": "the object's angle in the hand frame (left finger joint at the origin, "
    "x towards the right finger joint, y along the fingers), counter-clockwise positive",
    "rotate_cw / rotate_ccw": ROTATION_NAMES,
    "cost_m": COST,
    "switch_jumps": "where the object changes the finger it lies flat on, the model's pose "
    "jumps by the switching offset (the flat-on-left and flat-on-right poses of the same "
    "state differ); path_length_m leaves these jumps out",
    "exit_codes": {str(k): v for k, v in EXIT_CODES.items()},
}


def fmt(value: float, digits: int = 1) -> str:
    """``value`` with ``digits`` decimals, never ``-0`` or ``-0.0``."""
    rounded = round(float(value), digits) + 0.0  # -0.0 + 0.0 is 0.0
    return f"{rounded:.{digits}f}"


def _mm(value_m: float) -> str:
    return fmt(value_m * 1e3, 1)


def _deg(value_rad: float, digits: int = 0, signed: bool = True) -> str:
    text = fmt(math.degrees(value_rad), digits)
    return f"+{text}" if signed and not text.startswith("-") and float(text) != 0.0 else text


def clean(obj):
    """``obj`` with every float made JSON-safe: ``-0.0`` becomes ``0.0``."""
    if isinstance(obj, float):
        return obj + 0.0
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean(v) for v in obj]
    return obj


@dataclass(frozen=True, slots=True)
class Target:
    """A start or goal as the user gave it and as it was understood."""

    label: str  # "start" or "goal"
    typed: str  # the text given (or the default's)
    default: bool  # True when the option was not given
    state: object  # FingerSpaceState
    orientation: float  # relative to the left finger, rad (the face's)
    typed_deg: float  # the orientation as typed, deg

    def record(self) -> dict:
        s = self.state
        return {
            "typed": self.typed,
            "default": self.default,
            "d_left_m": s.d_left,
            "d_right_m": s.d_right,
            "face": s.face,
            "orientation_rad": self.orientation + 0.0,
        }

    def line(self) -> str:
        s = self.state
        text = (
            f"  {self.label:<6}d_L {_mm(s.d_left)}, d_R {_mm(s.d_right)}, orientation "
            f"{_deg(self.orientation)} relative to the left finger (face {s.face}"
        )
        if abs(self.typed_deg - math.degrees(self.orientation)) > 1e-9:
            typed = fmt(self.typed_deg, 6).rstrip("0").rstrip(".")
            text += f"; {typed} typed, read as {_deg(self.orientation)}"
        text += ")"
        if self.default:
            text += " [default]"
        return text


def query_lines(object_spec: str, start: Target, goal: Target) -> list[str]:
    """What the command understood: object, start and goal (mm, deg)."""
    lines = [f"query: {object_spec} (lengths in mm, angles in deg)", start.line(), goal.line()]
    given = [t.label for t in (start, goal) if t.default]
    if given:
        lines.append(f"  [default]: --{' and --'.join(given)} not given, the lab's query")
    return lines


def _turn_costs_mm(planner) -> list[float]:
    lat = planner.lattice
    return sorted({round(c * lat.resolution * 1e3, 6) for c in lat.cw_cost})


def plan_lines(plan, planner) -> list[str]:
    """A plan for people: one unit (mm, deg), both frames named, cost and jumps explained."""
    lat = planner.lattice
    turns = _turn_costs_mm(planner)
    turn = f"{fmt(turns[0])} mm" if len(turns) == 1 else f"{fmt(turns[0])}-{fmt(turns[-1])} mm"
    jumps = [off for _, off in plan.switch_jumps]
    if jumps:
        jump_text = (
            f"leaves out {len(jumps)} switching jump{'s' if len(jumps) != 1 else ''} of "
            f"{_mm(sum(jumps))} mm in all (largest {_mm(max(jumps))} mm)"
        )
    else:
        jump_text = "has no switching jumps"
    lines = [
        f"plan: {len(plan.actions)} steps, {plan.switches} friction switches, "
        f"{plan.expansions} expansions in {plan.plan_time_s * 1e3:.2f} ms "
        f"({plan.heuristic} heuristic, epsilon {plan.epsilon:g}, beta {plan.beta:g})",
    ]
    for text in (
        f"cost {_mm(plan.cost)} mm of contact travel (a slide costs the distance its "
        f"contact slides, a turn both contacts' travel: {turn} for this object)",
        f"object path {_mm(plan.path_length_m)} mm; it {jump_text}, where the object "
        f"changes the finger it lies flat on and the model's pose jumps by the switching "
        f"offset (up to {_mm(lat.max_switch_offset)} mm for this object)",
    ):
        lines += textwrap.wrap(text, 96, initial_indent="  ", subsequent_indent="    ")
    lines += [
        "via points (lengths in mm, angles in deg; orientation relative to the left finger,",
        "  object pose in the hand frame, counter-clockwise positive):",
        f"  {'action':<17}{'steps':>5}  {'mode':<12}{'d_L':>7}{'d_R':>7}  "
        f"{'orientation':<16}{'x':>7}{'y':>7}{'angle':>8}",
    ]
    by_state = dict(zip(plan.states, plan.orientations, strict=True))
    for v in plan.via_points:
        s = v.state
        orient = f"{_deg(by_state[s])} (face {s.face})"
        lines.append(
            f"  {v.action:<17}{v.steps:>5}  {str(v.mode):<12}{_mm(s.d_left):>7}"
            f"{_mm(s.d_right):>7}  {orient:<16}{_mm(v.pose.x):>7}{_mm(v.pose.y):>7}"
            f"{_deg(v.pose.theta, 1, signed=False):>8}"
        )
    if any(a.startswith("rotate") for a in plan.actions):
        turn_deg = sorted(
            {_deg(a, 1).rstrip("0").rstrip(".") for a in planner.grasp.faces.exterior_at_p1}
        )
        names = ROTATION_NAMES.replace(
            "(+90 deg for a square)", f"({' or '.join(turn_deg)} deg for this object)"
        )
        lines += textwrap.wrap(f"rotations: {names}", 96, subsequent_indent="  ")
    return lines


def plan_record(plan, planner, **extra) -> dict:
    """A plan for scripts: :meth:`Plan.to_dict` (SI) plus the object's switching
    offset and turn costs, the conventions, ``error: None`` and ``extra`` keys."""
    lat = planner.lattice
    out = {"found": True, "error": None, **extra}
    out.update(plan.to_dict())
    out["max_switch_offset_m"] = lat.max_switch_offset
    out["turn_costs_m"] = [c / 1e3 for c in _turn_costs_mm(planner)]
    out["resolution_m"] = lat.resolution
    out["conventions"] = CONVENTIONS
    out["exit_code"] = EXIT_FOUND
    return clean(out)


def exit_code_for(err) -> int:
    """The exit code of an error raised while planning (see :data:`EXIT_CODES`)."""
    from ihmkit.errors import NoPathError

    if isinstance(err, NoPathError):
        return EXIT_UNREACHABLE if err.reason == "exhausted" else EXIT_LIMIT
    return EXIT_INPUT


def error_record(err_type: str, message: str, code: int, **extra) -> dict:
    """An outcome without a plan, for scripts: ``found`` false and a typed ``error``."""
    out = {"found": False, "error": {"type": err_type, "message": message}}
    out["error"].update(extra.pop("error_extra", {}))
    out.update(extra)
    out["conventions"] = CONVENTIONS
    out["exit_code"] = code
    return clean(out)
