import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ihmkit.errors import InfeasibleStateError, NoPathError
from ihmkit.kinematics import Polygon, VFGrasp, VFHand, rotate, rotation_feasible
from ihmkit.search import ACTIONS, VFPlanner
from ihmkit.state import FingerSpaceState, FrictionMode

RES = 0.0025
FLAT = {"slide_left": "right", "slide_right": "left"}


@pytest.fixture(scope="module")
def square():
    return VFGrasp(VFHand(), Polygon.square(0.02))


@pytest.fixture(scope="module")
def planner(square):
    return VFPlanner(square, resolution=RES)


@pytest.fixture(scope="module")
def reference(square):
    """Independent shortest paths: the lattice graph built from the kinematics alone."""
    lo, hi = square.hand.contact_range
    d = np.round(np.arange(lo, hi + 1e-9, RES), 12)
    m, k = len(d), square.n_faces
    idx = lambda f, i, j: (f * m + i) * m + j  # noqa: E731
    rows, cols, vals = [], [], []
    for f in range(k):
        for i in range(m):
            for j in range(m):
                s = FingerSpaceState(d[i], d[j], f)
                for di, dj, side in (
                    (1, 0, "right"),
                    (-1, 0, "right"),
                    (0, 1, "left"),
                    (0, -1, "left"),
                ):
                    if 0 <= i + di < m and 0 <= j + dj < m:
                        t = FingerSpaceState(d[i + di], d[j + dj], f)
                        if square.is_feasible(s, side) and square.is_feasible(t, side):
                            rows.append(idx(f, i, j))
                            cols.append(idx(f, i + di, j + dj))
                            vals.append(RES)
                for turn in ("cw", "ccw"):
                    if rotation_feasible(square, s, turn):
                        t = rotate(square, s, turn)
                        ti, tj = round((t.d_left - lo) / RES), round((t.d_right - lo) / RES)
                        rows.append(idx(f, i, j))
                        cols.append(idx(t.face, ti, tj))
                        vals.append(abs(t.d_left - s.d_left) + abs(t.d_right - s.d_right))
    graph = csr_matrix((vals, (rows, cols)), shape=(k * m * m,) * 2)
    return d, m, graph


def _random_queries(planner, rng, n):
    lat = planner.lattice
    nodes = np.flatnonzero(lat.feasible.ravel())
    out = []
    while len(out) < n:
        a, b = (int(x) for x in rng.choice(nodes, 2, replace=False))
        out.append((lat.state(a), lat.state(b), a, b))
    return out


def _check_valid(planner, plan, start, goal):
    g = planner.grasp
    assert plan.states[0] == start and plan.states[-1] == goal
    assert len(plan.states) == len(plan.actions) + 1
    for a, s, t in zip(plan.actions, plan.states, plan.states[1:], strict=False):
        assert a in ACTIONS
        if a.startswith("slide"):
            finger, direction = a.rsplit("_", 1)
            step = RES if direction == "up" else -RES
            dl, dr = (step, 0.0) if finger == "slide_left" else (0.0, step)
            assert t.face == s.face
            assert t.d_left == pytest.approx(s.d_left + dl, abs=1e-12)
            assert t.d_right == pytest.approx(s.d_right + dr, abs=1e-12)
            assert g.is_feasible(s, FLAT[finger]) and g.is_feasible(t, FLAT[finger])
        else:
            want = rotate(g, s, a.split("_")[1])
            assert t.face == want.face
            np.testing.assert_allclose(
                [t.d_left, t.d_right], [want.d_left, want.d_right], atol=1e-12
            )
    assert sum(v.steps for v in plan.via_points) == len(plan.actions)
    if plan.actions:
        assert plan.via_points[-1].state == goal


def test_plain_astar_is_optimal_against_scipy_dijkstra(planner, reference, rng):
    d, m, graph = reference
    queries = _random_queries(planner, rng, 40)
    found = 0
    for start, goal, a, b in queries:
        best = dijkstra(graph, indices=a)[b]
        if not np.isfinite(best):
            with pytest.raises(NoPathError):
                planner.plan(start, goal, epsilon=1.0, beta=1.0)
            continue
        plan = planner.plan(start, goal, epsilon=1.0, beta=1.0)
        _check_valid(planner, plan, start, goal)
        assert plan.cost == pytest.approx(best, abs=1e-9)
        found += 1
    assert found >= 30


@pytest.mark.parametrize("epsilon", [1.5, 2.0, 3.0, 5.0])
def test_weighted_plans_are_within_epsilon_of_optimal(planner, reference, rng, epsilon):
    _, _, graph = reference
    for start, goal, a, b in _random_queries(planner, rng, 30):
        best = dijkstra(graph, indices=a)[b]
        if not np.isfinite(best):
            continue
        plan = planner.plan(start, goal, epsilon=epsilon, beta=1.0)
        _check_valid(planner, plan, start, goal)
        assert plan.cost <= epsilon * best + 1e-9


@pytest.mark.parametrize("beta", [0.1, 0.5])
def test_discounted_plans_are_valid(planner, rng, beta):
    for start, goal, _, _ in _random_queries(planner, rng, 20):
        try:
            plan = planner.plan(start, goal, epsilon=2.0, beta=beta)
        except NoPathError:
            continue
        _check_valid(planner, plan, start, goal)


def test_figure_3_effects(square):
    """On 40 fixed random queries: beta < 1 switches friction no more often (on
    average), and epsilon > 1 expands fewer nodes (the VF paper's Fig. 3)."""
    planner = VFPlanner(square)
    lat = planner.lattice
    nodes = np.flatnonzero(lat.feasible.ravel())
    fixed = np.random.default_rng(3)
    queries = [tuple(int(x) for x in fixed.choice(nodes, 2, replace=False)) for _ in range(40)]
    runs = {}
    for a, b in queries:
        start, goal = lat.state(a), lat.state(b)
        for eps, beta in [(1.0, 1.0), (1.0, 0.1), (2.0, 1.0), (2.0, 0.1)]:
            plan = planner.plan(start, goal, epsilon=eps, beta=beta)
            runs.setdefault((eps, beta), []).append((plan.switches, plan.expansions))
    switches = {key: np.mean([r[0] for r in v]) for key, v in runs.items()}
    expansions = {key: np.mean([r[1] for r in v]) for key, v in runs.items()}
    for eps in (1.0, 2.0):
        assert switches[eps, 0.1] <= switches[eps, 1.0]
    for beta in (1.0, 0.1):
        assert expansions[2.0, beta] < expansions[1.0, beta]


def test_lab_query(square):
    planner = VFPlanner(square)
    start = FingerSpaceState(0.075, 0.075, square.face_for_orientation(math.radians(-90)))
    goal = FingerSpaceState(0.107, 0.115, square.face_for_orientation(math.radians(90)))
    plan = planner.plan(start, goal, epsilon=2.0, beta=0.1)
    assert plan.states[0] == start and plan.states[-1] == goal
    assert plan.actions.count("rotate_cw") + plan.actions.count("rotate_ccw") == 2
    modes = [v.mode for v in plan.via_points]
    assert plan.switches == sum(a != b for a, b in zip(modes, modes[1:], strict=False))
    assert all(
        m in (FrictionMode.SLIDE_ON_LEFT, FrictionMode.SLIDE_ON_RIGHT, FrictionMode.ROTATE)
        for m in modes
    )
    d = plan.to_dict()
    first, last = d["states"][0], d["states"][-1]
    assert d["found"] and (first["d_left_m"], first["d_right_m"]) == (0.075, 0.075)
    assert first["orientation_rad"] == pytest.approx(-math.pi / 2)
    assert (last["d_left_m"], last["d_right_m"]) == (0.107, 0.115)
    assert last["orientation_rad"] == pytest.approx(math.pi / 2)
    assert d["expansions"] == plan.expansions and d["switches"] == plan.switches
    # one meaning per key: a via point's state is a state, its pose a hand-frame pose
    assert d["via_points"][-1]["state"] == last
    assert d["via_points"][-1]["pose"]["theta_rad"] == pytest.approx(plan.poses[-1].theta)


def test_goal_as_a_pose(planner, square):
    goal = FingerSpaceState(0.1, 0.09, 2)
    pose = square.pose(goal, "left")
    start = FingerSpaceState(0.08, 0.1, 3)
    by_pose = planner.plan(start, pose, epsilon=2.0, beta=0.1)
    by_state = planner.plan(start, goal, epsilon=2.0, beta=0.1)
    assert by_pose.states == by_state.states


def test_unreachable_goal_is_a_clear_error_in_bounded_time():
    # A contact range shorter than two sides: no rotation is ever feasible.
    grasp = VFGrasp(VFHand(contact_range=(0.075, 0.09)), Polygon.square(0.02))
    planner = VFPlanner(grasp)
    with pytest.raises(NoPathError, match="unreachable") as info:
        planner.plan(FingerSpaceState(0.08, 0.08, 0), FingerSpaceState(0.08, 0.08, 1))
    assert info.value.reason == "exhausted"
    assert 0 < info.value.expansions <= planner.lattice.feasible[0].sum()


def test_infeasible_and_outside_goals(planner):
    start = FingerSpaceState(0.08, 0.1, 3)
    with pytest.raises(InfeasibleStateError, match="outside the workspace"):
        planner.plan(start, FingerSpaceState(0.2, 0.1, 3))
    with pytest.raises(InfeasibleStateError, match="goal .* is infeasible: .*theta_left"):
        planner.plan(start, FingerSpaceState(0.07, 0.12, 3))
    with pytest.raises(InfeasibleStateError, match="start .* is infeasible"):
        planner.plan(FingerSpaceState(0.07, 0.12, 3), start)
    with pytest.raises(InfeasibleStateError, match="not on the 2.5 mm lattice"):
        planner.plan(start, FingerSpaceState(0.081, 0.1, 3))


def test_search_limits_are_honoured(square):
    planner = VFPlanner(square)
    # a query that needs about 1100 expansions (the benchmarks' detour query)
    start, goal = FingerSpaceState(0.094, 0.092, 1), FingerSpaceState(0.107, 0.068, 3)
    with pytest.raises(NoPathError, match="max_expansions=10") as info:
        planner.plan(start, goal, epsilon=1.0, beta=1.0, max_expansions=10)
    assert info.value.expansions == 10 and info.value.reason == "max_expansions"
    with pytest.raises(NoPathError, match="time_budget") as info:
        planner.plan(start, goal, epsilon=1.0, beta=1.0, time_budget=1e-9)
    assert info.value.reason == "time_budget" and info.value.expansions == 256


def test_anytime_plans_improve_and_end_optimal(planner, reference, rng):
    _, _, graph = reference
    for start, goal, a, b in _random_queries(planner, rng, 10):
        best = dijkstra(graph, indices=a)[b]
        if not np.isfinite(best):
            continue
        plans = planner.plan_anytime(start, goal, time_budget=10.0)
        costs = [p.cost for p, _ in plans]
        assert costs == sorted(costs, reverse=True)
        for plan, bound in plans:
            _check_valid(planner, plan, start, goal)
            assert plan.cost <= bound * best + 1e-9
        assert plans[-1][1] == 1.0 and costs[-1] == pytest.approx(best, abs=1e-9)


def test_hexagon_and_rectangle_plans(rng):
    for shape in (Polygon.hexagon(0.0125), Polygon.rectangle(0.02, 0.03)):
        grasp = VFGrasp(VFHand(), shape)
        planner = VFPlanner(grasp, resolution=RES)
        for start, goal, _, _ in _random_queries(planner, rng, 10):
            try:
                plan = planner.plan(start, goal, epsilon=2.0, beta=0.1)
            except NoPathError:
                continue
            _check_valid(planner, plan, start, goal)


@pytest.mark.parametrize("eps, beta", [(1.0, 1.0), (2.0, 1.0), (2.0, 0.1), (1.0, 0.5)])
def test_lattice_search_matches_the_generic_core(planner, rng, eps, beta):
    """The hand-written inner loop and the generic core give the same plan."""
    from ihmkit.search import LatticeSearch, best_first_search

    lat = planner.lattice
    fresh = LatticeSearch(lat)
    for _, _, a, b in _random_queries(planner, rng, 15):
        h = lat.heuristic_table(b)
        generic = best_first_search(
            a, lat.successors.__getitem__, b.__eq__, h.__getitem__, epsilon=eps, beta=beta
        )
        for searcher in (lat.searcher, fresh):  # reused buffers and new ones
            fast = searcher.run(a, b, h, epsilon=eps, beta=beta)
            assert fast.found == generic.found
            assert fast.path == generic.path and fast.actions == generic.actions
            assert fast.expansions == generic.expansions and fast.cost == generic.cost


def test_successor_lists_are_the_kinematic_moves(planner):
    """Each listed move is the action's effect and is feasible by the kinematics."""
    lat, g = planner.lattice, planner.grasp
    for node in range(0, lat.n_nodes, 7):
        s = lat.state(node)
        for child, action, cost in lat.successors[node]:
            t = lat.state(child)
            name = ACTIONS[action]
            if name.startswith("rotate"):
                want = rotate(g, s, name.split("_")[1])
                assert (t.face, t.d_left, t.d_right) == (
                    want.face,
                    pytest.approx(want.d_left),
                    pytest.approx(want.d_right),
                )
                travel = abs(t.d_left - s.d_left) + abs(t.d_right - s.d_right)
                assert cost * RES == pytest.approx(travel)
            else:
                side = "right" if name.startswith("slide_left") else "left"
                assert g.is_feasible(s, side) and g.is_feasible(t, side) and cost == 1.0


def test_lattice_search_validates(planner):
    from ihmkit.errors import ConfigurationError

    lat = planner.lattice
    h = lat.heuristic_table(0)
    with pytest.raises(ConfigurationError, match="goal node"):
        lat.searcher.run(0, 10**9, h)
    with pytest.raises(ConfigurationError, match="heuristic has 3 entries"):
        lat.searcher.run(0, 1, [0.0, 0.0, 0.0])
    with pytest.raises(ConfigurationError, match="start must be an int node index"):
        lat.searcher.run(1.5, 1, h)


def test_turns_that_do_not_fit_the_lattice_are_refused_unless_snapped():
    from ihmkit.errors import ConfigurationError

    grasp = VFGrasp(VFHand(), Polygon.hexagon(0.0125))
    with pytest.raises(ConfigurationError, match="not multiples of the 1 mm resolution"):
        VFPlanner(grasp)
    snapped = VFPlanner(grasp, snap_rotations=True)
    assert 0 < snapped.lattice.snap_error <= 0.0005 + 1e-12
    assert VFPlanner(grasp, resolution=0.0025).lattice.snap_error < 1e-12


def test_lattice_size_is_capped(square):
    from ihmkit.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="use a resolution of at least"):
        VFPlanner(square, resolution=0.00005)


def test_node_indices_are_checked(planner):
    from ihmkit.errors import ConfigurationError

    lat = planner.lattice
    for bad in (-1, lat.n_nodes, 2.5):
        with pytest.raises(ConfigurationError, match="node"):
            lat.state(bad)
        with pytest.raises(ConfigurationError, match="node"):
            lat.heuristic_table(bad)


def test_goal_pose_flat_on_the_right(planner, square):
    goal = FingerSpaceState(0.1, 0.09, 3)
    pose = square.pose(goal, "right")
    plan = planner.plan(FingerSpaceState(0.08, 0.1, 3), pose, epsilon=2.0, beta=0.1)
    assert plan.states[-1] == goal


def test_thin_object_turns_match_rotation_feasible():
    """Where the four-bar sweep leaves the finger limits, the lattice has no turn."""
    grasp = VFGrasp(VFHand(), Polygon.rectangle(0.004, 0.03))
    lat = VFPlanner(grasp, resolution=0.0005).lattice
    m, mm = lat.m, lat.m * lat.m
    blocked = turns = 0
    for face in range(4):
        di, dj, nxt = lat.cw_di[face], lat.cw_dj[face], (face - 1) % 4
        ends_ok = lat.flat_left[face, : m - di, dj:] & lat.flat_left[nxt, di:, : m - dj]
        for i, j in zip(*np.nonzero(ends_ok), strict=True):
            node = face * mm + int(i) * m + int(j) + int(dj)
            allowed = bool(lat.moves[node] >> 4 & 1)
            assert allowed == rotation_feasible(grasp, lat.state(node), "cw")
            turns += allowed
            blocked += not allowed
    assert turns > 100 and blocked > 0


def test_heuristic_is_admissible_and_consistent(planner, reference, rng):
    """Against exact costs-to-go (Dijkstra on the reversed graph) and over every move."""
    _, _, graph = reference
    lat = planner.lattice
    nodes = np.flatnonzero(lat.feasible.ravel())
    for goal in rng.choice(nodes, 6, replace=False):
        goal = int(goal)
        h = np.array(lat.heuristic_table(goal))
        exact = dijkstra(graph.T.tocsr(), indices=goal)
        reach = np.isfinite(exact)
        assert h[goal] == 0.0
        assert np.all(h[reach] * RES <= exact[reach] + 1e-9)
        assert np.mean(h[reach] * RES >= exact[reach] - 1e-9) > 0.5  # and usually exact
        for node in nodes[::3]:
            for child, _, cost in lat.successors[node]:
                assert h[node] <= cost + h[child] + 1e-9


def test_no_negative_zero_orientation(planner):
    """Face 2 of a square is at 0 rad relative to the left finger (atan2 gives -0.0)."""
    plan = planner.plan(FingerSpaceState(0.08, 0.1, 2), FingerSpaceState(0.09, 0.1, 2))
    assert all(math.copysign(1.0, a) == 1.0 for a in plan.orientations)
    for s in plan.to_dict()["states"]:
        assert math.copysign(1.0, s["orientation_rad"]) == 1.0


def test_manhattan_heuristic_is_the_papers_and_admissible(planner, reference, rng):
    """|d_L - g_L| + |d_R - g_R| in lattice steps, below exact costs-to-go, consistent,
    and never above the turns heuristic (which is tighter)."""
    _, _, graph = reference
    lat = planner.lattice
    m = lat.m
    nodes = np.flatnonzero(lat.feasible.ravel())
    for goal in rng.choice(nodes, 4, replace=False):
        goal = int(goal)
        h = np.array(lat.heuristic_table(goal, "manhattan"))
        turns = np.array(lat.heuristic_table(goal))
        gs = lat.state(goal)
        for node in rng.choice(lat.n_nodes, 50):
            s = lat.state(int(node))
            want = (abs(s.d_left - gs.d_left) + abs(s.d_right - gs.d_right)) / RES
            assert h[node] == pytest.approx(want, abs=1e-6)
        exact = dijkstra(graph.T.tocsr(), indices=goal)
        reach = np.isfinite(exact)
        assert np.all(h[reach] * RES <= exact[reach] + 1e-9)
        assert np.all(h <= turns + 1e-9)
        assert np.mean(h[reach] < turns[reach]) > 0.3  # it ignores the turns
        for node in nodes[::5]:
            for child, _, cost in lat.successors[node]:
                assert h[node] <= cost + h[child] + 1e-9
    assert m > 2


@pytest.mark.parametrize("eps, beta", [(1.0, 1.0), (2.0, 1.0), (2.0, 0.1), (1.0, 0.1)])
def test_manhattan_lattice_search_matches_the_generic_core(planner, rng, eps, beta):
    """Both searches take the Manhattan heuristic and agree node for node."""
    from ihmkit.search import search

    lat = planner.lattice
    for start, goal, a, _ in _random_queries(planner, rng, 12):
        generic = search(planner.problem(goal, "manhattan"), a, epsilon=eps, beta=beta)
        try:
            plan = planner.plan(start, goal, epsilon=eps, beta=beta, heuristic="manhattan")
        except NoPathError:
            assert not generic.found
            continue
        assert plan.heuristic == "manhattan"
        assert tuple(lat.index(s) for s in plan.states) == generic.path
        assert plan.expansions == generic.expansions
        assert plan.cost == pytest.approx(generic.cost * RES, abs=1e-12)


def test_manhattan_plans_are_optimal_at_epsilon_one(planner, reference, rng):
    _, _, graph = reference
    for start, goal, a, b in _random_queries(planner, rng, 15):
        best = dijkstra(graph, indices=a)[b]
        if not np.isfinite(best):
            continue
        plan = planner.plan(start, goal, epsilon=1.0, beta=1.0, heuristic="manhattan")
        _check_valid(planner, plan, start, goal)
        assert plan.cost == pytest.approx(best, abs=1e-9)
        weighted = planner.plan(start, goal, epsilon=3.0, beta=1.0, heuristic="manhattan")
        assert weighted.cost <= 3.0 * best + 1e-9


def test_unknown_heuristic_is_refused(planner):
    from ihmkit.errors import ConfigurationError

    s = FingerSpaceState(0.08, 0.1, 3)
    with pytest.raises(ConfigurationError, match="heuristic must be one of"):
        planner.plan(s, s, heuristic="euclid")


@pytest.mark.parametrize(
    "side, low, high", [(0.02, 3.3, 3.7), (0.025, 6.8, 7.2), (0.033, 14.2, 14.6)]
)
def test_switching_offset_is_the_two_poses_apart(side, low, high):
    """The largest jump between the flat-on-left and flat-on-right poses on the 1 mm
    lattice, against poses computed one by one (the issue measured 3.4, 7.0, 14.4 mm)."""
    grasp = VFGrasp(VFHand(), Polygon.square(side))
    lat = VFPlanner(grasp, snap_rotations=True).lattice
    offsets = lat.switch_offsets
    assert low * 1e-3 < lat.max_switch_offset < high * 1e-3
    face, i, j = np.unravel_index(np.nanargmax(offsets), offsets.shape)
    s = FingerSpaceState(float(lat.d[i]), float(lat.d[j]), int(face))
    left, right = grasp.pose(s, "left"), grasp.pose(s, "right")
    assert math.hypot(left.x - right.x, left.y - right.y) == pytest.approx(lat.max_switch_offset)
    one_sided = ~(lat.flat_left & lat.flat_right)
    assert np.all(np.isnan(offsets[one_sided]))


def test_plan_lists_its_switching_jumps(square):
    """Every change of the finger the object lies flat on is a jump, of the offset there;
    the path length leaves it out."""
    planner = VFPlanner(square)
    plan = planner.plan(FingerSpaceState(0.075, 0.075, 3), FingerSpaceState(0.107, 0.115, 1))
    flat = [FLAT[a[:10]] if a.startswith("slide") else "left" for a in plan.actions]
    want = [i + 1 for i in range(len(flat) - 1) if flat[i] != flat[i + 1]]
    assert [i for i, _ in plan.switch_jumps] == want and want
    for i, off in plan.switch_jumps:
        left, right = square.pose(plan.states[i], "left"), square.pose(plan.states[i], "right")
        assert off == pytest.approx(math.hypot(left.x - right.x, left.y - right.y))
    # the path length: each action's move in its own mode, jumps left out
    moved = 0.0
    for side, a, b in zip(flat, plan.states[:-1], plan.states[1:], strict=True):
        pa, pb = square.pose(a, side), square.pose(b, side)
        moved += math.hypot(pb.x - pa.x, pb.y - pa.y)
    assert plan.path_length_m == pytest.approx(moved)


def test_figure_3_effects_with_the_papers_heuristic(square):
    """With the paper's Manhattan heuristic, on 40 fixed random queries, Fig. 3's four
    panels: the discount gives fewer switches but more expansions (b), weighting fewer
    expansions (c), both together fewer switches and fewer expansions than plain A* (d)."""
    planner = VFPlanner(square)
    lat = planner.lattice
    nodes = np.flatnonzero(lat.feasible.ravel())
    fixed = np.random.default_rng(3)
    runs = {}
    while len(runs.get((1.0, 1.0), ())) < 40:
        start, goal = (lat.state(int(x)) for x in fixed.choice(nodes, 2, replace=False))
        try:
            plans = {
                (eps, beta): planner.plan(
                    start, goal, epsilon=eps, beta=beta, heuristic="manhattan"
                )
                for eps, beta in [(1.0, 1.0), (1.0, 0.1), (2.0, 1.0), (2.0, 0.1)]
            }
        except NoPathError:
            continue
        for key, plan in plans.items():
            runs.setdefault(key, []).append((plan.switches, plan.expansions))
    switches = {key: np.mean([r[0] for r in v]) for key, v in runs.items()}
    expansions = {key: np.mean([r[1] for r in v]) for key, v in runs.items()}
    plain, parent, weighted, both = (1.0, 1.0), (1.0, 0.1), (2.0, 1.0), (2.0, 0.1)
    assert switches[parent] < switches[plain] and expansions[parent] > expansions[plain]
    assert expansions[weighted] < 0.85 * expansions[plain]
    assert switches[both] < switches[plain] and expansions[both] < expansions[plain]


def test_anytime_limits_say_which(square):
    """plan_anytime passes max_expansions to every round and names the limit it hit."""
    planner = VFPlanner(square)
    start, goal = FingerSpaceState(0.094, 0.092, 1), FingerSpaceState(0.107, 0.068, 3)
    with pytest.raises(NoPathError, match="max_expansions=3") as info:
        planner.plan_anytime(start, goal, max_expansions=3, time_budget=10.0)
    assert info.value.reason == "max_expansions" and info.value.expansions == 3 * 6
    plans = planner.plan_anytime(start, goal, heuristic="manhattan", time_budget=10.0)
    assert plans[-1][1] == 1.0 and plans[-1][0].heuristic == "manhattan"
    best = planner.plan(start, goal, epsilon=1.0, beta=1.0)
    assert plans[-1][0].cost == pytest.approx(best.cost)
