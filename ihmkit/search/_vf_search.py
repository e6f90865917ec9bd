"""The VF planner's inner loop: weighted A* over the lattice's move bytes.

Same semantics as :func:`ihmkit.search.best_first_search` (Eqs. 3-6 of the VF
paper, ties on ``(f, h, insertion order)``, stale entries skipped, no re-opening;
the tests check both return the same plan node for node), specialised to the
lattice of :class:`ihmkit.search.VFLattice` because the planner replans inside a
controller's budget:

* moves come from one byte per node (bit ``a`` allows action ``a``) and fixed node
  offsets, not from per-node successor lists, which keeps the hot data compact;
* costs are in lattice steps, so path costs add exactly;
* cost-so-far and parent live in two lists allocated once and reset by a slice copy
  per query; an expanded node's cost is set to -1, so one comparison rejects both
  closed nodes and worse paths; parent and action share one int.

About 2.5x the throughput of a plain heapq-and-dict implementation of the same
domain (``benchmarks/test_bench_planner.py``).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Sequence

from ihmkit.errors import ConfigurationError
from ihmkit.search._core import SearchResult, check_limits, check_node_index, check_weights

__all__ = ["LatticeSearch"]


class LatticeSearch:
    """Reusable search buffers over one :class:`~ihmkit.search.VFLattice`."""

    def __init__(self, lattice):
        self.lattice = lattice
        n = lattice.n_nodes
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
        clock: Callable[[], float] = time.perf_counter,
    ) -> SearchResult:
        """Search from node ``start`` to node ``goal``; costs in lattice steps.

        ``heuristic`` is :meth:`VFLattice.heuristic_table` of ``goal``. Parameters
        and result as for :func:`ihmkit.search.best_first_search`.
        """
        eps, b = check_weights(epsilon, beta)
        cap, budget = check_limits(max_expansions, time_budget)
        lat = self.lattice
        n = lat.n_nodes
        start = check_node_index("start", start, n)
        goal = check_node_index("goal", goal, n)
        if len(heuristic) != n:
            raise ConfigurationError(f"heuristic has {len(heuristic)} entries, need {n}")
        t0 = clock()
        deadline = t0 + budget
        g, link, h = self._g, self._link, heuristic
        g[:] = self._fresh
        moves, m, mm = lat.moves, lat.m, lat.m * lat.m
        cw_delta, ccw_delta, cw_cost, ccw_cost = (
            lat.cw_delta,
            lat.ccw_delta,
            lat.cw_cost,
            lat.ccw_cost,
        )
        # weight[p][a]: the heuristic's weight for action a after parent action p
        # (p = 7 at the start node, which has none).
        weight = [[eps * b if a == p else eps for a in range(6)] for p in range(8)]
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
            w = weight[link[node] & 7]
            base = node * 8
            bits = moves[node]
            ng = g_node + 1.0
            # Unrolled on purpose: one block per action, in action order 0..5 (the
            # order of the generic core's successor lists); a loop over a tuple of
            # moves costs a third of the throughput.
            if bits & 1:
                child = node + m
                if ng < g[child]:
                    hc = h[child]
                    g[child], link[child] = ng, base
                    push(heap, (ng + w[0] * hc, hc, counter, child, ng))
                    counter += 1
            if bits & 2:
                child = node - m
                if ng < g[child]:
                    hc = h[child]
                    g[child], link[child] = ng, base + 1
                    push(heap, (ng + w[1] * hc, hc, counter, child, ng))
                    counter += 1
            if bits & 4:
                child = node + 1
                if ng < g[child]:
                    hc = h[child]
                    g[child], link[child] = ng, base + 2
                    push(heap, (ng + w[2] * hc, hc, counter, child, ng))
                    counter += 1
            if bits & 8:
                child = node - 1
                if ng < g[child]:
                    hc = h[child]
                    g[child], link[child] = ng, base + 3
                    push(heap, (ng + w[3] * hc, hc, counter, child, ng))
                    counter += 1
            if bits & 48:
                face = node // mm
                if bits & 16:
                    child, ng2 = node + cw_delta[face], g_node + cw_cost[face]
                    if ng2 < g[child]:
                        hc = h[child]
                        g[child], link[child] = ng2, base + 4
                        push(heap, (ng2 + w[4] * hc, hc, counter, child, ng2))
                        counter += 1
                if bits & 32:
                    child, ng2 = node + ccw_delta[face], g_node + ccw_cost[face]
                    if ng2 < g[child]:
                        hc = h[child]
                        g[child], link[child] = ng2, base + 5
                        push(heap, (ng2 + w[5] * hc, hc, counter, child, ng2))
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
