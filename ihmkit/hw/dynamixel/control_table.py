"""Dynamixel control tables as plain data, unit conversions and motor configuration.

The tables list the fields ihmkit uses (address and size in bytes, from the
vendor's e-manual) for the X series on Protocol 2.0 (XM430-W350) and for the MX-28 /
RX series on Protocol 1.0. Everything here is pure data and arithmetic: no serial
port, no SDK import.

Conventions
-----------
* A *motor angle* is the servo's own angle from its centre tick, rad, positive in
  the servo's counter-clockwise direction.
* A *joint angle* (what :class:`~ihmkit.hw.interfaces.ServoBus` reads and writes) is
  ``direction * motor_angle + offset``.
* Raw register values are unsigned, as the SDK returns them; fields marked
  ``signed`` are two's complement and decoded with :func:`to_signed`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from types import MappingProxyType

from ihmkit._validation import check_range, check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.hw.interfaces import OperatingMode

__all__ = [
    "Field",
    "ModelSpec",
    "MotorConfig",
    "MODELS",
    "X_SERIES_TABLE",
    "PROTOCOL1_TABLE",
    "X_OPERATING_MODES",
    "X_HARDWARE_ERROR_BITS",
    "P1_ERROR_BITS",
    "model_spec",
    "model_by_number",
    "to_signed",
    "to_unsigned",
    "decode_sign_magnitude",
    "encode_sign_magnitude",
    "ticks_to_rad",
    "rad_to_ticks",
    "current_to_amps",
    "amps_to_current",
    "velocity_to_rad_s",
    "rad_s_to_velocity",
    "decode_error_bits",
    "RPM_TO_RAD_S",
]

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
"""One revolution per minute in rad/s."""


@dataclass(frozen=True, slots=True)
class Field:
    """One control-table field.

    Parameters
    ----------
    address : int
        First byte of the field.
    size : int
        Length in bytes (1, 2 or 4).
    signed : bool
        Two's-complement value (present current, present velocity, ...).
    """

    address: int
    size: int
    signed: bool = False

    @property
    def value_range(self) -> tuple[int, int]:
        """``(lo, hi)``, the values the field holds (two's complement when ``signed``)."""
        bits = 8 * self.size
        if self.signed:
            return -(1 << (bits - 1)), (1 << (bits - 1)) - 1
        return 0, (1 << bits) - 1


def _table(entries: dict[str, tuple[int, int] | tuple[int, int, bool]]) -> Mapping[str, Field]:
    return MappingProxyType({name: Field(*spec) for name, spec in entries.items()})


X_SERIES_TABLE: Mapping[str, Field] = _table(
    {
        "model_number": (0, 2),
        "firmware_version": (6, 1),
        "id": (7, 1),
        "baud_rate": (8, 1),
        "return_delay_time": (9, 1),
        "drive_mode": (10, 1),
        "operating_mode": (11, 1),
        "homing_offset": (20, 4, True),
        "current_limit": (38, 2),
        "velocity_limit": (44, 4),
        "max_position_limit": (48, 4),
        "min_position_limit": (52, 4),
        "torque_enable": (64, 1),
        "led": (65, 1),
        "hardware_error_status": (70, 1),
        "bus_watchdog": (98, 1, True),
        "goal_current": (102, 2, True),
        "goal_velocity": (104, 4, True),
        "profile_acceleration": (108, 4),
        "profile_velocity": (112, 4),
        "goal_position": (116, 4, True),
        "moving": (122, 1),
        "present_current": (126, 2, True),
        "present_velocity": (128, 4, True),
        "present_position": (132, 4, True),
        "present_input_voltage": (144, 2),
        "present_temperature": (146, 1),
    }
)
"""X series (Protocol 2.0) fields; EEPROM is addresses 0-63."""

PROTOCOL1_TABLE: Mapping[str, Field] = _table(
    {
        "model_number": (0, 2),
        "firmware_version": (2, 1),
        "id": (3, 1),
        "baud_rate": (4, 1),
        "return_delay_time": (5, 1),
        "cw_angle_limit": (6, 2),
        "ccw_angle_limit": (8, 2),
        "max_torque": (14, 2),
        "alarm_shutdown": (18, 1),
        "torque_enable": (24, 1),
        "led": (25, 1),
        "goal_position": (30, 2),
        "moving_speed": (32, 2),
        "torque_limit": (34, 2),
        "present_position": (36, 2),
        "present_speed": (38, 2),
        "present_load": (40, 2),
        "present_voltage": (42, 1),
        "present_temperature": (43, 1),
        "moving": (46, 1),
    }
)
"""MX-28 / RX series (Protocol 1.0) fields; EEPROM is addresses 0-23.

``present_speed``, ``moving_speed`` and ``present_load`` are sign-magnitude with the
sign in bit 10 (see :func:`decode_sign_magnitude`).
"""

X_OPERATING_MODES: Mapping[OperatingMode, int] = MappingProxyType(
    {
        OperatingMode.CURRENT: 0,
        OperatingMode.VELOCITY: 1,
        OperatingMode.POSITION: 3,
        OperatingMode.EXTENDED_POSITION: 4,
        OperatingMode.CURRENT_BASED_POSITION: 5,
        OperatingMode.PWM: 16,
    }
)
"""Operating Mode register (address 11) values of the X series."""

X_HARDWARE_ERROR_BITS: Mapping[int, str] = MappingProxyType(
    {
        0: "input voltage",
        2: "overheating",
        3: "motor encoder",
        4: "electrical shock",
        5: "overload",
    }
)
"""Bits of the X series Hardware Error Status register (address 70)."""

P1_ERROR_BITS: Mapping[int, str] = MappingProxyType(
    {
        0: "input voltage",
        1: "angle limit",
        2: "overheating",
        3: "range",
        4: "checksum",
        5: "overload",
        6: "instruction",
    }
)
"""Bits of the Protocol 1.0 status packet's error byte."""


@dataclass(frozen=True, slots=True)
class ModelSpec:
    """What ihmkit needs to know about one servo model.

    Parameters
    ----------
    name : str
        Vendor model name, e.g. ``"XM430-W350"``.
    model_number : int
        Value of the Model Number register.
    protocol : float
        ``2.0`` or ``1.0``.
    rad_per_tick : float
        Position resolution, rad per tick.
    center_ticks : int
        Tick value of the centre (motor angle 0).
    max_ticks : int
        Largest position tick in (non-extended) position mode; the smallest is 0.
    velocity_unit : float
        Velocity register unit, rad/s per unit.
    current_unit : float or None
        Current register unit, A per unit (None: the model has no current sensing).
    max_current_units : int
        Largest current register value (0 without current sensing).
    max_velocity : float
        No-load speed at 12 V, rad/s; the default velocity limit.
    eeprom_end : int
        First RAM address; fields below it are EEPROM.
    table_size : int
        Bytes of control table the emulator keeps.
    table : Mapping[str, Field]
        The fields.
    """

    name: str
    model_number: int
    protocol: float
    rad_per_tick: float
    center_ticks: int
    max_ticks: int
    velocity_unit: float
    current_unit: float | None
    max_current_units: int
    max_velocity: float
    eeprom_end: int
    table_size: int
    table: Mapping[str, Field] = dc_field(repr=False)

    def field(self, name: str) -> Field:
        """Return the field called ``name``, or raise ConfigurationError naming the model."""
        try:
            return self.table[name]
        except KeyError as err:
            raise ConfigurationError(f"{self.name} has no control-table field {name!r}") from err

    @property
    def has_current(self) -> bool:
        """True when the model reads and commands current."""
        return self.current_unit is not None


_X_TICK = 2.0 * math.pi / 4096.0
_RX_TICK = math.radians(300.0) / 1024.0


def _protocol1(
    name: str, number: int, rad_per_tick: float, ticks: int, rpm_unit: float, max_rpm: float
) -> ModelSpec:
    """A Protocol 1.0 model (MX/RX): no current sensing, EEPROM below address 24."""
    return ModelSpec(
        name=name,
        model_number=number,
        protocol=1.0,
        rad_per_tick=rad_per_tick,
        center_ticks=ticks // 2,
        max_ticks=ticks - 1,
        velocity_unit=rpm_unit * RPM_TO_RAD_S,
        current_unit=None,
        max_current_units=0,
        max_velocity=max_rpm * RPM_TO_RAD_S,
        eeprom_end=24,
        table_size=50,
        table=PROTOCOL1_TABLE,
    )


MODELS: Mapping[str, ModelSpec] = MappingProxyType(
    {
        "XM430-W350": ModelSpec(
            name="XM430-W350",
            model_number=1020,
            protocol=2.0,
            rad_per_tick=_X_TICK,
            center_ticks=2048,
            max_ticks=4095,
            velocity_unit=0.229 * RPM_TO_RAD_S,
            current_unit=2.69e-3,
            max_current_units=1193,
            max_velocity=46.0 * RPM_TO_RAD_S,
            eeprom_end=64,
            table_size=147,
            table=X_SERIES_TABLE,
        ),
        "MX-28": _protocol1("MX-28", 29, _X_TICK, 4096, 0.114, 55.0),
        "RX-28": _protocol1("RX-28", 28, _RX_TICK, 1024, 0.111, 67.0),
        "RX-64": _protocol1("RX-64", 64, _RX_TICK, 1024, 0.111, 64.0),
        "RX-10": _protocol1("RX-10", 10, _RX_TICK, 1024, 0.111, 54.0),
    }
)
"""Supported models by name."""

_BY_NUMBER: Mapping[tuple[float, int], ModelSpec] = MappingProxyType(
    {(spec.protocol, spec.model_number): spec for spec in MODELS.values()}
)


def model_spec(model: str | int, protocol: float | None = None) -> ModelSpec:
    """Return the :class:`ModelSpec` for a model name or model number.

    Parameters
    ----------
    model : str or int
        Model name (``"XM430-W350"``) or Model Number register value (``1020``).
    protocol : float, optional
        Needed to disambiguate a model number; ignored for a name.

    Raises
    ------
    ConfigurationError
        The model is not supported.
    """
    if isinstance(model, str):
        try:
            return MODELS[model]
        except KeyError as err:
            known = ", ".join(sorted(MODELS))
            raise ConfigurationError(f"unknown servo model {model!r} (known: {known})") from err
    return model_by_number(int(model), protocol)


def model_by_number(number: int, protocol: float | None = None) -> ModelSpec:
    """Return the supported model whose Model Number is ``number``."""
    for (proto, num), spec in _BY_NUMBER.items():
        if num == number and (protocol is None or float(protocol) == proto):
            return spec
    raise ConfigurationError(f"unsupported servo model number {number} (protocol {protocol})")


def to_signed(value: int, size: int) -> int:
    """Decode an unsigned ``size``-byte register value as two's complement."""
    bits = 8 * size
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


def to_unsigned(value: int, size: int) -> int:
    """Encode a signed integer as an unsigned ``size``-byte two's-complement value.

    Raises
    ------
    ConfigurationError
        ``value`` does not fit in ``size`` bytes.
    """
    bits = 8 * size
    if not -(1 << (bits - 1)) <= value < (1 << bits):
        raise ConfigurationError(f"{value} does not fit in {size} byte(s)")
    return value & ((1 << bits) - 1)


def decode_sign_magnitude(value: int, sign_bit: int = 10) -> int:
    """Decode Protocol 1.0 speed/load: magnitude in the low bits, bit ``sign_bit`` = negative.

    On the MX/RX series values ``0..1023`` turn counter-clockwise (positive) and
    ``1024..2047`` clockwise (negative).
    """
    magnitude = value & ((1 << sign_bit) - 1)
    return -magnitude if value & (1 << sign_bit) else magnitude


def encode_sign_magnitude(value: int, sign_bit: int = 10) -> int:
    """Inverse of :func:`decode_sign_magnitude`; the magnitude must fit below ``sign_bit``."""
    magnitude = abs(int(value))
    if magnitude >= 1 << sign_bit:
        raise ConfigurationError(f"{value} does not fit in a {sign_bit}-bit magnitude")
    return magnitude | (1 << sign_bit) if value < 0 else magnitude


def ticks_to_rad(ticks: int, spec: ModelSpec) -> float:
    """Motor angle, rad, of a position register value (already sign-decoded)."""
    return (ticks - spec.center_ticks) * spec.rad_per_tick


def rad_to_ticks(angle: float, spec: ModelSpec) -> int:
    """Nearest position tick to a motor angle, rad (not clipped; callers check limits)."""
    return spec.center_ticks + round(angle / spec.rad_per_tick)


def current_to_amps(units: int, spec: ModelSpec) -> float:
    """Current, A, of a sign-decoded current register value."""
    if spec.current_unit is None:
        raise ConfigurationError(f"{spec.name} has no current sensing")
    return units * spec.current_unit


def amps_to_current(amps: float, spec: ModelSpec) -> int:
    """Nearest current register value to ``amps`` (signed, not clipped)."""
    if spec.current_unit is None:
        raise ConfigurationError(f"{spec.name} has no current control")
    return round(amps / spec.current_unit)


def velocity_to_rad_s(units: int, spec: ModelSpec) -> float:
    """Velocity, rad/s, of a sign-decoded velocity register value."""
    return units * spec.velocity_unit


def rad_s_to_velocity(rad_s: float, spec: ModelSpec) -> int:
    """Nearest velocity register value to ``rad_s`` (signed, not clipped)."""
    return round(rad_s / spec.velocity_unit)


def decode_error_bits(value: int, names: Mapping[int, str]) -> tuple[str, ...]:
    """Names of the bits set in an error register (unknown bits as ``"bit N"``)."""
    out = []
    for bit in range(8):
        if value & (1 << bit):
            out.append(names.get(bit, f"bit {bit}"))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class MotorConfig:
    """One named servo on a bus.

    Parameters
    ----------
    name : str
        Name the controllers use (``"left"``, ``"right"``).
    id : int
        Dynamixel ID, 0-252.
    model : str
        Model name, a key of :data:`MODELS` (not a model number).
    direction : int
        ``+1`` or ``-1``: sign of the joint angle relative to the motor angle.
    offset : float
        Joint angle at the motor's centre tick, rad.
    position_limits : tuple of float
        ``(lo, hi)`` joint-angle limits, rad; goals outside are refused.
    current_limit : float
        Largest goal current, A (also the default torque bound of current-based
        position control). Ignored by models without current control.
    velocity_limit : float or None
        Largest goal velocity, rad/s; None uses the model's no-load speed.
    """

    name: str
    id: int
    model: str
    direction: int = 1
    offset: float = 0.0
    position_limits: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    current_limit: float = 1.0
    velocity_limit: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigurationError(f"motor name must be a non-empty string, got {self.name!r}")
        if isinstance(self.id, bool) or not isinstance(self.id, int) or not 0 <= self.id <= 252:
            raise ConfigurationError(f"motor {self.name!r}: id must be an int in 0..252")
        if not isinstance(self.model, str) or self.model not in MODELS:
            known = ", ".join(sorted(MODELS))
            raise ConfigurationError(
                f"motor {self.name!r}: model must be a model name, one of {known}; "
                f"got {self.model!r}"
            )
        spec = MODELS[self.model]
        if self.direction not in (1, -1):
            raise ConfigurationError(f"motor {self.name!r}: direction must be +1 or -1")
        object.__setattr__(self, "offset", check_scalar(f"motor {self.name!r} offset", self.offset))
        limits = self.position_limits
        if isinstance(limits, str | bytes) or not isinstance(limits, Sequence) or len(limits) != 2:
            raise ConfigurationError(
                f"motor {self.name!r}: position_limits must be a pair (lo, hi) of joint "
                f"angles, rad; got {limits!r}"
            )
        lo, hi = check_range(f"motor {self.name!r} position_limits", *limits)
        object.__setattr__(self, "position_limits", (lo, hi))
        for limit in (lo, hi):
            ticks = rad_to_ticks(self.direction * (limit - self.offset), spec)
            if not 0 <= ticks <= spec.max_ticks:
                raise ConfigurationError(
                    f"motor {self.name!r}: position limit {limit:.4f} rad is outside the "
                    f"{spec.name}'s range (tick {ticks} not in 0..{spec.max_ticks})"
                )
        current = check_scalar(
            f"motor {self.name!r} current_limit", self.current_limit, positive=True
        )
        if spec.has_current and amps_to_current(current, spec) > spec.max_current_units:
            raise ConfigurationError(
                f"motor {self.name!r}: current_limit {current} A exceeds the {spec.name}'s "
                f"{spec.max_current_units * spec.current_unit:.3f} A"
            )
        object.__setattr__(self, "current_limit", current)
        if self.velocity_limit is not None:
            vel = check_scalar(
                f"motor {self.name!r} velocity_limit", self.velocity_limit, positive=True
            )
            object.__setattr__(self, "velocity_limit", vel)

    @property
    def spec(self) -> ModelSpec:
        """The model's :class:`ModelSpec`."""
        return MODELS[self.model]

    @property
    def max_velocity(self) -> float:
        """The velocity limit in force, rad/s."""
        return self.spec.max_velocity if self.velocity_limit is None else self.velocity_limit

    def joint_to_ticks(self, angle: float) -> int:
        """Position ticks of a joint angle, rad."""
        return rad_to_ticks(self.direction * (angle - self.offset), self.spec)

    def ticks_to_joint(self, ticks: int) -> float:
        """Joint angle, rad, of sign-decoded position ticks."""
        return self.direction * ticks_to_rad(ticks, self.spec) + self.offset
