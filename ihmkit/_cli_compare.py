"""``ihmkit plan --compare``: the four searches of the VF paper's Fig. 3, per heuristic.

Plain A*, the parent-action discount (Eqs. 4-5), weighted A* (Eq. 6) and both, with
ihmkit's ``turns`` heuristic and the paper's ``manhattan`` one; a note per heuristic
says, from the numbers, what weighting and the discount did on this query.
"""

from __future__ import annotations

import json
import sys
import textwrap

from ihmkit._cli_report import EXIT_FOUND, clean, fmt, plan_record

__all__ = ["COMPARE", "run_compare"]

COMPARE = (
    ("plain A*", 1.0, None),
    ("parent-action", 1.0, "beta"),
    ("weighted", "eps", None),
    ("both", "eps", "beta"),
)


def run_compare(args, planner, start, goal, epsilon, query) -> int:
    """Plan the four searches of Fig. 3 with each heuristic; print a table and notes."""
    from ihmkit.search import HEURISTICS

    heuristics = HEURISTICS if args.heuristic is None else (args.heuristic,)
    lat = planner.lattice
    s, g = lat.index(start.state), lat.index(goal.state)
    rows, notes = [], []
    for heuristic in heuristics:
        group = []
        for name, eps, beta in COMPARE:
            e = epsilon if eps == "eps" else eps
            b = args.beta if beta == "beta" else 1.0
            plan = planner.plan(
                start.state,
                goal.state,
                epsilon=e,
                beta=b,
                max_expansions=args.max_expansions,
                time_budget=args.time_budget,
                heuristic=heuristic,
            )
            group.append((heuristic, name, e, b, plan))
        h0 = lat.heuristic_table(g, heuristic)[s] * lat.resolution
        notes.append(_compare_note(heuristic, h0, group, epsilon, args.beta))
        rows += group
    if args.json:
        searches = []
        for _, name, _, _, plan in rows:
            entry = {"search": name, **plan_record(plan, planner)}
            for key in ("found", "error", "conventions", "exit_code"):
                entry.pop(key)  # said once, at the top
            searches.append(entry)
        print(
            json.dumps(
                clean(
                    {
                        "found": True,
                        "error": None,
                        "query": query,
                        "searches": searches,
                        "notes": notes,
                        "conventions": plan_record(rows[0][4], planner)["conventions"],
                        "exit_code": EXIT_FOUND,
                    }
                )
            )
        )
    else:
        print("four searches per heuristic, as in the VF paper's Fig. 3 (lengths in mm):")
        print(
            f"{'heuristic':<11}{'search':<15}{'epsilon':>8}{'beta':>6}{'expansions':>12}"
            f"{'switches':>10}{'path (mm)':>11}{'cost (mm)':>11}{'time (ms)':>11}"
        )
        for heuristic, name, e, b, p in rows:
            print(
                f"{heuristic:<11}{name:<15}{e:>8g}{b:>6g}{p.expansions:>12}{p.switches:>10}"
                f"{fmt(p.path_length_m * 1e3):>11}{fmt(p.cost * 1e3):>11}"
                f"{p.plan_time_s * 1e3:>11.2f}"
            )
        for note in notes:
            print("\n".join(textwrap.wrap(note, 96, subsequent_indent="  ")))
    if args.plot:
        _plot(args.plot, rows)
        print(f"wrote {args.plot}", file=sys.stderr)
    return EXIT_FOUND


def _compare_note(heuristic, h0, group, epsilon, beta) -> str:
    """What the four searches of one heuristic show, from their numbers."""
    plain, parent, weighted, both = (row[4] for row in group)
    best = plain.cost  # epsilon = beta = 1 with an admissible, consistent h: optimal
    share = h0 / best if best > 0 else 1.0
    saved = 1.0 - weighted.expansions / plain.expansions if plain.expansions else 0.0
    head = (
        f"{heuristic}: h(start) {fmt(h0 * 1e3)} mm is {share:.0%} of the optimal cost "
        f"{fmt(best * 1e3)} mm; epsilon {epsilon:g} takes plain A* from {plain.expansions} "
        f"to {weighted.expansions} expansions"
    )
    if saved < 0.1:
        head += (
            f" ({-saved:+.0%}): a heuristic this close to exact leaves epsilon nothing to save"
            if saved < 0
            else f" ({-saved:.0%}): a heuristic this close to exact leaves epsilon nothing to save"
        )
    else:
        head += f" ({-saved:.0%}), as in Fig. 3-c"
    head += (
        f"; beta {beta:g} takes switches from {plain.switches} to {parent.switches} "
        f"(plain), {weighted.switches} to {both.switches} (weighted)"
    )
    return head


def _plot(path, rows):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - depends on the environment
        from ihmkit.errors import MissingDependencyError

        raise MissingDependencyError("--plot needs matplotlib: pip install 'ihmkit[plot]'") from err
    n_rows = max(1, len(rows) // 4)
    fig, axes = plt.subplots(
        n_rows, 4, figsize=(16, 4 * n_rows), sharex=True, sharey=True, squeeze=False
    )
    for ax, (heuristic, name, e, b, plan) in zip(axes.ravel(), rows, strict=True):
        dl = [s.d_left * 1e3 for s in plan.states]
        dr = [s.d_right * 1e3 for s in plan.states]
        ax.plot(dl, dr, "-", lw=1.5)
        turns = [i for i, a in enumerate(plan.actions) if a.startswith("rotate")]
        ax.plot([dl[i] for i in turns], [dr[i] for i in turns], "o", label="rotation starts")
        ax.plot(dl[0], dr[0], "gs", label="start")
        ax.plot(dl[-1], dr[-1], "r*", ms=12, label="goal")
        ax.set_title(
            f"{heuristic}: {name} (eps {e:g}, beta {b:g})\n{plan.expansions} expansions, "
            f"{plan.switches} switches",
            fontsize=9,
        )
        ax.set_xlabel("d_L (mm)")
        ax.set_ylabel("d_R (mm)")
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
