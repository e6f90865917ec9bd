import itertools
import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ihmkit.errors import ConfigurationError
from ihmkit.search import best_first_search, search

MOVES = {"E": (1, 0), "W": (-1, 0), "N": (0, 1), "S": (0, -1)}


class Grid:
    """A 4-connected grid with blocked cells and random step costs >= 1."""

    def __init__(self, rng, n=30, blocked=0.25):
        self.n = n
        self.free = rng.random((n, n)) > blocked
        self.free[:2, :2] = True
        self.cost = 1.0 + rng.random((n, n))  # cost of entering a cell
        self.goal = None

    def successors(self, node):
        x, y = node
        for name, (dx, dy) in MOVES.items():
            cx, cy = x + dx, y + dy
            if 0 <= cx < self.n and 0 <= cy < self.n and self.free[cx, cy]:
                yield (cx, cy), name, float(self.cost[cx, cy])

    def is_goal(self, node):
        return node == self.goal

    def heuristic(self, node):
        return abs(node[0] - self.goal[0]) + abs(node[1] - self.goal[1])

    def shortest(self, start):
        """Independent shortest-path costs with scipy's Dijkstra."""
        n = self.n
        rows, cols, vals = [], [], []
        for x, y in itertools.product(range(n), range(n)):
            if not self.free[x, y]:
                continue
            for child, _, c in self.successors((x, y)):
                rows.append(x * n + y)
                cols.append(child[0] * n + child[1])
                vals.append(c)
        graph = csr_matrix((vals, (rows, cols)), shape=(n * n, n * n))
        return dijkstra(graph, indices=start[0] * n + start[1])


def _random_goal(grid, dist, rng):
    reachable = np.flatnonzero(np.isfinite(dist) & (dist > 0))
    cell = int(rng.choice(reachable))
    return divmod(cell, grid.n), dist[cell]


def test_plain_astar_is_optimal(rng):
    for _ in range(20):
        grid = Grid(rng)
        dist = grid.shortest((0, 0))
        grid.goal, best = _random_goal(grid, dist, rng)
        res = search(grid, (0, 0))
        assert res.found and res.reason == "goal"
        assert res.cost == pytest.approx(best, rel=1e-12)
        assert res.path[0] == (0, 0) and res.path[-1] == grid.goal
        assert len(res.actions) == len(res.path) - 1


@pytest.mark.parametrize("epsilon", [1.5, 2.0, 5.0])
def test_weighted_astar_is_within_epsilon_of_optimal(rng, epsilon):
    for _ in range(20):
        grid = Grid(rng)
        dist = grid.shortest((0, 0))
        grid.goal, best = _random_goal(grid, dist, rng)
        res = search(grid, (0, 0), epsilon=epsilon)
        assert res.found
        assert res.cost <= epsilon * best + 1e-9


def test_path_follows_the_actions(rng):
    grid = Grid(rng, blocked=0.1)
    grid.goal = (grid.n - 1, grid.n - 1)
    grid.free[grid.goal] = True
    res = search(grid, (0, 0), epsilon=2.0)
    if not res.found:
        pytest.skip("goal walled off for this seed")
    for a, p, q in zip(res.actions, res.path, res.path[1:], strict=False):
        assert (q[0] - p[0], q[1] - p[1]) == MOVES[a]


def test_unreachable_goal_is_exhausted_not_endless():
    rng = np.random.default_rng(1)
    grid = Grid(rng, n=12, blocked=0.0)
    grid.free[:, 6] = False  # a wall
    grid.goal = (0, 11)
    res = search(grid, (0, 0))
    assert not res.found and res.reason == "exhausted"
    assert res.expansions == 12 * 6
    assert math.isinf(res.cost) and res.path == ()


def test_max_expansions_is_honoured(rng):
    grid = Grid(rng, blocked=0.0)
    grid.goal = (29, 29)
    res = search(grid, (0, 0), max_expansions=25)
    assert not res.found and res.reason == "max_expansions"
    assert res.expansions == 25


def test_time_budget_is_honoured_with_an_injected_clock(rng):
    grid = Grid(rng, n=60, blocked=0.0)
    grid.goal = (59, 59)
    ticks = itertools.count()
    clock = lambda: next(ticks) * 1e-3  # noqa: E731  (1 ms per call)
    res = search(grid, (0, 0), time_budget=0.0005, clock=clock)
    assert not res.found and res.reason == "time_budget"
    assert res.expansions == 256  # first check after 256 expansions


def test_ties_break_on_smaller_h_then_insertion_order():
    # Two equal-cost routes from s to goal; the one whose first child has smaller h wins.
    graph = {
        "s": [("a", "to_a", 1.0), ("b", "to_b", 1.0)],
        "a": [("g", "a_g", 1.0)],
        "b": [("g", "b_g", 1.0)],
        "g": [],
    }
    h = {"s": 2.0, "a": 1.0, "b": 1.0, "g": 0.0}
    res = best_first_search("s", graph.__getitem__, "g".__eq__, h.__getitem__)
    assert res.path == ("s", "a", "g")  # equal f and h: inserted first
    # Equal f (2.0) at a and b; b has the smaller h, so it is expanded first and its
    # route to g is the one found (insertion order alone would pick a).
    graph2 = {
        "s": [("a", "to_a", 1.0), ("b", "to_b", 1.5)],
        "a": [("g", "a_g", 1.0)],
        "b": [("g", "b_g", 0.5)],
        "g": [],
    }
    h2 = {"s": 2.0, "a": 1.0, "b": 0.5, "g": 0.0}
    res2 = best_first_search("s", graph2.__getitem__, "g".__eq__, h2.__getitem__)
    assert res2.path == ("s", "b", "g") and res2.cost == 2.0
    again = best_first_search("s", graph.__getitem__, "g".__eq__, h.__getitem__)
    assert again.path == res.path and again.expansions == res.expansions


def test_parent_action_discount_reduces_action_changes(rng):
    changes = {1.0: 0, 0.1: 0}
    for _ in range(15):
        grid = Grid(rng, n=25, blocked=0.0)  # random step costs make straight runs rare
        grid.goal = tuple(int(v) for v in rng.integers(10, 25, 2))
        for beta in changes:
            res = search(grid, (0, 0), epsilon=1.5, beta=beta)
            changes[beta] += sum(a != b for a, b in zip(res.actions, res.actions[1:], strict=False))
    assert changes[0.1] < 0.5 * changes[1.0]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"epsilon": 0.5}, "epsilon must be >= 1"),
        ({"epsilon": float("nan")}, "epsilon must be finite"),
        ({"beta": 0.0}, "beta must be in"),
        ({"beta": 1.5}, "beta must be in"),
        ({"max_expansions": 0}, "max_expansions must be >= 1"),
        ({"max_expansions": 2.5}, "max_expansions must be an int"),
        ({"time_budget": -1.0}, "time_budget must be > 0"),
    ],
)
def test_bad_parameters(kwargs, match, rng):
    grid = Grid(rng)
    grid.goal = (1, 1)
    with pytest.raises(ConfigurationError, match=match):
        search(grid, (0, 0), **kwargs)
