"""Rotations for visual servoing: which turns, where they are feasible, how far to drive.

Visual servoing is a local method; a rotation ({high, high}) needs the object where the
four-bar sweep stays inside the workspace. The VF paper moved the object to hard-coded
locations near the workspace edges first (Sec. 2). Here the locations come from the
kinematics of the object at hand: :func:`turn_region` is the set of finger-space states
from which :func:`ihmkit.kinematics.rotation_feasible` holds, eroded by a margin so that
a measured state near it still turns; :func:`turn_location` is its state nearest to
where the object is.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, InfeasibleStateError
from ihmkit.kinematics import Turn, VFGrasp, rotate, sweep_feasible
from ihmkit.state import Finger, FingerSpaceState

__all__ = [
    "turn_directions",
    "turn_region",
    "turn_location",
    "turn_feasible_here",
    "turn_drive",
]


def turn_directions(n_faces: int, face: int, goal_face: int) -> tuple[Turn, ...]:
    """The turns that take ``face`` to ``goal_face`` the shorter way round.

    A clockwise turn takes face ``k`` to ``k - 1``; a tie (half way round) goes
    clockwise.
    """
    if isinstance(n_faces, bool) or not isinstance(n_faces, int) or n_faces < 3:
        raise ConfigurationError(f"n_faces must be an int >= 3, got {n_faces!r}")
    for name, v in (("face", face), ("goal_face", goal_face)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or not 0 <= v < n_faces:
            raise ConfigurationError(f"{name} must be an int in [0, {n_faces - 1}], got {v!r}")
    cw = (face - goal_face) % n_faces
    ccw = (goal_face - face) % n_faces
    return (Turn.CW,) * cw if cw <= ccw else (Turn.CCW,) * ccw


@functools.lru_cache(maxsize=64)
def _region(grasp: VFGrasp, face: int, turn: Turn, resolution: float, cells: int):
    h, f, n = grasp.hand, grasp.faces, grasp.n_faces
    lo, hi = h.contact_range
    m = int(math.floor((hi - lo) / resolution + 1e-9)) + 1
    d = lo + resolution * np.arange(m)
    dl, dr = np.meshgrid(d, d, indexing="ij")
    if turn is Turn.CW:
        start_face = face
        end = (dl + f.length[face], dr - f.below_v[face], (face - 1) % n)
        before = (dl, dr, face)
    else:
        up = (face + 1) % n
        start_face = up
        end = (dl - f.length[up], dr + f.above_v[face], up)
        before = end
    ok = np.zeros((m, m), dtype=bool)
    if f.cw_consistent[start_face]:
        with np.errstate(invalid="ignore"):
            ok = grasp.solve(dl, dr, face, Finger.LEFT).feasible
            ok &= (end[0] > 0.0) & (end[1] > 0.0)
            ok &= grasp.solve(np.maximum(end[0], 1e-9), np.maximum(end[1], 1e-9), end[2]).feasible
            ok &= sweep_feasible(grasp, before[0], before[1], before[2])
    eroded = ok.copy()
    for di in range(-cells, cells + 1):
        for dj in range(-cells, cells + 1):
            shifted = np.zeros_like(ok)
            src = ok[max(0, di) : m + min(0, di), max(0, dj) : m + min(0, dj)]
            shifted[max(0, -di) : m + min(0, -di), max(0, -dj) : m + min(0, -dj)] = src
            eroded &= shifted
    for arr in (d, ok, eroded):
        arr.setflags(write=False)
    return d, ok, eroded


def turn_region(
    grasp: VFGrasp,
    face: int,
    direction,
    *,
    margin: float = 0.003,
    resolution: float = 0.001,
) -> tuple[np.ndarray, np.ndarray]:
    """Where a turn from ``face`` is feasible, on a lattice of contact distances.

    Parameters
    ----------
    grasp : VFGrasp
        The model of hand and object.
    face : int
        Face against the left finger before the turn.
    direction : Turn or str
        ``"cw"`` or ``"ccw"``.
    margin : float
        Keep only states whose whole square neighbourhood of half-width ``margin`` m
        turns too (a measured state is not the true one).
    resolution : float
        Lattice spacing, m.

    Returns
    -------
    d : ndarray, shape (m,)
        Contact distances of the lattice, m (``d_L = d[i]``, ``d_R = d[j]``).
    region : ndarray of bool, shape (m, m)
        ``region[i, j]``: the turn from ``(d[i], d[j], face)`` is feasible with margin.
    """
    if not isinstance(grasp, VFGrasp):
        raise ConfigurationError(f"grasp must be a VFGrasp, got {grasp!r}")
    turn = direction if isinstance(direction, Turn) else Turn(str(direction).lower())
    grasp._face_index(face)
    res = check_scalar("resolution", resolution, positive=True)
    margin = check_scalar("margin", margin, nonnegative=True)
    d, _, eroded = _region(grasp, int(face), turn, res, int(math.ceil(margin / res - 1e-9)))
    return d, eroded


def turn_location(
    grasp: VFGrasp,
    state: FingerSpaceState,
    direction,
    *,
    margin: float = 0.003,
    resolution: float = 0.001,
) -> FingerSpaceState:
    """The state nearest to ``state`` (same face) from which the turn is feasible.

    Nearest in contact distances (Euclidean in ``(d_L, d_R)``) within
    :func:`turn_region`. Raises :class:`InfeasibleStateError` when this object cannot
    turn that way from that face anywhere in the workspace.
    """
    turn = direction if isinstance(direction, Turn) else Turn(str(direction).lower())
    d, region = turn_region(grasp, state.face, turn, margin=margin, resolution=resolution)
    ii, jj = np.nonzero(region)
    if ii.size == 0:
        raise InfeasibleStateError(
            f"{grasp.polygon.name} cannot turn {turn.value} from face {state.face} anywhere "
            f"in the workspace (margin {margin * 1e3:g} mm)"
        )
    dist = (d[ii] - state.d_left) ** 2 + (d[jj] - state.d_right) ** 2
    best = int(np.argmin(dist))
    return FingerSpaceState(float(d[ii[best]]), float(d[jj[best]]), state.face)


def turn_feasible_here(
    grasp: VFGrasp,
    state: FingerSpaceState,
    direction,
    *,
    margin: float = 0.003,
    resolution: float = 0.001,
) -> bool:
    """True when the turn is feasible from ``state`` with its neighbourhood of half-width
    ``margin`` (so that a measurement error does not spoil it).

    A lookup in :func:`turn_region` at the lattice state nearest to ``state`` (same
    face): a controller asks this every tick.
    """
    d, region = turn_region(grasp, state.face, direction, margin=margin, resolution=resolution)
    i = int(round((state.d_left - d[0]) / resolution))
    j = int(round((state.d_right - d[0]) / resolution))
    m = len(d)
    return 0 <= i < m and 0 <= j < m and bool(region[i, j])


def turn_drive(grasp: VFGrasp, state: FingerSpaceState, direction) -> tuple[float, float, int]:
    """How far each finger turns during a rotation from ``state`` in the model.

    Returns ``(delta_theta_left, delta_theta_right, new_face)``: the closure's finger
    angles at the turned state (:func:`ihmkit.kinematics.rotate`) less those at
    ``state``, both flat on the left finger, rad, and the face after the turn.
    Raises :class:`InfeasibleStateError` when the turn is infeasible from ``state``.
    """
    end = rotate(grasp, state, direction)
    tl0, tr0 = grasp.finger_angles(state, Finger.LEFT)
    tl1, tr1 = grasp.finger_angles(end, Finger.LEFT)
    return tl1 - tl0, tr1 - tr0, end.face
