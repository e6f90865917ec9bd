"""Servos found outside their configured limits on connect: refused, or brought inside.

A servo powered up (or left by hand) outside its ``position_limits`` would, once
torqued on, be commanded back at full speed by the first goal inside them. Connecting
therefore checks every motor's position first (in the position modes; a wheel has no
position limits) and, by :attr:`BusOptions.outside_limits`, refuses with a message
that names each motor, its position and its limits, or moves each one to its nearest
limit at :attr:`BusOptions.bring_inside_speed` (Profile Velocity on the X series,
Moving Speed on Protocol 1.0, restored afterwards, as is the torque).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from ihmkit.errors import SafetyLimitError
from ihmkit.hw.dynamixel._options import BusOptions
from ihmkit.hw.dynamixel._registers import Registers
from ihmkit.hw.dynamixel.control_table import MotorConfig, rad_s_to_velocity

if TYPE_CHECKING:
    from ihmkit.hw.dynamixel._bus import DynamixelBus

__all__ = ["outside_limits", "refusal", "bring_inside"]

_POLL_S = 0.02


def outside_limits(regs: Registers, motors: Sequence[MotorConfig]) -> dict[str, float]:
    """Joint angle, rad, of each motor outside its ``position_limits`` (half a tick of
    tolerance)."""
    raw = regs.read_many(motors, "present_position")
    out = {}
    for m in motors:
        angle = m.ticks_to_joint(raw[m.id])
        lo, hi = m.position_limits
        half_tick = 0.5 * m.spec.rad_per_tick
        if not lo - half_tick <= angle <= hi + half_tick:
            out[m.name] = angle
    return out


def refusal(
    port: str,
    motors: Mapping[str, MotorConfig],
    outside: Mapping[str, float],
    options: BusOptions,
) -> str:
    """The message of a refused connect: each motor, where it is, its limits, the way out."""
    parts = []
    for name, angle in outside.items():
        m = motors[name]
        lo, hi = m.position_limits
        parts.append(
            f"motor {name!r} (id {m.id}) is at {angle:.4f} rad, outside its position "
            f"limits [{lo:.4f}, {hi:.4f}] rad"
        )
    return (
        f"connecting on {port}: " + "; ".join(parts) + ". Nothing was torqued on. Move "
        "it inside by hand, fix the limits or the calibration (offset, direction), or "
        "pass outside_limits=OutsideLimits.BRING_INSIDE to move it to its nearest limit "
        f"at {options.bring_inside_speed} rad/s"
    )


def bring_inside(
    bus: DynamixelBus, regs: Registers, outside: Mapping[str, float], options: BusOptions
) -> None:
    """Move each motor of ``outside`` to its nearest limit at a bounded speed, wait for
    it to arrive (``options.bring_inside_timeout``), then restore its speed register
    and torque."""
    field = regs.protocol.profile_velocity_field
    clock, sleep = regs.transport.clock, regs.transport.sleep
    for name, angle in outside.items():
        m = bus.motors[name]
        lo, hi = m.position_limits
        goal = lo if angle < lo else hi
        speed = min(options.bring_inside_speed, m.max_velocity)
        before = regs.read(m, field, allow_alert=True)
        torque = regs.torque.get(name, False)
        try:
            regs.write(m, field, max(1, rad_s_to_velocity(speed, m.spec)))
            bus.set_torque(True, [name])  # holds here: torque on sets goal = present
            bus.write_goal_positions({name: goal})
            deadline = clock() + options.bring_inside_timeout
            while abs(bus.read_positions([name])[name] - goal) > m.spec.rad_per_tick:
                if clock() > deadline:
                    raise SafetyLimitError(
                        f"motor {name!r} (id {m.id}) was not brought inside its limits "
                        f"within {options.bring_inside_timeout} s"
                    )
                sleep(_POLL_S)
        finally:
            regs.write(m, field, before)
            if not torque:
                bus.set_torque(False, [name])
