"""Goals in SI units checked against each motor's limits and turned into register values.

Pure functions, no I/O: :class:`~ihmkit.hw.dynamixel.DynamixelBus` calls them before a
byte is sent, so a goal out of bounds raises :class:`~ihmkit.errors.SafetyLimitError`
(or a goal the mode cannot take raises :class:`~ihmkit.errors.ConfigurationError`)
with nothing on the wire.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, SafetyLimitError
from ihmkit.hw.dynamixel.control_table import MotorConfig, amps_to_current, rad_s_to_velocity
from ihmkit.hw.interfaces import OperatingMode

__all__ = ["checked_goals", "position_ticks", "current_units", "velocity_units"]


def checked_goals(
    goals: Mapping[str, float], what: str, motor: Callable[[str], MotorConfig]
) -> dict[MotorConfig, float]:
    """``{motor: finite float}`` of a non-empty mapping of motor name to goal."""
    if not isinstance(goals, Mapping) or not goals:
        raise ConfigurationError(f"{what} goals must be a non-empty mapping of name to value")
    out = {}
    for name, value in goals.items():
        m = motor(name)
        out[m] = check_scalar(f"{what} goal of {name!r}", value, error=SafetyLimitError)
    return out


def position_ticks(goals: Mapping[MotorConfig, float]) -> dict[MotorConfig, int]:
    """Goal position ticks of joint angles, rad, each inside its ``position_limits``."""
    ticks = {}
    for m, angle in goals.items():
        lo, hi = m.position_limits
        if not lo <= angle <= hi:
            raise SafetyLimitError(
                f"goal position {angle:.4f} rad for motor {m.name!r} (id {m.id}) is "
                f"outside its limits [{lo:.4f}, {hi:.4f}] rad; nothing sent"
            )
        ticks[m] = m.joint_to_ticks(angle)
    return ticks


def current_units(
    goals: Mapping[MotorConfig, float], modes: Mapping[str, OperatingMode]
) -> dict[MotorConfig, int]:
    """Goal Current register values of currents, A.

    In ``CURRENT`` mode the goal is a signed current along the joint direction. In
    every other mode (current-based position above all) the X series e-manual gives
    Goal Current (address 102) as the *limit* of the current the position loop may
    use: a magnitude. A negative goal there is refused rather than folded to its
    magnitude, since it is almost always a pushing current left over from current
    mode, and silently turning it into a limit would hide that mistake.
    """
    units = {}
    for m, amps in goals.items():
        if not m.spec.has_current:
            raise ConfigurationError(f"motor {m.name!r}: {m.model} has no current control")
        if abs(amps) > m.current_limit:
            raise SafetyLimitError(
                f"goal current {amps:.4f} A for motor {m.name!r} (id {m.id}) exceeds its "
                f"limit {m.current_limit:.4f} A; nothing sent"
            )
        mode = modes.get(m.name)
        if mode is OperatingMode.CURRENT:
            units[m] = amps_to_current(m.direction * amps, m.spec)
            continue
        if amps < 0.0:
            shown = "no known" if mode is None else f"{mode.value}"
            raise SafetyLimitError(
                f"goal current {amps:.4f} A for motor {m.name!r} (id {m.id}) is negative, "
                f"but in {shown} mode the goal current is the limit of the position "
                "loop's current (a magnitude, 0 to current_limit); switch to CURRENT mode "
                "to push, or pass abs(current); nothing sent"
            )
        units[m] = amps_to_current(amps, m.spec)
    return units


def velocity_units(
    goals: Mapping[MotorConfig, float], modes: Mapping[str, OperatingMode]
) -> dict[MotorConfig, int]:
    """Signed velocity register units of joint velocities, rad/s (``VELOCITY`` mode only).

    Other modes are refused: in Protocol 1.0 joint mode the same Moving Speed register
    is the speed limit of position moves, where 0 means *maximum* speed.
    """
    units = {}
    for m, vel in goals.items():
        if abs(vel) > m.max_velocity:
            raise SafetyLimitError(
                f"goal velocity {vel:.4f} rad/s for motor {m.name!r} (id {m.id}) exceeds "
                f"its limit {m.max_velocity:.4f} rad/s; nothing sent"
            )
        units[m] = rad_s_to_velocity(m.direction * vel, m.spec)
    for m in goals:
        mode = modes.get(m.name)
        if mode is not OperatingMode.VELOCITY:
            state = "has no mode set" if mode is None else f"is in {mode.value} mode"
            raise ConfigurationError(
                f"goal velocities need VELOCITY mode, but motor {m.name!r} (id {m.id}) "
                f"{state}; call set_operating_mode({m.name!r}, OperatingMode.VELOCITY) "
                "first; nothing sent"
            )
    return units
