import math

import numpy as np
import pytest

from ihmkit.experiments import SetPointResult
from ihmkit.experiments._t42_results import _distance, _heading, _mean_heading, _segment


def frames(points):
    """30 fps frames along ``points`` (shape (n, 2)): times and (u, v, alpha) features."""
    pts = np.asarray(points, dtype=float)
    feats = np.column_stack([pts, np.zeros(len(pts))])
    return np.arange(len(pts)) / 30.0, feats


def spiral(angle, target=(300.0, 200.0), r0=80.0, turn=3.0, n=900):
    """A logarithmic spiral into ``target`` whose motion is ``angle`` rad off the line to
    it everywhere: ``r = r0 exp(-phi / tan(angle))`` for ``phi`` in [0, turn]."""
    phi = np.linspace(0.0, turn, n)
    r = r0 * np.exp(-phi / math.tan(angle))
    return np.column_stack([target[0] + r * np.cos(phi), target[1] + r * np.sin(phi)])


@pytest.mark.parametrize("deg", [0.0, 20.0, 45.0, 70.0], ids=lambda d: f"{d:g}deg")
def test_heading_of_a_path_at_a_constant_angle_to_its_set_point(deg):
    target = (300.0, 200.0)
    if deg == 0.0:  # straight in along a line
        s = np.linspace(0.0, 1.0, 300)[:, None]
        pts = np.array([220.0, 160.0]) + s * (np.array(target) - [220.0, 160.0])
    else:
        pts = spiral(math.radians(deg), target)
    t, f = frames(pts)
    # the 2 Hz chords of the spiral, seen from their midpoints: within a degree
    assert _heading(t, f, target, [0, 1]) == pytest.approx(deg, abs=1.0)


def test_heading_of_a_spiral_as_fast_as_eq_16s():
    """At lambda = 0.6 /s the error falls by about a fifth between 2 Hz chords: 35 deg off
    the line all the way in still reads 35 (from the chords' starts it would read 30)."""
    pts = spiral(math.radians(35.0), turn=3.5, n=300)
    t, f = frames(pts)
    assert _heading(t, f, (300.0, 200.0), [0, 1]) == pytest.approx(35.0, abs=1.0)


def test_heading_leaves_out_motion_near_the_set_point_and_non_image_projections(rng):
    target = np.array([300.0, 200.0])
    # jitter within 6 px of the set point: no direction to speak of
    pts = target + rng.uniform(-4.0, 4.0, (90, 2))
    t, f = frames(pts)
    assert _heading(t, f, target, [0, 1]) is None
    t, f = frames(spiral(math.radians(30.0), tuple(target)))
    assert _heading(t, f, (target[0], 0.3), [0, 2]) is None  # x-theta: one image axis
    # round the set point at a constant distance: every 2 Hz chord is square to the line
    # from its midpoint to the set point
    ang = np.linspace(0.0, math.pi, 600)
    pts = target + 40.0 * np.column_stack([np.cos(ang), np.sin(ang)])
    t, f = frames(pts)
    assert _heading(t, f, target, [0, 1]) == pytest.approx(90.0, abs=0.5)


def test_segment_gives_travel_and_heading_and_the_episode_weights_by_travel():
    t, f = frames(spiral(math.radians(30.0)))
    travel, heading = _segment(t, f, 0.0, float(t[-1]), [0, 1], (300.0, 200.0))
    assert heading == pytest.approx(30.0, abs=2.0)
    # the spiral's length is r0 / cos(angle) times (1 - exp(-turn / tan(angle)))
    length = 80.0 / math.cos(math.radians(30.0)) * (1 - math.exp(-3.0 / math.tan(math.radians(30))))
    assert travel == pytest.approx(length, rel=0.02)
    assert _segment(t, f, 0.0, float(t[-1]), [0, 1])[1] is None  # no target given
    results = [
        SetPointResult(1, (0.0, 0.0), True, 1.0, 30.0, 10.0),
        SetPointResult(2, (0.0, 0.0), True, 1.0, 10.0, 30.0),
        SetPointResult(3, (0.0, 0.0), True, 1.0, 50.0, None),
    ]
    assert _mean_heading(results) == pytest.approx((30 * 10 + 10 * 30) / 40)
    assert _mean_heading(results[2:]) is None


def test_distance_is_from_the_first_frame_of_the_set_point():
    s = np.linspace(0.0, 1.0, 61)[:, None]
    t, f = frames(np.array([220.0, 160.0]) + s * [60.0, 0.0])  # 220 -> 280 px in u over 2 s
    assert _distance(t, f, 0.0, (300.0, 200.0), [0, 1]) == pytest.approx(math.hypot(80, 40))
    assert _distance(t, f, 1.0, (300.0, 200.0), [0, 1]) == pytest.approx(math.hypot(50, 40))
    assert _distance(t, f, 1.0, (300.0, 0.2), [0, 2]) == pytest.approx(50.0)  # x-theta: u only
    assert _distance(t, f, 1.0, (150.0, 0.2), [1, 2]) == pytest.approx(10.0)  # y-theta: v only
    assert _distance(t, f, 5.0, (300.0, 200.0), [0, 1]) is None  # no frame after it
