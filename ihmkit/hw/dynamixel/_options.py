"""The options of a :class:`~ihmkit.hw.dynamixel.DynamixelBus`, validated once, frozen.

:class:`BusOptions` holds what a bus does beyond talking to its motors: tries, the
Bus Watchdog, the mode set on connect, the end policy and its positions and current,
rebooting, and what to do with a servo found outside its limits on connect. A bus
takes one and exposes it as :attr:`~ihmkit.hw.dynamixel.DynamixelBus.options`; to
change an option, hand the bus a new one (``bus.options = dataclasses.replace(...)``),
which is validated against the bus's motors like the first.
"""

from __future__ import annotations

import dataclasses
import enum
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import _wire
from ihmkit.hw.dynamixel.control_table import MotorConfig
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.hw.safety import EndPolicy

__all__ = ["BusOptions", "OutsideLimits", "check_motors"]


class OutsideLimits(enum.Enum):
    """What connecting does with a servo found outside its ``position_limits``.

    * ``REFUSE`` - connecting fails with :class:`~ihmkit.errors.SafetyLimitError`
      naming the motor, its position and its limits (nothing is torqued on).
    * ``BRING_INSIDE`` - the servo is moved to its nearest limit at
      ``BusOptions.bring_inside_speed`` (torque on), then left as it was before.
    """

    REFUSE = "refuse"
    BRING_INSIDE = "bring_inside"


@dataclass(frozen=True, slots=True)
class BusOptions:
    """Validated options of a Dynamixel bus.

    Parameters
    ----------
    tries : int
        Tries of each read or plain write before it raises (at least 1).
    safety_tries : int, optional
        Tries of each safety write (torque off, hold); at least ``tries``; default
        ``2 * tries``.
    watchdog : float
        X series Bus Watchdog timeout armed in velocity, current and PWM modes, s
        (0.02 to 2.54).
    default_mode : OperatingMode, optional
        Mode set on connect; None: current-based position on Protocol 2.0, joint
        (position) mode on 1.0.
    end_policy : EndPolicy
        Applied motor by motor when a ``with bus:`` block ends.
    park_positions : mapping of str to float, optional
        Park positions, rad, for ``PARK_THEN_RELEASE``.
    hold_current : float, optional
        Goal current of the hold and park policies, A (X series only).
    reboot_timeout : float
        Longest wait for a rebooted servo to answer again, s.
    reboot_faulted : bool
        On connect, reboot (X series) servos that report a hardware error instead of
        raising :class:`~ihmkit.errors.ServoHardwareError`.
    outside_limits : OutsideLimits
        What connecting does with a servo outside its position limits.
    bring_inside_speed : float
        Speed of ``OutsideLimits.BRING_INSIDE``, rad/s.
    bring_inside_timeout : float
        Longest wait for a servo brought inside to arrive, s.
    """

    tries: int = 3
    safety_tries: int | None = None
    watchdog: float = 0.1
    default_mode: OperatingMode | None = None
    end_policy: EndPolicy = EndPolicy.TORQUE_OFF
    park_positions: Mapping[str, float] | None = None
    hold_current: float | None = None
    reboot_timeout: float = 2.0
    reboot_faulted: bool = False
    outside_limits: OutsideLimits = OutsideLimits.REFUSE
    bring_inside_speed: float = 0.2
    bring_inside_timeout: float = 10.0

    def __post_init__(self) -> None:
        tries = _check_tries("tries", self.tries)
        safety = _check_tries(
            "safety_tries", 2 * tries if self.safety_tries is None else self.safety_tries
        )
        if safety < tries:
            raise ConfigurationError(
                f"safety_tries ({safety}) must be >= tries ({tries}): a safety write gets "
                "at least the budget of a read"
            )
        object.__setattr__(self, "safety_tries", safety)
        watchdog = check_scalar("watchdog", self.watchdog, positive=True)
        if not 1 <= round(watchdog / _wire.WATCHDOG_UNIT_S) <= 127:
            raise ConfigurationError(f"watchdog must be in 0.02..2.54 s, got {watchdog}")
        object.__setattr__(self, "watchdog", watchdog)
        if self.default_mode is not None:
            mode = _check_enum(self.default_mode, OperatingMode, "default_mode")
            object.__setattr__(self, "default_mode", mode)
        object.__setattr__(
            self, "end_policy", _check_enum(self.end_policy, EndPolicy, "end_policy")
        )
        if self.park_positions is not None:
            parks = {}
            for name, value in dict(self.park_positions).items():
                parks[name] = check_scalar(f"park position of {name!r}", value)
            object.__setattr__(self, "park_positions", MappingProxyType(parks))
        if self.hold_current is not None:
            object.__setattr__(
                self, "hold_current", check_scalar("hold_current", self.hold_current, positive=True)
            )
        object.__setattr__(
            self,
            "reboot_timeout",
            check_scalar("reboot_timeout", self.reboot_timeout, positive=True),
        )
        if not isinstance(self.reboot_faulted, bool):
            raise ConfigurationError(
                f"reboot_faulted must be True or False, got {self.reboot_faulted!r}"
            )
        object.__setattr__(
            self,
            "outside_limits",
            _check_enum(self.outside_limits, OutsideLimits, "outside_limits"),
        )
        for name in ("bring_inside_speed", "bring_inside_timeout"):
            object.__setattr__(self, name, check_scalar(name, getattr(self, name), positive=True))

    @property
    def watchdog_units(self) -> int:
        """The Bus Watchdog register value (20 ms units)."""
        return round(self.watchdog / _wire.WATCHDOG_UNIT_S)

    def check_for(self, motors: Sequence[MotorConfig]) -> BusOptions:
        """Check the options against the bus's ``motors``; return ``self``."""
        names = {m.name for m in motors}
        if self.end_policy is EndPolicy.PARK_THEN_RELEASE:
            missing = [n for n in sorted(names) if n not in (self.park_positions or {})]
            if missing:
                raise ConfigurationError(f"PARK_THEN_RELEASE needs park positions for {missing}")
        unknown = sorted(set(self.park_positions or {}) - names)
        if unknown:
            raise ConfigurationError(f"park positions for unknown motors {unknown}")
        return self


def check_motors(motors: Sequence[MotorConfig], protocol: float) -> tuple[MotorConfig, ...]:
    """``motors`` as a tuple: at least one, unique names and ids, all on ``protocol``."""
    motors = tuple(motors)
    if not motors:
        raise ConfigurationError("a DynamixelBus needs at least one motor")
    names = [m.name for m in motors]
    ids = [m.id for m in motors]
    if len(set(names)) != len(names) or len(set(ids)) != len(ids):
        raise ConfigurationError(f"motor names and ids must be unique: {names}, {ids}")
    for m in motors:
        if m.spec.protocol != protocol:
            raise ConfigurationError(
                f"motor {m.name!r}: {m.model} speaks protocol {m.spec.protocol}, the bus {protocol}"
            )
    return motors


def options_from_keywords(
    options: BusOptions | None, keywords: Mapping[str, Any], *, stacklevel: int = 3
) -> BusOptions:
    """A :class:`BusOptions` from an ``options`` object and/or the bus's keywords.

    ``retries`` and ``safety_retries`` are deprecated aliases of ``tries`` and
    ``safety_tries`` (they always counted tries); they warn with DeprecationWarning.
    """
    given = dict(keywords)
    known = {f.name for f in dataclasses.fields(BusOptions)} | {"retries", "safety_retries"}
    unknown = sorted(set(given) - known)
    if unknown:
        raise TypeError(f"DynamixelBus() got unexpected keyword arguments {unknown}")
    for old, new in (("retries", "tries"), ("safety_retries", "safety_tries")):
        if old in given:
            warnings.warn(
                f"DynamixelBus({old}=...) is deprecated and will be removed in the next "
                f"release: it always counted tries; pass {new}=... instead",
                DeprecationWarning,
                stacklevel=stacklevel,
            )
            if new in given:
                raise ConfigurationError(f"pass {new} or {old}, not both")
            given[new] = given.pop(old)
    if options is None:
        return BusOptions(**given)
    if not isinstance(options, BusOptions):
        raise ConfigurationError(f"options must be a BusOptions, got {options!r}")
    if given:
        raise ConfigurationError(
            f"pass options=BusOptions(...) or the keywords {sorted(given)}, not both"
        )
    return options


def _check_enum(value: Any, kind: type[enum.Enum], name: str) -> Any:
    """``value`` as a member of enum ``kind`` (a member or its value), else ConfigurationError."""
    if isinstance(value, kind):
        return value
    try:
        return kind(value)
    except (ValueError, TypeError) as err:
        known = ", ".join(f"{kind.__name__}.{v.name}" for v in kind)
        raise ConfigurationError(f"{name} must be one of {known}, got {value!r}") from err


def _check_tries(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigurationError(f"{name} must be an int >= 1, got {value!r}")
    return value
