"""The same search as :func:`ihmkit.search.best_first_search`, for integer nodes.

Nodes are ints ``0 <= n < n_nodes`` with precomputed successor lists and a
heuristic given as a list. Costs-so-far and parents live in preallocated lists
reused across queries (reset by one slice copy); an expanded node's cost is set to
-1, so a single comparison rejects both closed nodes and worse paths, and parent
and action share one int. Same ordering, same tie-breaking,
same results as the generic core (the tests check both agree node for node); this
loop exists because a planner that replans online needs the extra speed (about
1.3x the dict-based core on the VF lattice; see ``benchmarks/``). Actions must be
ints in ``0..7``.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Sequence

from ihmkit.errors import ConfigurationError
from ihmkit.search._core import SearchResult, _limits, check_node_index, check_weights

__all__ = ["IndexedSearch"]


class IndexedSearch:
    """Weighted A* with the parent-action discount over nodes ``0 .. n_nodes - 1``.

    Parameters
    ----------
    successors : sequence of sequence of (int, int, float)
        ``successors[n]`` lists ``(child, action, step_cost)``; actions are ints.
    """

    def __init__(self, successors: Sequence[Sequence[tuple[int, int, float]]]):
        self.successors = successors
        n = len(successors)
        self.n_nodes = n
        self._fresh = [math.inf] * n
        self._g = list(self._fresh)
        self._link = [0] * n  # parent * 8 + action; -1 at the start node

    def run(
        self,
        start: int,
        goal: int,
        heuristic: Sequence[float],
        *,
        epsilon: float = 1.0,
        beta: float = 1.0,
        max_expansions: int | None = None,
        time_budget: float | None = None,
        prune_cost: float = math.inf,
        clock: Callable[[], float] = time.perf_counter,
    ) -> SearchResult:
        """Search from ``start`` to ``goal``; see :func:`ihmkit.search.best_first_search`."""
        eps, b = check_weights(epsilon, beta)
        cap, budget = _limits(max_expansions, time_budget)
        n = self.n_nodes
        start = check_node_index("start", start, n)
        goal = check_node_index("goal", goal, n)
        if len(heuristic) != n:
            raise ConfigurationError(f"heuristic has {len(heuristic)} entries, need {n}")
        t0 = clock()
        deadline = t0 + budget
        g, link = self._g, self._link
        g[:] = self._fresh
        succ, h = self.successors, heuristic
        eps_same = eps * b
        g[start], link[start] = 0.0, -1
        heap = [(eps * h[start], h[start], 0, start, 0.0)]
        push, pop = heapq.heappush, heapq.heappop
        counter = 1
        expansions = 0
        reason = "exhausted"
        found = False
        while heap:
            _, _, _, node, g_node = pop(heap)
            if g_node > g[node]:
                continue  # stale entry, or closed (g = -1)
            if node == goal:
                found, reason = True, "goal"
                break
            if expansions >= cap:
                reason = "max_expansions"
                break
            if not expansions & 255 and expansions and clock() > deadline:
                reason = "time_budget"
                break
            g[node] = -1.0
            expansions += 1
            p_action = link[node] & 7
            base = node * 8
            for child, action, cost in succ[node]:
                ng = g_node + cost
                if ng < g[child]:
                    hc = h[child]
                    if ng + hc >= prune_cost:
                        continue
                    g[child] = ng
                    link[child] = base + action
                    push(
                        heap,
                        (
                            ng + (eps_same if action == p_action else eps) * hc,
                            hc,
                            counter,
                            child,
                            ng,
                        ),
                    )
                    counter += 1
        elapsed = clock() - t0
        if not found:
            return SearchResult(False, reason, (), (), math.inf, expansions, counter, elapsed)
        cost = g[goal]
        path, actions = [goal], []
        node = goal
        while link[node] != -1:
            node, action = divmod(link[node], 8)
            actions.append(action)
            path.append(node)
        path.reverse()
        actions.reverse()
        return SearchResult(
            True, reason, tuple(path), tuple(actions), cost, expansions, counter, elapsed
        )
