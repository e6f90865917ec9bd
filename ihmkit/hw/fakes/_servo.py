"""Fake servos: a motor's configuration and first-order dynamics, and the servo bus."""

from __future__ import annotations

import math
import warnings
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


_DEPRECATED_FIELDS = {
    "min_position": "position_limits=(lo, hi)",
    "max_position": "position_limits=(lo, hi)",
    "max_velocity": "velocity_limit",
    "max_current": "current_limit",
}
# The positional order of FakeMotor's fields after ``id`` before they became keyword-only
# (ihmkit 0.x, commit e624c71); accepted for one release with a DeprecationWarning.
_OLD_POSITIONAL = (
    "min_position",
    "max_position",
    "max_velocity",
    "max_current",
    "time_constant",
    "position",
    "bus_watchdog",
)
_KEPT_DEFAULTS = {"time_constant": 0.05, "position": 0.0, "bus_watchdog": None}


@dataclass(frozen=True, slots=True, init=False)
class FakeMotor:
    """Configuration of one fake servo, with the field names of
    :class:`~ihmkit.hw.dynamixel.control_table.MotorConfig`.

    Parameters
    ----------
    name : str
        The motor's name on the bus (``"left"``).
    id : int
        Its bus id (used in error messages).
    position_limits : tuple of float
        ``(lo, hi)`` position limits, rad; goals outside raise :class:`SafetyLimitError`.
    velocity_limit : float
        Speed limit, rad/s (XM430-W350 no-load speed is about 4.8 rad/s).
    current_limit : float
        Current limit, A; also the current bound of current-based position mode after
        a mode change into it.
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
    modes : tuple of OperatingMode, optional
        The modes the servo has (None: all). The servo starts in the first one, other
        modes are refused, and goal currents are refused without a current mode (an
        RX servo on Protocol 1.0: ``(OperatingMode.POSITION,)``).
    min_position, max_position, max_velocity, max_current : float, optional
        Deprecated names of ``position_limits``, ``velocity_limit`` and
        ``current_limit`` (DeprecationWarning); removed in the next release.
    *legacy : float, optional
        Deprecated: the old positional arguments after ``id``, in their old order
        ``min_position, max_position, max_velocity, max_current, time_constant, position,
        bus_watchdog`` (DeprecationWarning); removed in the next release. Pass them by
        keyword with the new names instead.

    Notes
    -----
    :attr:`max_velocity` is the velocity limit in force, as on ``MotorConfig`` (not
    deprecated). :attr:`min_position`, :attr:`max_position` and :attr:`max_current` are
    deprecated read-only aliases of ``position_limits`` and ``current_limit``.
    """

    name: str
    id: int
    position_limits: tuple[float, float]
    velocity_limit: float
    current_limit: float
    time_constant: float
    position: float
    bus_watchdog: float | None
    modes: tuple[OperatingMode, ...] | None

    def __init__(
        self,
        name: str,
        id: int,  # noqa: A002 - the name MotorConfig uses
        *legacy: float | None,
        position_limits: tuple[float, float] = (-math.pi, math.pi),
        velocity_limit: float = 4.8,
        current_limit: float = 3.2,
        time_constant: float = 0.05,
        position: float = 0.0,
        bus_watchdog: float | None = None,
        modes: tuple[OperatingMode, ...] | None = None,
        **deprecated: float,
    ) -> None:
        unknown = sorted(set(deprecated) - set(_DEPRECATED_FIELDS))
        if unknown:
            raise TypeError(f"FakeMotor() got unexpected keyword arguments {unknown}")
        if legacy:
            if len(legacy) > len(_OLD_POSITIONAL):
                raise TypeError(
                    f"FakeMotor() takes at most {2 + len(_OLD_POSITIONAL)} positional "
                    f"arguments, got {2 + len(legacy)}"
                )
            named = _OLD_POSITIONAL[: len(legacy)]
            warnings.warn(
                f"FakeMotor(name, id, {', '.join(named)}) with positional arguments after id "
                "is deprecated; pass keywords (position_limits=(lo, hi), velocity_limit, "
                "current_limit, time_constant, position, bus_watchdog)",
                DeprecationWarning,
                stacklevel=2,
            )
            kept = {"time_constant": time_constant, "position": position}
            kept["bus_watchdog"] = bus_watchdog
            for field_name, value in zip(named, legacy, strict=True):
                if field_name in deprecated or (
                    field_name in kept and kept[field_name] != _KEPT_DEFAULTS[field_name]
                ):
                    raise TypeError(f"FakeMotor() got multiple values for {field_name!r}")
                if field_name in kept:
                    kept[field_name] = value
                else:
                    deprecated[field_name] = value
            time_constant = kept["time_constant"]
            position = kept["position"]
            bus_watchdog = kept["bus_watchdog"]
        for old in deprecated:
            if legacy and old in _OLD_POSITIONAL[: len(legacy)]:
                continue  # warned above, once
            warnings.warn(
                f"FakeMotor({old}=...) is deprecated; pass {_DEPRECATED_FIELDS[old]} "
                "(the field names of MotorConfig)",
                DeprecationWarning,
                stacklevel=2,
            )
        if "min_position" in deprecated or "max_position" in deprecated:
            lo, hi = position_limits
            position_limits = (
                deprecated.get("min_position", lo),
                deprecated.get("max_position", hi),
            )
        velocity_limit = deprecated.get("max_velocity", velocity_limit)
        current_limit = deprecated.get("max_current", current_limit)
        if not isinstance(name, str) or not name:
            raise ConfigurationError(f"FakeMotor.name must be a non-empty str, got {name!r}")
        if isinstance(id, bool) or not isinstance(id, int) or not 0 <= id <= 252:
            raise ConfigurationError(f"FakeMotor.id must be an int in [0, 252], got {id!r}")
        limits = position_limits
        if isinstance(limits, str | bytes) or not isinstance(limits, Sequence) or len(limits) != 2:
            raise ConfigurationError(
                f"motor {name!r}: position_limits must be a pair (lo, hi), rad; got {limits!r}"
            )
        lo = check_scalar("FakeMotor.position_limits[0]", limits[0])
        hi = check_scalar("FakeMotor.position_limits[1]", limits[1])
        if not lo < hi:
            raise ConfigurationError(
                f"motor {name!r}: position_limits must have lo < hi, got ({lo}, {hi})"
            )
        position = check_scalar("FakeMotor.position", position)
        if not lo <= position <= hi:
            raise ConfigurationError(
                f"motor {name!r}: initial position {position} outside its limits"
            )
        values = {
            "velocity_limit": velocity_limit,
            "current_limit": current_limit,
            "time_constant": time_constant,
        }
        for field_name, value in values.items():
            values[field_name] = check_scalar(f"FakeMotor.{field_name}", value, positive=True)
        if bus_watchdog is not None:
            bus_watchdog = check_scalar("FakeMotor.bus_watchdog", bus_watchdog, positive=True)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "id", id)
        object.__setattr__(self, "position_limits", (lo, hi))
        for field_name, value in values.items():
            object.__setattr__(self, field_name, value)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "bus_watchdog", bus_watchdog)
        if modes is not None:
            modes = tuple(modes)
            if not modes or not all(isinstance(m, OperatingMode) for m in modes):
                raise ConfigurationError(
                    f"motor {name!r}: modes must be OperatingMode members, got {modes!r}"
                )
        object.__setattr__(self, "modes", modes)

    @property
    def max_velocity(self) -> float:
        """The velocity limit in force, rad/s (as :attr:`MotorConfig.max_velocity`)."""
        return self.velocity_limit

    @property
    def min_position(self) -> float:
        """Deprecated: ``position_limits[0]``, rad (removed in the next release)."""
        _warn_attribute("min_position", "position_limits[0]")
        return self.position_limits[0]

    @property
    def max_position(self) -> float:
        """Deprecated: ``position_limits[1]``, rad (removed in the next release)."""
        _warn_attribute("max_position", "position_limits[1]")
        return self.position_limits[1]

    @property
    def max_current(self) -> float:
        """Deprecated: ``current_limit``, A (removed in the next release)."""
        _warn_attribute("max_current", "current_limit")
        return self.current_limit


def _warn_attribute(old: str, new: str) -> None:
    warnings.warn(
        f"FakeMotor.{old} is deprecated; read FakeMotor.{new} (the field names of MotorConfig)",
        DeprecationWarning,
        stacklevel=3,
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
        self.goal_current = cfg.current_limit
        self.mode = OperatingMode.CURRENT_BASED_POSITION if cfg.modes is None else cfg.modes[0]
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
            # Current-based position: the goal current is the loop's current *limit*, a
            # magnitude (the bus refuses a negative one; abs() keeps the loop from ever
            # running away from its goal).
            limit = (
                abs(self.goal_current)
                if mode is OperatingMode.CURRENT_BASED_POSITION
                else cfg.current_limit
            )
            self.current = limit * max(-1.0, min(1.0, error / _CURRENT_SPAN))
        elif mode is OperatingMode.VELOCITY:
            move = self.goal_velocity * dt
            self.current = cfg.current_limit * self.goal_velocity / vmax
        elif mode is OperatingMode.CURRENT:
            move = vmax * (self.goal_current / cfg.current_limit) * dt
            self.current = self.goal_current
        else:  # PWM: no goal PWM in the interface, so the motor idles
            move = 0.0
            self.current = 0.0
        lo, hi = cfg.position_limits
        new = min(hi, max(lo, self.position + move))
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
        checked = self._checked_goals(goals, "goal position", lambda c: c.position_limits)
        self._begin("write_goal_positions", "write", tuple(checked))
        for n, v in checked.items():
            self._servos[n].goal_position = v

    def write_goal_velocities(self, goals: Mapping[str, float]) -> None:
        """Goal velocities, rad/s, within the speed limit (used in velocity mode)."""
        checked = self._checked_goals(
            goals, "goal velocity", lambda c: (-c.velocity_limit, c.velocity_limit)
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
            goals, "goal current", lambda c: (-c.current_limit, c.current_limit)
        )
        current_modes = {OperatingMode.CURRENT, OperatingMode.CURRENT_BASED_POSITION}
        none = [
            n
            for n in checked
            if (m := self._servos[n].cfg.modes) is not None and not set(m) & current_modes
        ]
        if none:  # as an RX servo: no current control
            raise ConfigurationError(f"motors without current control: {', '.join(none)}")
        for n, v in checked.items():
            mode = self._servos[n].mode
            if v < 0.0 and mode is not OperatingMode.CURRENT:
                raise SafetyLimitError(  # as DynamixelBus: a current limit is a magnitude
                    f"goal current {v!r} for motor {n!r} is negative, but in {mode.value} "
                    "mode the goal current is the limit of the position loop's current; "
                    "nothing sent"
                )
        self._begin("write_goal_currents", "write", tuple(checked))
        for n, v in checked.items():
            self._servos[n].goal_current = v

    def set_operating_mode(self, name: str, mode: OperatingMode) -> None:
        """Switch one servo's mode; entering a position mode resets its goal to here.

        Entering current-based position mode sets the goal current to the motor's
        ``current_limit`` (as :class:`~ihmkit.hw.dynamixel.DynamixelBus` does), so the
        position loop never inherits a pushing current from current mode.
        """
        (name,) = self._select([name])
        if not isinstance(mode, OperatingMode):
            raise ConfigurationError(f"mode must be an OperatingMode, got {mode!r}")
        servo = self._servos[name]
        if servo.cfg.modes is not None and mode not in servo.cfg.modes:
            have = ", ".join(m.value for m in servo.cfg.modes)
            raise ConfigurationError(
                f"motor {name!r} (id {servo.cfg.id}) has no {mode.value} mode; it has {have}"
            )
        self._begin("set_operating_mode", "write", (name,))
        if mode is not servo.mode and mode in _POSITION_MODES:
            servo.goal_position = servo.position  # a real mode switch resets the goal
        if mode is not servo.mode and mode is OperatingMode.CURRENT_BASED_POSITION:
            servo.goal_current = servo.cfg.current_limit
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
