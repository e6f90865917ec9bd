"""Dynamixel servos over ``dynamixel_sdk``: :class:`DynamixelBus`, a :class:`ServoBus`.

Two layers. The public one speaks SI units (rad, rad/s, A) to named motors and checks
every goal against the motor's limits before a byte is sent. The private one runs
each transaction under a lock with a bounded number of tries, checks every status
packet (result, id, data length, error byte), and turns whatever went wrong into one
typed exception from :mod:`ihmkit.errors` naming the motors and the number of tries:

=====================================  ==============================================
what happened                          raised
=====================================  ==============================================
no status packet in time               :class:`~ihmkit.errors.CommTimeoutError`
bad CRC / checksum, cut-off packet     :class:`~ihmkit.errors.ChecksumError`
wrong id, wrong data length            :class:`~ihmkit.errors.PacketError`
port vanished (unplugged, pty closed)  :class:`~ihmkit.errors.DisconnectedError`
port owned by another process          :class:`~ihmkit.errors.PortBusyError`
hardware error bit / refused command   :class:`~ihmkit.errors.ServoHardwareError`
goal outside the configured limits     :class:`~ihmkit.errors.SafetyLimitError`
=====================================  ==============================================

After any exception inside a transaction (``KeyboardInterrupt`` included) the SDK's
``is_using`` flag is cleared and stale input bytes are flushed, so the same bus keeps
working. ``dynamixel_sdk`` and ``serial`` are imported only when a bus or port is
built; ``import ihmkit`` does not load them.

The retry layer is :mod:`ihmkit.hw._dxl_transport`. Port helpers
(:func:`open_port_handler`, :func:`scan`, :func:`read_latency_timer_ms`,
:func:`find_port_by_serial`, ...) live in :mod:`ihmkit.hw._dxl_port` and are
re-exported here. Parts of :class:`DynamixelBus` are mixed in from private modules:
the constructor checks (:mod:`~ihmkit.hw._dxl_config`), the limit-checked goal writes
(:mod:`~ihmkit.hw._dxl_goals`), mode switching and EEPROM writes
(:mod:`~ihmkit.hw._dxl_modes`), and faults and recovery: hardware errors, reboot, Bus
Watchdog, reconnect (:mod:`~ihmkit.hw._dxl_maintenance`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import Any

from ihmkit.errors import (
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    HardwareFault,
    ServoHardwareError,
)
from ihmkit.hw._dxl_config import _Configuration
from ihmkit.hw._dxl_goals import _GoalWrites
from ihmkit.hw._dxl_maintenance import _Maintenance
from ihmkit.hw._dxl_modes import _Modes
from ihmkit.hw._dxl_port import (
    SDK_LATENCY_MS,
    LatencyTimerWarning,
    _check_baudrate,
    adapter_serial_number,
    find_port_by_serial,
    make_port_handler,
    open_port_handler,
    read_latency_timer_ms,
    scan,
)
from ihmkit.hw._dxl_transport import _Transactions
from ihmkit.hw.control_table import (
    MotorConfig,
    amps_to_current,
    current_to_amps,
    decode_sign_magnitude,
    model_by_number,
    velocity_to_rad_s,
)
from ihmkit.hw.interfaces import Clock, OperatingMode
from ihmkit.hw.safety._policy import report_failures

__all__ = [
    "DynamixelBus",
    "LatencyTimerWarning",
    "read_latency_timer_ms",
    "adapter_serial_number",
    "find_port_by_serial",
    "make_port_handler",
    "open_port_handler",
    "scan",
    "SDK_LATENCY_MS",
]


# --- the bus ---------------------------------------------------------------------------


class DynamixelBus(_Configuration, _GoalWrites, _Modes, _Maintenance, _Transactions):
    """Named Dynamixel servos on one port, in SI units (a :class:`ServoBus`).

    The bus owns the port handler it is given and closes it on :meth:`close` or when
    connecting fails. Connecting (done by the constructor unless ``connect=False``) is
    all or nothing: every configured id must answer with its configured model, or the
    port is closed and the error names what was expected and what was found. Each
    motor is then put in its default mode (current-based position on the X series,
    joint mode on Protocol 1.0); on the X series its Current Limit register (EEPROM,
    written only when it differs) and its goal current are set to ``current_limit``.
    A motor reporting a hardware error makes connecting fail unless
    ``reboot_faulted``.

    Use it as a context manager: leaving the ``with`` block, normally or by any
    exception (``KeyboardInterrupt`` included), applies :attr:`end_policy` motor by
    motor and closes the port.

    Parameters
    ----------
    port_handler : dynamixel_sdk.PortHandler
        An open port handler (:func:`open_port_handler` builds one; :meth:`open` does
        it all).
    motors : sequence of MotorConfig
        The servos, with unique names and ids, all speaking ``protocol``.
    protocol : float
        ``2.0`` (X series) or ``1.0`` (MX / RX series).
    packet_handler : dynamixel_sdk packet handler, optional
        Default ``dynamixel_sdk.PacketHandler(protocol)``.
    retries : int
        Tries of each read or plain write before it raises (at least 1).
    safety_retries : int, optional
        Tries of each safety write (torque off, hold); at least ``retries``; default
        ``2 * retries``.
    watchdog : float
        X series Bus Watchdog timeout armed in velocity, current and PWM modes, s
        (0.02 to 2.54).
    default_mode : OperatingMode, optional
        Mode set on connect; ``CURRENT_BASED_POSITION`` by default (joint mode on 1.0).
    end_policy : ihmkit.hw.safety.EndPolicy, optional
        Applied motor by motor when a ``with bus:`` block ends, normally or by an
        exception; ``TORQUE_OFF`` by default.
    park_positions : mapping of str to float, optional
        Park positions, rad, for ``PARK_THEN_RELEASE``.
    hold_current : float, optional
        Goal current of the hold and park policies, A (X series only).
    calibration : ihmkit.hw.calibration.Calibration, optional
        Checked on connect (adapter serial number, ids, models) and applied to the
        motor configs (offsets, directions, limits).
    adapter_serial : str, optional
        Serial number of the USB adapter, checked against ``calibration``.
    reboot_timeout : float
        Longest wait for a rebooted servo to answer again, s.
    reboot_faulted : bool
        On connect, reboot (X series) servos that report a hardware error instead of
        raising :class:`~ihmkit.errors.ServoHardwareError`.
    clock : callable
        Monotonic time source, s.
    sleep : callable
        Sleep function (injected in simulation).
    connect : bool
        Ping and configure the motors now (default True).

    Examples
    --------
    >>> motors = [MotorConfig("left", 20, "XM430-W350", position_limits=(-1.0, 1.0)),
    ...           MotorConfig("right", 21, "XM430-W350", direction=-1)]
    >>> with DynamixelBus.open("/dev/ttyUSB0", 57600, motors) as bus:  # doctest: +SKIP
    ...     bus.set_torque(True)
    ...     bus.write_goal_positions({"left": 0.3, "right": -0.2})
    ...     bus.read_positions()
    """

    def __init__(
        self,
        port_handler: Any,
        motors: Sequence[MotorConfig],
        *,
        protocol: float = 2.0,
        packet_handler: Any = None,
        retries: int = 3,
        safety_retries: int | None = None,
        watchdog: float = 0.1,
        default_mode: OperatingMode | None = None,
        end_policy: Any = None,
        park_positions: Mapping[str, float] | None = None,
        hold_current: float | None = None,
        calibration: Any = None,
        adapter_serial: str | None = None,
        reboot_timeout: float = 2.0,
        reboot_faulted: bool = False,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        connect: bool = True,
    ) -> None:
        self._port = port_handler
        self._closed = False
        try:
            self._configure_bus(
                motors,
                protocol=protocol,
                packet_handler=packet_handler,
                retries=retries,
                safety_retries=safety_retries,
                watchdog=watchdog,
                default_mode=default_mode,
                end_policy=end_policy,
                park_positions=park_positions,
                hold_current=hold_current,
                calibration=calibration,
                adapter_serial=adapter_serial,
                reboot_timeout=reboot_timeout,
                reboot_faulted=reboot_faulted,
                clock=clock,
                sleep=sleep,
            )
            if connect:
                self.connect()
        except BaseException:
            self.close()  # the bus owns the port: never leave it open behind a failure
            raise

    # --- construction -----------------------------------------------------------------
    @classmethod
    def open(
        cls,
        port: str,
        baudrate: int,
        motors: Sequence[MotorConfig],
        protocol: float = 2.0,
        *,
        latency_ms: float | None = None,
        exclusive: bool = True,
        **kwargs: Any,
    ) -> DynamixelBus:
        """Open ``port`` exclusively at ``baudrate`` and connect to ``motors``.

        Warns with :class:`LatencyTimerWarning` when the adapter's latency timer is
        above 1 ms. Other keyword arguments go to the constructor.

        Raises
        ------
        PortBusyError
            Another process or bus owns the port.
        DisconnectedError
            The port does not exist.
        CommunicationError, ConfigurationError
            Connecting failed (the port is closed again).
        """
        baudrate = _check_baudrate(baudrate)
        handler = open_port_handler(port, baudrate, latency_ms=latency_ms, exclusive=exclusive)
        kwargs.setdefault("adapter_serial", adapter_serial_number(port))
        return cls(handler, motors, protocol=protocol, **kwargs)

    def connect(self) -> None:
        """Check every motor answers with its model, then configure it (all or nothing)."""
        expected = {m.id: m.model for m in self._motors.values()}
        found: dict[int, str | None] = {}
        wrong = False
        for m in self._motors.values():
            try:
                number = self._ping(m)
            except CommunicationError as err:
                if isinstance(err, DisconnectedError):
                    raise
                found[m.id] = None
                continue
            try:
                found[m.id] = model_by_number(number, self.protocol).name
            except ConfigurationError:
                found[m.id] = f"model {number}"
            wrong = wrong or found[m.id] != m.model
        self.found_models = found
        if wrong or None in found.values():
            shown = {i: ("no answer" if v is None else v) for i, v in found.items()}
            message = f"connecting on {self.port_name} failed: expected {expected}, found {shown}"
            missing = tuple(i for i, v in found.items() if v is None)
            if wrong:
                raise ConfigurationError(message)
            raise CommTimeoutError(message, ids=missing, tries=self.retries)
        faulted = {n: bits for n, bits in self.read_hardware_errors().items() if bits}
        if faulted and not self.reboot_faulted:
            detail = "; ".join(
                f"motor {n!r} (id {self._motors[n].id}): {', '.join(b)}" for n, b in faulted.items()
            )
            raise ServoHardwareError(
                f"connecting on {self.port_name}: hardware error on {detail} (pass "
                "reboot_faulted=True to reboot them on connect)",
                ids=tuple(self._motors[n].id for n in faulted),
            )
        for m in self._motors.values():
            if m.name in faulted:
                self.reboot(m.name)
            self._configure(m)

    def _configure(self, m: MotorConfig) -> None:
        self._torque[m.name] = bool(self._read(m, "torque_enable"))
        self.set_operating_mode(m.name, self.default_mode)
        if m.spec.has_current:
            units = amps_to_current(m.current_limit, m.spec)
            # The servo's own Current Limit (EEPROM) bounds current and current-based
            # position modes even if a bad goal ever got through; written only on change.
            if self._read(m, "current_limit", allow_alert=True) != units:
                self.write_eeprom(m.name, "current_limit", units)
            self._write(m, "goal_current", units)

    # --- properties -------------------------------------------------------------------
    @property
    def motor_names(self) -> tuple[str, ...]:
        return tuple(self._motors)

    @property
    def motors(self) -> Mapping[str, MotorConfig]:
        """The motor configs by name (after any calibration)."""
        return dict(self._motors)

    @property
    def port_name(self) -> str:
        return str(getattr(self._port, "port_name", "?"))

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def error_counts(self) -> dict[str, int]:
        """Failed tries per motor since the bus was built."""
        with self._lock:
            return dict(self._errors)

    # --- ServoBus ---------------------------------------------------------------------
    def _motor(self, name: str) -> MotorConfig:
        if isinstance(name, str) and name in self._motors:
            return self._motors[name]
        raise ConfigurationError(f"unknown motor {name!r} (motors: {', '.join(self._motors)})")

    def _select(self, names: Sequence[str] | None) -> list[MotorConfig]:
        """The motors named in ``names`` (all when None); a bare string is refused."""
        if names is None:
            return list(self._motors.values())
        if isinstance(names, str | bytes) or not isinstance(names, Sequence | AbstractSet):
            raise ConfigurationError(
                f"names must be a sequence of motor names such as [{next(iter(self._motors))!r}]"
                f" (or None for all), got {names!r}"
            )
        return [self._motor(n) for n in names]

    def read_positions(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Joint angles, rad."""
        motors = self._select(names)
        raw = self._read_many(motors, "present_position")
        return {m.name: m.ticks_to_joint(raw[m.id]) for m in motors}

    def read_velocities(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Joint velocities, rad/s."""
        motors = self._select(names)
        if self.protocol == 2.0:
            raw = self._read_many(motors, "present_velocity")
        else:
            raw = {
                i: decode_sign_magnitude(v)
                for i, v in self._read_many(motors, "present_speed").items()
            }
        return {m.name: m.direction * velocity_to_rad_s(raw[m.id], m.spec) for m in motors}

    def read_currents(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Motor currents, A (sign of the joint direction)."""
        motors = self._select(names)
        for m in motors:
            if not m.spec.has_current:
                raise ConfigurationError(f"motor {m.name!r}: {m.model} has no current sensing")
        raw = self._read_many(motors, "present_current")
        return {m.name: m.direction * current_to_amps(raw[m.id], m.spec) for m in motors}

    def set_torque(self, enabled: bool, names: Sequence[str] | None = None) -> None:
        """Torque on or off, motor by motor: one failure never skips the others.

        Torque off is a safety write (``safety_retries`` tries, hardware alerts
        ignored). Torque on refuses a motor with a hardware error.

        Raises
        ------
        ConfigurationError
            ``enabled`` is not a bool (nothing is sent).
        """
        if not isinstance(enabled, bool):
            raise ConfigurationError(f"enabled must be True or False, got {enabled!r}")
        errors: list[Exception] = []
        for m in self._select(names):
            try:
                if enabled:
                    self._write(m, "torque_enable", 1, allow_alert=False)
                else:
                    self._write(m, "torque_enable", 0, tries=self.safety_retries)
                self._torque[m.name] = bool(enabled)
            except (CommunicationError, HardwareFault) as err:
                errors.append(err)
        if errors:
            first = errors[0]
            for other in errors[1:]:
                first.add_note(f"also: {other}")
            raise first

    # --- end state --------------------------------------------------------------------
    def apply_end_policy(self) -> dict[str, BaseException]:
        """Apply :attr:`end_policy` motor by motor; return the motors it could not treat."""
        from ihmkit.hw.safety import apply_end_policy

        hold = self.hold_current if self.protocol == 2.0 else None
        return apply_end_policy(
            self,
            self.end_policy,
            park_positions=self.park_positions,
            hold_current=hold,
            tries=2,
            clock=self._clock,
            sleep=self._sleep,
        )

    def __enter__(self) -> DynamixelBus:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            failures = self.apply_end_policy() if not self._closed else {}
        finally:
            self.close()
        report_failures(failures, f"end policy {self.end_policy.value} not applied to", exc)
        return False

    def close(self) -> None:
        """Close the port (idempotent). Motors keep their last state; use ``with bus:``
        to apply the end policy first."""
        if self._closed:
            return
        self._closed = True
        lock = getattr(self, "_lock", None)
        locked = lock.acquire(timeout=1.0) if lock is not None else False
        try:  # wait (briefly) for a transaction in another thread to finish
            self._port.closePort()
        except Exception:  # noqa: BLE001 - closing a vanished port
            pass
        finally:
            if locked:
                lock.release()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        motors = ", ".join(f"{m.name}={m.id}" for m in self._motors.values())
        return f"DynamixelBus({self.port_name!r}, protocol={self.protocol}, [{motors}], {state})"
