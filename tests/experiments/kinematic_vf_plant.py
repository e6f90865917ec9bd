"""A small kinematic VF plant for the episode tests: the closure of a (true) VFGrasp.

Not the issue's physical plant (``ihmkit.sim.plants``): it follows the model's
kinematics exactly for its own geometry, with one seeded imperfection - the sticking
contact creeps by ``slip`` metres per radian of the driven finger - so that open-loop
execution drifts. The follower finger (the one not driven in position) is imposed
through the seam, as a finger in current mode pushing on the object would be.
"""

from __future__ import annotations

import math

import numpy as np

from ihmkit.errors import GraspLostError
from ihmkit.kinematics import VFGrasp, rotate, sweep_angles
from ihmkit.state import Finger, FingerSpaceState, FrictionMode, Pose2D


class KinematicVFPlant:
    def __init__(self, grasp: VFGrasp, start: FingerSpaceState, *, slip=0.0, seed=0):
        self.grasp = grasp
        self.state = start
        self.flat = Finger.LEFT
        self.slip = slip
        self.rng = np.random.default_rng(seed)
        self._pose = grasp.pose(start, Finger.LEFT)
        self._turn = None
        self._last_driven = None
        self.imposed = 0

    @property
    def object_pose(self) -> Pose2D:
        return self._pose

    def _check(self, state, flat):
        lo, hi = self.grasp.hand.contact_range
        if not (
            lo - 0.005 <= state.d_left <= hi + 0.005 and lo - 0.005 <= state.d_right <= hi + 0.005
        ):
            raise GraspLostError(f"plant: {state} leaves the fingers")
        try:
            return self.grasp.finger_angles(state, flat)
        except Exception as err:
            raise GraspLostError(f"plant: {state} does not close: {err}") from err

    def step(self, dt, act):
        g, fw, w = self.grasp, self.grasp.hand.pad_thickness, self.grasp.hand.palm_width
        mode = act.friction or FrictionMode.ROTATE
        tl, tr = act.positions["left"], act.positions["right"]
        if mode == FrictionMode.ROTATE:
            return self._rotate(tl)
        if self._turn is not None and self._turn.get("x", 0.0) > 0.5:
            self.state = self._turn["chosen"][2]  # left {high, high} most of the way round
        self._turn = None
        f, s = g.faces, self.state
        k = s.face
        if mode == FrictionMode.SLIDE_ON_RIGHT:  # flat on left, left driven
            dl = s.d_left
            if self._last_driven is not None and self.slip:
                dl += self.slip * abs(tl - self._last_driven)
            self._last_driven = tl
            x1, y1 = dl + f.t_v[k], fw + f.n_v[k]
            vx = x1 * math.cos(tl) + y1 * math.sin(tl)
            vy = x1 * math.sin(tl) - y1 * math.cos(tl)
            dr = math.sqrt(max((vx - w) ** 2 + vy**2 - fw * fw, 1e-12))
            new = FingerSpaceState(dl, dr, k)
            angles = self._check(new, Finger.LEFT)
            self.state, self.flat = new, Finger.LEFT
            self._pose = g.pose(new, Finger.LEFT) if g.is_feasible(new) else self._pose
            return {"right": angles[1]}
        if mode == FrictionMode.SLIDE_ON_LEFT:  # flat on right, right driven
            dr = s.d_right
            if self._last_driven is not None and self.slip:
                dr += self.slip * abs(tr - self._last_driven)
            self._last_driven = tr
            x2, y2 = dr + f.t_p[k], fw + f.n_p[k]
            px = w + x2 * math.cos(tr) - y2 * math.sin(tr)
            py = x2 * math.sin(tr) + y2 * math.cos(tr)
            dl = math.sqrt(max(px * px + py * py - fw * fw, 1e-12))
            new = FingerSpaceState(dl, dr, k)
            angles = self._check(new, Finger.RIGHT)
            self.state, self.flat = new, Finger.RIGHT
            self._pose = (
                g.pose(new, Finger.RIGHT) if g.is_feasible(new, Finger.RIGHT) else self._pose
            )
            return {"left": angles[0]}
        raise GraspLostError("plant: {low, low} drops the object")

    def _angles(self, state, flat):
        return self.grasp.finger_angles(state, flat)

    def _rotate(self, tl):
        g = self.grasp
        if self._turn is None:
            options = {}
            for turn in ("cw", "ccw"):
                try:
                    end = rotate(g, self.state, turn)
                except Exception:
                    continue
                before = self.state if turn == "cw" else end
                tls, trs, _ = sweep_angles(
                    g, before.d_left, before.d_right, before.face, np.linspace(0, 1, 81)
                )
                if turn == "ccw":
                    tls, trs = tls[::-1], trs[::-1]
                options[turn] = (tls, trs, end)
            self._turn = {"tl0": tl, "options": options, "chosen": None, "start": self.state}
            self._last_driven = None
        turn = self._turn
        if turn.get("done"):  # one turn per {high, high} session
            return {"right": self._angles(self.state, Finger.LEFT)[1]}
        start = turn["start"]
        if turn["chosen"] is None:
            if abs(tl - turn["tl0"]) < math.radians(0.2):
                return {"right": self._angles(start, self.flat)[1]}
            name = "cw" if tl < turn["tl0"] else "ccw"
            if name not in turn["options"]:
                raise GraspLostError(f"plant: the object cannot turn {name} from {start}")
            turn["chosen"] = turn["options"][name]
        tls, trs, end = turn["chosen"]
        frac = np.linspace(0.0, 1.0, len(tls))
        # fraction of the turn from the left finger's travel (monotonic along the sweep)
        x = float(np.clip((tl - tls[0]) / (tls[-1] - tls[0]), 0.0, 1.0))
        x = float(np.interp(x, (tls - tls[0]) / (tls[-1] - tls[0]), frac))
        p0, p1 = g.pose(start, Finger.LEFT), g.pose(end, Finger.LEFT)
        turn["x"] = x
        if x >= 0.97:
            self.state, self.flat, self._turn = end, Finger.LEFT, {"done": True}
            self._pose = p1
            return {"right": self._angles(end, Finger.LEFT)[1]}
        dth = math.remainder(p1.theta - p0.theta, 2 * math.pi)
        self._pose = Pose2D(p0.x + x * (p1.x - p0.x), p0.y + x * (p1.y - p0.y), p0.theta + x * dth)
        return {"right": float(np.interp(x, frac, trs))}
