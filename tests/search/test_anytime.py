import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.search import anytime_search, search

from .test_core import Grid, _random_goal


def test_anytime_improves_to_the_optimum(rng):
    proved = 0
    for _ in range(10):
        grid = Grid(rng, n=40, blocked=0.2)
        dist = grid.shortest((0, 0))
        grid.goal, best = _random_goal(grid, dist, rng)
        seen = []
        out = anytime_search(grid, (0, 0), time_budget=5.0, on_improvement=seen.append)
        costs = [imp.cost for imp in out.improvements]
        assert costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)
        assert [imp.cost for imp in seen] == costs
        for imp in out.improvements:
            assert imp.bound is not None and imp.cost <= imp.bound * best + 1e-9
        assert out.proved_optimal
        assert out.best.cost == pytest.approx(best)
        assert out.best.bound == 1.0
        proved += 1
    assert proved == 10


def test_first_plan_is_cheap_to_find(rng):
    grid = Grid(rng, n=60, blocked=0.15)
    grid.goal = (59, 59)
    grid.free[59, 59] = True
    first = anytime_search(grid, (0, 0), epsilons=(5.0,), time_budget=5.0)
    optimal = search(grid, (0, 0))
    if not optimal.found:
        pytest.skip("goal walled off for this seed")
    assert first.best.result.expansions < optimal.expansions


def test_discounted_heuristic_reports_no_bound(rng):
    grid = Grid(rng)
    dist = grid.shortest((0, 0))
    grid.goal, _ = _random_goal(grid, dist, rng)
    out = anytime_search(grid, (0, 0), beta=0.5, time_budget=5.0)
    assert out.improvements and all(imp.bound is None for imp in out.improvements)
    assert not out.proved_optimal


def test_anytime_validates(rng):
    grid = Grid(rng)
    grid.goal = (1, 1)
    with pytest.raises(ConfigurationError, match="decreasing"):
        anytime_search(grid, (0, 0), epsilons=(1.0, 2.0))
    with pytest.raises(ConfigurationError, match="time_budget"):
        anytime_search(grid, (0, 0), time_budget=0.0)
