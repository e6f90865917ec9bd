"""Closure speed: the vectorised lattice solve the planner precomputes, and one state.

Run: ``pytest benchmarks/test_bench_kinematics.py --benchmark-only``. Each benchmark
also checks its result against an independent property (closure residual, agreement
of the scalar and vectorised forms).
"""

from __future__ import annotations

import numpy as np
import pytest

from ihmkit.kinematics import Polygon, VFGrasp, VFHand, finger_rate, sweep_feasible
from ihmkit.search import VFPlanner
from ihmkit.state import FingerSpaceState

SIDES = ["left", "right"]


@pytest.fixture(scope="module")
def grasp():
    return VFGrasp(VFHand(), Polygon.square(0.02))


@pytest.fixture(scope="module")
def lattice(grasp):
    """The planner's 0.5 mm lattice: 4 faces x 131 x 131 states."""
    lo, hi = grasp.hand.contact_range
    d = np.linspace(lo, hi, 131)
    dl, dr = np.meshgrid(d, d, indexing="ij")
    return dl[None], dr[None], np.arange(grasp.n_faces)[:, None, None]


@pytest.mark.benchmark(group="closure-lattice")
@pytest.mark.parametrize("flat_on", SIDES)
def test_solve_lattice(benchmark, grasp, lattice, flat_on):
    c = benchmark(grasp.solve, *lattice, flat_on)
    assert c.theta_left.shape == (4, 131, 131) and 0 < c.feasible.sum() < c.feasible.size
    res = grasp.residual(*lattice, c.theta_left, c.theta_right, flat_on)
    assert np.nanmax(res[c.solvable]) < 1e-9


@pytest.mark.benchmark(group="closure-lattice")
@pytest.mark.parametrize("flat_on", SIDES)
def test_pose_array_lattice(benchmark, grasp, lattice, flat_on):
    out = benchmark(grasp.pose_array, *lattice, flat_on)
    c = grasp.solve(*lattice, flat_on)
    assert np.isfinite(out[c.feasible]).all() and np.isnan(out[~c.feasible]).all()


@pytest.mark.benchmark(group="closure-lattice")
def test_sweep_feasible_lattice(benchmark, grasp, lattice):
    ok = benchmark(sweep_feasible, grasp, *lattice)
    assert ok.shape == (4, 131, 131) and 0 < ok.sum() < ok.size


@pytest.mark.benchmark(group="closure-lattice")
def test_planner_construction(benchmark, grasp):
    planner = benchmark(VFPlanner, grasp, resolution=0.0005)
    assert planner.lattice.feasible.any()


@pytest.mark.benchmark(group="closure-state")
@pytest.mark.parametrize("flat_on", SIDES)
def test_finger_angles_one_state(benchmark, grasp, flat_on):
    s = FingerSpaceState(0.09, 0.1, 1)
    th = benchmark(grasp.finger_angles, s, flat_on)
    c = grasp.solve(s.d_left, s.d_right, s.face, flat_on)
    np.testing.assert_allclose(th, [c.theta_left, c.theta_right], atol=1e-13)


@pytest.mark.benchmark(group="closure-state")
@pytest.mark.parametrize("flat_on", SIDES)
def test_is_feasible_one_state(benchmark, grasp, flat_on):
    s = FingerSpaceState(0.09, 0.1, 1)
    assert benchmark(grasp.is_feasible, s, flat_on)


@pytest.mark.benchmark(group="closure-state")
def test_finger_rate_one_state(benchmark, grasp):
    s = FingerSpaceState(0.09, 0.1, 1)
    rate = benchmark(finger_rate, grasp, s, "right")
    h = 1e-7
    up = grasp.finger_angles(FingerSpaceState(0.09, 0.1 + h, 1))[0]
    down = grasp.finger_angles(FingerSpaceState(0.09, 0.1 - h, 1))[0]
    assert rate == pytest.approx((up - down) / (2 * h), rel=1e-6)
