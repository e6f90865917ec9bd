"""The variable-friction hand's planning domain (VF paper, Sec. 2 "WIHM Planner").

State ``s = (d_L, d_R, alpha)`` on a lattice of contact distances (default 1 mm)
and faces. Six actions:

==================  ============  =========================================
action              mode          effect
==================  ============  =========================================
``slide_left_up``   {low, high}   ``d_L += res`` (object flat on the right)
``slide_left_down`` {low, high}   ``d_L -= res``
``slide_right_up``  {high, low}   ``d_R += res`` (object flat on the left)
``slide_right_down`` {high, low}  ``d_R -= res``
``rotate_cw``       {high, high}  face k -> k-1 (see :mod:`ihmkit.kinematics`)
``rotate_ccw``      {high, high}  face k -> k+1
==================  ============  =========================================

A slide is allowed when both of its end states close with the object flat on the
holding finger; a rotation when :func:`ihmkit.kinematics.rotation_feasible` holds
(both end states, and the sweep within the finger limits). Feasibility is computed once per
hand, object and resolution, vectorised, and cached as successor lists.

Step cost is the contact travel (one lattice step per slide, ``|dd_L| + |dd_R|``
per rotation, plus an optional ``rotation_cost``), counted in lattice steps inside
the search so that sums stay exact, and reported in metres. The heuristic is the
turns' cost on the cheaper way round the faces plus the Manhattan distance the
slides must still cover after the turns' displacement
(:meth:`VFLattice.heuristic_table`, ``heuristic="turns"``, the default), or the
paper's plain Manhattan distance ``|d_L - g_L| + |d_R - g_R|`` (``heuristic="manhattan"``,
the "Manhattan distance towards the goal" of Eq. 3). Both are admissible and
consistent (every action costs at least the Manhattan distance it covers), so
``epsilon = beta = 1`` plans are optimal with either. The turns heuristic is exact on
most nodes, which leaves ``epsilon`` little to save; the Manhattan one ignores the
turns, so weighting it (Eq. 6) cuts expansions as in the paper's Fig. 3.

Rotation names are the lab's: ``rotate_cw`` puts the face above the left contact
down on the left finger, so the orientation relative to the left finger *rises* by
the exterior angle (+90 deg for a square), and the object turns counter-clockwise in
the hand frame (counter-clockwise positive); ``rotate_ccw`` is its inverse.

The switching offset: one ``(d_L, d_R, face)`` gives two poses, flat on the left
and flat on the right finger, so the modelled object jumps at a switch between them
(:attr:`VFLattice.switch_offsets`; up to about 3.5 mm for a 2 cm square, 7.0 mm for
2.5 cm and 14.3 mm for 3.3 cm on the 1 mm lattice). :class:`Plan` lists its jumps;
its path length leaves them out.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, InfeasibleStateError, NoPathError
from ihmkit.kinematics import VFGrasp, sweep_feasible
from ihmkit.search._anytime import anytime_search
from ihmkit.search._core import check_node_index, check_weights
from ihmkit.search._vf_search import LatticeSearch
from ihmkit.state import Finger, FingerSpaceState, FrictionMode, Pose2D

__all__ = ["ACTIONS", "HEURISTICS", "MAX_NODES", "ViaPoint", "Plan", "VFLattice", "VFPlanner"]

MAX_NODES = 400_000
"""Largest lattice built (about 2 s and 0.5 GB; the 0.5 mm square lattice has 68k)."""

ACTIONS = (
    "slide_left_up",
    "slide_left_down",
    "slide_right_up",
    "slide_right_down",
    "rotate_cw",
    "rotate_ccw",
)
HEURISTICS = ("turns", "manhattan")
"""Names of the planner's heuristics (see :meth:`VFLattice.heuristic_table`)."""

SLIDE_LEFT_UP, SLIDE_LEFT_DOWN, SLIDE_RIGHT_UP, SLIDE_RIGHT_DOWN, ROTATE_CW, ROTATE_CCW = range(6)

MODES = (
    FrictionMode.SLIDE_ON_LEFT,
    FrictionMode.SLIDE_ON_LEFT,
    FrictionMode.SLIDE_ON_RIGHT,
    FrictionMode.SLIDE_ON_RIGHT,
    FrictionMode.ROTATE,
    FrictionMode.ROTATE,
)
# The finger the object lies flat on (sticks to) during each action.
FLAT_ON = (Finger.RIGHT, Finger.RIGHT, Finger.LEFT, Finger.LEFT, Finger.LEFT, Finger.LEFT)


class VFLattice:
    """Feasibility and successor lists of one hand, object and resolution.

    Node index ``n = (face * M + i) * M + j`` for ``d_L = lo + i * res`` and
    ``d_R = lo + j * res``.
    """

    def __init__(
        self,
        grasp: VFGrasp,
        resolution: float = 0.001,
        rotation_cost: float = 0.0,
        snap_rotations: bool = False,
    ):
        if not isinstance(grasp, VFGrasp):
            raise ConfigurationError(f"grasp must be a VFGrasp, got {grasp!r}")
        self.grasp = grasp
        self.resolution = res = check_scalar("resolution", resolution, positive=True)
        self.rotation_cost = check_scalar("rotation_cost", rotation_cost, nonnegative=True)
        lo, hi = grasp.hand.contact_range
        m = int(math.floor((hi - lo) / res + 1e-9)) + 1
        if m < 2:
            raise ConfigurationError(
                f"resolution {res!r} m is coarser than the contact range {grasp.hand.contact_range}"
            )
        k = grasp.n_faces
        if k * m * m > MAX_NODES:
            finest = (hi - lo) / (math.sqrt(MAX_NODES / k) - 1.0)
            raise ConfigurationError(
                f"resolution {res!r} m makes {k * m * m} lattice nodes (at most {MAX_NODES}); "
                f"use a resolution of at least {finest * 1e3:.2f} mm"
            )
        self.m = m
        self.k = k
        self.d = np.round(lo + res * np.arange(m), 12)  # 0.107, not 0.10700000000000001
        dl, dr = np.meshgrid(self.d, self.d, indexing="ij")
        faces = np.arange(k)[:, None, None]
        self.flat_left = grasp.solve(dl[None], dr[None], faces, Finger.LEFT).feasible
        self.flat_right = grasp.solve(dl[None], dr[None], faces, Finger.RIGHT).feasible
        self.feasible = self.flat_left | self.flat_right
        f = grasp.faces
        self.cw_di = np.rint(f.length / res).astype(int)
        self.cw_dj = np.rint(f.below_v / res).astype(int)
        # How far rounding the turns' contact travel to the lattice moves a contact, m.
        self.snap_error = self.turn_snap_error(grasp, res)
        if self.snap_error > 1e-6 * res and not snap_rotations:
            travel = sorted({round(float(v) * 1e3, 6) for v in np.r_[f.length, f.below_v]})
            raise ConfigurationError(
                f"{grasp.polygon.name} turns move the contacts by {travel} mm, not multiples "
                f"of the {res * 1e3:g} mm resolution; choose a resolution that divides them, "
                f"or pass snap_rotations=True to round turns to the lattice (contacts then "
                f"land up to {self.snap_error * 1e3:.3g} mm off)"
            )
        self.cw_ok = self._rotation_table()
        self.moves = self._move_masks()
        # Per face: node offset and cost (lattice steps) of a cw turn from it and of a
        # ccw turn from it (the inverse of the cw turn from the next face).
        mm, extra = m * m, self.rotation_cost / res
        nxt = [(face + 1) % k for face in range(k)]
        self.cw_delta = [
            ((face - 1) % k - face) * mm + int(self.cw_di[face]) * m - int(self.cw_dj[face])
            for face in range(k)
        ]
        self.ccw_delta = [
            (nxt[face] - face) * mm - int(self.cw_di[nxt[face]]) * m + int(self.cw_dj[nxt[face]])
            for face in range(k)
        ]
        self.cw_cost = [float(self.cw_di[face] + self.cw_dj[face]) + extra for face in range(k)]
        self.ccw_cost = [self.cw_cost[nxt[face]] for face in range(k)]
        self.searcher = LatticeSearch(self)
        self._lock = threading.Lock()  # the searcher's buffers serve one query at a time

    @staticmethod
    def turn_snap_error(grasp: VFGrasp, resolution: float) -> float:
        """How far rounding the turns' contact travel to a lattice of ``resolution`` (m)
        would move a contact, m (0 when every turn fits the lattice)."""
        res = check_scalar("resolution", resolution, positive=True)
        travel = np.r_[grasp.faces.length, grasp.faces.below_v]
        return float(np.abs(np.rint(travel / res) * res - travel).max())

    @functools.cached_property
    def switch_offsets(self) -> np.ndarray:
        """The switching offset at every node, m, shape (n_faces, m, m).

        The distance between the object centre's poses flat on the left and flat on
        the right finger (Eq. 1 and its mirror) at the same ``(d_L, d_R, face)``: how
        far the modelled object jumps at a friction switch there. NaN where the object
        cannot be held flat on both fingers.
        """
        dl, dr = np.meshgrid(self.d, self.d, indexing="ij")
        out = np.full((self.k, self.m, self.m), np.nan)
        for face in range(self.k):
            both = self.flat_left[face] & self.flat_right[face]
            left = self.grasp.pose_array(dl, dr, face, Finger.LEFT)
            right = self.grasp.pose_array(dl, dr, face, Finger.RIGHT)
            jump = np.hypot(left[..., 0] - right[..., 0], left[..., 1] - right[..., 1])
            out[face][both] = jump[both]
        out.setflags(write=False)
        return out

    @property
    def max_switch_offset(self) -> float:
        """The largest switching offset on the lattice, m (0 if no node has both)."""
        offsets = self.switch_offsets
        return float(np.nanmax(offsets)) if np.isfinite(offsets).any() else 0.0

    # -- indexing ---------------------------------------------------------------
    def index(self, state: FingerSpaceState) -> int:
        """Lattice node of ``state``; raises if it is off the lattice or outside the workspace."""
        lo, hi = self.grasp.hand.contact_range
        res = self.resolution
        ij = []
        for name, d in (("d_left", state.d_left), ("d_right", state.d_right)):
            if not lo - 1e-9 <= d <= hi + 1e-9:
                raise InfeasibleStateError(
                    f"{name}={d:.6g} m is outside the workspace (contact range [{lo:g}, {hi:g}] m)"
                )
            i = int(round((d - lo) / res))
            if i >= self.m or abs(lo + i * res - d) > res * 1e-6 + 1e-12:
                raise InfeasibleStateError(
                    f"{name}={d:.6g} m is not on the {res * 1e3:g} mm lattice from {lo:g} m"
                )
            ij.append(i)
        face = self.grasp._face_index(state.face)
        return (face * self.m + ij[0]) * self.m + ij[1]

    @property
    def n_nodes(self) -> int:
        return self.k * self.m * self.m

    def state(self, node: int) -> FingerSpaceState:
        """The :class:`FingerSpaceState` of lattice node ``node``."""
        node = check_node_index("node", node, self.n_nodes)
        face, rest = divmod(node, self.m * self.m)
        i, j = divmod(rest, self.m)
        return FingerSpaceState(float(self.d[i]), float(self.d[j]), face)

    def snap(self, state: FingerSpaceState) -> FingerSpaceState:
        """The lattice state nearest ``state`` (distances rounded to the resolution)."""
        lo, res = self.grasp.hand.contact_range[0], self.resolution
        snapped = [lo + round((d - lo) / res) * res for d in (state.d_left, state.d_right)]
        return FingerSpaceState(snapped[0], snapped[1], state.face)

    # -- construction -------------------------------------------------------------
    def _rotation_table(self) -> np.ndarray:
        k, m = self.k, self.m
        ok = np.zeros((k, m, m), dtype=bool)
        consistent = self.grasp.faces.cw_consistent
        for face in range(k):
            if not consistent[face]:
                continue
            di, dj = self.cw_di[face], self.cw_dj[face]
            if di >= m or dj >= m:
                continue
            nxt = (face - 1) % k
            # start (face, i, j) -> end (nxt, i + di, j - dj), as rotation_feasible
            start = self.flat_left[face, : m - di, dj:]
            end = self.flat_left[nxt, di:, : m - dj]
            d_l, d_r = np.meshgrid(self.d[: m - di], self.d[dj:], indexing="ij")
            sweep = sweep_feasible(self.grasp, d_l, d_r, face)
            ok[face, : m - di, dj:] = start & end & sweep
        return ok

    def _move_masks(self) -> bytearray:
        """One byte per node: bit ``a`` set when action ``a`` is allowed there."""
        k, m = self.k, self.m
        fl, fr = self.flat_left, self.flat_right
        bits = np.zeros((k, m, m), dtype=np.uint8)
        both_r = fr[:, :-1, :] & fr[:, 1:, :]  # slides along the left, flat on the right
        bits[:, :-1, :] |= both_r.astype(np.uint8) << SLIDE_LEFT_UP
        bits[:, 1:, :] |= both_r.astype(np.uint8) << SLIDE_LEFT_DOWN
        both_l = fl[:, :, :-1] & fl[:, :, 1:]  # slides along the right, flat on the left
        bits[:, :, :-1] |= both_l.astype(np.uint8) << SLIDE_RIGHT_UP
        bits[:, :, 1:] |= both_l.astype(np.uint8) << SLIDE_RIGHT_DOWN
        bits |= self.cw_ok.astype(np.uint8) << ROTATE_CW
        for face in range(k):
            nxt = (face + 1) % k
            di, dj = self.cw_di[nxt], self.cw_dj[nxt]
            if di < m and dj < m:  # ccw from (face, i, j) undoes cw from (nxt, i - di, j + dj)
                back = self.cw_ok[nxt, : m - di, dj:].astype(np.uint8) << ROTATE_CCW
                bits[face, di:, : m - dj] |= back
        return bytearray(bits.tobytes())

    @functools.cached_property
    def successors(self) -> list[list[tuple[int, int, float]]]:
        """``successors[n]``: ``(child, action, cost in lattice steps)`` in action order.

        The same moves as :attr:`moves`, as lists for the generic search core.
        """
        k, m = self.k, self.m
        mm = m * m
        node = np.arange(k * mm)
        face = node // mm
        bits = np.frombuffer(bytes(self.moves), dtype=np.uint8)
        deltas = [m, -m, 1, -1, np.array(self.cw_delta)[face], np.array(self.ccw_delta)[face]]
        costs = [1.0, 1.0, 1.0, 1.0, np.array(self.cw_cost)[face], np.array(self.ccw_cost)[face]]
        src, dst, act, cost = [], [], [], []
        for a in range(6):
            on = (bits >> a) & 1 == 1
            src.append(node[on])
            dst.append((node + deltas[a])[on])
            act.append(np.full(int(on.sum()), a))
            cost.append(np.broadcast_to(costs[a], node.shape)[on].astype(float))
        src_a, dst_a = np.concatenate(src), np.concatenate(dst)
        act_a, cost_a = np.concatenate(act), np.concatenate(cost)
        order = np.lexsort((act_a, src_a))
        edges = list(
            zip(dst_a[order].tolist(), act_a[order].tolist(), cost_a[order].tolist(), strict=True)
        )
        bounds = np.searchsorted(src_a[order], np.arange(k * mm + 1)).tolist()
        return [edges[bounds[n] : bounds[n + 1]] for n in range(k * mm)]

    def turn_routes(self, face: int, goal_face: int) -> tuple[tuple[int, int, float], ...]:
        """The two ways round the faces: ``(dd_L, dd_R, cost)`` in lattice steps.

        The contact displacement and cost of the clockwise turns from ``face`` down to
        ``goal_face``, and of the counter-clockwise turns up to it (none when the faces
        are equal). Any other sequence of turns adds pairs that cancel or whole loops,
        whose displacement is never shorter than their cost.
        """
        k = self.k
        cw_l = cw_r = ccw_l = ccw_r = 0
        cw_c = ccw_c = 0.0
        f = face
        while f != goal_face:
            cw_l, cw_r, cw_c = cw_l + self.cw_di[f], cw_r - self.cw_dj[f], cw_c + self.cw_cost[f]
            f = (f - 1) % k
        f = face
        while f != goal_face:
            up = (f + 1) % k
            ccw_l, ccw_r = ccw_l - self.cw_di[up], ccw_r + self.cw_dj[up]
            ccw_c += self.ccw_cost[f]
            f = up
        return (int(cw_l), int(cw_r), cw_c), (int(ccw_l), int(ccw_r), ccw_c)

    def heuristic_table(self, goal: int, heuristic: str = "turns") -> list[float]:
        """Admissible, consistent cost-to-go to ``goal`` (lattice steps), one per node.

        ``heuristic="turns"`` (the default): for each way round the faces
        (:meth:`turn_routes`), the turns' cost plus the Manhattan distance the slides
        must still cover after the turns' displacement; the smaller of the two.
        ``heuristic="manhattan"``: the VF paper's plain Manhattan distance in finger
        space, ``|d_L - g_L| + |d_R - g_R|`` (Eq. 3's ``h``), which ignores the face.
        Slides cost their length and turns their travel (at least the Manhattan
        distance they cover), so no plan is cheaper than either (the tests also check
        both against exact costs-to-go).
        """
        kind = check_heuristic(heuristic)
        k, m = self.k, self.m
        goal = check_node_index("goal", goal, self.n_nodes)
        gk, rest = divmod(goal, m * m)
        gi, gj = divmod(rest, m)
        di = (gi - np.arange(m))[:, None]  # slides still needed on each finger, steps
        dj = (gj - np.arange(m))[None, :]
        if kind == "manhattan":
            plain = (np.abs(di) + np.abs(dj)).astype(float)
            return np.broadcast_to(plain, (k, m, m)).ravel().tolist()
        h = np.empty((k, m, m))
        for face in range(k):
            h[face] = np.min(
                [
                    np.abs(di - t_l) + np.abs(dj - t_r) + cost
                    for t_l, t_r, cost in self.turn_routes(face, gk)
                ],
                axis=0,
            )
        return h.ravel().tolist()


def check_heuristic(heuristic) -> str:
    """Return ``heuristic`` if it names one of :data:`HEURISTICS`."""
    if heuristic not in HEURISTICS:
        raise ConfigurationError(f"heuristic must be one of {HEURISTICS}, got {heuristic!r}")
    return heuristic


def _state_dict(state: FingerSpaceState, orientation: float) -> dict:
    return {
        "d_left_m": state.d_left,
        "d_right_m": state.d_right,
        "face": state.face,
        "orientation_rad": orientation + 0.0,  # never -0.0
    }


def _pose_dict(pose: Pose2D) -> dict:
    return {"x_m": pose.x + 0.0, "y_m": pose.y + 0.0, "theta_rad": pose.theta + 0.0}


@dataclass(frozen=True, slots=True)
class ViaPoint:
    """The end of a run of one action: what the hybrid controller tracks."""

    action: str
    mode: FrictionMode
    steps: int
    state: FingerSpaceState
    pose: Pose2D


@dataclass(frozen=True, slots=True)
class Plan:
    """A plan from a start to a goal state.

    ``orientations[i]`` is the object's orientation relative to the left finger at
    ``states[i]`` (``alpha`` of the VF paper), rad.
    ``poses[i]`` is the object pose at ``states[i]`` with the object flat on the
    finger of the action that reached it (the first action's for ``states[0]``).
    ``path_length_m`` sums the object centre's straight moves, each pair of poses
    taken in the mode of the action between them. ``switches`` counts friction-mode
    changes between consecutive actions. ``switch_jumps`` lists ``(i, offset_m)`` for
    every ``states[i]`` where the finger the object lies flat on changes, so that the
    modelled pose jumps by the switching offset (:attr:`VFLattice.switch_offsets`);
    the path length leaves these jumps out. ``heuristic`` names the search's
    heuristic (:data:`HEURISTICS`).
    """

    actions: tuple[str, ...]
    states: tuple[FingerSpaceState, ...]
    orientations: tuple[float, ...]
    poses: tuple[Pose2D, ...]
    via_points: tuple[ViaPoint, ...]
    cost: float
    switches: int
    path_length_m: float
    expansions: int
    plan_time_s: float
    epsilon: float
    beta: float
    switch_jumps: tuple[tuple[int, float], ...] = ()
    heuristic: str = "turns"

    def to_dict(self) -> dict:
        """A JSON-ready summary in SI units, one meaning per key.

        ``states`` and ``via_points[].state`` are objects with ``d_left_m``,
        ``d_right_m``, ``face`` and ``orientation_rad`` (relative to the left finger);
        ``poses`` and ``via_points[].pose`` are hand-frame poses ``x_m``, ``y_m``,
        ``theta_rad`` (counter-clockwise positive).
        """
        by_state = dict(zip(self.states, self.orientations, strict=True))
        return {
            "found": True,
            "heuristic": self.heuristic,
            "epsilon": self.epsilon,
            "beta": self.beta,
            "cost_m": self.cost,
            "expansions": self.expansions,
            "switches": self.switches,
            "switch_jumps": [{"state_index": i, "offset_m": off} for i, off in self.switch_jumps],
            "path_length_m": self.path_length_m,
            "plan_time_s": self.plan_time_s,
            "actions": list(self.actions),
            "states": [
                _state_dict(s, a) for s, a in zip(self.states, self.orientations, strict=True)
            ],
            "poses": [_pose_dict(p) for p in self.poses],
            "via_points": [
                {
                    "action": v.action,
                    "mode": str(v.mode),
                    "steps": v.steps,
                    "state": _state_dict(v.state, by_state[v.state]),
                    "pose": _pose_dict(v.pose),
                }
                for v in self.via_points
            ],
        }


class VFPlanner:
    """Plans friction-mode action sequences for a VF grasp (VF paper, Eqs. 3-6).

    Parameters
    ----------
    grasp : VFGrasp
        Hand and object.
    resolution : float
        Lattice spacing of ``d_L`` and ``d_R``, m (default 1 mm, the lab's slide step).
    rotation_cost : float
        Extra cost of each rotation on top of its contact travel, m-equivalent.
    snap_rotations : bool
        Round rotations whose contact travel is not a multiple of ``resolution`` to the
        lattice (else such an object raises :class:`ConfigurationError`).

    A goal given as a pose is matched in finger space: the plan ends at that pose's
    lattice state. If the last action holds the object on the other finger than the
    pose was computed for, the model's pose there differs by the switching offset
    (:attr:`VFLattice.switch_offsets`: up to about 3.5 mm for a 2 cm square, 7.0 mm for
    2.5 cm, 14.3 mm for 3.3 cm); the closed loop removes it.
    """

    def __init__(
        self,
        grasp: VFGrasp,
        resolution: float = 0.001,
        rotation_cost: float = 0.0,
        snap_rotations: bool = False,
    ):
        self.lattice = VFLattice(grasp, resolution, rotation_cost, snap_rotations)
        self.grasp = grasp

    # -- queries -------------------------------------------------------------------
    def node(self, target: FingerSpaceState | Pose2D, label: str) -> int:
        """Lattice node of a start or goal given as a finger-space state or a pose."""
        if isinstance(target, Pose2D):
            target = self._state_from_pose(target, label)
        if not isinstance(target, FingerSpaceState):
            raise InfeasibleStateError(
                f"{label} must be a FingerSpaceState or a Pose2D, got {target!r}"
            )
        try:
            n = self.lattice.index(target)
        except InfeasibleStateError as err:
            raise InfeasibleStateError(f"{label}: {err}") from err
        face, rest = divmod(n, self.lattice.m**2)
        i, j = divmod(rest, self.lattice.m)
        if not self.lattice.feasible[face, i, j]:
            reasons = "; ".join(
                msg for side in Finger if (msg := self.grasp.violation(target, side)) is not None
            )
            raise InfeasibleStateError(f"{label} {target} is infeasible: {reasons}")
        return n

    def _state_from_pose(self, pose: Pose2D, label: str) -> FingerSpaceState:
        errors = []
        for side in Finger:
            try:
                return self.lattice.snap(self.grasp.finger_state(pose, side, tol=1e-4))
            except InfeasibleStateError as err:
                errors.append(str(err))
        raise InfeasibleStateError(f"{label} pose {pose} is not reachable: {' / '.join(errors)}")

    def plan(
        self,
        start: FingerSpaceState | Pose2D,
        goal: FingerSpaceState | Pose2D,
        *,
        epsilon: float = 2.0,
        beta: float = 0.1,
        max_expansions: int | None = None,
        time_budget: float | None = None,
        heuristic: str = "turns",
    ) -> Plan:
        """Plan from ``start`` to ``goal``; raises :class:`NoPathError` when there is none.

        Parameters
        ----------
        start, goal : FingerSpaceState or Pose2D
            Lattice states (or poses, snapped to the lattice).
        epsilon : float
            Heuristic weight (Eq. 6), ``>= 1``.
        beta : float
            Parent-action discount (Eqs. 4-5), ``0 < beta <= 1``.
        max_expansions, time_budget : optional
            Search limits; hitting one raises :class:`NoPathError` saying which. The
            clock is read every 256 expansions, so a search may overrun
            ``time_budget`` by up to 256 expansions.
        heuristic : {"turns", "manhattan"}
            The heuristic (:meth:`VFLattice.heuristic_table`); both admissible.
        """
        t0 = time.perf_counter()
        eps, b = check_weights(epsilon, beta)
        kind = check_heuristic(heuristic)
        s, g = self.node(start, "start"), self.node(goal, "goal")
        h = self.lattice.heuristic_table(g, kind)
        with self.lattice._lock:
            res = self.lattice.searcher.run(
                s,
                g,
                h,
                epsilon=eps,
                beta=b,
                max_expansions=max_expansions,
                time_budget=time_budget,
            )
        if not res.found:
            what = {
                "exhausted": "the goal is unreachable from the start",
                "max_expansions": f"max_expansions={max_expansions} reached",
                "time_budget": f"time_budget={time_budget} s spent (the clock is read "
                "every 256 expansions)",
            }[res.reason]
            raise NoPathError(
                f"no plan from {self.lattice.state(s)} to {self.lattice.state(g)}: {what} "
                f"after {res.expansions} expansions",
                reason=res.reason,
                expansions=res.expansions,
            )
        return self._plan_from(res.path, res.actions, res.cost, res.expansions, t0, eps, b, kind)

    def plan_anytime(
        self,
        start,
        goal,
        *,
        epsilons=(5.0, 3.0, 2.0, 1.5, 1.2, 1.0),
        beta: float = 1.0,
        time_budget: float = 0.1,
        max_expansions: int | None = None,
        heuristic: str = "turns",
    ) -> list[tuple[Plan, float | None]]:
        """Improving plans ``(plan, suboptimality bound)``; the last is the best.

        One weighted A* search per ``epsilons`` entry (decreasing), each pruned by the
        incumbent's cost (:func:`ihmkit.search.anytime_search`), until they run out or
        ``time_budget`` s pass; ``max_expansions`` caps each search. Raises
        :class:`NoPathError` when not even a first plan was found.
        """
        t0 = time.perf_counter()
        kind = check_heuristic(heuristic)
        s, g = self.node(start, "start"), self.node(goal, "goal")
        problem = _Problem(self.lattice, g, kind)
        out = anytime_search(
            problem,
            s,
            epsilons=epsilons,
            beta=beta,
            time_budget=time_budget,
            max_expansions=max_expansions,
        )
        if not out.improvements:
            if out.elapsed_s >= time_budget or out.last_reason == "time_budget":
                reason, what = "time_budget", f"within {time_budget} s"
            elif out.last_reason == "max_expansions":
                reason, what = "max_expansions", f"within max_expansions={max_expansions}"
            else:
                reason, what = "exhausted", "(the goal is unreachable from the start)"
            raise NoPathError(
                f"no plan {what} ({out.expansions} expansions)",
                reason=reason,
                expansions=out.expansions,
            )
        return [
            (
                self._plan_from(
                    imp.result.path,
                    imp.result.actions,
                    imp.cost,
                    imp.expansions,
                    t0,
                    imp.epsilon,
                    beta,
                    kind,
                    elapsed=imp.elapsed_s,
                ),
                imp.bound,
            )
            for imp in out.improvements
        ]

    def problem(self, goal: FingerSpaceState | Pose2D, heuristic: str = "turns"):
        """The domain as a :class:`ihmkit.search.Problem` over lattice node ints, with
        costs and heuristic (``"turns"`` or ``"manhattan"``) in lattice steps (multiply
        by the resolution for metres)."""
        return _Problem(self.lattice, self.node(goal, "goal"), check_heuristic(heuristic))

    # -- results -------------------------------------------------------------------
    def _plan_from(
        self, path, actions, cost, expansions, t0, eps, beta, heuristic, elapsed=None
    ) -> Plan:
        lat, grasp = self.lattice, self.grasp
        states = tuple(lat.state(n) for n in path)
        dl = np.array([s.d_left for s in states])
        dr = np.array([s.d_right for s in states])
        face = np.array([s.face for s in states])
        by_side = {side: grasp.pose_array(dl, dr, face, side) for side in Finger}
        flat = [FLAT_ON[actions[0]] if actions else Finger.LEFT]
        flat += [FLAT_ON[a] for a in actions]
        if not actions and not grasp.is_feasible(states[0], Finger.LEFT):
            flat = [Finger.RIGHT]
        poses = tuple(Pose2D(*by_side[f][i]) for i, f in enumerate(flat))
        length = 0.0
        for i, a in enumerate(actions):
            xy = by_side[FLAT_ON[a]]
            length += math.hypot(*(xy[i + 1, :2] - xy[i, :2]))
        switches = sum(MODES[a] != MODES[b] for a, b in zip(actions, actions[1:], strict=False))
        jumps = tuple(
            (
                i + 1,
                float(
                    math.hypot(
                        *(by_side[Finger.LEFT][i + 1, :2] - by_side[Finger.RIGHT][i + 1, :2])
                    )
                ),
            )
            for i, (a, b) in enumerate(zip(actions, actions[1:], strict=False))
            if FLAT_ON[a] != FLAT_ON[b]
        )
        vias, run_start = [], 0
        for i, a in enumerate(actions):
            if i + 1 == len(actions) or actions[i + 1] != a:
                steps = i + 1 - run_start
                vias.append(ViaPoint(ACTIONS[a], MODES[a], steps, states[i + 1], poses[i + 1]))
                run_start = i + 1
        took = time.perf_counter() - t0 if elapsed is None else elapsed
        return Plan(
            actions=tuple(ACTIONS[a] for a in actions),
            states=states,
            orientations=tuple(float(grasp.faces.alpha[s.face]) + 0.0 for s in states),
            poses=poses,
            via_points=tuple(vias),
            cost=float(cost) * lat.resolution,
            switches=int(switches),
            path_length_m=float(length),
            expansions=int(expansions),
            plan_time_s=float(took),
            epsilon=float(eps),
            beta=float(beta),
            switch_jumps=jumps,
            heuristic=heuristic,
        )


class _Problem:
    """:class:`ihmkit.search.Problem` view of a lattice and a goal node."""

    def __init__(self, lattice: VFLattice, goal: int, heuristic: str = "turns"):
        self.goal = goal
        self.successors = lattice.successors.__getitem__
        self.heuristic = lattice.heuristic_table(goal, heuristic).__getitem__

    def is_goal(self, node: int) -> bool:
        return node == self.goal
