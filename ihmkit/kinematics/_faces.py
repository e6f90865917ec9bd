"""Per-face contact geometry of a polygon held by a VF hand (arrays over faces).

For face ``k`` (edge from vertex ``k`` to ``k + 1``, counter-clockwise) lying flat
on the **left** finger, the face's lower corner ``P0 = v[k+1]`` is the left contact
(``d_L`` is measured to it) and its upper corner is ``P1 = v[k]``. The right contact
is the vertex ``V`` farthest from the face (the lowest one on a tie), and ``d_R`` is
measured to it. When the object is instead flat on the **right** finger, the face
through ``V`` going up the right finger (edge ``V -> v[j+1]``) lies on the right pad
and ``P0`` touches the left pad. This keeps the same two contact corners in both
sliding modes. For a square of side ``s`` it is the lab's model, whose closure is
``d_L u_L + (f_w + s) n_L == (w_p, 0) + d_R u_R + f_w m_R`` flat on the left
(:mod:`ihmkit.kinematics._closure`); here it is generalised to any convex polygon.

Two consequences of that model, kept on purpose because the lab's planner and
servoing were built on it (figures in :mod:`ihmkit.kinematics`):

* where the fingers close towards their tips (``theta_R > theta_L`` flat on the
  left), the object's upper far corner lies a few millimetres inside the other pad;
  :attr:`ihmkit.kinematics.VFHand.max_penetration` rejects such states if asked;
* the same ``(d_L, d_R, face)`` gives two slightly different poses flat on the left
  and flat on the right, so a friction switch moves the modelled object by up to a
  few millimetres (the closed loop absorbs it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ihmkit.kinematics._polygon import Polygon

__all__ = ["FaceTable", "face_table"]


@dataclass(frozen=True, slots=True, eq=False)
class FaceTable:
    """Contact geometry of every face, each field an array of shape (n_faces,).

    Left-face frame: origin ``P0``, ``t`` up the face, ``n`` into the object.
    Right-face frame: origin ``V``, ``t`` up the right face, ``n`` into the object.
    """

    length: np.ndarray  # |P1 - P0|, m
    t_v: np.ndarray  # V in the left-face frame
    n_v: np.ndarray
    v_index: np.ndarray  # index j of V
    b_left: np.ndarray  # centroid in the left-face frame (Eq. 1's b, a)
    a_left: np.ndarray
    alpha: np.ndarray  # object orientation relative to the left finger, rad
    t_p: np.ndarray  # P0 in the right-face frame
    n_p: np.ndarray
    b_right: np.ndarray  # centroid in the right-face frame
    a_right: np.ndarray
    right_angle: np.ndarray  # body angle of the right face's up direction, rad
    below_v: np.ndarray  # |V - v[j-1]|: how far d_R drops in a clockwise turn
    above_v: np.ndarray  # |v[j+1] - V|: how far d_R rises in a counter-clockwise turn
    cw_consistent: np.ndarray  # bool: after a cw turn, v[j-1] is the new right contact
    exterior_at_p1: np.ndarray  # exterior angle at P1 (the cw turn's rotation), rad
    t_all: np.ndarray  # every vertex in the left-face frame, shape (n_faces, n_vertices)
    n_all: np.ndarray
    t_all_right: np.ndarray  # every vertex in the right-face frame
    n_all_right: np.ndarray


def _frame(origin, direction, inward_sign):
    ex = direction / np.linalg.norm(direction)
    ey = inward_sign * np.array([-ex[1], ex[0]])
    return origin, ex, ey


def face_table(polygon: Polygon) -> FaceTable:
    """Compute the :class:`FaceTable` of ``polygon`` (once per hand-object pair)."""
    v = polygon.vertices
    n = polygon.n_faces
    scale = polygon.diameter
    rows = []
    for k in range(n):
        p0, p1 = v[(k + 1) % n], v[k]
        # Left face: interior lies to the right of P0 -> P1 (counter-clockwise winding).
        o, ex, ey = _frame(p0, p1 - p0, -1.0)
        rel = v - o
        t, nn = rel @ ex, rel @ ey
        far = nn.max()
        ties = np.flatnonzero(nn >= far - 1e-9 * scale)
        j = int(ties[np.argmin(t[ties])])
        c = -o
        # Right face through V going up the right finger: V -> v[j+1], interior to its left.
        ro, rx, ry = _frame(v[j], v[(j + 1) % n] - v[j], 1.0)
        p_rel, c_rel = p0 - ro, -ro
        v_rel = v - ro
        rows.append(
            dict(
                length=float(np.linalg.norm(p1 - p0)),
                t_v=float(t[j]),
                n_v=float(nn[j]),
                v_index=j,
                b_left=float(c @ ex),
                a_left=float(c @ ey),
                alpha=-math.atan2(ex[1], ex[0]),
                t_p=float(p_rel @ rx),
                n_p=float(p_rel @ ry),
                b_right=float(c_rel @ rx),
                a_right=float(c_rel @ ry),
                right_angle=math.atan2(rx[1], rx[0]),
                below_v=float(np.linalg.norm(v[j] - v[(j - 1) % n])),
                above_v=float(np.linalg.norm(v[(j + 1) % n] - v[j])),
                t_all=t,
                n_all=nn,
                t_all_right=v_rel @ rx,
                n_all_right=v_rel @ ry,
            )
        )
    cols = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    vj = cols["v_index"].astype(int)
    cols["v_index"] = vj
    # Clockwise turn from face k lands on face k-1 with V's lower neighbour as contact.
    cols["cw_consistent"] = np.array([vj[(k - 1) % n] == (vj[k] - 1) % n for k in range(n)])
    alpha = cols["alpha"]
    cols["exterior_at_p1"] = np.array(
        [(alpha[(k - 1) % n] - alpha[k]) % (2.0 * math.pi) for k in range(n)]
    )
    for arr in cols.values():
        arr.setflags(write=False)
    return FaceTable(**cols)
