"""A generic best-first search: weighted A* with the parent-action discount.

Implements Eqs. (3)-(6) of the VF paper for any problem::

    f(s') = g(s') + epsilon * beta(a, P_a) * h(s')
    beta(a, P_a) = beta if a == P_a else 1

where ``a`` is the action that reached ``s'`` and ``P_a`` the action that reached its
parent. The search knows nothing of hands: a problem supplies successors (child,
action label, step cost), a goal test and a heuristic.

Heap entries are ``(f, h, counter, node, g, action)``: ties prefer the smaller
``h``, then the earlier insertion, and nodes are never compared. A node is expanded at most once
(no re-opening); stale heap entries are skipped on pop. With an admissible,
consistent ``h``, ``epsilon = 1`` and ``beta = 1`` give an optimal plan, and
``beta = 1`` with any ``epsilon >= 1`` a plan within ``epsilon`` of optimal. A
``beta < 1`` makes the heuristic inconsistent and trades optimality for fewer
action changes.

The loop is hand-written (not networkx) because it runs inside a controller's
replanning budget: plain ints, floats and bound methods inside, results converted
at the edge.
"""

from __future__ import annotations

import heapq
import math
import operator
import sys
import time
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Protocol

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = [
    "Problem",
    "SearchResult",
    "search",
    "best_first_search",
    "check_limits",
    "check_node_index",
    "check_weights",
]

Successors = Callable[[Hashable], Iterable[tuple[Hashable, Hashable, float]]]


class Problem(Protocol):
    """What :func:`search` needs from a problem."""

    def successors(self, node) -> Iterable[tuple[Hashable, Hashable, float]]:
        """``(child, action, step_cost)`` for every action applicable at ``node``."""
        ...

    def is_goal(self, node) -> bool: ...

    def heuristic(self, node) -> float: ...


@dataclass(frozen=True, slots=True)
class SearchResult:
    """Outcome of one search.

    ``found`` is False when no plan was found; ``reason`` then says why:
    ``"exhausted"`` (every reachable node expanded: the goal is unreachable),
    ``"max_expansions"`` or ``"time_budget"``. On success ``reason`` is ``"goal"``.
    """

    found: bool
    reason: str
    path: tuple
    actions: tuple
    cost: float
    expansions: int
    generated: int
    elapsed_s: float


def check_weights(epsilon: float, beta: float) -> tuple[float, float]:
    """Validate ``epsilon >= 1`` and ``0 < beta <= 1``."""
    eps = check_scalar("epsilon", epsilon)
    b = check_scalar("beta", beta)
    if eps < 1.0:
        raise ConfigurationError(f"epsilon must be >= 1 (Eq. 6 of the VF paper), got {eps!r}")
    if not 0.0 < b <= 1.0:
        raise ConfigurationError(f"beta must be in (0, 1] (Eq. 5 of the VF paper), got {b!r}")
    return eps, b


def check_node_index(name: str, value, n_nodes: int) -> int:
    """Return ``value`` as an int node index in ``[0, n_nodes)``."""
    try:
        if isinstance(value, bool):
            raise TypeError
        node = operator.index(value)
    except TypeError as err:
        raise ConfigurationError(f"{name} must be an int node index, got {value!r}") from err
    if not 0 <= node < n_nodes:
        raise ConfigurationError(f"{name} node {node} outside 0..{n_nodes - 1}")
    return node


def check_limits(max_expansions, time_budget):
    """Validate the search limits: ``(cap, budget)`` with no-limit as maxsize and inf."""
    if max_expansions is not None:
        try:
            if isinstance(max_expansions, bool):
                raise TypeError
            max_expansions = operator.index(max_expansions)
        except TypeError as err:
            raise ConfigurationError(
                f"max_expansions must be an int, got {max_expansions!r}"
            ) from err
        if max_expansions < 1:
            raise ConfigurationError(f"max_expansions must be >= 1, got {max_expansions}")
    cap = sys.maxsize if max_expansions is None else max_expansions  # an int compares fastest
    budget = math.inf if time_budget is None else check_scalar("time_budget", time_budget)
    if budget <= 0.0:
        raise ConfigurationError(f"time_budget must be > 0 s, got {budget!r}")
    return cap, budget


def search(problem: Problem, start, **kwargs) -> SearchResult:
    """Run :func:`best_first_search` on a :class:`Problem` object."""
    return best_first_search(
        start, problem.successors, problem.is_goal, problem.heuristic, **kwargs
    )


def best_first_search(
    start,
    successors: Successors,
    is_goal: Callable[[Hashable], bool],
    heuristic: Callable[[Hashable], float],
    *,
    epsilon: float = 1.0,
    beta: float = 1.0,
    max_expansions: int | None = None,
    time_budget: float | None = None,
    prune_cost: float = math.inf,
    clock: Callable[[], float] = time.perf_counter,
) -> SearchResult:
    """Weighted A* with the parent-action discount (VF paper, Eqs. 3-6).

    Parameters
    ----------
    start : hashable
        The start node.
    successors, is_goal, heuristic : callable
        The problem (see :class:`Problem`). ``heuristic`` must be admissible for the
        optimality and suboptimality guarantees.
    epsilon : float
        Heuristic weight, ``>= 1`` (Eq. 6).
    beta : float
        Discount of the heuristic when a node's action repeats its parent's,
        ``0 < beta <= 1`` (Eqs. 4-5).
    max_expansions : int, optional
        Stop after this many expansions.
    time_budget : float, optional
        Stop after this many seconds of ``clock`` time (checked every 256 expansions).
    prune_cost : float
        Discard nodes whose ``g + h`` is not below this (an incumbent's cost, for the
        anytime mode).
    clock : callable
        Time source, s.

    Returns
    -------
    SearchResult
        Never loops forever: the search ends when the goal is expanded, every
        reachable node was expanded, or a limit was hit.
    """
    eps, b = check_weights(epsilon, beta)
    cap, budget = check_limits(max_expansions, time_budget)
    t0 = clock()
    deadline = t0 + budget
    eps_same = eps * b
    h0 = float(heuristic(start))
    best = {start: (0.0, None, None)}  # node -> (g, parent, action that reached it)
    get = best.get
    closed = set()
    close = closed.add
    # (f, h, counter, node, g, action): the counter keeps nodes from being compared.
    heap = [(eps * h0, h0, 0, start, 0.0, None)]
    push, pop = heapq.heappush, heapq.heappop
    counter = 1
    expansions = 0
    reason = "exhausted"
    goal = None
    while heap:
        _, _, _, node, g_node, p_action = pop(heap)
        if node in closed or g_node > best[node][0]:
            continue  # expanded already, or a stale entry
        if is_goal(node):
            goal, reason = node, "goal"
            break
        if expansions >= cap:
            reason = "max_expansions"
            break
        if not expansions & 255 and expansions and clock() > deadline:
            reason = "time_budget"
            break
        close(node)
        expansions += 1
        for child, action, cost in successors(node):
            if child in closed:
                continue
            ng = g_node + cost
            old = get(child)
            if old is None or ng < old[0]:
                h = heuristic(child)
                if ng + h >= prune_cost:
                    continue
                best[child] = (ng, node, action)
                push(
                    heap,
                    (
                        ng + (eps_same if action == p_action else eps) * h,
                        h,
                        counter,
                        child,
                        ng,
                        action,
                    ),
                )
                counter += 1
    elapsed = clock() - t0
    if goal is None:
        return SearchResult(False, reason, (), (), math.inf, expansions, counter, elapsed)
    path, actions = [goal], []
    cost, parent, action = best[goal]
    while parent is not None:
        actions.append(action)
        path.append(parent)
        _, parent, action = best[parent]
    path.reverse()
    actions.reverse()
    return SearchResult(
        True, reason, tuple(path), tuple(actions), cost, expansions, counter, elapsed
    )
