import numpy as np
import pytest

from ihmkit.kinematics import Polygon, VFGrasp, VFHand

SHAPES = {
    "square": Polygon.square(0.02),
    "rectangle": Polygon.rectangle(0.02, 0.03),
    "hexagon": Polygon.hexagon(0.012),
    "pentagon-vertices": Polygon.from_vertices(
        [[0.0, 0.0], [0.022, 0.0], [0.026, 0.012], [0.011, 0.022], [-0.004, 0.012]]
    ),
}


@pytest.fixture(params=list(SHAPES), ids=list(SHAPES))
def grasp(request):
    return VFGrasp(VFHand(), SHAPES[request.param])


@pytest.fixture
def square_grasp():
    return VFGrasp(VFHand(), SHAPES["square"])


def random_feasible(grasp, rng, n, flat_on="left"):
    """n random feasible states (d_left, d_right, face) as arrays."""
    lo, hi = grasp.hand.contact_range
    out = []
    while sum(len(o[0]) for o in out) < n:
        dl = rng.uniform(lo, hi, 4 * n)
        dr = rng.uniform(lo, hi, 4 * n)
        k = rng.integers(0, grasp.n_faces, 4 * n)
        ok = grasp.solve(dl, dr, k, flat_on).feasible
        out.append((dl[ok], dr[ok], k[ok]))
    dl, dr, k = (np.concatenate([o[i] for o in out])[:n] for i in range(3))
    return dl, dr, k
