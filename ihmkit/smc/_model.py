"""The pinched tool's model: Eqs. (1)-(7) of the gravity-pivoting paper.

A parallel gripper holds a tool in a pinch grasp that affords one rotation, the angle
``theta`` from the horizontal (rad). Gravity turns it; the friction at the grasp, set
by the finger separation ``d`` (m) through the fingertips' deformation, resists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError

__all__ = [
    "PivotModel",
    "TABLE_II",
    "TABLE_I",
    "normal_force",
    "pivot_acceleration",
    "drift",
    "input_gain",
]

GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True, slots=True)
class PivotModel:
    """Parameters of Eq. (5) of the gravity-pivoting paper, SI units.

    Parameters
    ----------
    inertia : float
        ``I``, moment of inertia about the grasp axis, kg m^2 (Table II: 30 kg cm^2).
    mass : float
        ``m``, kg.
    com_distance : float
        ``l``, distance from the grasp axis to the centre of mass, m.
    mu : float
        ``mu``, Coulomb coefficient of the torsional friction, N m per N of normal force
        (m), Eq. (1).
    sigma : float
        ``sigma``, viscous coefficient, N m s/rad, Eq. (1).
    f0 : float
        ``f0`` of the deformation model Eq. (3), N.
    stiffness : float
        ``k`` of Eq. (3), N/m.
    gravity : float
        ``g``, m/s^2.
    """

    inertia: float
    mass: float
    com_distance: float
    mu: float
    sigma: float
    f0: float
    stiffness: float
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        for name in ("inertia", "mass", "com_distance", "mu", "f0", "stiffness", "gravity"):
            value = check_scalar(f"PivotModel.{name}", getattr(self, name), positive=True)
            object.__setattr__(self, name, value)
        sigma = check_scalar("PivotModel.sigma", self.sigma, nonnegative=True)
        object.__setattr__(self, "sigma", sigma)

    @property
    def contact_separation(self) -> float:
        """Separation at which Eq. (3) gives zero normal force, ``f0 / k``, m."""
        return self.f0 / self.stiffness


TABLE_II = PivotModel(
    inertia=30e-4, mass=0.100, com_distance=0.12, mu=0.05, sigma=0.2, f0=175.0, stiffness=3871.0
)
"""The controller's model of Table II of the gravity-pivoting paper (overestimated I, m)."""

TABLE_I: dict[str, tuple[float, float]] = {
    "tool1": (10.64e-4, 52.83e-3),
    "tool2": (14.27e-4, 68.50e-3),
    "tool3": (17.90e-4, 84.17e-3),
}
"""The paper's three tools (Table I): name -> (inertia kg m^2, mass kg)."""


def _direction(direction: float) -> float:
    if direction not in (-1.0, 1.0, -1, 1):
        raise ConfigurationError(f"direction must be +1 or -1 (sgn of thetadot), got {direction!r}")
    return float(direction)


def normal_force(model: PivotModel, separation: float) -> float:
    """``f_n(d) = f0 - k d``, N: the linear deformation model, Eq. (3) of the paper.

    The model's value, which goes negative past :attr:`PivotModel.contact_separation`
    (a real grasp's force cannot: see :class:`ihmkit.sim.plants.PivotPlant`).
    """
    return model.f0 - model.stiffness * separation


def pivot_acceleration(model: PivotModel, theta: float, omega: float, separation: float) -> float:
    """Angular acceleration of Eq. (5) of the gravity-pivoting paper, rad/s^2.

    .. math:: I\\ddot\\theta = -mgl\\cos\\theta - \\mu\\,\\mathrm{sgn}(\\dot\\theta)(f_0 - kd)
              - \\sigma\\dot\\theta

    With ``sgn(0) = 0``: the model's Coulomb term vanishes at rest (it has no stiction).
    """
    sgn = (omega > 0.0) - (omega < 0.0)
    torque = (
        -model.mass * model.gravity * model.com_distance * math.cos(theta)
        - model.mu * sgn * normal_force(model, separation)
        - model.sigma * omega
    )
    return torque / model.inertia


def drift(model: PivotModel, theta: float, omega: float, direction: float) -> float:
    """``f(theta, thetadot)`` of Eq. (7a), rad/s^2, with ``sgn(thetadot) = direction``.

    The robot knows the sign of the motion from the tool's orientation to gravity, so
    Eqs. (7a)-(7b) are continuous in the state (Sec. IV of the paper).
    """
    sgn = _direction(direction)
    return (
        -model.mass * model.gravity * model.com_distance * math.cos(theta)
        - model.sigma * omega
        - model.mu * model.f0 * sgn
    ) / model.inertia


def input_gain(model: PivotModel, direction: float) -> float:
    """``b = mu sgn(thetadot) k / I`` of Eq. (7b), rad/s^2 per m of separation."""
    return model.mu * _direction(direction) * model.stiffness / model.inertia
