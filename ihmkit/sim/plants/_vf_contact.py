"""Contact geometry of a polygon between the two fingers of a VF hand, in plain floats.

The hot path of :class:`~ihmkit.sim.plants.VFPlant`: every function takes and returns
Python floats (no numpy small arrays), so that a plant step costs microseconds.

Frames (VF paper, Fig. 2; REFERENCE.md section 1): the left finger's frame has its
origin at the left joint ``O`` and is turned by ``theta_L``; the right finger's frame
has its origin at the right joint ``J = (w_p, 0)`` and is turned by ``theta_R``. In
both, ``x`` runs along the finger. The left pad's surface is the line ``y = -f_w`` of
the left frame (the left inward normal ``n_L = R(theta_L) (0, -1)``), the right pad's
the line ``y = +f_w`` of the right frame (``m_R = R(theta_R) (0, 1)``). A point of
the pad's surface at ``x = d`` is the contact at distance ``d`` along that finger.
"""

from __future__ import annotations

import math

__all__ = [
    "follower_angle",
    "holding_angle",
    "circle_meet",
]


def follower_angle(
    hold_left: bool, theta_hold: float, points, w: float, fw: float
) -> tuple[float, float, int] | None:
    """Angle at which the sliding finger's pad first touches a set of points.

    ``points`` are ``(x, y)`` in the holding finger's frame (the object's contact
    candidates, rigidly held by that finger at ``theta_hold``). The sliding finger
    closes on them from outside (the right finger turning counter-clockwise, the left
    clockwise) and stops at the first one that reaches its pad: for a point at
    distance ``rho`` and bearing ``gamma`` from the sliding finger's joint, the pad
    touches it at ``gamma -/+ asin(f_w / rho)``.

    Returns ``(theta, d, index)``: the sliding finger's angle, rad, the contact
    distance along it, m, and the index of the touching point; None when a point lies
    within ``f_w`` of the joint (no pad angle can touch it).
    """
    c, s = math.cos(theta_hold), math.sin(theta_hold)
    best = None
    for i, (px, py) in enumerate(points):
        if hold_left:
            qx, qy = c * px - s * py - w, s * px + c * py
        else:
            qx, qy = w + c * px - s * py, s * px + c * py
        rho2 = qx * qx + qy * qy
        if rho2 <= fw * fw:
            return None
        rho = math.sqrt(rho2)
        if hold_left:  # the right finger closes by turning counter-clockwise: first = min
            th = math.atan2(qy, qx) - math.asin(fw / rho)
            if best is None or th < best[0]:
                best = (th, i, rho2)
        else:  # the left finger closes clockwise: first = max
            th = math.atan2(qy, qx) + math.asin(fw / rho)
            if best is None or th > best[0]:
                best = (th, i, rho2)
    th, i, rho2 = best
    return th, math.sqrt(rho2 - fw * fw), i


def holding_angle(
    hold_left: bool, theta_slide: float, points, w: float, fw: float
) -> tuple[float, float, int] | None:
    """Angle of the holding finger (with the object) whose object first touches the
    sliding finger's pad held at ``theta_slide``.

    Each point (holding frame) turns with the holding finger on a circle about its
    joint; the circle meets the other pad's surface line where (contact distance
    ``s`` along the sliding finger)::

        s^2 -+ 2 s w_p cos(theta) + w_p^2 + f_w^2 - 2 w_p f_w sin(theta) - r^2 = 0

    The larger root is the first contact as the holding finger closes; of all the
    points, the first to touch wins (largest ``theta_L`` / smallest ``theta_R``).

    Returns ``(theta_hold, s, index)`` or None when no point can reach the pad (the
    pad has moved out of the object's reach: the grasp opens).
    """
    c, sn = math.cos(theta_slide), math.sin(theta_slide)
    best = None
    for i, (px, py) in enumerate(points):
        r2 = px * px + py * py
        const = w * w + fw * fw - 2.0 * w * fw * sn - r2
        if hold_left:  # right pad: J + s u_R + f_w m_R
            half = -w * c
        else:  # left pad: s u_L + f_w n_L
            half = w * c
        disc = half * half - const
        if disc < 0.0:
            continue
        s = half + math.sqrt(disc)
        if s <= 0.0:
            continue
        if hold_left:
            bx, by = w + s * c - fw * sn, s * sn + fw * c
            th = math.atan2(by, bx) - math.atan2(py, px)
            if best is None or th > best[0]:
                best = (th, s, i)
        else:
            bx, by = s * c + fw * sn, s * sn - fw * c
            th = math.atan2(by, bx - w) - math.atan2(py, px)
            if best is None or th < best[0]:
                best = (th, s, i)
    return best


def circle_meet(
    ax: float, ay: float, ra: float, bx: float, by: float, rb: float, near_x: float, near_y: float
) -> tuple[float, float] | str:
    """Where the circle of radius ``ra`` about ``a`` meets the one of ``rb`` about ``b``,
    the intersection nearer ``near``; or ``"apart"`` (the circles are too far apart to
    meet) or ``"inside"`` (one lies inside the other)."""
    dx, dy = bx - ax, by - ay
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    if d > ra + rb:
        return "apart"
    if d < abs(ra - rb) or d == 0.0:
        return "inside"
    a = (ra * ra - rb * rb + d2) / (2.0 * d)
    h = math.sqrt(max(0.0, ra * ra - a * a))
    mx, my = ax + a * dx / d, ay + a * dy / d
    ox, oy = -dy * h / d, dx * h / d
    p1x, p1y, p2x, p2y = mx + ox, my + oy, mx - ox, my - oy
    if (p1x - near_x) ** 2 + (p1y - near_y) ** 2 <= (p2x - near_x) ** 2 + (p2y - near_y) ** 2:
        return p1x, p1y
    return p2x, p2y
