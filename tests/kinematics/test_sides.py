"""The per-side geometry and the one closure core both sides and the sweep share."""

import math

import numpy as np
import pytest

from ihmkit.kinematics._closure import ARRAY, SCALAR, close
from ihmkit.state import Finger, FingerSpaceState

SIDES = [Finger.LEFT, Finger.RIGHT]


@pytest.mark.parametrize("flat_on", SIDES, ids=["left", "right"])
def test_side_maps_are_inverse_pairs(grasp, rng, flat_on):
    side = grasp._sides[flat_on]
    assert side.flat_on is flat_on and side.mirrored is (flat_on is Finger.RIGHT)
    th = rng.uniform(0.0, math.pi, (2, 50))
    np.testing.assert_allclose(side.side_angles(*side.hand_angles(*th)), th, atol=1e-15)
    np.testing.assert_allclose(side.angle(side.angle(th[0])), th[0], atol=1e-15)
    x = rng.uniform(-0.1, 0.1, 50)
    np.testing.assert_allclose(side.x(side.x(x)), x, atol=1e-15)
    d_hold, d_other = side.hold_other(0.08, 0.11)
    assert side.state(d_hold, d_other, 2) == FingerSpaceState(0.08, 0.11, 2)
    assert (d_hold == 0.11) is side.mirrored


def test_close_puts_the_corner_on_the_other_pad(rng):
    """Independent of the law of cosines: place the corner and the pad point by the
    returned angles and compare them."""
    w, fw = 0.05, 0.01
    x, y = rng.uniform(0.06, 0.14, 2000), rng.uniform(0.01, 0.04, 2000)
    d = rng.uniform(0.06, 0.14, 2000)
    tri = close(x, y, d, w, fw, ARRAY)
    ok = tri.closes
    assert np.array_equal(ok, ~np.isnan(tri.phi))
    assert 100 < ok.sum() < ok.size
    th, to = tri.theta_hold[ok], tri.theta_other[ok]
    corner = np.stack(
        [x[ok] * np.cos(th) + y[ok] * np.sin(th), x[ok] * np.sin(th) - y[ok] * np.cos(th)]
    )
    pad = np.stack([w + d[ok] * np.cos(to) - fw * np.sin(to), d[ok] * np.sin(to) + fw * np.cos(to)])
    np.testing.assert_allclose(corner, pad, atol=1e-12)
    assert np.all(corner[1] >= -1e-12)  # the root above the palm line
    np.testing.assert_allclose(tri.r1[ok], np.hypot(x[ok], y[ok]), rtol=1e-15)
    # where it does not close the circles really miss: |r1 - r2| > w or r1 + r2 < w
    r1, r2 = np.hypot(x[~ok], y[~ok]), np.hypot(d[~ok], fw)
    assert np.all((np.abs(r1 - r2) > w) | (r1 + r2 < w))
    assert np.isnan(tri.theta_hold[~ok]).all() and np.isnan(tri.theta_other[~ok]).all()


def test_close_scalar_and_array_agree(rng):
    w, fw = 0.062, 0.018
    for _ in range(500):
        x, y, d = rng.uniform(0.05, 0.15), rng.uniform(0.01, 0.05), rng.uniform(0.05, 0.15)
        a, s = close(x, y, d, w, fw, ARRAY), close(x, y, d, w, fw, SCALAR)
        assert s.closes is bool(a.closes)
        if not s.closes:
            assert math.isnan(s.phi) and math.isnan(s.theta_hold) and np.isnan(a.theta_hold)
        else:
            np.testing.assert_allclose(tuple(s), [float(v) for v in a], atol=1e-14)
