"""The PMP visual-servoing law of the T42 paper (Eqs. 15-16 and 20) and its actuator limits."""

from __future__ import annotations

import math

import numpy as np

from ihmkit._validation import check_array, check_range, check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.servo._pmp import Projection, pmp_components

__all__ = ["pmp_velocity_command", "limit_squeeze", "saturate_rate"]


def pmp_velocity_command(
    error,
    image_to_hand,
    j_pri,
    projection: Projection | str,
    gain: float,
    *,
    correction=None,
    feedforward=None,
) -> np.ndarray:
    """Actuator rates of Eq. (16), or of Eq. (20) with a correction ``H``, shape (2,).

    .. math:: \\dot q = -\\lambda J_{pri} H J_{cam}^{hand} J_{int}^+ e

    Parameters
    ----------
    error : array_like, shape (3,)
        Feature error ``e = s - s*`` ``(u, v, alpha)``, px, px, rad.
    image_to_hand : array_like, shape (3, 3)
        ``J_cam^hand J_int^+`` (see :meth:`ihmkit.servo.PinholeCamera.image_to_hand`).
    j_pri : array_like, shape (2, 2)
        The projection's PMP Jacobian, Eq. (12), (13) or (14).
    projection : Projection or str
        Which two hand-frame components ``j_pri`` takes.
    gain : float
        ``lambda``, 1/s (> 0).
    correction : array_like, shape (2, 2), optional
        The adaptive ``H`` of Eq. (20), acting on the projection's two components; None
        is Eq. (16) (``H = I``).
    feedforward : array_like, shape (3,), optional
        Desired feature velocity ``sdot*`` (px/s, px/s, rad/s) added to ``-lambda e``
        for tracking a moving reference (``edot = -lambda e``); None for regulation.

    Returns
    -------
    ndarray, shape (2,)
        ``(qdot_1, qdot_2)``, rad/s.
    """
    e = check_array("error", error, (3,))
    m = check_array("image_to_hand", image_to_hand, (3, 3))
    j = check_array("j_pri", j_pri, (2, 2))
    lam = check_scalar("gain", gain, positive=True)
    idx = list(Projection(projection).components)
    sdot = -lam * e
    if feedforward is not None:
        sdot = sdot + check_array("feedforward", feedforward, (3,))
    v = (m @ sdot)[idx]
    if correction is not None:
        v = check_array("correction", correction, (2, 2)) @ v
    return j @ v


def limit_squeeze(q, qdot, dt: float, squeeze_range) -> np.ndarray:
    """Keep the grip's restoring force: bound ``q_1 + q_2`` over the next ``dt``.

    Sec. III.A of the T42 paper: PMP1 keeps the spring force that holds the object (it
    moves the actuators opposite ways), PMP2 raises it (``qdot_1 = qdot_2 > 0``) or
    lowers it (``< 0``), so the actuators need a position limit. In the convention of
    Eqs. (1)-(6), where PMP2 moves both actuators the same way, the coordinate PMP2
    changes and PMP1 keeps is ``q_1 + q_2`` (the paper's ``q_1 - q_2`` counts the second
    actuator the mirror way). The PMP2 part of ``qdot`` is cut so that
    ``q_1 + q_2 + (qdot_1 + qdot_2) dt`` stays in ``squeeze_range`` (or, when already
    outside it, only moves back towards it); the PMP1 part is kept.

    Parameters
    ----------
    q : array_like, shape (2,)
        Present commanded actuator positions, rad.
    qdot : array_like, shape (2,)
        Proposed rates, rad/s.
    dt : float
        Time until the next command, s.
    squeeze_range : tuple of float
        ``(lo, hi)`` bounds of ``q_1 + q_2``, rad.
    """
    q = check_array("q", q, (2,))
    qd = check_array("qdot", qdot, (2,))
    dt = check_scalar("dt", dt, positive=True)
    lo, hi = check_range("squeeze_range", *squeeze_range)
    a, b = pmp_components(qd)
    g = float(q[0] + q[1])
    g_next = g + 2.0 * b * dt
    if g_next > hi:
        g_next = max(hi, min(g, g_next)) if g > hi else hi
    elif g_next < lo:
        g_next = min(lo, max(g, g_next)) if g < lo else lo
    b = (g_next - g) / (2.0 * dt)
    return np.array([a + b, b - a])


def saturate_rate(qdot, max_rate: float) -> np.ndarray:
    """Scale ``qdot`` down (keeping its direction) so no actuator exceeds ``max_rate``, rad/s."""
    qd = check_array("qdot", qdot)
    limit = check_scalar("max_rate", max_rate, positive=True)
    if qd.ndim != 1:
        raise ConfigurationError(f"qdot must be a vector, got shape {qd.shape}")
    peak = float(np.max(np.abs(qd))) if qd.size else 0.0
    if peak > limit and math.isfinite(peak):
        return qd * (limit / peak)
    return qd
