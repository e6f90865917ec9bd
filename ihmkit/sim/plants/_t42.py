"""A Yale OpenHand T42 pinching an object: quasi-static equilibrium of the closed chain.

Geometry (REFERENCE section 2, the T42's published dimensions): two fingers whose
proximal joints sit 35.56 mm apart on the palm (the left at the hand frame's origin, the
right at ``(w, 0)``), a 62.5 mm proximal link and a distal link reaching 48 mm past its
joint, pads about 4.5 mm thick. Each finger has one tendon, pulled by one servo,
running over both joints::

    r1 phi_1 + r2 phi_2 = rho * a            (taut tendon; a is the servo angle, rad)

and torsion springs in both joints that open the finger (rest angles ``phi_rest``). The
object closes the chain between the two pads:

* a cylinder rolls on the pads without slipping (its centre is ``R + pad`` off each pad
  line; the contact travels along a pad by ``R`` times the relative turn), so it turns as
  the fingers move;
* a prism (with its 0.5 cm rubber coat, Fig. 5) sits with a face on each pad, stuck, and
  rocks on it against the rubber (a bed of springs); once the rocking moment a face
  needs lifts the edge of the face off the pad (``N l / 6`` for a face of length ``l``
  pressed with ``N``), the prism rolls onto its corners: the flip of Fig. 9.

Each joint turns within the T42's range of 0-3 rad (REFERENCE section 2) and rests on
a hard stop at either end. Joint 0 is the finger's open posture, where its spring holds
it: straight at the distal joint, 0.35 rad outward of the palm's normal at the proximal
one (``T42Geometry.proximal_limits``, the spring's rest ``phi_rest``). A stop is a
one-sided contact: a joint driven onto it (as the releasing finger's proximal joint is
by the object when PMP1 pushes the object sideways) rests there and carries the load,
the finger then turns at its distal joint alone, and it leaves the stop once the stop
would have to pull (an active set over the equilibrium's conditions).

The object's pose is where the spring energy (plus the rubber's rocking energy) is least
under the tendon, contact and stop constraints: a constrained minimum found by solving
its first-order (KKT) conditions with :func:`scipy.optimize.root`, warm-started from the
last step. The contact forces are the constraint multipliers. The grasp is lost - and
:class:`~ihmkit.errors.GraspLostError` raised from :meth:`T42Plant.step` - when a
contact would leave its friction cone, a pad would stop pressing, a prism would flip,
a contact would leave the end of a pad, both joints of a finger would need their stops
(its tendon would go slack), or no equilibrium exists. Afterwards the object is gone:
later steps do nothing and its pose stays where it was lost (the camera stops seeing
it, see :class:`T42Camera`).

What the PMP model of the controller does not know, and this plant has: gains that vary
over the workspace (:func:`~ihmkit.sim.t42_gain_map`; medium cylinder: ``K_x`` about
38 mm/rad while both proximal joints are off their stops, within about 13 mm of the
axis, falling to 6-25 mm/rad once one rests on its stop, ``K_theta_y`` five times larger
there; REFERENCE section 2's physics model: ``K_x`` 19-50 mm/rad), the coupling of x,
y and rotation in both primitives (the object moves on an arc), the rolling of
cylinders and the rocking of prisms, the RX servos' 0.29 deg steps, camera noise and
latency (:class:`~ihmkit.sim.T42Camera`), and - seeded - fingers that differ from each
other (``mismatch``) and a slow creep of each contact along its pad when the tangential
load is high (``creep``), the slip the paper calls nonholonomic motion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.sim._plant import ActuatorState
from ihmkit.sim.plants._t42_objects import T42Geometry, T42Object, t42_object
from ihmkit.state import Pose2D, wrap_angle

__all__ = ["T42Plant"]

_HALF_PI = 0.5 * math.pi
_CREEP_RESOLVE = 1e-5  # m of accumulated creep that triggers a new solve (0.03 px)


class T42Plant:
    """The T42 hand-object chain at quasi-static equilibrium (see the module docstring).

    Parameters
    ----------
    obj : T42Object or str
        The object (a name of :data:`T42_OBJECTS`).
    geometry : T42Geometry, optional
        The hand.
    actuators : tuple of str
        Servo names of the left (``q_1``) and right (``q_2``) tendons.
    grasp_at : float
        Where along the pads the object is first pinched, as a fraction of the pad
        length from the distal joint.
    creep : float
        Contact creep rate along the pad, m per s per unit of the tangential-to-normal
        force ratio beyond half the friction coefficient, scaled by a seeded random
        factor per contact in ``[0.5, 1.5]`` (0: no creep).
    resolve : float
        Largest actuator change, rad, that does not trigger a new equilibrium solve.
    servo_resolution : float
        The servos settle on whole ticks of this size, rad (an RX servo: 300 deg over
        1024 ticks); 0 for exact positions.
    mismatch : float
        Relative spread of each finger's tendon moment arms and spring stiffnesses about
        the nominal geometry (hand-made fingers differ): every one of the eight is scaled
        by ``1 + mismatch * z`` with ``z`` seeded standard normal (clipped at 2). The hand
        is then not symmetric, so PMP2 also moves the object along x and turns it on the
        axis - coupling the PMP model does not have.
    seed : int, optional
        Seed of the creep factors and of the finger mismatch.
    """

    def __init__(
        self,
        obj: T42Object | str = "cylinder-3cm",
        *,
        geometry: T42Geometry | None = None,
        actuators: tuple[str, str] = ("left", "right"),
        grasp_at: float = 0.6,
        creep: float = 2e-4,
        resolve: float = 1e-3,
        servo_resolution: float = math.radians(300.0) / 1024.0,
        mismatch: float = 0.02,
        seed: int | None = None,
    ) -> None:
        self.obj = t42_object(obj)
        self.geometry = geometry if geometry is not None else T42Geometry()
        if len(actuators) != 2 or actuators[0] == actuators[1]:
            raise ConfigurationError(f"actuators must name two servos, got {actuators!r}")
        self.actuators = tuple(actuators)
        self.grasp_at = check_scalar("grasp_at", grasp_at, positive=True)
        if not self.grasp_at < 1.0:
            raise ConfigurationError(f"grasp_at must be in (0, 1), got {grasp_at}")
        self.creep = check_scalar("creep", creep, nonnegative=True)
        self.resolve = check_scalar("resolve", resolve, nonnegative=True)
        self.servo_resolution = check_scalar("servo_resolution", servo_resolution, nonnegative=True)
        face = min(self.obj.length, self.geometry.distal)
        self._rocking = self.obj.rubber_stiffness * face**3 / 12.0
        rng = np.random.default_rng(seed)
        self._creep_gain = tuple(float(v) for v in rng.uniform(0.5, 1.5, 2))
        self.mismatch = check_scalar("mismatch", mismatch, nonnegative=True)
        g = self.geometry
        nominal = np.array([g.r1, g.r2, g.k1, g.k2])
        self._nominal = (tuple(nominal), tuple(nominal))
        factors = 1.0 + self.mismatch * np.clip(rng.standard_normal((2, 4)), -2.0, 2.0)
        self._fingers = self._nominal  # the first pinch is found on the nominal hand
        self._built = (tuple(nominal * factors[0]), tuple(nominal * factors[1]))
        self._crept = 0.0
        self._pending_loss: str | None = None
        self._z: np.ndarray | None = None  # unknowns and multipliers of the last solve
        self._q: tuple[float, float] | None = None
        self._pose = Pose2D(0.5 * self.geometry.palm, 0.0, 0.0)
        self.lost: str | None = None
        """Why the grasp was lost (None while held)."""
        self.contact_forces: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        """``(N_left, T_left, N_right, T_right)`` of the last solve, N."""
        self.solves = 0
        self.joints: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        """``(phi_L1, phi_L2, phi_R1, phi_R2)`` of the last solve, rad."""

    # ---- Plant protocol ----------------------------------------------------------------
    @property
    def object_pose(self) -> Pose2D:
        return self._pose

    def step(self, dt: float, actuators: ActuatorState) -> Mapping[str, float] | None:
        """Settle the chain at the present servo angles; raise GraspLostError on a loss."""
        if self.lost is not None:
            return None
        try:
            q = (
                float(actuators.positions[self.actuators[0]]),
                float(actuators.positions[self.actuators[1]]),
            )
        except KeyError as err:
            raise ConfigurationError(
                f"T42Plant needs servos {self.actuators}, the hand has "
                f"{sorted(actuators.positions)}"
            ) from err
        if self.servo_resolution > 0.0:
            res = self.servo_resolution
            q = (round(q[0] / res) * res, round(q[1] / res) * res)
        if self._z is None:
            self._grasp(q)
            return None
        crept = dt > 0.0 and self.creep > 0.0 and self._creep_contacts(dt)
        moved = max(abs(q[0] - self._q[0]), abs(q[1] - self._q[1])) > self.resolve
        if not (crept or moved or self._pending_loss):
            return None
        self._settle(q)
        return None

    def lose(self, reason: str = "dropped by a fault script") -> None:
        """Lose the grasp (fault scripts): the next step raises GraspLostError."""
        if not isinstance(reason, str) or not reason:
            raise ConfigurationError(f"reason must be a non-empty str, got {reason!r}")
        self._pending_loss = reason

    # ---- kinematics ----------------------------------------------------------------------
    def _chain(self, q, v):
        """Centre of the object through each finger, the orientation residual and their
        derivatives. ``v = (phi_L1, phi_R1, u_L, u_R)`` where ``u`` is the object's turn
        (cylinder: ``u_L = theta``, ``u_R`` unused) or rocking angle (prism)."""
        g = self.geometry
        pL1, pR1, uL, uR = v
        (r1L, r2L, _, _), (r1R, r2R, _, _) = self._fingers
        pL2 = (g.rho * q[0] - r1L * pL1) / r2L
        pR2 = (g.rho * q[1] - r1R * pR1) / r2R
        cl = -1.0 + r1L / r2L  # d beta_L2 / d phi_L1
        cr = 1.0 - r1R / r2R  # d beta_R2 / d phi_R1
        bL1 = _HALF_PI - pL1
        bL2 = bL1 - pL2
        bR1 = _HALF_PI + pR1
        bR2 = bR1 + pR2
        cL1, sL1, cL2, sL2 = math.cos(bL1), math.sin(bL1), math.cos(bL2), math.sin(bL2)
        cR1, sR1, cR2, sR2 = math.cos(bR1), math.sin(bR1), math.cos(bR2), math.sin(bR2)
        L1, t = g.proximal, g.pad
        # left: e = (cL2, sL2), n = (sL2, -cL2); right: e = (cR2, sR2), n = (-sR2, cR2)
        jLx, jLy = L1 * cL1, L1 * sL1
        djLx, djLy = L1 * sL1, -L1 * cL1
        jRx, jRy = g.palm + L1 * cR1, L1 * sR1
        djRx, djRy = -L1 * sR1, L1 * cR1
        k = self._k
        if self.obj.shape == "cylinder":
            R = 0.5 * self.obj.width
            th = uL
            sL = R * (th - bL2) + k[0]
            sR = -R * (th - bR2) + k[1]
            d = R + t
            CLx = jLx + sL * cL2 + d * sL2
            CLy = jLy + sL * sL2 - d * cL2
            CRx = jRx + sR * cR2 - d * sR2
            CRy = jRy + sR * sR2 + d * cR2
            # d C_L / d phi_L1 = dJ_L + cl (t e_L - s_L n_L)
            aLx = djLx + cl * (t * cL2 - sL * sL2)
            aLy = djLy + cl * (t * sL2 + sL * cL2)
            # d C_R / d phi_R1 = dJ_R + cr (s_R n_R - t e_R)
            aRx = djRx + cr * (-sR * sR2 - t * cR2)
            aRy = djRy + cr * (sR * cR2 - t * sR2)
            h = (CLx - CRx, CLy - CRy)
            # columns: phi_L1, phi_R1, theta
            G = ((aLx, -aRx, R * (cL2 + cR2)), (aLy, -aRy, R * (sL2 + sR2)))
            theta = th
            pads = (sL, sR)
        else:
            a = 0.5 * self.obj.width
            sL, sR = k[0], k[1]
            mLa, mRa = bL2 + uL, bR2 + uR
            qLx, qLy = math.cos(mLa), math.sin(mLa)
            qRx, qRy = math.cos(mRa), math.sin(mRa)
            PLx = jLx + sL * cL2 + t * sL2
            PLy = jLy + sL * sL2 - t * cL2
            PRx = jRx + sR * cR2 - t * sR2
            PRy = jRy + sR * sR2 + t * cR2
            CLx, CLy = PLx + a * qLy, PLy - a * qLx  # m_L = (sin, -cos)(beta_L2 + u_L)
            CRx, CRy = PRx - a * qRy, PRy + a * qRx  # m_R = (-sin, cos)(beta_R2 + u_R)
            aLx = djLx + cl * (t * cL2 - sL * sL2) + a * cl * qLx
            aLy = djLy + cl * (t * sL2 + sL * cL2) + a * cl * qLy
            aRx = djRx + cr * (-sR * sR2 - t * cR2) - a * cr * qRx
            aRy = djRy + cr * (sR * cR2 - t * sR2) - a * cr * qRy
            h = (CLx - CRx, CLy - CRy, mLa - mRa - k[2])
            # columns: phi_L1, phi_R1, u_L, u_R
            G = (
                (aLx, -aRx, a * qLx, a * qRx),
                (aLy, -aRy, a * qLy, a * qRy),
                (cl, -cr, 1.0, -1.0),
            )
            theta = mLa + k[3]
            pads = (sL, sR)
        frame = (
            (cL2, sL2, sL2, -cL2),
            (cR2, sR2, -sR2, cR2),
        )
        return (CLx, CLy), h, G, theta, pads, (pL1, pL2, pR1, pR2), frame

    def _energy_gradient(self, q, v):
        g = self.geometry
        pL1, pR1, uL, uR = v
        (r1L, r2L, k1L, k2L), (r1R, r2R, k1R, k2R) = self._fingers
        pL2 = (g.rho * q[0] - r1L * pL1) / r2L
        pR2 = (g.rho * q[1] - r1R * pR1) / r2R
        r1, r2 = g.phi_rest
        lim1, lim2 = g.proximal_limits, g.distal_limits
        stop = self._stop_torque
        dL = k1L * (pL1 - r1) + stop(pL1, lim1) - (r1L / r2L) * (k2L * (pL2 - r2) + stop(pL2, lim2))
        dR = k1R * (pR1 - r1) + stop(pR1, lim1) - (r1R / r2R) * (k2R * (pR2 - r2) + stop(pR2, lim2))
        if self.obj.shape == "cylinder":
            return (dL, dR, 0.0)
        kr = self._rocking
        return (dL, dR, kr * uL, kr * uR)

    # ---- equilibrium ---------------------------------------------------------------------
    def _nvars(self) -> int:
        return 3 if self.obj.shape == "cylinder" else 4

    def _stop_torque(self, phi: float, limits: tuple[float, float]) -> float:
        """Torque of a joint's hard stops on it, N m (restoring, 0 between them)."""
        lo, hi = limits
        ks = self.geometry.stop_stiffness
        if phi < lo:
            return ks * (phi - lo)
        if phi > hi:
            return ks * (phi - hi)
        return 0.0

    def _residual(self, z, q):
        n = self._nvars()
        v = (z[0], z[1], z[2], z[3] if n == 4 else 0.0)
        _, h, G, *_ = self._chain(q, v)
        grad = self._energy_gradient(q, v)
        mu = z[n:]
        out = [grad[j] + sum(G[i][j] * mu[i] for i in range(len(h))) for j in range(n)]
        out.extend(h)
        return out

    def _solve(self, q, z0):
        from scipy.optimize import root

        sol = root(self._residual, z0, args=(q,), method="hybr", options={"xtol": 1e-11})
        self.solves += 1
        if not sol.success or max(abs(r) for r in self._residual(sol.x, q)) > 1e-8:
            return None
        return np.asarray(sol.x, dtype=float)

    def _grasp(self, q) -> None:
        """First pinch: the symmetric chain at the mean servo angle, contact at grasp_at."""
        from scipy.optimize import brentq

        g = self.geometry
        qm = 0.5 * (q[0] + q[1])
        s0 = self.grasp_at * g.distal
        half = 0.5 * self.obj.width + g.pad  # pad surface to the object's centre

        def centre_x(p1):  # left finger's object centre x with the contact at s0, theta=0
            p2 = (g.rho * qm - g.r1 * p1) / g.r2
            b1 = _HALF_PI - p1
            b2 = b1 - p2
            return g.proximal * math.cos(b1) + s0 * math.cos(b2) + half * math.sin(b2)

        lo, hi = g.proximal_limits
        grid = np.linspace(lo, hi, 61)  # the most open pinch: the first crossing from lo
        f = [centre_x(p) - 0.5 * g.palm for p in grid]
        cross = [i for i in range(60) if f[i] * f[i + 1] <= 0.0]
        try:
            if not cross:
                raise ValueError("no crossing")
            i = cross[0]
            p1 = brentq(lambda p: centre_x(p) - 0.5 * g.palm, grid[i], grid[i + 1])
        except ValueError as err:
            raise ConfigurationError(
                f"{self.obj.name}: no pinch at servo angle {qm:.3f} rad with the contact at "
                f"{self.grasp_at:.2f} of the pad (fingers cannot reach the object)"
            ) from err
        p2 = (g.rho * qm - g.r1 * p1) / g.r2
        b2 = _HALF_PI - p1 - p2
        if self.obj.shape == "cylinder":
            R = 0.5 * self.obj.width
            # s_L = R (theta - beta_L2) + k_L, s_R = -R (theta - beta_R2) + k_R; theta = 0,
            # s = s0 on both pads, beta_R2 = pi - beta_L2 (mirror)
            self._k = (s0 + R * b2, s0 - R * (math.pi - b2))
            z0 = [p1, p1, 0.0, 0.0, 0.0]
        else:
            mL, mR = b2, math.pi - b2  # beta_L2 and beta_R2 (mirror), no rocking
            self._k = (s0, s0, mL - mR, -mL)
            z0 = [p1, p1, 0.0, 0.0, 0.0, 0.0, 0.0]
        z0 = self._with_multipliers(np.array(z0), (qm, qm))
        z = self._solve((qm, qm), z0)
        if z is None:
            raise ConfigurationError(f"{self.obj.name}: the first pinch has no equilibrium")
        self._z = z
        self._q = (qm, qm)
        self._accept(z, (qm, qm), raise_on_loss=False)
        if self.lost is None and self._built != self._nominal:
            # the built hand settles from the nominal pinch, in small steps
            start = [np.array(f) for f in self._nominal]
            end = [np.array(f) for f in self._built]
            for frac in (0.25, 0.5, 0.75, 1.0):
                self._fingers = tuple(
                    tuple(a + frac * (b - a)) for a, b in zip(start, end, strict=True)
                )
                z = self._solve((qm, qm), self._z)
                if z is None:
                    self.lost = "no equilibrium on the built (mismatched) hand"
                    break
                self._accept(z, (qm, qm), raise_on_loss=False)
        if self.lost is not None:
            raise ConfigurationError(f"{self.obj.name}: the first pinch does not hold: {self.lost}")
        if q != (qm, qm):
            self._settle(q)

    def _with_multipliers(self, z, q):
        """``z`` with the multipliers that best balance the energy gradient there."""
        n = self._nvars()
        v = (z[0], z[1], z[2], z[3] if n == 4 else 0.0)
        _, h, G, *_ = self._chain(q, v)
        grad = np.array(self._energy_gradient(q, v))
        mu, *_ = np.linalg.lstsq(np.array(G).T, -grad, rcond=None)
        return np.concatenate([np.asarray(z[:n], dtype=float), mu])

    def _settle(self, q) -> None:
        z = self._solve(q, self._z)
        if z is None:
            # big jumps: walk there in smaller steps from the last equilibrium
            z = self._z
            q0 = self._q
            for f in (0.25, 0.5, 0.75, 1.0):
                qi = (q0[0] + f * (q[0] - q0[0]), q0[1] + f * (q[1] - q0[1]))
                z = self._solve(qi, z)
                if z is None:
                    self._fail("no equilibrium: the fingers cannot keep the object")
                    return
        self._accept(z, q, raise_on_loss=True)

    def _accept(self, z, q, *, raise_on_loss: bool) -> None:
        n = self._nvars()
        v = (z[0], z[1], z[2], z[3] if n == 4 else 0.0)
        (cx, cy), _, _, theta, pads, joints, frame = self._chain(q, v)
        mu = z[n:]
        fx, fy = float(mu[0]), float(mu[1])  # force of the left pad on the object
        (eLx, eLy, nLx, nLy), (eRx, eRy, nRx, nRy) = frame
        nL, tL = fx * nLx + fy * nLy, fx * eLx + fy * eLy
        nR, tR = -(fx * nRx + fy * nRy), -(fx * eRx + fy * eRy)
        self.contact_forces = (nL, tL, nR, tR)
        self.joints = joints
        self._z = z
        self._q = q
        self._pose = Pose2D(cx, cy, wrap_angle(theta))
        reason = self._loss_reason(z, pads, joints)
        if self._pending_loss:
            reason = self._pending_loss
        if reason is not None:
            if raise_on_loss:
                self._fail(reason)
            else:
                self.lost = reason

    def _loss_reason(self, z, pads, joints) -> str | None:
        g = self.geometry
        nL, tL, nR, tR = self.contact_forces
        if nL < g.min_squeeze or nR < g.min_squeeze:
            return f"a pad stopped pressing (normal forces {nL:.3f} / {nR:.3f} N)"
        if abs(tL) > g.friction * nL or abs(tR) > g.friction * nR:
            return (
                f"a contact left its friction cone (|T|/N = {abs(tL) / nL:.2f} / "
                f"{abs(tR) / nR:.2f}, friction {g.friction})"
            )
        for side, s in zip(("left", "right"), pads, strict=True):
            if not 0.0 <= s <= g.distal:
                return (
                    f"the {side} contact left the pad (at {s * 1e3:.1f} mm of {g.distal * 1e3:.0f})"
                )
        lo1, hi1 = g.proximal_limits
        lo2, hi2 = g.distal_limits
        for name, phi, lo, hi in (
            ("left proximal", joints[0], lo1, hi1),
            ("left distal", joints[1], lo2, hi2),
            ("right proximal", joints[2], lo1, hi1),
            ("right distal", joints[3], lo2, hi2),
        ):
            past = max(lo - phi, phi - hi)
            if past > g.stop_give:  # pressed into its stop beyond what the stop gives
                return (
                    f"the {name} joint was forced {past:.3f} rad past its stop ({phi:.2f} rad, "
                    f"range [{lo}, {hi}]): the finger jams against the object"
                )
        if self.obj.shape == "prism":
            hold = min(self.obj.length, g.distal) / 6.0
            kr = self._rocking
            for side, u, n in (("left", z[2], nL), ("right", z[3], nR)):
                if kr * abs(u) > n * hold:
                    return (
                        f"the prism flipped onto its corners at the {side} pad (rocking "
                        f"{math.degrees(u):.1f} deg needs {kr * abs(u):.4f} N m, the face "
                        f"holds {n * hold:.4f})"
                    )
        return None

    def _fail(self, reason: str) -> None:
        self.lost = reason
        raise GraspLostError(f"T42 grasp of the {self.obj.name} lost: {reason}")

    def _creep_contacts(self, dt: float) -> bool:
        """Seeded creep of each contact along its pad under high tangential load."""
        g = self.geometry
        nL, tL, nR, tR = self.contact_forces
        k = list(self._k)
        changed = False
        for i, (n, t) in enumerate(((nL, tL), (nR, tR))):
            if n <= 0.0:
                continue
            excess = abs(t) / n - 0.5 * g.friction
            if excess > 0.0:
                k[i] += math.copysign(self.creep * self._creep_gain[i] * excess * dt, t)
                changed = True
        if not changed:
            return False
        self._crept += sum(abs(a - b) for a, b in zip(k, self._k, strict=True))
        self._k = tuple(k)
        if self._crept < _CREEP_RESOLVE:
            return False
        self._crept = 0.0
        return True
