"""The {high, high} rotation of a VF grasp as a four-bar linkage, in plain floats.

Palm, left finger, object and right finger: the object is pinned at a corner ``A`` on
the left pad (at a fixed point of the left finger's frame) and a corner ``B`` on the
right pad (fixed in the right finger's frame), so its corners stay ``|AB|`` apart. With
the driving finger's angle known, the other pin lies where two circles meet (the
kinematics' :func:`~ihmkit.kinematics.sweep_angles` samples the same linkage).
"""

from __future__ import annotations

import math

from ihmkit.sim.plants._vf_contact import circle_meet
from ihmkit.sim.plants._vf_held import HeldObject

__all__ = ["Linkage", "left_pad_gaps", "pin_from_right", "repin", "start_linkage"]

_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % _TWO_PI


class Linkage:
    """One turn in progress.

    Parameters
    ----------
    cw : bool
        Clockwise in the lab's naming (the object turns by ``+end`` relative to the left
        finger) or counter-clockwise (``end`` < 0).
    body_a, body_b : tuple of float
        The pinned corners in the object's body frame, m.
    a_local : tuple of float
        Pin ``A`` in the left finger's frame, m.
    b_local : tuple of float
        Pin ``B`` in the right finger's frame, m.
    rel0 : float
        The object's angle relative to the left finger when the face lay flat, rad.
    end : float
        The relative turn at which the next face lies flat on the left finger, rad.
    palm_width : float
        ``w_p``, m.
    th_l, th_r : float
        The fingers' present angles, rad (the linkage starts continuous with them).
    """

    __slots__ = (
        "cw", "body_a", "c", "body_ab", "la", "a_off", "lb", "b_off", "a_local", "b_local",
        "rel0", "end", "w", "progress", "p0", "th_l", "th_r", "x", "y", "theta",
        "ax", "ay", "bx", "by", "th_start", "pins",
    )  # fmt: skip

    def __init__(self, cw, body_a, body_b, a_local, b_local, rel0, end, palm_width, th_l, th_r):
        self.cw, self.end, self.rel0, self.w = cw, end, rel0, palm_width
        self.body_a = body_a
        self.a_local, self.b_local = a_local, b_local
        self.c = math.hypot(body_b[0] - body_a[0], body_b[1] - body_a[1])
        self.body_ab = math.atan2(body_b[1] - body_a[1], body_b[0] - body_a[0])
        self.la, self.a_off = math.hypot(*a_local), math.atan2(a_local[1], a_local[0])
        self.lb, self.b_off = math.hypot(*b_local), math.atan2(b_local[1], b_local[0])
        self.ax = self.la * math.cos(th_l + self.a_off)
        self.ay = self.la * math.sin(th_l + self.a_off)
        self.bx = palm_width + self.lb * math.cos(th_r + self.b_off)
        self.by = self.lb * math.sin(th_r + self.b_off)
        self.th_l, self.th_r, self.th_start = th_l, th_r, th_l
        self.progress = self.p0 = 0.0
        self.x = self.y = self.theta = 0.0
        self.pins: tuple[int, int] | None = None  # (A, B) corner indices, when known

    def solve(self, left_drives: bool, angle: float) -> str | None:
        """Place the linkage with the driving finger at ``angle``, rad, the other pin on
        the branch nearer where it was. Returns None when placed, ``"apart"`` when the
        fingers are too far apart for the object, ``"inside"`` when too close (jammed);
        nothing changes unless placed."""
        w = self.w
        if left_drives:
            ax = self.la * math.cos(angle + self.a_off)
            ay = self.la * math.sin(angle + self.a_off)
            b = circle_meet(ax, ay, self.c, w, 0.0, self.lb, self.bx, self.by)
            if isinstance(b, str):
                return b
            bx, by = b
            th_l, th_r = angle, math.atan2(by, bx - w) - self.b_off
        else:
            bx = w + self.lb * math.cos(angle + self.b_off)
            by = self.lb * math.sin(angle + self.b_off)
            a = circle_meet(0.0, 0.0, self.la, bx, by, self.c, self.ax, self.ay)
            if isinstance(a, str):
                return a
            ax, ay = a
            th_l, th_r = math.atan2(ay, ax) - self.a_off, angle
        vax, vay = self.body_a
        theta = math.atan2(by - ay, bx - ax) - self.body_ab
        c, s = math.cos(theta), math.sin(theta)
        self.x, self.y, self.theta = ax - (c * vax - s * vay), ay - (s * vax + c * vay), theta
        self.ax, self.ay, self.bx, self.by = ax, ay, bx, by
        self.th_l, self.th_r = th_l, th_r
        self.progress = _wrap(theta - th_l - self.rel0)
        return None

    @property
    def moved(self) -> float:
        """How far the object has turned since the linkage was placed at the start, rad."""
        return self.progress - self.p0

    def done(self, tol: float) -> bool:
        """True when the next face lies flat on the left finger (within ``tol`` rad)."""
        return self.progress >= self.end - tol if self.cw else self.progress <= self.end + tol


def start_linkage(
    obj: HeldObject, cw, corner_contact, touch, d_touch, th_l, th_r, left_drives
) -> Linkage | None:
    """The linkage of a turn from the object lying flat on the left finger, placed at the
    fingers' present angles ``th_l``, ``th_r`` (None when it does not close there).

    Clockwise it pivots on the face's upper corner ``P1`` and the right contact ``V``;
    counter-clockwise on its lower corner ``P0`` and the corner above ``V``, at the
    distance that makes it the exact inverse of the clockwise turn ending here (the
    kinematics' :func:`~ihmkit.kinematics.rotate`). With the physical contact, the
    corner ``touch`` that touches the right pad at ``d_touch`` m is pinned instead.
    """
    k, n, f, fw = obj.face, obj.n, obj.f, obj.fw
    j = obj.v_index[k]
    if cw:
        pin_a, pin_b = k, j
        b_x = obj.along(j, False, th_l, th_r)
        end = f["exterior_at_p1"][k]
    else:
        pin_a, pin_b = (k + 1) % n, (j + 1) % n
        b_x = obj.along(j, False, th_l, th_r) + f["above_v"][k]
        end = -f["exterior_at_p1"][(k + 1) % n]
    if corner_contact:
        pin_b, b_x = touch, d_touch
    turn = Linkage(
        cw,
        obj.verts[pin_a],
        obj.verts[pin_b],
        obj.all_local[pin_a],
        (b_x, fw),
        obj.lth,
        end,
        obj.w,
        th_l,
        th_r,
    )
    if turn.solve(left_drives, th_l if left_drives else th_r) is not None:
        return None
    turn.p0 = turn.progress
    return turn


def repin(obj: HeldObject, turn: Linkage, left_drives: bool, angle: float) -> Linkage:
    """The physical contact in a turn: when another corner reaches the right pad, it
    becomes the pinned one (the first pin lifts off); ``turn`` itself otherwise."""
    w, fw = obj.w, obj.fw
    c, s = math.cos(turn.theta), math.sin(turn.theta)
    cr, sr = math.cos(turn.th_r), math.sin(turn.th_r)
    deepest, worst, along = -1, -1e-9, 0.0
    for i, (vx, vy) in enumerate(obj.verts):
        px, py = turn.x + c * vx - s * vy - w, turn.y + s * vx + c * vy
        gap = -px * sr + py * cr - fw
        if gap < worst:
            deepest, worst, along = i, gap, px * cr + py * sr
    if deepest < 0:
        return turn
    new = Linkage(
        turn.cw,
        turn.body_a,
        obj.verts[deepest],
        turn.a_local,
        (along, fw),
        turn.rel0,
        turn.end,
        w,
        turn.th_l,
        turn.th_r,
    )
    if new.solve(left_drives, angle) is not None:
        return turn
    new.p0, new.th_start = turn.p0, turn.th_start
    if turn.pins is not None:
        new.pins = (turn.pins[0], deepest)
    return new


def pin_from_right(
    obj: HeldObject, touch: int, d_touch: float, th_l, th_r, left_drives: bool, angle: float
) -> Linkage | str | None:
    """The linkage of {high, high} entered with the object flat on the RIGHT finger.

    Both pads grip, so the object stays pinned where it touches: at the corner
    ``touch`` on the left pad (``d_touch`` m along it) and on its face on the right
    pad, about whichever corner of that face the motion tips it (the face's other
    corner lifts off the pad; a corner that would sink into the pad rules that pivot
    out). Placed at the fingers' present angles ``th_l``, ``th_r``, then with the
    driving finger at ``angle``; ``progress`` counts the object's turn from here.

    Returns the placed linkage; ``"apart"`` when the fingers are too far apart for
    the object; None when it jams both ways (the driver is blocked).
    """
    n, w, fw = obj.n, obj.w, obj.fw
    v = obj.v_index[obj.face]
    theta0 = obj.pose(th_l, th_r)[2]
    apart = False
    for pin_b in (v, (v + 1) % n):
        other = (v + 1) % n if pin_b == v else v
        turn = Linkage(
            True,
            obj.verts[touch],
            obj.verts[pin_b],
            (d_touch, -fw),
            obj.all_local[pin_b],
            theta0 - th_l,
            math.pi,
            w,
            th_l,
            th_r,
        )
        if turn.solve(left_drives, th_l if left_drives else th_r) is not None:
            continue
        turn.p0 = turn.progress
        turn.pins = (touch, pin_b)
        out = turn.solve(left_drives, angle)
        if out == "apart":
            apart = True
            continue
        if out is not None or _right_gap(obj, turn, other) < -1e-9:
            continue  # jams this way, or the face's other corner would sink into the pad
        return turn
    return "apart" if apart else None


def _right_gap(obj: HeldObject, turn: Linkage, i: int) -> float:
    """How far corner ``i`` lies outside the right pad, m."""
    c, s = math.cos(turn.theta), math.sin(turn.theta)
    vx, vy = obj.verts[i]
    px, py = turn.x + c * vx - s * vy - obj.w, turn.y + s * vx + c * vy
    return -px * math.sin(turn.th_r) + py * math.cos(turn.th_r) - obj.fw


def left_pad_gaps(obj: HeldObject, pose, th_l: float, pin: int) -> list[tuple[int, float]]:
    """The corners beside ``pin`` (the one pinned on the left pad) and how far each
    lies outside the left pad, m (negative inside it, as the lab's contact model may
    leave a corner), for the object at ``pose`` = ``(x, y, theta)`` in the hand frame."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    cl, sl = math.cos(th_l), math.sin(th_l)
    out = []
    for i in ((pin - 1) % obj.n, (pin + 1) % obj.n):
        vx, vy = obj.verts[i]
        px, py = x + c * vx - s * vy, y + s * vx + c * vy
        out.append((i, px * sl - py * cl - obj.fw))
    return out
