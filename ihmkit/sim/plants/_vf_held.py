"""The object on its holding finger: where it lies, its corners, slip and tipping.

In a slide the object sticks to the high-friction finger, so its pose in that finger's
frame (:mod:`ihmkit.sim.plants._vf_contact` has the frames) is constant but for the
imperfections: slip along the finger and tipping onto a corner of the holding face.
Plain floats throughout (the plant's hot path).
"""

from __future__ import annotations

import math

from ihmkit.kinematics import VFGrasp

__all__ = ["HeldObject"]

_TIP_RATE = 1.0  # rad/s at which the object tips onto a corner and settles back
_TIP_SPEED = 1e-3  # m/s: slower slides keep the tipping decided before (no chatter)


class HeldObject:
    """A polygon lying on its holding finger, flat or tipped onto a corner.

    Parameters
    ----------
    grasp : VFGrasp
        The true hand and object.
    corner_contact : bool
        Whether every corner off the holding face may touch the far pad (the physical
        contact) or only the kinematics' contact corner (``V`` flat on the left,
        ``P0`` flat on the right: the lab's model).
    """

    __slots__ = (
        "verts", "n", "f", "v_index", "w", "fw", "corner", "hold_left", "face", "d_flat",
        "tilt", "pivot", "tip_sgn", "tip_goal", "ids", "lpos", "lth", "all_local", "points",
    )  # fmt: skip

    def __init__(self, grasp: VFGrasp, corner_contact: bool) -> None:
        self.verts = [(float(x), float(y)) for x, y in grasp.polygon.vertices]
        self.n = len(self.verts)
        f = grasp.faces
        self.f = {
            key: [float(v) for v in getattr(f, key)]
            for key in (
                "length", "b_left", "a_left", "alpha", "b_right", "a_right", "right_angle",
                "below_v", "above_v", "exterior_at_p1",
            )
        }  # fmt: skip
        self.v_index = [int(j) for j in f.v_index]
        self.w, self.fw = grasp.hand.palm_width, grasp.hand.pad_thickness
        self.corner = corner_contact

    def place_flat(self, hold_left: bool, face: int, d_hold: float) -> None:
        """Lay the object flat on the holding finger with its contact corner (``P0`` on
        the left, ``V`` on the right) at ``d_hold`` m: Eq. (1) of the VF paper and its
        mirror."""
        self.hold_left, self.face, self.d_flat = hold_left, face, d_hold
        self.tilt, self.pivot = 0.0, -1
        self.tip_sgn, self.tip_goal = 0, (0.0, -1)
        n, v = self.n, self.v_index[face]
        if self.corner:  # any corner but those of the holding face may touch the far pad
            held = (face, (face + 1) % n) if hold_left else (v, (v + 1) % n)
            self.ids = [i for i in range(n) if i not in held]
        else:
            self.ids = [v] if hold_left else [(face + 1) % n]
        self.refresh()

    def flat_pose(self, hold_left: bool, face: int, d: float) -> tuple[float, float, float]:
        """``(x, y, theta)`` of the object lying flat, in the holding finger's frame."""
        f, fw = self.f, self.fw
        if hold_left:
            return d + f["b_left"][face], -(fw + f["a_left"][face]), f["alpha"][face]
        return d + f["b_right"][face], fw + f["a_right"][face], -f["right_angle"][face]

    def refresh(self) -> None:
        """The pose and corners in the holding finger's frame, from the flat pose and the
        tilt about the pivot corner."""
        lx, ly, lth = self.flat_pose(self.hold_left, self.face, self.d_flat)
        if self.tilt != 0.0:
            vx, vy = self.verts[self.pivot]
            c, s = math.cos(lth), math.sin(lth)
            px, py = lx + c * vx - s * vy, ly + s * vx + c * vy
            c, s = math.cos(self.tilt), math.sin(self.tilt)
            lx, ly = px + c * (lx - px) - s * (ly - py), py + s * (lx - px) + c * (ly - py)
            lth += self.tilt
        self.lpos, self.lth = (lx, ly), lth
        c, s = math.cos(lth), math.sin(lth)
        self.all_local = [(lx + c * vx - s * vy, ly + s * vx + c * vy) for vx, vy in self.verts]
        self.points = [self.all_local[i] for i in self.ids]

    def shift(self, dx: float) -> None:
        """Move the object ``dx`` m along its holding finger (slip)."""
        self.d_flat += dx
        lx, ly = self.lpos
        self.lpos = (lx + dx, ly)
        self.all_local = [(x + dx, y) for x, y in self.all_local]
        self.points = [(x + dx, y) for x, y in self.points]

    def pose(self, th_l: float, th_r: float) -> tuple[float, float, float]:
        """``(x, y, theta)`` in the hand frame with the fingers at these angles, rad."""
        lx, ly = self.lpos
        th, ox = (th_l, 0.0) if self.hold_left else (th_r, self.w)
        c, s = math.cos(th), math.sin(th)
        return ox + c * lx - s * ly, s * lx + c * ly, th + self.lth

    def along(self, i: int, left: bool, th_l: float, th_r: float) -> float:
        """Corner ``i``'s distance along a finger (its projection on the finger's axis)."""
        px, py = self.all_local[i]
        if self.hold_left:
            if left:
                return px
            rel = th_r - th_l
            return px * math.cos(rel) + py * math.sin(rel) - self.w * math.cos(th_r)
        if not left:
            return px
        rel = th_l - th_r
        return px * math.cos(rel) + py * math.sin(rel) + self.w * math.cos(th_l)

    def model_distances(self, th_l: float, th_r: float) -> tuple[float, float]:
        """``(d_L, d_R)`` to the kinematics' contact corners ``P0`` and ``V``."""
        k = self.face
        p0, v = (k + 1) % self.n, self.v_index[k]
        if self.hold_left:
            return self.all_local[p0][0], self.along(v, False, th_l, th_r)
        return self.along(p0, True, th_l, th_r), self.all_local[v][0]

    def settled(self, hold_left: bool, touch: int, d_touch: float, th_l, th_r) -> float:
        """Where the contact corner lies on the other finger once the object has settled
        flat on it about the corner ``touch`` that touches it at ``d_touch`` m: the face
        through ``V`` going up the right finger, or the face ``P0 P1`` on the left."""
        k, n, f = self.face, self.n, self.f
        v, p0 = self.v_index[k], (k + 1) % n
        if hold_left:  # the left pad touches P0 (the model) or P1 = v[k]
            if touch == p0:
                return d_touch
            if touch == k:
                return d_touch - f["length"][k]
            return self.model_distances(th_l, th_r)[0]
        if touch == v:  # the right pad touches V (the model) or the corner above it
            return d_touch
        if touch == (v + 1) % n:
            return d_touch - f["above_v"][k]
        return self.model_distances(th_l, th_r)[1]

    def tip(self, dt, slide, touch, th_l, th_r, tip_angle, mu) -> bool:
        """Tip onto a corner of the holding face when the sliding pad's force, tilted by
        the friction angle ``atan(mu)`` against the slide, points outside that face;
        settle back flat when it points inside. Decided on the face lying flat when a
        slide starts or reverses faster than 1 mm/s, then kept for the slide; tips at
        1 rad/s. Returns whether the tilt changed (then call :meth:`refresh`)."""
        sgn = 1 if slide > 0.0 else -1
        if sgn != self.tip_sgn and abs(slide) > _TIP_SPEED * dt:
            self.tip_sgn = sgn
            self.tip_goal = self._tip_target(sgn, touch, th_l, th_r, tip_angle, mu)
        target, pivot = self.tip_goal
        if self.tilt != 0.0 and pivot != self.pivot:
            target, pivot = 0.0, self.pivot  # back flat before tipping the other way
        step = _TIP_RATE * dt
        if abs(target - self.tilt) <= step:
            new = target
        else:
            new = self.tilt + math.copysign(step, target - self.tilt)
        if new == self.tilt:
            return False
        self.tilt, self.pivot = new, (pivot if new != 0.0 else -1)
        return True

    def _tip_target(self, sgn, touch, th_l, th_r, tip_angle, mu) -> tuple[float, int]:
        """``(tilt, pivot corner)`` the sliding pad's force leads to, for a slide whose
        contact moves up (``sgn`` = 1) or down (-1) the sliding finger."""
        hl, k, fw = self.hold_left, self.face, self.fw
        lx, ly, lth = self.flat_pose(hl, k, self.d_flat)
        vx, vy = self.verts[touch]
        c, sn = math.cos(lth), math.sin(lth)
        cx, cy = lx + c * vx - sn * vy, ly + sn * vx + c * vy  # the contact, flat
        if hl:  # the right pad pushes along m_R, friction along -sgn u_R (left frame)
            rel = th_r - th_l
            fx = -math.sin(rel) - sgn * mu * math.cos(rel)
            fy = math.cos(rel) - sgn * mu * math.sin(rel)
            surface, lower, upper = -fw, (k + 1) % self.n, k
            span = self.f["length"][k]
            lift_lower = -1.0  # P1 lifts off when the object turns clockwise about P0
        else:  # the left pad pushes along n_L, friction along -sgn u_L (right frame)
            rel = th_l - th_r
            fx = math.sin(rel) - sgn * mu * math.cos(rel)
            fy = -math.cos(rel) - sgn * mu * math.sin(rel)
            surface, lower = fw, self.v_index[k]
            upper = (lower + 1) % self.n
            span = self.f["above_v"][k]
            lift_lower = 1.0
        if abs(fy) < 1e-12:
            return 0.0, -1
        hit = cx + (surface - cy) / fy * fx  # where the force's line meets the holding pad
        if hit < self.d_flat:
            return lift_lower * tip_angle, lower
        if hit > self.d_flat + span:
            return -lift_lower * tip_angle, upper
        return 0.0, -1
