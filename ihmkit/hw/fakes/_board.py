"""Fake boards: the friction surfaces and the parallel gripper."""

from __future__ import annotations

from collections.abc import Mapping

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, SafetyLimitError
from ihmkit.hw.fakes._base import _Clocked
from ihmkit.hw.fakes._faults import FaultInjector
from ihmkit.hw.interfaces import Clock
from ihmkit.state import Finger, Friction

__all__ = ["FakeFrictionBoard", "FakeGripper"]


class FakeFrictionBoard(_Clocked):
    """An in-memory :class:`~ihmkit.hw.interfaces.FrictionBoard`.

    :meth:`set_friction` blocks for ``switch_delay`` through the injected ``sleep``
    (in simulation, :meth:`ihmkit.sim.SimClock.sleep`, so the world moves meanwhile)
    and returns once the surface has switched, as the real board confirms it.

    Parameters
    ----------
    sleep : callable
        Sleep used while a surface moves (``time.sleep`` or a simulated clock's).
    switch_delay : float
        Time a surface takes to switch, s (about 0.5 s on the lab's hand).
    initial : mapping of Finger to Friction, optional
        Starting surfaces; both high by default.
    """

    def __init__(
        self,
        sleep,
        *,
        switch_delay: float = 0.5,
        initial: Mapping[Finger, Friction] | None = None,
    ) -> None:
        super().__init__(None)
        self.sleep = sleep
        self.switch_delay = check_scalar("switch_delay", switch_delay, nonnegative=True)
        self._state = {Finger.LEFT: Friction.HIGH, Finger.RIGHT: Friction.HIGH}
        for finger, friction in (initial or {}).items():
            self._state[Finger(finger)] = Friction(friction)
        self.faults = FaultInjector("FakeFrictionBoard")
        self.switches = 0

    def set_friction(self, finger: Finger, friction: Friction) -> None:
        """Move one surface; blocks ``switch_delay`` and returns once it is confirmed."""
        try:
            finger, friction = Finger(finger), Friction(friction)
        except ValueError as err:
            raise ConfigurationError(f"bad finger/friction {finger!r}/{friction!r}") from err
        self.faults.check("set_friction", "write", (finger.value,))
        if self._state[finger] is not friction:
            if self.switch_delay > 0.0:
                self.sleep(self.switch_delay)
            self.faults.check("set_friction confirm", "read", (finger.value,))
            self._state[finger] = friction
            self.switches += 1

    def read_friction(self) -> dict[Finger, Friction]:
        """Both surfaces as the board reports them."""
        self.faults.check("read_friction", "read", ("left", "right"))
        return dict(self._state)

    def true_friction(self) -> dict[Finger, Friction]:
        """Ground truth, bypassing faults (for plants and tests)."""
        return dict(self._state)

    def _advance(self, dt: float) -> None:
        pass


class FakeGripper(_Clocked):
    """An in-memory :class:`~ihmkit.hw.interfaces.GripperBoard`: rate-limited separation.

    Parameters
    ----------
    separation : float
        Initial finger separation, m.
    limits : tuple of float
        ``(min, max)`` separation, m; commands outside raise :class:`SafetyLimitError`.
    max_rate : float
        Largest separation rate, m/s.
    clock : callable, optional
        Lazy time keeping (see :mod:`ihmkit.hw.fakes`).
    """

    def __init__(
        self,
        separation: float = 0.05,
        *,
        limits: tuple[float, float] = (0.0, 0.1),
        max_rate: float = 0.02,
        clock: Clock | None = None,
    ) -> None:
        super().__init__(clock)
        lo, hi = (check_scalar("limits[0]", limits[0]), check_scalar("limits[1]", limits[1]))
        if not lo < hi:
            raise ConfigurationError(f"limits must satisfy min < max, got {limits!r}")
        self.limits = (lo, hi)
        self.max_rate = check_scalar("max_rate", max_rate, positive=True)
        sep = check_scalar("separation", separation)
        if not lo <= sep <= hi:
            raise ConfigurationError(f"separation {sep} outside limits {self.limits}")
        self._sep = self._goal = sep
        self._rate = 0.0
        self.faults = FaultInjector("FakeGripper")

    def command_separation(self, separation: float) -> None:
        """Goal separation, m, within the limits."""
        sep = check_scalar("separation", separation)
        lo, hi = self.limits
        if not lo <= sep <= hi:
            raise SafetyLimitError(f"separation {sep} m outside [{lo}, {hi}] m")
        self.faults.check("command_separation", "write")
        self._sync()
        self._goal = sep

    def read_separation(self) -> tuple[float, float]:
        """``(separation, separation_rate)``, m and m/s."""
        self.faults.check("read_separation", "read")
        self._sync()
        return self._sep, self._rate

    def _advance(self, dt: float) -> None:
        move = max(-self.max_rate * dt, min(self.max_rate * dt, self._goal - self._sep))
        self._sep += move
        self._rate = move / dt

    @property
    def true_separation(self) -> float:
        """Ground truth, m, bypassing faults."""
        return self._sep
