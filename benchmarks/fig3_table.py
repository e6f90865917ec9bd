"""The VF paper's Fig. 3 as a table: four searches, two heuristics, fixed random queries.

Run: ``python benchmarks/fig3_table.py [--queries 100] [--seed 3] [--resolution 0.001]``.
For each heuristic (``turns``, ihmkit's default, and ``manhattan``, the paper's) and each
search of Fig. 3 (plain A*, parent-action ``beta``, weighted ``epsilon``, both), the mean
expansions, friction switches, cost and time over the same random feasible start/goal
pairs of a 2 cm square (queries with no plan are skipped, the same for all searches).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ihmkit.errors import NoPathError
from ihmkit.kinematics import Polygon, VFGrasp, VFHand
from ihmkit.search import HEURISTICS, VFPlanner

SEARCHES = (("plain A*", 1.0, 1.0), ("parent-action", 1.0, 0.1), ("weighted", 2.0, 1.0))
SEARCHES += (("both", 2.0, 0.1),)


def table(n_queries: int = 100, seed: int = 3, resolution: float = 0.001) -> dict:
    """``{(heuristic, search): {"expansions", "switches", "cost_mm", "ms"}}`` means."""
    planner = VFPlanner(VFGrasp(VFHand(), Polygon.square(0.02)), resolution=resolution)
    lat = planner.lattice
    nodes = np.flatnonzero(lat.feasible.ravel())
    rng = np.random.default_rng(seed)
    runs: dict = {}
    used = 0
    while used < n_queries:
        a, b = (lat.state(int(x)) for x in rng.choice(nodes, 2, replace=False))
        try:
            planner.plan(a, b, epsilon=1.0, beta=1.0)
        except NoPathError:
            continue
        used += 1
        for heuristic in HEURISTICS:
            for name, eps, beta in SEARCHES:
                t0 = time.perf_counter()
                plan = planner.plan(a, b, epsilon=eps, beta=beta, heuristic=heuristic)
                ms = (time.perf_counter() - t0) * 1e3
                row = (plan.expansions, plan.switches, plan.cost * 1e3, ms)
                runs.setdefault((heuristic, name), []).append(row)
    keys = ("expansions", "switches", "cost_mm", "ms")
    return {k: dict(zip(keys, np.mean(v, axis=0), strict=True)) for k, v in runs.items()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=100)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--resolution", type=float, default=0.001)
    args = parser.parse_args(argv)
    rows = table(args.queries, args.seed, args.resolution)
    print(
        f"means over {args.queries} random queries (seed {args.seed}), 2 cm square, "
        f"{args.resolution * 1e3:g} mm lattice"
    )
    print(
        f"{'heuristic':<11}{'search':<15}{'expansions':>11}{'switches':>10}{'cost (mm)':>11}"
        f"{'time (ms)':>11}"
    )
    for (heuristic, name), r in rows.items():
        print(
            f"{heuristic:<11}{name:<15}{r['expansions']:>11.0f}{r['switches']:>10.2f}"
            f"{r['cost_mm']:>11.1f}{r['ms']:>11.2f}"
        )


if __name__ == "__main__":
    main()
