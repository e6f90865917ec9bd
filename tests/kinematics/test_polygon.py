import math

import numpy as np
import pytest

from ihmkit.errors import ShapeError
from ihmkit.kinematics import Polygon, VFGrasp, VFHand


def test_square_is_counter_clockwise_about_its_centroid():
    p = Polygon.square(0.02)
    assert p.n_faces == 4
    np.testing.assert_allclose(p.vertices.mean(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(p.face_lengths, 0.02)
    x, y = p.vertices.T
    assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


def test_clockwise_vertex_list_is_reordered_and_centred():
    p = Polygon.from_vertices([[0, 0], [0, 0.01], [0.03, 0.01], [0.03, 0]])
    x, y = p.vertices.T
    assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    np.testing.assert_allclose(p.vertices.mean(axis=0), 0.0, atol=1e-15)
    assert sorted(np.round(p.face_lengths, 12)) == [0.01, 0.01, 0.03, 0.03]


def test_hexagon_geometry():
    p = Polygon.hexagon(0.015)
    np.testing.assert_allclose(p.face_lengths, 0.015)
    np.testing.assert_allclose(p.diameter, 0.03)


@pytest.mark.parametrize(
    "make",
    [
        lambda: Polygon.square(0.0),
        lambda: Polygon.square(-0.01),
        lambda: Polygon.square(float("nan")),
        lambda: Polygon.rectangle(0.02, float("inf")),
        lambda: Polygon.regular(2, 0.01),
        lambda: Polygon.from_vertices([[0, 0], [1, 0]]),
        lambda: Polygon.from_vertices([[0, 0], [1, 0], [1, 0], [0, 1]]),
        lambda: Polygon.from_vertices([[0, 0], [0.5, 0], [1, 0], [0, 1]]),
        lambda: Polygon.from_vertices([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]]),
        lambda: Polygon.from_vertices([[0, 0], [1, 0], [0, 1], [1, 1]]),
        lambda: Polygon.from_vertices([[0, 0], [1, float("nan")], [0, 1]]),
        lambda: Polygon.from_vertices(np.zeros((4, 3))),
        lambda: Polygon.from_vertices([[0, 0], [1], [0, 1]]),
        lambda: Polygon.from_vertices("abc"),
        lambda: Polygon.square(30.0),
    ],
    ids=[
        "zero-side",
        "negative-side",
        "nan-side",
        "inf-height",
        "two-sided",
        "two-vertices",
        "repeated-vertex",
        "collinear",
        "reflex",
        "self-intersecting",
        "nan-vertex",
        "wrong-shape",
        "ragged",
        "string",
        "twenty-metres",
    ],
)
def test_bad_shapes_raise_shape_error(make):
    with pytest.raises(ShapeError):
        make()


def test_error_names_the_bad_value():
    with pytest.raises(ShapeError, match="side must be > 0, got -0.01"):
        Polygon.square(-0.01)
    with pytest.raises(ShapeError, match=r"vertex 2 \(\[1.0, 0.2\]\) is reflex"):
        Polygon.from_vertices([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]])


def test_object_wider_than_the_palm_allows():
    with pytest.raises(ShapeError, match="cannot be grasped"):
        VFGrasp(VFHand(), Polygon.square(0.5))


def test_regular_polygon_face_orientations_step_by_the_exterior_angle():
    g = VFGrasp(VFHand(), Polygon.hexagon(0.012))
    steps = np.degrees((g.faces.alpha[:-1] - g.faces.alpha[1:]) % (2 * math.pi))
    np.testing.assert_allclose(steps, 60.0)
