"""The PMP gains of the simulated T42 mapped over its workspace (Eqs. 1-6 of the T42 paper).

The paper's PMP model takes ``K_x``, ``K_y``, ``K_theta_x`` and ``K_theta_y`` as constants;
on a real T42 they change with the hand's pose ("the values of K_x, K_y and K_theta
change depending on the hand and the object pose", Sec. III.A). :func:`t42_gain_map`
measures them on :class:`~ihmkit.sim.plants.T42Plant` by finite differences at a grid of
actuator offsets from the first pinch, walking there from the pinch along PMP2 then PMP1
(the plant is path dependent only through creep, which is off here), so that one can
see how far the PMP model is from the plant it drives. Ground truth: for checking the
plant, never for a controller.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.sim._plant import ActuatorState
from ihmkit.sim._t42_hand import t42_pinch_angle
from ihmkit.sim.plants import T42Geometry, T42Object, T42Plant, t42_object

__all__ = ["T42GainMap", "t42_gain_map"]


@dataclass(frozen=True, slots=True)
class T42GainMap:
    """Gains at the points of the map, one row per point (hand frame of ``Pose2D``).

    ``a``, ``b``: PMP1 and PMP2 offsets of the servos from the pinch angle, rad
    (``q_1 = q_0 + b + a``, ``q_2 = q_0 + b - a``). ``pose``: ``(x, y, theta)`` there, m,
    m, rad, shape (n, 3). ``k_x = dx/da``, ``k_y = dy/db`` (m/rad), ``k_theta_x =
    -dtheta/da`` (1), ``k_theta_y = -dtheta/db / p`` (1/m, NaN within 4 mm of the axis,
    where it is not observable), ``p`` the distance from the symmetry axis, m; the
    couplings the PMP model leaves out: ``dy_da`` and ``dx_db`` (m/rad).
    """

    a: np.ndarray
    b: np.ndarray
    pose: np.ndarray
    k_x: np.ndarray
    k_y: np.ndarray
    k_theta_x: np.ndarray
    k_theta_y: np.ndarray
    p: np.ndarray
    dy_da: np.ndarray
    dx_db: np.ndarray


def _go(plant: T42Plant, q1: float, q2: float) -> np.ndarray:
    plant.step(0.0, ActuatorState(0.0, {"left": q1, "right": q2}, {}, {}, {}))
    pose = plant.object_pose
    return np.array([pose.x, pose.y, pose.theta])


def t42_gain_map(
    obj: T42Object | str = "cylinder-3cm",
    *,
    geometry: T42Geometry | None = None,
    pmp1=None,
    pmp2=None,
    step: float = 0.01,
) -> T42GainMap:
    """Finite-difference PMP gains of the nominal T42 plant (no mismatch, creep or servo
    steps) over its workspace.

    Parameters
    ----------
    obj : T42Object or str
        The object pinched (at the hand's default squeeze, at 0.6 of the pads).
    geometry : T42Geometry, optional
    pmp1, pmp2 : array_like of float, optional
        The PMP1 and PMP2 offsets, rad (default -1.2 to 1.2 by 0.05, -0.4 to 0.6 by
        0.1). Along each PMP2 offset the map walks out from ``a = 0`` both ways and
        stops where the grasp is lost: the rows are the held points.
    step : float
        Finite-difference step, rad.

    Returns
    -------
    T42GainMap
    """
    obj = t42_object(obj)
    h = check_scalar("step", step, positive=True)
    geo = geometry if geometry is not None else T42Geometry()
    q0 = t42_pinch_angle(obj, geometry=geo)
    axis = 0.5 * geo.palm
    if pmp1 is None:
        pmp1 = np.round(np.arange(-24, 25) * 0.05, 12)
    if pmp2 is None:
        pmp2 = np.round(np.arange(-4, 7) * 0.1, 12)
    a_grid = np.asarray(pmp1, dtype=float)
    rows = []

    def fresh() -> T42Plant:
        plant = T42Plant(obj, geometry=geo, creep=0.0, servo_resolution=0.0, mismatch=0.0)
        _go(plant, q0, q0)
        return plant

    for b in np.asarray(pmp2, dtype=float):
        for half in (a_grid[a_grid >= 0.0], a_grid[a_grid < 0.0][::-1]):
            plant = fresh()
            try:
                for bb in np.linspace(0.0, b, 6)[1:]:
                    _go(plant, q0 + bb, q0 + bb)
            except GraspLostError:
                break
            for a in half:
                q1, q2 = q0 + b + a, q0 + b - a
                try:
                    c = _go(plant, q1, q2)
                    xa = _go(copy.deepcopy(plant), q1 + h, q2 - h)
                    xb = _go(copy.deepcopy(plant), q1 + h, q2 + h)
                except GraspLostError:
                    break
                da, db = (xa - c) / h, (xb - c) / h
                da[2] = math.remainder(da[2] * h, 2.0 * math.pi) / h
                db[2] = math.remainder(db[2] * h, 2.0 * math.pi) / h
                p = c[0] - axis
                kty = -db[2] / p if abs(p) >= 0.004 else math.nan
                rows.append((a, b, *c, da[0], db[1], -da[2], kty, p, da[1], db[0]))
    if not rows:
        raise ConfigurationError(f"{obj.name}: no point of the map holds the object")
    r = np.array(rows)
    return T42GainMap(r[:, 0], r[:, 1], r[:, 2:5], r[:, 5], r[:, 6], r[:, 7], r[:, 8],
                      r[:, 9], r[:, 10], r[:, 11])  # fmt: skip
