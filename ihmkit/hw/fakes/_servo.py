"""Fake servos: a motor's configuration and first-order dynamics, and the servo bus."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, SafetyLimitError, ServoHardwareError
from ihmkit.hw.fakes._base import _Clocked
from ihmkit.hw.fakes._faults import FaultInjector
from ihmkit.hw.interfaces import Clock, OperatingMode

__all__ = ["FakeMotor", "FakeServoBus"]

_POSITION_MODES = (
    OperatingMode.POSITION,
    OperatingMode.EXTENDED_POSITION,
    OperatingMode.CURRENT_BASED_POSITION,
)
_UNGUARDED_MODES = (OperatingMode.VELOCITY, OperatingMode.CURRENT, OperatingMode.PWM)
_CURRENT_SPAN = 0.1  # rad of position error at which a position loop saturates its current


@dataclass(frozen=True, slots=True)
class FakeMotor:
    """Configuration of one fake servo.

    Parameters
    ----------
    name : str
        The motor's name on the bus (``"left"``).
    id : int
        Its bus id (used in error messages).
    min_position, max_position : float
        Position limits, rad; goals outside raise :class:`SafetyLimitError`.
    max_velocity : float
        Speed limit, rad/s (XM430-W350 no-load speed is about 4.8 rad/s).
    max_current : float
        Current limit, A.
    time_constant : float
        First-order time constant of the position loop, s.
    position : float
        Initial position, rad.
    bus_watchdog : float, optional
        The servo's own Bus Watchdog, s (address 98 on X series): in velocity, current
        or PWM mode the servo stops (goal velocity and goal current set to 0) when no
        packet has reached it for this long, so a dead host or an unplugged adapter
        stops the motor. The next write that reaches it re-arms it (a simplification
        of the real reset by writing 0). None: no watchdog.
    """

    name: str
    id: int
    min_position: float = -math.pi
    max_position: float = math.pi
    max_velocity: float = 4.8
    max_current: float = 3.2
    time_constant: float = 0.05
    position: float = 0.0
    bus_watchdog: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigurationError(f"FakeMotor.name must be a non-empty str, got {self.name!r}")
        if isinstance(self.id, bool) or not isinstance(self.id, int) or not 0 <= self.id <= 252:
            raise ConfigurationError(f"FakeMotor.id must be an int in [0, 252], got {self.id!r}")
        for field_name in ("min_position", "max_position", "position"):
            value = check_scalar(f"FakeMotor.{field_name}", getattr(self, field_name))
            object.__setattr__(self, field_name, value)
        for field_name in ("max_velocity", "max_current", "time_constant"):
            value = check_scalar(
                f"FakeMotor.{field_name}", getattr(self, field_name), positive=True
            )
            object.__setattr__(self, field_name, value)
        if self.bus_watchdog is not None:
            value = check_scalar("FakeMotor.bus_watchdog", self.bus_watchdog, positive=True)
            object.__setattr__(self, "bus_watchdog", value)
        if not self.min_position < self.max_position:
            raise ConfigurationError(
                f"motor {self.name!r}: min_position must be < max_position, "
                f"got {self.min_position} >= {self.max_position}"
            )
        if not self.min_position <= self.position <= self.max_position:
            raise ConfigurationError(
                f"motor {self.name!r}: initial position {self.position} outside its limits"
            )


class _Servo:
    """Mutable state of one fake servo (private; plain floats for speed)."""

    __slots__ = (
        "cfg",
        "position",
        "velocity",
        "current",
        "goal_position",
        "goal_velocity",
        "goal_current",
        "mode",
        "torque",
        "error_code",
        "since_contact",
        "watchdog_tripped",
    )

    def __init__(self, cfg: FakeMotor) -> None:
        self.cfg = cfg
        self.position = cfg.position
        self.velocity = 0.0
        self.current = 0.0
        self.goal_position = cfg.position
        self.goal_velocity = 0.0
        self.goal_current = cfg.max_current
        self.mode = OperatingMode.CURRENT_BASED_POSITION
        self.torque = False
        self.error_code = 0
        self.since_contact = 0.0
        self.watchdog_tripped = False

    def contact(self, write: bool) -> None:
        """A packet reached the servo (a write also re-arms a tripped bus watchdog)."""
        self.since_contact = 0.0
        if write:
            self.watchdog_tripped = False

    def step(self, dt: float) -> None:
        cfg = self.cfg
        self.since_contact += dt
        if (
            cfg.bus_watchdog is not None
            and not self.watchdog_tripped
            and self.since_contact > cfg.bus_watchdog
            and self.mode in _UNGUARDED_MODES
        ):
            self.watchdog_tripped = True
            self.goal_velocity = 0.0
            self.goal_current = 0.0
        if not self.torque or self.error_code or self.watchdog_tripped:
            self.velocity = 0.0
            self.current = 0.0
            return
        vmax = cfg.max_velocity
        mode = self.mode
        if mode in _POSITION_MODES:
            target = self.goal_position
            error = target - self.position
            new = target - error * math.exp(-dt / cfg.time_constant)
            move = max(-vmax * dt, min(vmax * dt, new - self.position))
            limit = (
                self.goal_current
                if mode is OperatingMode.CURRENT_BASED_POSITION
                else (cfg.max_current)
            )
            self.current = limit * max(-1.0, min(1.0, error / _CURRENT_SPAN))
        elif mode is OperatingMode.VELOCITY:
            move = self.goal_velocity * dt
            self.current = cfg.max_current * self.goal_velocity / vmax
        elif mode is OperatingMode.CURRENT:
            move = vmax * (self.goal_current / cfg.max_current) * dt
            self.current = self.goal_current
        else:  # PWM: no goal PWM in the interface, so the motor idles
            move = 0.0
            self.current = 0.0
        new = min(cfg.max_position, max(cfg.min_position, self.position + move))
        self.velocity = (new - self.position) / dt
        self.position = new


class FakeServoBus(_Clocked):
    """An in-memory :class:`~ihmkit.hw.interfaces.ServoBus` of named servos.

    Servos start torqued off in current-based position mode (current-limited position
    control, the fingers' default) with the goal current at the current limit. Position
    modes follow a first-order lag capped at the speed limit; velocity and current
    modes integrate (a free finger, no load); every mode stops at the position limits.
    Mode changes are accepted with torque on (a real driver turns torque off around
    the EEPROM write and restores it).

    Parameters
    ----------
    motors : iterable of FakeMotor
        The servos, with unique names and ids.
    clock : callable, optional
        When given, motion advances lazily to ``clock()`` at each call; otherwise call
        :meth:`step`.
    position_noise : float
        Standard deviation of read position noise, rad (0: exact reads).
    seed : int, optional
        Seed of the noise generator.
    """

    def __init__(
        self,
        motors: Iterable[FakeMotor],
        *,
        clock: Clock | None = None,
        position_noise: float = 0.0,
        seed: int | None = None,
    ) -> None:
        motors = list(motors)
        if not motors:
            raise ConfigurationError("FakeServoBus needs at least one motor")
        for m in motors:
            if not isinstance(m, FakeMotor):
                raise ConfigurationError(f"motors must be FakeMotor instances, got {m!r}")
        names = [m.name for m in motors]
        ids = [m.id for m in motors]
        if len(set(names)) != len(names) or len(set(ids)) != len(ids):
            raise ConfigurationError(f"motor names and ids must be unique, got {names} / {ids}")
        super().__init__(clock)
        self._servos = {m.name: _Servo(m) for m in motors}
        self._names = tuple(names)
        self.position_noise = check_scalar("position_noise", position_noise, nonnegative=True)
        self._rng = np.random.default_rng(seed)
        self.faults = FaultInjector("FakeServoBus", {m.name: m.id for m in motors})

    # ---- protocol -----------------------------------------------------------------
    @property
    def motor_names(self) -> tuple[str, ...]:
        return self._names

    def _select(self, names: Sequence[str] | None) -> tuple[str, ...]:
        if names is None:
            return self._names
        if isinstance(names, str):
            raise ConfigurationError(f"names must be a sequence of names, got the str {names!r}")
        out = tuple(names)
        unknown = [n for n in out if n not in self._servos]
        if unknown:
            raise ConfigurationError(f"unknown motors {unknown}; the bus has {list(self._names)}")
        return out

    def _begin(self, op: str, kind: str, names: Sequence[str]) -> None:
        self.faults.check(op, kind, names)
        self._sync()
        for n in names:
            self._servos[n].contact(kind == "write")
        bad = [n for n in names if self._servos[n].error_code]
        if bad:
            ids = tuple(self._servos[n].cfg.id for n in bad)
            codes = {n: self._servos[n].error_code for n in bad}
            self.faults.count_failure(bad)
            raise ServoHardwareError(
                f"FakeServoBus: {op}: hardware error status on {bad} (ids {list(ids)}): {codes}",
                ids=ids,
                code=self._servos[bad[0]].error_code,
            )

    def read_positions(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Present positions, rad, of ``names`` (default all), with the optional noise."""
        sel = self._select(names)
        self._begin("read_positions", "read", sel)
        out = {n: self._servos[n].position for n in sel}
        if self.position_noise > 0.0:
            noise = self._rng.normal(0.0, self.position_noise, len(sel))
            out = {n: v + float(e) for (n, v), e in zip(out.items(), noise, strict=True)}
        return out

    def read_velocities(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Present velocities, rad/s."""
        sel = self._select(names)
        self._begin("read_velocities", "read", sel)
        return {n: self._servos[n].velocity for n in sel}

    def read_currents(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Present currents, A."""
        sel = self._select(names)
        self._begin("read_currents", "read", sel)
        return {n: self._servos[n].current for n in sel}

    def _checked_goals(self, goals: Mapping[str, float], what: str, limits) -> dict[str, float]:
        sel = self._select(list(goals))
        out = {}
        for n in sel:
            value = check_scalar(f"{what}[{n!r}]", goals[n])
            lo, hi = limits(self._servos[n].cfg)
            if not lo <= value <= hi:
                raise SafetyLimitError(
                    f"{what} {value!r} for motor {n!r} (id {self._servos[n].cfg.id}) "
                    f"outside [{lo}, {hi}]"
                )
            out[n] = value
        return out

    def write_goal_positions(self, goals: Mapping[str, float]) -> None:
        """Goal positions, rad; all checked against the limits before any is written."""
        checked = self._checked_goals(
            goals, "goal position", lambda c: (c.min_position, c.max_position)
        )
        self._begin("write_goal_positions", "write", tuple(checked))
        for n, v in checked.items():
            self._servos[n].goal_position = v

    def write_goal_velocities(self, goals: Mapping[str, float]) -> None:
        """Goal velocities, rad/s, within the speed limit (used in velocity mode)."""
        checked = self._checked_goals(
            goals, "goal velocity", lambda c: (-c.max_velocity, c.max_velocity)
        )
        wrong = [n for n in checked if self._servos[n].mode is not OperatingMode.VELOCITY]
        if wrong:  # as DynamixelBus: a goal velocity outside velocity mode is refused
            raise ConfigurationError(
                f"goal velocities need velocity mode; not in it: {', '.join(wrong)}"
            )
        self._begin("write_goal_velocities", "write", tuple(checked))
        for n, v in checked.items():
            self._servos[n].goal_velocity = v

    def write_goal_currents(self, goals: Mapping[str, float]) -> None:
        """Goal currents, A, within the current limit (current and current-based modes)."""
        checked = self._checked_goals(
            goals, "goal current", lambda c: (-c.max_current, c.max_current)
        )
        self._begin("write_goal_currents", "write", tuple(checked))
        for n, v in checked.items():
            self._servos[n].goal_current = v

    def set_operating_mode(self, name: str, mode: OperatingMode) -> None:
        """Switch one servo's mode; entering a position mode resets its goal to here."""
        (name,) = self._select([name])
        if not isinstance(mode, OperatingMode):
            raise ConfigurationError(f"mode must be an OperatingMode, got {mode!r}")
        self._begin("set_operating_mode", "write", (name,))
        servo = self._servos[name]
        if mode is not servo.mode and mode in _POSITION_MODES:
            servo.goal_position = servo.position  # a real mode switch resets the goal
        servo.mode = mode

    def set_torque(self, enabled: bool, names: Sequence[str] | None = None) -> None:
        """Torque on or off for ``names`` (default all); off works despite a hardware error."""
        sel = self._select(names)
        if enabled:
            self._begin("set_torque", "write", sel)
        else:  # torque off is allowed on a servo in hardware error: only comm faults stop it
            self.faults.check("set_torque", "write", sel)
            self._sync()
            for n in sel:
                self._servos[n].contact(True)
        for n in sel:
            self._servos[n].torque = bool(enabled)

    # ---- simulation and fault control ---------------------------------------------
    def _advance(self, dt: float) -> None:
        for servo in self._servos.values():
            servo.step(dt)

    def set_hardware_error(self, name: str, code: int = 0x20) -> None:
        """Raise a Hardware Error Status bit on ``name`` (default 0x20, overload).

        The servo drops torque; every later call involving it raises
        :class:`ServoHardwareError` (torque off excepted) until :meth:`reboot`.
        """
        (name,) = self._select([name])
        if isinstance(code, bool) or not isinstance(code, int) or not 0 < code < 256:
            raise ConfigurationError(f"code must be an int in [1, 255], got {code!r}")
        self._sync()
        servo = self._servos[name]
        servo.error_code = code
        servo.torque = False

    def reboot(self, name: str) -> None:
        """Reboot one servo: clear its hardware error; it comes back torqued off.

        Mode and limits survive (they live in EEPROM); the goal resets to the present
        position. Raises like any other call while the bus is disconnected.
        """
        (name,) = self._select([name])
        self.faults.check("reboot", "write", (name,))
        self._sync()
        servo = self._servos[name]
        servo.error_code = 0
        servo.torque = False
        servo.goal_position = servo.position

    @property
    def error_counts(self) -> dict[str, int]:
        """Failed operations per motor so far (injected faults and hardware errors)."""
        return dict(self.faults.error_counts)

    def clear_faults(self) -> None:
        """Drop pending comm faults, reconnect and clear every hardware error."""
        self.faults.clear()
        for servo in self._servos.values():
            servo.error_code = 0

    def set_present_positions(self, positions: Mapping[str, float]) -> None:
        """Move servos from outside (a plant's contact, a hand pushing a finger), rad."""
        self._sync()
        for n in self._select(list(positions)):
            self._servos[n].position = check_scalar(f"positions[{n!r}]", positions[n])

    def set_present_velocities(self, velocities: Mapping[str, float]) -> None:
        """Present velocities imposed from outside (a plant's contact), rad/s, until the
        next step (a finger a contact blocks reads 0)."""
        self._sync()
        for n in self._select(list(velocities)):
            self._servos[n].velocity = check_scalar(f"velocities[{n!r}]", velocities[n])

    def true_actuators(self) -> tuple[dict, dict, dict, dict, dict]:
        """Ground truth of every servo in one pass, bypassing faults: ``(positions,
        velocities, currents, torque, modes)``, each a dict by name (what a simulated
        hand's plant sees every substep)."""
        pos, vel, cur, tor, mod = {}, {}, {}, {}, {}
        for n, sv in self._servos.items():
            pos[n], vel[n], cur[n], tor[n], mod[n] = (
                sv.position,
                sv.velocity,
                sv.current,
                sv.torque,
                sv.mode,
            )
        return pos, vel, cur, tor, mod

    def true_state(self, name: str) -> dict[str, object]:
        """Ground truth of one servo (for tests and plants): bypasses every fault."""
        s = self._servos[self._select([name])[0]]
        return {
            "position": s.position,
            "velocity": s.velocity,
            "current": s.current,
            "goal_position": s.goal_position,
            "goal_velocity": s.goal_velocity,
            "goal_current": s.goal_current,
            "mode": s.mode,
            "torque": s.torque,
            "error_code": s.error_code,
            "watchdog_tripped": s.watchdog_tripped,
        }

    def motor(self, name: str) -> FakeMotor:
        """The configuration of ``name``."""
        return self._servos[self._select([name])[0]].cfg
