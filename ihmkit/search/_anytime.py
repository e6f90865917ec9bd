"""Anytime planning: a first plan fast with a large ``epsilon``, improved while time remains.

Beyond the VF paper, in the spirit of ARA* (Likhachev et al.; the paper's ref. [8],
Hansen and Zhou, is anytime weighted A*): a sequence of weighted A* searches with
decreasing ``epsilon``, each pruned by the incumbent plan's cost (``g + h`` at or
above it cannot improve the plan when ``h`` is admissible; the final
``epsilon = 1`` round proves optimality when ``h`` is also consistent, since the
search does not re-open nodes). Each improvement is
reported with its cost and its suboptimality bound.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.search._core import Problem, SearchResult, best_first_search, check_weights

__all__ = ["Improvement", "AnytimeResult", "anytime_search"]


@dataclass(frozen=True, slots=True)
class Improvement:
    """One improved plan: its cost, the ``epsilon`` that found it and its bound.

    ``bound`` is the guaranteed ratio cost / optimal cost (``epsilon``, or 1.0 once
    an ``epsilon = 1`` search has finished); None when ``beta < 1``, where the
    discounted heuristic voids the guarantee.
    """

    cost: float
    epsilon: float
    bound: float | None
    expansions: int
    elapsed_s: float
    result: SearchResult


@dataclass(frozen=True, slots=True)
class AnytimeResult:
    """All improvements in order (the last is the best) and the total effort.

    ``last_reason`` is the last search round's :attr:`SearchResult.reason` (``""`` when
    no round ran).
    """

    improvements: tuple[Improvement, ...]
    expansions: int
    elapsed_s: float
    proved_optimal: bool
    last_reason: str = ""

    @property
    def best(self) -> Improvement | None:
        return self.improvements[-1] if self.improvements else None


def anytime_search(
    problem: Problem,
    start,
    *,
    epsilons: Sequence[float] = (5.0, 3.0, 2.0, 1.5, 1.2, 1.0),
    beta: float = 1.0,
    time_budget: float = 0.1,
    max_expansions: int | None = None,
    clock: Callable[[], float] = time.perf_counter,
    on_improvement: Callable[[Improvement], None] | None = None,
) -> AnytimeResult:
    """Return improving plans until the ``epsilons`` run out or ``time_budget`` s pass.

    Parameters
    ----------
    problem, start
        As for :func:`ihmkit.search.search`.
    epsilons : sequence of float
        Decreasing heuristic weights, each ``>= 1``.
    beta : float
        Parent-action discount (Eq. 5), applied in every round.
    time_budget : float
        Total wall time, s.
    max_expansions : int, optional
        Cap on the expansions of each round.
    on_improvement : callable, optional
        Called with each :class:`Improvement` as it is found.
    """
    try:
        eps_list = [check_weights(e, beta)[0] for e in epsilons]
    except TypeError as err:
        raise ConfigurationError(
            f"epsilons must be a sequence of floats, got {epsilons!r}"
        ) from err
    if not eps_list or any(a < b for a, b in zip(eps_list, eps_list[1:], strict=False)):
        raise ConfigurationError(f"epsilons must be a non-empty decreasing list, got {epsilons!r}")
    time_budget = check_scalar("time_budget", time_budget, positive=True)
    t0 = clock()
    improvements: list[Improvement] = []
    total = 0
    incumbent = math.inf
    proved = False
    last_reason = ""
    for eps in eps_list:
        remaining = time_budget - (clock() - t0)
        if remaining <= 0.0:
            break
        res = best_first_search(
            start,
            problem.successors,
            problem.is_goal,
            problem.heuristic,
            epsilon=eps,
            beta=beta,
            max_expansions=max_expansions,
            time_budget=remaining,
            prune_cost=incumbent,
            clock=clock,
        )
        total += res.expansions
        last_reason = res.reason
        if res.found and res.cost < incumbent:
            incumbent = res.cost
            bound = None if beta < 1.0 else eps
            imp = Improvement(res.cost, eps, bound, res.expansions, clock() - t0, res)
            improvements.append(imp)
            if on_improvement is not None:
                on_improvement(imp)
        if eps == 1.0 and beta == 1.0 and res.reason in ("goal", "exhausted"):
            # An exhausted pruned optimal search proves the incumbent optimal.
            proved = bool(improvements)
            if proved and improvements[-1].bound != 1.0:
                last = improvements[-1]
                improvements[-1] = Improvement(
                    last.cost, last.epsilon, 1.0, last.expansions, last.elapsed_s, last.result
                )
            break
    return AnytimeResult(tuple(improvements), total, clock() - t0, proved, last_reason)
