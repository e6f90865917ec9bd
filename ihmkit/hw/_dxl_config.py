"""Constructor checks of :class:`~ihmkit.hw.dynamixel.DynamixelBus`.

:class:`_Configuration` validates the constructor's arguments and stores them on the
bus (nothing is sent); :func:`_check_mode`, :func:`_check_enum` and
:func:`_check_tries` turn a bad argument into a :class:`~ihmkit.errors.ConfigurationError`.
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ihmkit._optional import require
from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, DisconnectedError
from ihmkit.hw._dxl_port import _check_protocol
from ihmkit.hw._dxl_transport import _takes
from ihmkit.hw.control_table import MotorConfig
from ihmkit.hw.interfaces import Clock, OperatingMode

_WATCHDOG_UNIT_S = 0.020


class _Configuration:
    """Constructor checks mixed into :class:`~ihmkit.hw.dynamixel.DynamixelBus`."""

    def _configure_bus(
        self,
        motors: Sequence[MotorConfig],
        *,
        protocol: float,
        packet_handler: Any,
        retries: int,
        safety_retries: int | None,
        watchdog: float,
        default_mode: OperatingMode | None,
        end_policy: Any,
        park_positions: Mapping[str, float] | None,
        hold_current: float | None,
        calibration: Any,
        adapter_serial: str | None,
        reboot_timeout: float,
        reboot_faulted: bool,
        clock: Clock,
        sleep: Callable[[float], None],
    ) -> None:
        """Validate and store the constructor's arguments (nothing is sent)."""
        from ihmkit.hw.safety import EndPolicy

        self.reboot_faulted = bool(reboot_faulted)
        self.protocol = _check_protocol(protocol)
        if packet_handler is None:
            dynamixel_sdk = require("dynamixel_sdk")

            packet_handler = dynamixel_sdk.PacketHandler(self.protocol)
        self._ph = packet_handler
        # dynamixel-sdk 3.8+ added a fast_option argument to the Protocol 2.0 rxPacket
        # and syncReadTx; older releases (3.7.x) take one argument fewer.
        self._sdk_fast_option = _takes(getattr(packet_handler, "rxPacket", None), "fast_option")
        motors = tuple(motors)
        if not motors:
            raise ConfigurationError("a DynamixelBus needs at least one motor")
        if calibration is not None:
            motors = calibration.apply(motors, adapter_serial=adapter_serial)
        names = [m.name for m in motors]
        ids = [m.id for m in motors]
        if len(set(names)) != len(names) or len(set(ids)) != len(ids):
            raise ConfigurationError(f"motor names and ids must be unique: {names}, {ids}")
        for m in motors:
            if m.spec.protocol != self.protocol:
                raise ConfigurationError(
                    f"motor {m.name!r}: {m.model} speaks protocol {m.spec.protocol}, "
                    f"the bus {self.protocol}"
                )
        self._motors: dict[str, MotorConfig] = {m.name: m for m in motors}
        self._by_id: dict[int, MotorConfig] = {m.id: m for m in motors}
        self.retries = _check_tries("retries", retries)
        self.safety_retries = _check_tries(
            "safety_retries", 2 * self.retries if safety_retries is None else safety_retries
        )
        if self.safety_retries < self.retries:
            raise ConfigurationError(
                f"safety_retries ({self.safety_retries}) must be >= retries ({self.retries})"
            )
        watchdog = check_scalar("watchdog", watchdog, positive=True)
        self._watchdog_units = round(watchdog / _WATCHDOG_UNIT_S)
        if not 1 <= self._watchdog_units <= 127:
            raise ConfigurationError(f"watchdog must be in 0.02..2.54 s, got {watchdog}")
        if default_mode is None:
            default_mode = (
                OperatingMode.CURRENT_BASED_POSITION
                if self.protocol == 2.0
                else OperatingMode.POSITION
            )
        self.default_mode = _check_mode("default_mode", default_mode)
        self.end_policy = (
            EndPolicy.TORQUE_OFF if end_policy is None else _check_enum(end_policy, EndPolicy)
        )
        self.park_positions = None if park_positions is None else dict(park_positions)
        if self.end_policy is EndPolicy.PARK_THEN_RELEASE:
            missing = [n for n in self._motors if n not in (self.park_positions or {})]
            if missing:
                raise ConfigurationError(f"PARK_THEN_RELEASE needs park positions for {missing}")
        self.hold_current = (
            None
            if hold_current is None
            else check_scalar("hold_current", hold_current, positive=True)
        )
        self.adapter_serial = adapter_serial
        self.reboot_timeout = check_scalar("reboot_timeout", reboot_timeout, positive=True)
        self._clock = clock
        self._sleep = sleep
        self._lock = threading.RLock()
        self._disconnected: DisconnectedError | None = None
        self._errors = {name: 0 for name in self._motors}
        self._modes: dict[str, OperatingMode] = {}
        self._torque: dict[str, bool] = {}
        self.found_models: dict[int, str | None] = {}


def _check_mode(name: str, mode: Any) -> OperatingMode:
    """``mode`` as an :class:`OperatingMode` (a member or its value), else ConfigurationError."""
    return _check_enum(mode, OperatingMode, name)


def _check_enum(value: Any, kind: type[enum.Enum], name: str = "end_policy") -> Any:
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
