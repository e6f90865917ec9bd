"""The sliding-mode law of Sec. IV of the gravity-pivoting paper, Eqs. (8)-(12).

Pure functions of plain floats (a control tick's hot path) and the frozen parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.smc._model import PivotModel, drift, input_gain

__all__ = [
    "SlidingModeParams",
    "sat",
    "sliding_surface",
    "sliding_mode_separation",
    "gripper_velocity",
    "boundary_layer_bound",
]


@dataclass(frozen=True, slots=True)
class SlidingModeParams:
    """Gains and limits of the sliding-mode law, SI units.

    Parameters
    ----------
    lam : float
        ``lambda`` of Eq. (8), the control bandwidth, 1/s.
    phi : float
        ``phi`` of Eq. (9), the boundary layer's width on ``s``, rad/s.
    k_s : float
        ``k_s`` of Eq. (9), the switching gain, rad/s^2 (Table II: 600).
    k_v : float
        ``k_v`` of Eq. (12), the gripper's velocity gain, 1/s (Table II: 4).
    d_min, d_max : float
        The window of finger separations, m (``d_max - d_min = 5.5 mm`` in the paper).
    max_rate : float or None
        Largest commanded separation rate, m/s (None: no limit beyond the window).
    hold_on_arrival : bool
        Once the estimated angle has reached the target (``theta_d(t_f)``), command
        ``d_min`` from then on (see :class:`~ihmkit.smc.SlidingModeController`).
    """

    d_min: float
    d_max: float
    lam: float = 3.0
    phi: float = 0.1
    k_s: float = 600.0
    k_v: float = 4.0
    max_rate: float | None = None
    hold_on_arrival: bool = True

    def __post_init__(self) -> None:
        for name in ("lam", "phi", "k_s", "k_v"):
            value = getattr(self, name)
            out = check_scalar(f"SlidingModeParams.{name}", value)
            if out <= 0.0:
                raise ConfigurationError(f"SlidingModeParams.{name} must be > 0, got {value!r}")
            object.__setattr__(self, name, out)
        _check_window(self)
        if self.max_rate is not None:
            rate = check_scalar("SlidingModeParams.max_rate", self.max_rate, positive=True)
            object.__setattr__(self, "max_rate", rate)


def _check_window(params) -> None:
    lo = check_scalar(f"{type(params).__name__}.d_min", params.d_min, nonnegative=True)
    hi = check_scalar(f"{type(params).__name__}.d_max", params.d_max, positive=True)
    if not lo < hi:
        raise ConfigurationError(
            f"{type(params).__name__}: need d_min < d_max, got d_min={lo!r} m >= d_max={hi!r} m"
        )
    object.__setattr__(params, "d_min", lo)
    object.__setattr__(params, "d_max", hi)


def sat(z: float) -> float:
    """The saturation of Eq. (10): ``z`` inside ``[-1, 1]``, ``sgn(z)`` outside."""
    return 1.0 if z > 1.0 else (-1.0 if z < -1.0 else z)


def sliding_surface(lam: float, error: float, error_rate: float) -> float:
    """``s = thetadot_tilde + lambda theta_tilde``, Eq. (8), rad/s."""
    return error_rate + lam * error


def sliding_mode_separation(
    model: PivotModel,
    params: SlidingModeParams,
    direction: float,
    theta: float,
    omega: float,
    theta_d: float,
    omega_d: float,
    alpha_d: float,
) -> tuple[float, float, bool]:
    """The separation command ``u_d`` of Eqs. (9)-(11), saturated to ``[d_min, d_max]``.

    .. math::
        \\hat u_d = -\\hat f + \\ddot\\theta_d - \\lambda\\dot{\\tilde\\theta}, \\qquad
        u_d = \\hat b^{-1}\\left(\\hat u_d - k_s\\,\\mathrm{sat}(s/\\phi)\\right)

    with ``f_hat``, ``b_hat`` from Eqs. (7a)-(7b) of ``model`` and
    ``sgn(thetadot) = direction``.

    Returns
    -------
    u_d : float
        Separation, m, inside the window.
    s : float
        The sliding variable of Eq. (8), rad/s.
    saturated : bool
        Whether the window clipped ``u_d``.
    """
    e = theta - theta_d
    e_rate = omega - omega_d
    s = e_rate + params.lam * e
    z = s / params.phi
    u_hat = -drift(model, theta, omega, direction) + alpha_d - params.lam * e_rate
    u = (u_hat - params.k_s * (1.0 if z > 1.0 else (-1.0 if z < -1.0 else z))) / input_gain(
        model, direction
    )
    if u < params.d_min:
        return params.d_min, s, True
    if u > params.d_max:
        return params.d_max, s, True
    return u, s, False


def gripper_velocity(k_v: float, separation: float, u_d: float) -> float:
    """``u_v = -k_v (d - u_d)``, Eq. (12): the gripper's velocity command, m/s."""
    return -k_v * (separation - u_d)


def boundary_layer_bound(params: SlidingModeParams) -> tuple[float, float]:
    """Tracking-error bounds once ``|s| <= phi`` holds: ``(phi / lambda, 2 phi)``.

    For ``s = thetadot_tilde + lambda theta_tilde`` (Eq. 8), ``theta_tilde`` is ``s``
    through the stable filter ``1 / (p + lambda)``; so when ``|s(t)| <= phi`` from
    ``t_0`` on, ``|theta_tilde(t)| <= phi / lambda + (|theta_tilde(t_0)| - phi / lambda)
    exp(-lambda (t - t_0))`` and ``|thetadot_tilde| <= 2 phi`` in the limit: the
    boundary-layer result of Slotine and Li, *Applied Nonlinear Control* (1991), Sec. 7.2
    (the paper's Ref. [16]), ``|x_tilde^(i)| <= (2 lambda)^i phi / lambda^(n-1)`` with
    ``n = 2``. Returns ``(angle bound rad, velocity bound rad/s)``.
    """
    return params.phi / params.lam, 2.0 * params.phi
