"""Goal writes of :class:`~ihmkit.hw.dynamixel.DynamixelBus`, in SI units.

:class:`_GoalWrites` converts goal positions (rad), currents (A) and velocities
(rad/s) to register values after checking every goal against its motor's limits (and,
for velocities, its mode): a goal out of bounds raises
:class:`~ihmkit.errors.SafetyLimitError` before a byte is sent.

The mixin expects the bus's ``protocol`` and ``_modes`` attributes and its ``_motor``
and ``_write_many`` methods.
"""

from __future__ import annotations

from collections.abc import Mapping

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, SafetyLimitError
from ihmkit.hw.control_table import (
    MotorConfig,
    amps_to_current,
    encode_sign_magnitude,
    rad_s_to_velocity,
)
from ihmkit.hw.interfaces import OperatingMode


class _GoalWrites:
    """Limit-checked goal writes mixed into :class:`~ihmkit.hw.dynamixel.DynamixelBus`."""

    def _goals(self, goals: Mapping[str, float], what: str) -> dict[MotorConfig, float]:
        if not isinstance(goals, Mapping) or not goals:
            raise ConfigurationError(f"{what} goals must be a non-empty mapping of name to value")
        out = {}
        for name, value in goals.items():
            m = self._motor(name)
            out[m] = check_scalar(f"{what} goal of {name!r}", value, error=SafetyLimitError)
        return out

    def write_goal_positions(self, goals: Mapping[str, float]) -> None:
        """Command joint angles, rad; every goal is checked against its limits first.

        Raises
        ------
        SafetyLimitError
            A goal is outside its motor's ``position_limits`` (nothing is sent).
        """
        checked = self._goals(goals, "position")
        ticks = {}
        for m, angle in checked.items():
            lo, hi = m.position_limits
            if not lo <= angle <= hi:
                raise SafetyLimitError(
                    f"goal position {angle:.4f} rad for motor {m.name!r} (id {m.id}) is "
                    f"outside its limits [{lo:.4f}, {hi:.4f}] rad; nothing sent"
                )
            ticks[m] = m.joint_to_ticks(angle)
        self._write_many("goal_position", ticks)

    def write_goal_currents(self, goals: Mapping[str, float]) -> None:
        """Command currents, A (X series); each is checked against ``current_limit`` first.

        In current mode the sign follows the joint direction; in current-based position
        mode the goal current is the torque bound and only its magnitude is sent.

        Raises
        ------
        SafetyLimitError
            A goal exceeds its motor's current limit (nothing is sent).
        ConfigurationError
            A motor has no current control (Protocol 1.0 models).
        """
        checked = self._goals(goals, "current")
        units = {}
        for m, amps in checked.items():
            if not m.spec.has_current:
                raise ConfigurationError(f"motor {m.name!r}: {m.model} has no current control")
            if abs(amps) > m.current_limit:
                raise SafetyLimitError(
                    f"goal current {amps:.4f} A for motor {m.name!r} (id {m.id}) exceeds its "
                    f"limit {m.current_limit:.4f} A; nothing sent"
                )
            if self._modes.get(m.name) is OperatingMode.CURRENT:
                units[m] = amps_to_current(m.direction * amps, m.spec)
            else:  # a current bound in current-based position control: a magnitude
                units[m] = amps_to_current(abs(amps), m.spec)
        self._write_many("goal_current", units)

    def write_goal_velocities(self, goals: Mapping[str, float]) -> None:
        """Command joint velocities, rad/s, of motors in ``VELOCITY`` mode (wheel mode on
        Protocol 1.0).

        Other modes are refused: in Protocol 1.0 joint mode the same Moving Speed
        register is the speed limit of position moves, where 0 means *maximum* speed.

        Raises
        ------
        SafetyLimitError
            A goal exceeds its motor's velocity limit (nothing is sent).
        ConfigurationError
            A motor is not in ``VELOCITY`` mode (nothing is sent).
        """
        checked = self._goals(goals, "velocity")
        units = {}
        for m, vel in checked.items():
            if abs(vel) > m.max_velocity:
                raise SafetyLimitError(
                    f"goal velocity {vel:.4f} rad/s for motor {m.name!r} (id {m.id}) exceeds "
                    f"its limit {m.max_velocity:.4f} rad/s; nothing sent"
                )
            units[m] = rad_s_to_velocity(m.direction * vel, m.spec)
        for m in checked:
            mode = self._modes.get(m.name)
            if mode is not OperatingMode.VELOCITY:
                state = "has no mode set" if mode is None else f"is in {mode.value} mode"
                raise ConfigurationError(
                    f"goal velocities need VELOCITY mode, but motor {m.name!r} (id {m.id}) "
                    f"{state}; call set_operating_mode({m.name!r}, OperatingMode.VELOCITY) "
                    "first; nothing sent"
                )
        if self.protocol == 2.0:
            self._write_many("goal_velocity", units)
        else:
            self._write_many(
                "moving_speed",
                {m: encode_sign_magnitude(max(-1023, min(1023, u))) for m, u in units.items()},
            )
