"""Convex polygonal objects held by a VF hand."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_array, check_scalar
from ihmkit.errors import ShapeError

__all__ = ["Polygon"]


@dataclass(frozen=True, slots=True, eq=False)
class Polygon:
    """A convex polygon in its body frame.

    The body frame's origin is the polygon's area centroid (the reference point of
    :class:`ihmkit.state.Pose2D`); vertices are stored counter-clockwise. Face ``k``
    is the edge from vertex ``k`` to vertex ``k + 1`` (mod n).

    Use the constructors :meth:`square`, :meth:`rectangle`, :meth:`regular`,
    :meth:`hexagon` or :meth:`from_vertices`; they validate the shape.
    """

    vertices: np.ndarray
    name: str = "polygon"

    def __post_init__(self) -> None:
        verts = _validated_vertices(self.vertices)
        verts.setflags(write=False)
        object.__setattr__(self, "vertices", verts)

    # -- constructors -------------------------------------------------------
    @classmethod
    def from_vertices(cls, vertices, name: str = "polygon") -> Polygon:
        """Build a polygon from a convex vertex list, shape (n, 2), m, either winding.

        The vertices are shifted so that the body origin is the area centroid.
        """
        return cls(vertices, name=name)

    @classmethod
    def square(cls, side: float) -> Polygon:
        """A square of side ``side`` m, edges along the body axes."""
        s = check_scalar("side", side, positive=True, error=ShapeError)
        return cls.rectangle(s, s, name=f"square:{s:g}")

    @classmethod
    def rectangle(cls, width: float, height: float, name: str | None = None) -> Polygon:
        """A ``width`` x ``height`` rectangle (m), width along the body x axis."""
        w = check_scalar("width", width, positive=True, error=ShapeError)
        h = check_scalar("height", height, positive=True, error=ShapeError)
        v = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
        return cls(v, name=name or f"rectangle:{w:g}x{h:g}")

    @classmethod
    def regular(cls, n: int, side: float) -> Polygon:
        """A regular ``n``-gon of side ``side`` m with one face along the body x axis."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 3:
            raise ShapeError(f"a regular polygon needs an int n >= 3 sides, got {n!r}")
        s = check_scalar("side", side, positive=True, error=ShapeError)
        radius = s / (2.0 * math.sin(math.pi / n))
        angles = -math.pi / 2 - math.pi / n + 2.0 * math.pi * np.arange(n) / n
        v = radius * np.column_stack([np.cos(angles), np.sin(angles)])
        return cls(v, name=f"regular{n}:{s:g}")

    @classmethod
    def hexagon(cls, side: float) -> Polygon:
        """A regular hexagon of side ``side`` m."""
        poly = cls.regular(6, side)
        object.__setattr__(poly, "name", f"hexagon:{poly.face_lengths[0]:g}")
        return poly

    # -- derived geometry ---------------------------------------------------
    @property
    def n_faces(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def face_lengths(self) -> np.ndarray:
        """Length of each face ``k`` (vertex k to k+1), m, shape (n,)."""
        return np.linalg.norm(np.roll(self.vertices, -1, axis=0) - self.vertices, axis=1)

    @property
    def diameter(self) -> float:
        """Largest distance between two vertices, m."""
        d = self.vertices[:, None, :] - self.vertices[None, :, :]
        return float(np.sqrt((d**2).sum(-1)).max())

    def __repr__(self) -> str:
        return f"Polygon({self.name!r}, n_faces={self.n_faces})"


_MAX_EXTENT = 10.0  # m: a larger object is a unit mistake (mm given as m)


def _validated_vertices(vertices) -> np.ndarray:
    v = check_array("vertices", vertices, (None, 2), error=ShapeError)
    if np.abs(v).max(initial=0.0) > _MAX_EXTENT:
        raise ShapeError(
            f"polygon vertices reach {np.abs(v).max():.3g} m; sizes are in metres "
            f"(at most {_MAX_EXTENT:g} m)"
        )
    n = v.shape[0]
    if n < 3:
        raise ShapeError(f"a polygon needs at least 3 vertices, got {n}")
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.linalg.norm(edges, axis=1)
    scale = float(lengths.max())
    if scale <= 0.0 or lengths.min() <= 1e-9 * scale:
        raise ShapeError(f"polygon has a zero-length edge (edge lengths {lengths.tolist()})")
    nxt = np.roll(edges, -1, axis=0)
    cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    if area2 < 0.0:  # clockwise: reverse to counter-clockwise
        v = v[::-1].copy()
        return _validated_vertices(v)
    tol = 1e-9 * scale * scale
    if np.any(cross <= tol):
        bad = int(np.argmin(cross))
        kind = "collinear" if abs(cross[bad]) <= tol else "reflex"
        raise ShapeError(
            f"polygon is not strictly convex: the turn at vertex {(bad + 1) % n} "
            f"({v[(bad + 1) % n].tolist()}) is {kind}"
        )
    # Total turning of exactly one revolution rules out self-intersecting stars.
    turn = np.arctan2(cross, np.sum(edges * nxt, axis=1)).sum()
    if not math.isclose(turn, 2.0 * math.pi, abs_tol=1e-6):
        raise ShapeError(f"polygon winds {turn / (2 * math.pi):.3f} times; it must be simple")
    x, y = v[:, 0], v[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    c = x * y1 - x1 * y
    area = c.sum() / 2.0
    centroid = np.array([((x + x1) * c).sum(), ((y + y1) * c).sum()]) / (6.0 * area)
    return v - centroid
