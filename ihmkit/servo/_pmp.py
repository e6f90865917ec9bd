"""Precision manipulation primitives of the T42 hand (Eqs. 1-6 and 12-14 of the T42 paper).

Two primitives span the object motions a two-actuator underactuated hand can make:

* PMP1 - actuators opposite ways by the same increment, ``qdot_1 = -qdot_2``: the object
  moves along x and turns, ``V_x = K_x qdot_1`` and ``V_theta = -K_theta_x qdot_1``
  (Eqs. 1-3);
* PMP2 - actuators the same way, ``qdot_1 = qdot_2``: the object moves along y and turns
  by an amount proportional to its signed distance ``p`` from the symmetry axis,
  ``V_y = K_y qdot_1`` and ``V_theta = -p K_theta_y qdot_1`` (Eqs. 4-6).

Any actuator increment splits into a PMP1 part ``a = (dq_1 - dq_2) / 2`` and a PMP2 part
``b = (dq_1 + dq_2) / 2``. The ``K``'s are signed scalars: the paper's are positive in
image axes (x right, y towards the palm, theta clockwise as the camera sees it); in the
hand frame of :class:`ihmkit.state.Pose2D` (y out of the palm, theta counter-clockwise)
``K_y``, ``K_theta_x`` and ``K_theta_y`` come out negative. :func:`estimate_pmp_gains`
measures them, signs included, from small probing motions.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_array, check_scalar
from ihmkit.errors import ConfigurationError

__all__ = [
    "Projection",
    "PMPGains",
    "jacobian_xy",
    "jacobian_xtheta",
    "jacobian_ytheta",
    "pmp_jacobian",
    "pmp_components",
    "estimate_pmp_gains",
]


class Projection(enum.Enum):
    """The three 2-D projections of the object motion the T42 can control (Sec. IV.A).

    The value names the hand-frame components ``(V_x, V_y, V_theta)`` it keeps.
    """

    XY = "xy"  # Eq. (12), case 1
    X_THETA = "x-theta"  # Eq. (13), case 2
    Y_THETA = "y-theta"  # Eq. (14), case 3

    @classmethod
    def _missing_(cls, value):
        # Enum re-raises a ValueError from here as is: a typed error naming the choices
        raise ConfigurationError(
            f"projection must be one of {[p.value for p in cls]} (or a Projection), got {value!r}"
        )

    @property
    def components(self) -> tuple[int, int]:
        """Indices into ``(x, y, theta)`` of the two controlled components."""
        return {"xy": (0, 1), "x-theta": (0, 2), "y-theta": (1, 2)}[self.value]


def _nonzero(name: str, value: float) -> float:
    value = check_scalar(name, value)
    if value == 0.0:
        raise ConfigurationError(f"{name} must be non-zero (it is inverted), got 0")
    return value


@dataclass(frozen=True, slots=True)
class PMPGains:
    """The scalars of Eqs. (1)-(6): object motion per unit actuator motion.

    Parameters
    ----------
    k_x : float
        ``K_x``, m/rad: x velocity per PMP1 actuator rate (Eq. 1).
    k_y : float
        ``K_y``, m/rad: y velocity per PMP2 actuator rate (Eq. 5).
    k_theta_x : float
        ``K_theta_x``, rad/rad: minus the rotation rate per PMP1 actuator rate (Eq. 3).
    k_theta_y : float
        ``K_theta_y``, 1/m: minus the rotation rate per PMP2 actuator rate and per metre of
        distance from the symmetry axis (Eq. 6).

    All are signed and non-zero.
    """

    k_x: float
    k_y: float
    k_theta_x: float
    k_theta_y: float

    def __post_init__(self) -> None:
        for name in ("k_x", "k_y", "k_theta_x", "k_theta_y"):
            object.__setattr__(self, name, _nonzero(f"PMPGains.{name}", getattr(self, name)))


def jacobian_xy(gains: PMPGains) -> np.ndarray:
    """``J_pri_{x,y}`` of Eq. (12) of the T42 paper, shape (2, 2).

    .. math:: \\dot q = \\begin{bmatrix} 1/K_x & 1/K_y \\\\ -1/K_x & 1/K_y \\end{bmatrix}
              \\begin{bmatrix} V_{ox} \\\\ V_{oy} \\end{bmatrix}

    Maps ``(V_x, V_y)``, m/s, to ``(qdot_1, qdot_2)``, rad/s.
    """
    return np.array(
        [[1.0 / gains.k_x, 1.0 / gains.k_y], [-1.0 / gains.k_x, 1.0 / gains.k_y]],
    )


def jacobian_xtheta(gains: PMPGains, p: float) -> np.ndarray:
    """``J_pri_{x,theta}`` of Eq. (13) of the T42 paper, shape (2, 2).

    .. math:: \\dot q = \\begin{bmatrix} 1/K_x & -1/(pK_{\\theta y}) \\\\
              -1/K_x & -1/(pK_{\\theta y}) \\end{bmatrix}
              \\begin{bmatrix} V_{ox} \\\\ V_{o\\theta} \\end{bmatrix}

    Parameters
    ----------
    gains : PMPGains
    p : float
        Signed distance of the object from the symmetry axis, m (positive on the +x
        side); non-zero, since the rotation of PMP2 vanishes on the axis. Callers keep
        ``|p|`` above a floor (see :func:`ihmkit.servo.pmp_velocity_command`).

    Maps ``(V_x, V_theta)``, m/s and rad/s, to ``(qdot_1, qdot_2)``, rad/s.
    """
    p = _nonzero("p", p)
    r = -1.0 / (p * gains.k_theta_y)
    return np.array([[1.0 / gains.k_x, r], [-1.0 / gains.k_x, r]])


def jacobian_ytheta(gains: PMPGains) -> np.ndarray:
    """``J_pri_{y,theta}`` of Eq. (14) of the T42 paper, shape (2, 2).

    .. math:: \\dot q = \\begin{bmatrix} 1/K_y & -1/K_{\\theta x} \\\\
              1/K_y & 1/K_{\\theta x} \\end{bmatrix}
              \\begin{bmatrix} V_{oy} \\\\ V_{o\\theta} \\end{bmatrix}

    Maps ``(V_y, V_theta)``, m/s and rad/s, to ``(qdot_1, qdot_2)``, rad/s.
    """
    return np.array(
        [[1.0 / gains.k_y, -1.0 / gains.k_theta_x], [1.0 / gains.k_y, 1.0 / gains.k_theta_x]],
    )


def pmp_jacobian(projection: Projection | str, gains: PMPGains, p: float = 0.0) -> np.ndarray:
    """The ``J_pri`` of Eq. (15) for ``projection``: Eq. (12), (13) or (14), shape (2, 2).

    ``p`` (m, signed distance from the symmetry axis) is used by ``X_THETA`` only.
    """
    projection = Projection(projection)
    if projection is Projection.XY:
        return jacobian_xy(gains)
    if projection is Projection.X_THETA:
        return jacobian_xtheta(gains, p)
    return jacobian_ytheta(gains)


def pmp_components(dq) -> np.ndarray:
    """Split actuator increments into their PMP1 and PMP2 parts.

    Parameters
    ----------
    dq : array_like, shape (2,) or (n, 2)
        ``(dq_1, dq_2)``, rad.

    Returns
    -------
    ndarray, shape (2,) or (n, 2)
        ``(a, b)`` with ``dq = a (1, -1) + b (1, 1)``: ``a`` is the PMP1 amount, ``b``
        the PMP2 amount, rad.
    """
    arr = check_array("dq", dq)
    if arr.shape[-1:] != (2,) or arr.ndim > 2:
        raise ConfigurationError(f"dq must have shape (2,) or (n, 2), got {arr.shape}")
    a = 0.5 * (arr[..., 0] - arr[..., 1])
    b = 0.5 * (arr[..., 0] + arr[..., 1])
    return np.stack([a, b], axis=-1)


def estimate_pmp_gains(dq, dpose, p, *, min_excitation: float = 1e-4) -> PMPGains:
    """Estimate the ``K``'s of Eqs. (1)-(6) from small probing motions of the hand.

    Each probe is an actuator increment ``dq`` and the object displacement ``dpose`` it
    caused (measured, e.g. by the camera, in the hand frame). With ``(a, b)`` the PMP1 and
    PMP2 parts of ``dq`` (:func:`pmp_components`) the model is::

        dx     =  K_x a                       (Eq. 1)
        dy     =  K_y b                       (Eq. 5)
        dtheta = -K_theta_x a - p K_theta_y b (Eqs. 3 and 6)

    fitted by least squares over the probes (``K_x`` and ``K_y`` each from their own
    primitive, the two rotation gains jointly).

    Parameters
    ----------
    dq : array_like, shape (n, 2)
        Actuator increments, rad.
    dpose : array_like, shape (n, 3)
        Object displacements ``(dx, dy, dtheta)``, m and rad.
    p : array_like, shape (n,)
        Signed distance of the object from the symmetry axis during each probe, m.
    min_excitation : float
        Smallest root-sum-square PMP amount (rad) that makes a gain observable; the PMP2
        rotation gain also needs ``sum (p b)^2`` above ``(min_excitation * 1 mm)^2``.

    Raises
    ------
    ConfigurationError
        Bad shapes, or probes that do not excite a primitive enough to observe its gain
        (e.g. PMP2 probes only on the symmetry axis), or a fitted gain of zero.
    """
    dq = check_array("dq", dq, (None, 2))
    dpose = check_array("dpose", dpose, (None, 3))
    p = check_array("p", p, (None,))
    n = dq.shape[0]
    if dpose.shape[0] != n or p.shape[0] != n:
        raise ConfigurationError(
            f"dq, dpose and p need one row per probe, got {n}, {dpose.shape[0]}, {p.shape[0]}"
        )
    floor = check_scalar("min_excitation", min_excitation, positive=True)
    ab = pmp_components(dq)
    a, b = ab[:, 0], ab[:, 1]
    pb = p * b
    if math.sqrt(float(a @ a)) < floor:
        raise ConfigurationError("the probes do not excite PMP1 (dq_1 - dq_2 too small)")
    if math.sqrt(float(b @ b)) < floor:
        raise ConfigurationError("the probes do not excite PMP2 (dq_1 + dq_2 too small)")
    if math.sqrt(float(pb @ pb)) < floor * 1e-3:
        raise ConfigurationError(
            "K_theta_y is unobservable: PMP2 probes were made on the symmetry axis (p ~ 0)"
        )
    k_x = float(a @ dpose[:, 0]) / float(a @ a)
    k_y = float(b @ dpose[:, 1]) / float(b @ b)
    design = np.column_stack([-a, -pb])
    (k_tx, k_ty), *_ = np.linalg.lstsq(design, dpose[:, 2], rcond=None)
    try:
        return PMPGains(k_x, k_y, float(k_tx), float(k_ty))
    except ConfigurationError as err:
        raise ConfigurationError(f"a fitted PMP gain is zero: {err}") from err
