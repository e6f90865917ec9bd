"""A pinched tool turning under gravity: the plant of the gravity-pivoting experiments.

The paper's model (Eq. 5 of the gravity-pivoting paper, :mod:`ihmkit.smc`) is what the
controller assumes. This plant is what it meets, with what the paper names but could
not model (Sec. V), each a documented, defaulted parameter of :class:`PivotPlantParams`:

* **stiction above Coulomb** (``mu_static > mu_kinetic``) and the **Stribeck effect**
  (the kinetic coefficient falls from ``mu_static`` to ``mu_kinetic`` as the sliding speed
  grows past ``stribeck_velocity``); together they give **stick-slip**: the tool sticks
  until gravity exceeds the static torque, then jumps. ``friction="coulomb"`` gives the
  paper's Eq. (1) (Coulomb + viscous; at rest it holds up to ``mu_kinetic f_n``);
* the **deformation of semispherical rubber fingertips** (the paper's Fig. 3): Hertz
  contact, ``f_n = K max(0, d_c - d)^(3/2)``, soft near first contact and stiffer as
  they press, so that the force is never negative. ``deformation="linear"`` gives
  ``f_n = max(0, f0 - k d)``. ``K`` is set from what the paper's experiment 3 shows
  (Sec. V): the heaviest tool nearly slipped out at the 5.5 mm window's ``d_max``, and
  with ``d_max`` lowered by 0.5 mm it still broke free and turned. With stiction
  ``mu_static``, the separation at which tool 3 breaks free at 45 deg and the one at which
  it slips out are in the fixed ratio ``(2 grip_friction l cos 45 / mu_static)^(2/3)``
  = 2.1 of fingertip squeeze, whatever ``K``; for the two to lie more than 0.5 mm apart
  the slip-out squeeze must exceed 0.45 mm, so ``K <= 4.3e4 N/m^1.5``; ``K = 3.2e4``
  puts it at 0.55 mm (the experiments' ``d_max`` sits at 0.6 mm) and the breakaway at
  1.17 mm. For two hemispheres of radius ``R`` pressed together on a rigid tool,
  ``K = 0.47 E* sqrt(R)``: ``R = 10`` mm gives ``E* = 0.68`` MPa, a soft rubber or
  silicone. Over the 5.5 mm window the force then spans 0.5 to 15 N against Table II's
  linear 2.3 to 23.6 N: the model's ``k`` is stiffer than the fingertips' secant (an
  overestimate, as the paper says its model is) and its ``f0 / k`` coincides with
  first contact ``d_c``;
* a **tool that drops**: when the fingertips' tangential grip ``2 grip_friction f_n``
  cannot carry the tool's weight it slides out of the pinch; after ``slip_out`` m of
  that slide the plant raises :class:`~ihmkit.errors.GraspLostError` from its step,
  with the reason, and refuses to step again;
* **fingers that lag the gripper**: the fingertips follow the gripper's separation with
  a first-order lag ``finger_lag`` (s) and a speed limit ``finger_max_rate`` (m/s) (the
  drive's compliance and its own velocity loop); the encoder, not the plant, is what the
  controller reads;
* camera **noise and latency** at **30 fps** belong to the camera, not to the physics:
  :func:`ihmkit.sim.pivot_hand` builds the hand with a
  :class:`~ihmkit.sim.LatentPoseSource` (seeded noise, a latency, 30 fps frames).

Integration: a fixed step ``step`` (0.2 ms by default), semi-implicit Euler with the
viscous term implicit, and the friction's discontinuity handled as a stick/slip switch
(Karnopp's idea): at rest the tool stays stuck while ``|tau_g| <= mu_static f_n``;
sliding, the friction's sign is held for the step, and a step whose velocity would
change sign ends the slide at zero velocity (the stop located inside the step, the angle
advanced by the triangle up to it) and sticks. Explicit Euler on ``sgn(thetadot)`` would
instead chatter about zero velocity with an amplitude set by the step. 0.2 ms resolves
the fastest dynamics here: the Stribeck drop crossed at a few hundred rad/s^2 and the
finger lag. Halving it changes an open-loop stick-slip motion by less than 0.2 deg, and a
closed-loop episode's RMS and maximum tracking errors by less than 0.25 and 0.5 deg (see
the tests; measured: at most 0.11 and 0.33 deg over the three tools and two seeds); the
final error, set by where the last stick-slip jump ends, moved by up to 0.32 deg, about
its spread over the camera noise's seeds (0.1-0.2 deg std): a sensitive quantity, not a
numerical artefact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.sim._plant import ActuatorState
from ihmkit.smc import TABLE_I
from ihmkit.state import Pose2D

__all__ = ["PivotPlantParams", "PivotPlant", "paper_tool"]

GRAVITY = 9.81
ADDED_MASS = 15.67e-3  # kg, each mass the paper adds to tool 1, at 0.15 m from the axis
ADDED_AT = 0.15
TOOL1_COM = 0.12  # m: Table II's l (the paper overestimates only I and m, Sec. V)


@dataclass(frozen=True, slots=True)
class PivotPlantParams:
    """The true tool, grasp and fingers (SI units; see the module docstring).

    Parameters
    ----------
    inertia, mass, com_distance : float
        The tool: kg m^2, kg, m.
    mu_kinetic : float
        Coulomb coefficient of the torsional friction, m (N m per N).
    mu_static : float
        Static coefficient, m (>= ``mu_kinetic``; the Stribeck curve starts here).
    stribeck_velocity : float
        Sliding speed at which the Stribeck curve has fallen by 1/e, rad/s.
    sigma : float
        Viscous coefficient, N m s/rad: Table II's 0.2 by default (the paper calls only
        its ``I`` and ``m`` overestimated); rubber's friction grows with the sliding
        speed at low speeds (Grosch 1963, viscoelastic loss), which a viscous term
        stands for.
    deformation : {"hertz", "linear"}
        The fingertips' force law (see the module docstring).
    contact_separation : float
        ``d_c``, separation at first contact, m (Table II's ``f0 / k`` by default).
    hertz_stiffness : float
        ``K`` of the Hertz law, N/m^1.5.
    f0, stiffness : float
        The linear law's ``f_n = max(0, f0 - k d)``: N and N/m.
    grip_friction : float
        Tangential friction coefficient of each fingertip (holds the tool's weight).
    slip_out : float
        Translational slide, m, after which the tool has left the pinch.
    finger_lag : float
        Time constant of the fingertips behind the gripper's separation, s.
    finger_max_rate : float
        Their speed limit, m/s.
    friction : {"stribeck", "coulomb"}
        The friction model (``"coulomb"``: Eq. (1) of the paper, no stiction bump).
    step : float
        The fixed integration step, s.
    """

    inertia: float
    mass: float
    com_distance: float
    mu_kinetic: float = 0.05
    mu_static: float = 0.06
    stribeck_velocity: float = 0.05
    sigma: float = 0.2
    deformation: str = "hertz"
    contact_separation: float = 175.0 / 3871.0
    hertz_stiffness: float = 3.2e4
    f0: float = 175.0
    stiffness: float = 3871.0
    grip_friction: float = 1.0
    slip_out: float = 0.003
    finger_lag: float = 0.02
    finger_max_rate: float = 0.02
    friction: str = "stribeck"
    step: float = 2e-4

    def __post_init__(self) -> None:
        positive = (
            "inertia", "mass", "com_distance", "mu_kinetic", "mu_static", "stribeck_velocity",
            "contact_separation", "hertz_stiffness", "f0", "stiffness", "grip_friction",
            "slip_out", "finger_lag", "finger_max_rate", "step",
        )  # fmt: skip
        for name in positive:
            value = check_scalar(f"PivotPlantParams.{name}", getattr(self, name), positive=True)
            object.__setattr__(self, name, value)
        sigma = check_scalar("PivotPlantParams.sigma", self.sigma, nonnegative=True)
        object.__setattr__(self, "sigma", sigma)
        if self.friction not in ("stribeck", "coulomb"):
            raise ConfigurationError(
                f"friction must be 'stribeck' or 'coulomb', got {self.friction!r}"
            )
        if self.deformation not in ("hertz", "linear"):
            raise ConfigurationError(
                f"deformation must be 'hertz' or 'linear', got {self.deformation!r}"
            )
        if self.mu_static < self.mu_kinetic:
            raise ConfigurationError(
                f"mu_static ({self.mu_static}) must be >= mu_kinetic ({self.mu_kinetic})"
            )

    def normal_force(self, separation: float) -> float:
        """The fingertips' normal force at ``separation``, N (never negative)."""
        if self.deformation == "linear":
            return max(0.0, self.f0 - self.stiffness * separation)
        depth = self.contact_separation - separation
        return self.hertz_stiffness * depth * math.sqrt(depth) if depth > 0.0 else 0.0

    def separation_for_force(self, force: float) -> float:
        """The separation at which the fingertips press with ``force`` > 0 N, m."""
        force = check_scalar("force", force, positive=True)
        if self.deformation == "linear":
            return (self.f0 - force) / self.stiffness
        return self.contact_separation - (force / self.hertz_stiffness) ** (2.0 / 3.0)

    def slip_out_separation(self) -> float:
        """Separation past which the grip cannot carry the tool's weight, m."""
        return self.separation_for_force(self.mass * GRAVITY / (2.0 * self.grip_friction))


def paper_tool(name: str, *, mass_scale: float = 1.0, **overrides) -> PivotPlantParams:
    """The plant of one of the paper's tools (Table I), optionally heavier.

    Tool 1's centre of mass is at Table II's ``l`` = 0.12 m: the paper says it
    overestimated the inertia and the mass, not ``l``; with Table I's ``I / m`` =
    0.0201 m^2 that is a uniform 26 cm rod held 1 cm from its end. Tools 2 and 3
    add one and two 15.67 g masses at 0.15 m (Sec. V), which moves it. ``mass_scale``
    scales mass and inertia together (a denser tool of the same shape). ``overrides``
    replace other parameters.
    """
    if name not in TABLE_I:
        raise ConfigurationError(f"unknown tool {name!r}; the paper's are {sorted(TABLE_I)}")
    scale = check_scalar("mass_scale", mass_scale, positive=True)
    inertia, mass = TABLE_I[name]
    added = {"tool1": 0, "tool2": 1, "tool3": 2}[name]
    m1 = TABLE_I["tool1"][1]
    com = (m1 * TOOL1_COM + added * ADDED_MASS * ADDED_AT) / (m1 + added * ADDED_MASS)
    return PivotPlantParams(inertia * scale, mass * scale, com, **overrides)


class PivotPlant:
    """A tool pinched by a parallel gripper, turning about the grasp axis under gravity.

    Implements :class:`~ihmkit.sim.Plant`: :meth:`step` reads the gripper's separation
    from :attr:`ActuatorState.separation` (a hand without a gripper is an error).

    Parameters
    ----------
    params : PivotPlantParams
        The tool, friction and fingers.
    theta0 : float
        Initial angle from the horizontal, rad (at rest).
    separation0 : float, optional
        Initial fingertip separation, m (default: the gripper's at the first step).

    Attributes
    ----------
    theta, omega : float
        True angle, rad, and velocity, rad/s.
    finger_separation : float
        Where the fingertips are, m.
    stuck : bool
        Whether the tool is at rest in stiction.
    dropped : str or None
        Why the tool left the grasp, once it has.
    """

    def __init__(
        self, params: PivotPlantParams, theta0: float, *, separation0: float | None = None
    ) -> None:
        if not isinstance(params, PivotPlantParams):
            raise ConfigurationError(f"params must be PivotPlantParams, got {params!r}")
        self.params = params
        self.theta = check_scalar("theta0", theta0)
        self.omega = 0.0
        self.stuck = True
        self.slide = 0.0  # m the tool has slid out of the pinch
        self._slide_rate = 0.0
        self.finger_separation = (
            None if separation0 is None else check_scalar("separation0", separation0)
        )
        self.dropped: str | None = None
        self.time = 0.0
        self._remainder = 0.0

    @property
    def object_pose(self) -> Pose2D:
        """The tool's centre of mass in the gripper frame (axis at the origin), m, rad."""
        l = self.params.com_distance  # noqa: E741 - the paper's symbol
        return Pose2D(l * math.cos(self.theta), l * math.sin(self.theta), self.theta)

    def normal_force(self) -> float:
        """The fingertips' normal force now, N (never negative)."""
        return self.params.normal_force(self.finger_separation)

    def step(self, dt: float, actuators: ActuatorState) -> None:
        if self.dropped is not None:
            raise GraspLostError(f"the tool has already dropped: {self.dropped}")
        target = actuators.separation
        if target is None:
            raise ConfigurationError("PivotPlant needs a hand with a gripper (no separation)")
        if self.finger_separation is None:
            self.finger_separation = float(target)
        self.time = actuators.time
        if dt <= 0.0:
            return None
        h = self.params.step
        n = int((dt + self._remainder) / h + 1e-9)
        self._remainder = dt + self._remainder - n * h
        for _ in range(n):
            self._advance(h, target)
        return None

    def _advance(self, h: float, target: float) -> None:
        p = self.params
        # fingertips: first-order lag behind the gripper, speed-limited
        move = (target - self.finger_separation) * (1.0 - math.exp(-h / p.finger_lag))
        limit = p.finger_max_rate * h
        self.finger_separation += limit if move > limit else (-limit if move < -limit else move)
        fn = p.normal_force(self.finger_separation)
        # translation: can the pinch carry the weight?
        spare = 2.0 * p.grip_friction * fn / p.mass - GRAVITY  # m/s^2 the grip has left
        if spare < 0.0 or self._slide_rate > 0.0:
            self._slide_rate = max(0.0, self._slide_rate - spare * h)
            self.slide += self._slide_rate * h
            if self.slide > p.slip_out:
                self.dropped = (
                    f"the tool slipped out of the pinch at d = {self.finger_separation * 1e3:.2f}"
                    f" mm: normal force {fn:.2f} N holds {2 * p.grip_friction * fn:.2f} N of "
                    f"its {p.mass * GRAVITY:.2f} N weight"
                )
                raise GraspLostError(self.dropped)
        # rotation: stick/slip with the friction's sign held over the step
        tau_g = -p.mass * GRAVITY * p.com_distance * math.cos(self.theta)
        mu_s = p.mu_static if p.friction == "stribeck" else p.mu_kinetic
        if self.stuck:
            if abs(tau_g) <= mu_s * fn:
                return
            self.stuck = False
            sgn = 1.0 if tau_g > 0.0 else -1.0
        else:
            sgn = 1.0 if self.omega > 0.0 else -1.0
        w = self.omega
        mu = p.mu_kinetic
        if p.friction == "stribeck":
            x = w / p.stribeck_velocity
            mu += (p.mu_static - p.mu_kinetic) * math.exp(-x * x)
        new = (w + h * (tau_g - sgn * mu * fn) / p.inertia) / (1.0 + h * p.sigma / p.inertia)
        if new * sgn <= 0.0:  # friction stopped it inside the step: stick at zero velocity
            frac = w / (w - new) if w != new else 0.0
            self.theta += 0.5 * w * frac * h
            self.omega = 0.0
            self.stuck = True
            return
        self.omega = new
        self.theta += new * h
