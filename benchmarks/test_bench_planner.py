"""Planner throughput and milliseconds per query (pytest-benchmark).

Run: ``pytest benchmarks/test_bench_planner.py --benchmark-only``. Each benchmark
also checks that its plan is valid. ``baseline_plan`` below is a straightforward
heapq + dict-of-tuples weighted A* over the same domain (same feasibility, costs,
heuristic and tie-breaking on h), for the ratio.
"""

from __future__ import annotations

import heapq
import itertools
import math
from types import SimpleNamespace

import pytest

from ihmkit.kinematics import Polygon, VFGrasp, VFHand, rotate
from ihmkit.search import ACTIONS, VFPlanner, best_first_search
from ihmkit.state import FingerSpaceState as S

QUERIES = {
    "lab": (S(0.075, 0.075, 3), S(0.107, 0.115, 1)),  # -90 deg -> +90 deg
    "near": (S(0.09, 0.1, 3), S(0.095, 0.104, 3)),
    "far": (S(0.07, 0.066, 2), S(0.125, 0.13, 2)),
    "two_rotations": (S(0.08, 0.1, 3), S(0.1, 0.09, 1)),
    # ends next to the infeasible corner (high d_L, low d_R): two turns and a way round
    # it; the hardest of 3000 random queries for the planner's heuristic
    "detour": (S(0.094, 0.092, 1), S(0.107, 0.068, 3)),
}


@pytest.fixture(scope="module", params=[0.001, 0.0005], ids=["1mm", "0.5mm"])
def planner(request):
    return VFPlanner(VFGrasp(VFHand(), Polygon.square(0.02)), resolution=request.param)


@pytest.fixture(scope="module")
def planner_1mm():
    return VFPlanner(VFGrasp(VFHand(), Polygon.square(0.02)), resolution=0.001)


def check_plan(planner, plan, start, goal):
    g, res = planner.grasp, planner.lattice.resolution
    assert plan.states[0] == start and plan.states[-1] == goal
    assert len(plan.states) == len(plan.actions) + 1
    for a, s, t in zip(plan.actions, plan.states, plan.states[1:], strict=False):
        if a.startswith("rotate"):
            want = rotate(g, s, a.split("_")[1])
            assert t.face == want.face
            assert abs(t.d_left - want.d_left) < 1e-9 and abs(t.d_right - want.d_right) < 1e-9
        else:
            moved = abs(t.d_left - s.d_left) + abs(t.d_right - s.d_right)
            assert t.face == s.face and abs(moved - res) < 1e-9
            side = "right" if a.startswith("slide_left") else "left"
            assert g.is_feasible(s, side) and g.is_feasible(t, side)


@pytest.mark.benchmark(group="plan-query")
@pytest.mark.parametrize("query", list(QUERIES))
def test_ms_per_query(benchmark, planner, query):
    start, goal = QUERIES[query]
    plan = benchmark(planner.plan, start, goal, epsilon=2.0, beta=0.1)
    check_plan(planner, plan, start, goal)
    benchmark.extra_info["expansions"] = plan.expansions
    benchmark.extra_info["switches"] = plan.switches


def check_path(planner, res, query="detour"):
    """Validate a raw search result as a plan of the query."""
    lat = planner.lattice
    plan = SimpleNamespace(
        states=[lat.state(n) for n in res.path], actions=[ACTIONS[a] for a in res.actions]
    )
    check_plan(planner, plan, *QUERIES[query])


def _search_inputs(planner, query):
    start, goal = QUERIES[query]
    lat = planner.lattice
    s, g = lat.index(start), lat.index(goal)
    return s, g, lat.heuristic_table(g)


@pytest.mark.benchmark(group="throughput-detour")
def test_throughput_ihmkit(benchmark, planner):
    s, g, h = _search_inputs(planner, "detour")
    res = benchmark(planner.lattice.searcher.run, s, g, h, epsilon=1.0, beta=1.0)
    assert res.found
    check_path(planner, res)
    benchmark.extra_info["expansions"] = res.expansions
    if benchmark.stats is not None:
        benchmark.extra_info["expansions_per_s"] = res.expansions / benchmark.stats.stats.mean


@pytest.mark.benchmark(group="throughput-detour-manhattan")
def test_throughput_manhattan(benchmark, planner):
    """The paper's Manhattan heuristic on the detour query: an optimal search that
    expands several times more nodes than with the turns heuristic."""
    start, goal = QUERIES["detour"]
    lat = planner.lattice
    s, g = lat.index(start), lat.index(goal)
    h = lat.heuristic_table(g, "manhattan")
    res = benchmark(lat.searcher.run, s, g, h, epsilon=1.0, beta=1.0)
    assert res.found
    check_path(planner, res)
    ours = planner.plan(start, goal, epsilon=1.0, beta=1.0)
    assert math.isclose(res.cost * lat.resolution, ours.cost, abs_tol=1e-9)  # both optimal
    benchmark.extra_info["expansions"] = res.expansions
    if benchmark.stats is not None:
        benchmark.extra_info["expansions_per_s"] = res.expansions / benchmark.stats.stats.mean


@pytest.mark.benchmark(group="plan-query-manhattan")
def test_ms_per_query_manhattan(benchmark, planner):
    """The detour query planned as the lab did (epsilon 2, beta 0.1), Manhattan heuristic."""
    start, goal = QUERIES["detour"]
    plan = benchmark(planner.plan, start, goal, epsilon=2.0, beta=0.1, heuristic="manhattan")
    check_plan(planner, plan, start, goal)
    benchmark.extra_info["expansions"] = plan.expansions
    benchmark.extra_info["switches"] = plan.switches


@pytest.mark.benchmark(group="throughput-detour")
def test_throughput_generic_core(benchmark, planner):
    s, g, h = _search_inputs(planner, "detour")
    succ = planner.lattice.successors.__getitem__
    res = benchmark(best_first_search, s, succ, g.__eq__, h.__getitem__, epsilon=1.0, beta=1.0)
    assert res.found
    check_path(planner, res)
    benchmark.extra_info["expansions"] = res.expansions


@pytest.mark.benchmark(group="throughput-detour")
def test_throughput_baseline(benchmark, planner):
    start, goal = QUERIES["detour"]
    cost, expansions, path = benchmark(baseline_plan, planner, start, goal, 1.0, 1.0)
    ours = planner.plan(start, goal, epsilon=1.0, beta=1.0)
    assert math.isclose(cost, ours.cost, abs_tol=1e-9)  # both optimal
    assert path[0] == planner.lattice.index(start) and path[-1] == planner.lattice.index(goal)
    for a, b in zip(path, path[1:], strict=False):
        assert b in {child for child, _, _ in planner.lattice.successors[a]}
    benchmark.extra_info["expansions"] = expansions
    if benchmark.stats is not None:
        benchmark.extra_info["expansions_per_s"] = expansions / benchmark.stats.stats.mean


def baseline_plan(planner, start, goal, epsilon, beta):
    """Textbook weighted A*: tuple states, successors generated per expansion from the
    cached feasibility tables, heuristic computed per node, dicts for g and parents.
    Costs in lattice steps, as ihmkit's, so both searches expand the same nodes."""
    lat = planner.lattice
    k, m, res = lat.k, lat.m, lat.resolution
    fl, fr, cw = lat.flat_left.tolist(), lat.flat_right.tolist(), lat.cw_ok.tolist()
    di, dj = lat.cw_di.tolist(), lat.cw_dj.tolist()
    gn = lat.index(goal)
    gk, rest = divmod(gn, m * m)
    gi, gj = divmod(rest, m)

    routes = {f: lat.turn_routes(f, gk) for f in range(k)}

    def h(s):
        f, i, j = s
        return min(abs(gi - i - tl) + abs(gj - j - tr) + c for tl, tr, c in routes[f])

    def successors(s):
        f, i, j = s
        if i + 1 < m and fr[f][i][j] and fr[f][i + 1][j]:
            yield (f, i + 1, j), 0, 1
        if i > 0 and fr[f][i][j] and fr[f][i - 1][j]:
            yield (f, i - 1, j), 1, 1
        if j + 1 < m and fl[f][i][j] and fl[f][i][j + 1]:
            yield (f, i, j + 1), 2, 1
        if j > 0 and fl[f][i][j] and fl[f][i][j - 1]:
            yield (f, i, j - 1), 3, 1
        if cw[f][i][j]:
            yield ((f - 1) % k, i + di[f], j - dj[f]), 4, di[f] + dj[f]
        n = (f + 1) % k
        pi, pj = i - di[n], j + dj[n]
        if 0 <= pi < m and 0 <= pj < m and cw[n][pi][pj]:
            yield (n, pi, pj), 5, di[n] + dj[n]

    si, rest = divmod(lat.index(start), m * m)
    s0 = (si, *divmod(rest, m))
    goal_t = (gk, gi, gj)
    tie = itertools.count()
    g = {s0: 0.0}
    parent = {s0: (None, None)}
    closed = set()
    heap = [(epsilon * h(s0), h(s0), next(tie), s0)]
    expansions = 0
    while heap:
        _, _, _, s = heapq.heappop(heap)
        if s in closed:
            continue
        if s == goal_t:
            break
        closed.add(s)
        expansions += 1
        for c, a, cost in successors(s):
            ng = g[s] + cost
            if c not in closed and ng < g.get(c, math.inf):
                g[c] = ng
                parent[c] = (s, a)
                w = epsilon * (beta if a == parent[s][1] else 1.0)
                hc = h(c)
                heapq.heappush(heap, (ng + w * hc, hc, next(tie), c))
    else:
        raise AssertionError("baseline found no plan")
    path, node = [], goal_t
    while node is not None:
        path.append((node[0] * m + node[1]) * m + node[2])
        node = parent[node][0]
    return g[goal_t] * res, expansions, path[::-1]
