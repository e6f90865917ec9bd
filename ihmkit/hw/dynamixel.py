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
re-exported here.
"""

from __future__ import annotations

import contextlib
import enum
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import Any

from ihmkit._validation import check_scalar
from ihmkit.errors import (
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    HardwareFault,
    SafetyLimitError,
    ServoHardwareError,
)
from ihmkit.hw._dxl_port import (
    _COMM_SUCCESS,
    SDK_LATENCY_MS,
    LatencyTimerWarning,
    _check_baudrate,
    _check_protocol,
    _comm_failure,
    adapter_serial_number,
    find_port_by_serial,
    make_port_handler,
    open_port_handler,
    read_latency_timer_ms,
    scan,
)
from ihmkit.hw._dxl_transport import _takes, _Transactions
from ihmkit.hw.control_table import (
    P1_ERROR_BITS,
    X_HARDWARE_ERROR_BITS,
    X_OPERATING_MODES,
    MotorConfig,
    amps_to_current,
    current_to_amps,
    decode_error_bits,
    decode_sign_magnitude,
    encode_sign_magnitude,
    model_by_number,
    rad_s_to_velocity,
    velocity_to_rad_s,
)
from ihmkit.hw.interfaces import Clock, OperatingMode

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

_WATCHDOG_UNIT_S = 0.020
_WATCHDOG_MODES = (OperatingMode.VELOCITY, OperatingMode.CURRENT, OperatingMode.PWM)
_P1_MODES = (OperatingMode.POSITION, OperatingMode.CURRENT_BASED_POSITION, OperatingMode.VELOCITY)
_POSITION_MODES = (
    OperatingMode.POSITION,
    OperatingMode.EXTENDED_POSITION,
    OperatingMode.CURRENT_BASED_POSITION,
)


# --- the bus ---------------------------------------------------------------------------


class DynamixelBus(_Transactions):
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
            import dynamixel_sdk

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

    def mode(self, name: str) -> OperatingMode:
        """The operating mode this bus last set on motor ``name``."""
        m = self._motor(name)
        if m.name not in self._modes:
            raise ConfigurationError(
                f"motor {name!r} has no mode set (not connected, or its last mode change failed)"
            )
        return self._modes[m.name]

    # --- hardware errors --------------------------------------------------------------
    def read_hardware_errors(
        self, names: Sequence[str] | None = None
    ) -> dict[str, tuple[str, ...]]:
        """Hardware error bits of each motor by name (empty tuple: no error).

        X series: the Hardware Error Status register (address 70); Protocol 1.0: the
        error byte of a status packet.
        """
        out = {}
        for m in self._select(names):
            bits = self._hardware_bits(m)
            table = X_HARDWARE_ERROR_BITS if self.protocol == 2.0 else P1_ERROR_BITS
            out[m.name] = decode_error_bits(bits, table)
        return out

    def reboot(self, name: str) -> None:
        """Reboot one X-series servo (clears its hardware error), then restore its mode,
        watchdog, goal current and torque.

        Raises
        ------
        ConfigurationError
            On Protocol 1.0, which has no reboot instruction.
        CommTimeoutError
            The servo did not answer within ``reboot_timeout``.
        """
        m = self._motor(name)
        if self.protocol != 2.0:
            raise ConfigurationError(
                "Protocol 1.0 servos have no reboot instruction; "
                "remove the cause of the error or power-cycle"
            )

        def op() -> None:
            result, error = self._ph.reboot(self._port, m.id)
            if result != _COMM_SUCCESS:
                raise _comm_failure(result, (m.id,))

        self._run("reboot", [m], op, self.safety_retries)
        deadline = self._clock() + self.reboot_timeout
        while True:
            try:
                self._ping(m)
                break
            except CommunicationError:
                if self._clock() >= deadline:
                    raise
                self._sleep(0.05)
        mode = self._modes.pop(m.name, self.default_mode)
        torque = self._torque.get(m.name, False)
        self._torque[m.name] = False
        self.set_operating_mode(m.name, mode, force=True)
        if m.spec.has_current:
            self._write(m, "goal_current", amps_to_current(m.current_limit, m.spec))
        if torque:
            self.set_torque(True, [m.name])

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

    def set_operating_mode(self, name: str, mode: OperatingMode, *, force: bool = False) -> None:
        """Set a motor's mode (torque off while the EEPROM changes, then restored).

        The X series Bus Watchdog is armed in velocity, current and PWM modes (so a dead
        host stops the motor) and disarmed in the position modes. On Protocol 1.0 the
        position modes are joint mode with CW/CCW limits from ``position_limits`` and
        velocity is wheel mode.

        Changing into a position mode writes goal position = present position before
        the torque comes back on, so the servo holds where it is instead of moving to
        an old goal; if that write fails the torque stays off.
        """
        m = self._motor(name)
        mode = _check_mode("mode", mode)
        if not force and self._modes.get(m.name) is mode:
            return
        try:
            if self.protocol == 2.0:
                self._set_mode_x(m, mode)
            else:
                self._set_mode_p1(m, mode)
        except BaseException:
            self._modes.pop(m.name, None)  # half changed: its mode is unknown now
            raise
        self._modes[m.name] = mode

    def _set_mode_x(self, m: MotorConfig, mode: OperatingMode) -> None:
        code = X_OPERATING_MODES[mode]
        # Disarmed first: this also clears a tripped watchdog, which refuses goal writes.
        self._write(m, "bus_watchdog", 0)
        if self._read(m, "operating_mode", allow_alert=True) != code:
            with self._torque_released(m, settle_goal=mode in _POSITION_MODES):
                self._write_confirmed(m, "operating_mode", code)
        if mode in _WATCHDOG_MODES:
            self._write(m, "bus_watchdog", self._watchdog_units)

    def _set_mode_p1(self, m: MotorConfig, mode: OperatingMode) -> None:
        if mode not in _P1_MODES:
            raise ConfigurationError(
                f"motor {m.name!r}: Protocol 1.0 servos have no {mode.value} mode"
            )
        if mode is OperatingMode.VELOCITY:
            cw = ccw = 0
        else:
            a, b = (m.joint_to_ticks(v) for v in m.position_limits)
            cw, ccw = min(a, b), max(a, b)
        changes = {
            field: value
            for field, value in (("cw_angle_limit", cw), ("ccw_angle_limit", ccw))
            if self._read(m, field, allow_alert=True) != value
        }
        if changes:
            joint = mode is not OperatingMode.VELOCITY
            with self._torque_released(m, settle_goal=joint, goal_within=(cw, ccw)):
                for field, value in changes.items():
                    self._write_confirmed(m, field, value)

    def watchdog_tripped(self, names: Sequence[str] | None = None) -> dict[str, bool]:
        """Whether each X-series motor's Bus Watchdog has tripped (host was silent too
        long). A tripped servo has stopped and ignores goal writes until re-armed."""
        out = {}
        for m in self._select(names):
            if self.protocol != 2.0:
                out[m.name] = False
                continue
            value = self._read(m, "bus_watchdog", allow_alert=True)
            out[m.name] = value == -1  # the register reads 0xFF (-1) once tripped
        return out

    def rearm_watchdog(self, names: Sequence[str] | None = None) -> None:
        """Clear a tripped Bus Watchdog and arm it again (motors in velocity, current or
        PWM mode); goal writes are accepted again afterwards."""
        for m in self._select(names):
            if self.protocol != 2.0:
                continue
            self._write(m, "bus_watchdog", 0)
            if self._modes.get(m.name) in _WATCHDOG_MODES:
                self._write(m, "bus_watchdog", self._watchdog_units)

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

    def write_eeprom(self, name: str, field: str, value: int) -> None:
        """Write an EEPROM field with torque off, confirm it by reading back, then
        restore the torque.

        The value is range-checked before anything is sent. The torque is restored
        (when it was on) also when the write or its read-back fails; only an interrupt
        (``KeyboardInterrupt``) leaves it off.

        Raises
        ------
        ConfigurationError
            ``field`` is not in EEPROM, or ``value`` is not an int in its range.
        ServoHardwareError
            The value read back differs from the one written.
        """
        m = self._motor(name)
        fld = m.spec.field(field)
        if fld.address >= m.spec.eeprom_end:
            raise ConfigurationError(f"{field} is not an EEPROM field of the {m.model}")
        value = self._checked_value(m, field, value)
        with self._torque_released(m):
            self._write_confirmed(m, field, value)

    def _write_confirmed(self, m: MotorConfig, field: str, value: int) -> None:
        """Write one field, then read it back; raise ServoHardwareError on a mismatch."""
        self._write(m, field, value)
        back = self._read(m, field, allow_alert=True)
        if back != value:
            raise ServoHardwareError(
                f"EEPROM write of {field} on motor {m.name!r} (id {m.id}) not confirmed: "
                f"wrote {value}, read back {back}",
                ids=(m.id,),
            )

    @contextlib.contextmanager
    def _torque_released(
        self,
        m: MotorConfig,
        *,
        settle_goal: bool = False,
        goal_within: tuple[int, int] | None = None,
    ) -> Iterator[None]:
        """Torque off for the ``with`` block, then back to what it was.

        The torque is restored after the block also when it raised an
        :class:`Exception` (an interrupt leaves it off). With ``settle_goal``, goal
        position = present position (clipped to ``goal_within`` ticks) is written
        first; if that fails the torque stays off. The torque cache follows every step.
        """
        torque = bool(self._read(m, "torque_enable", allow_alert=True))
        self._torque[m.name] = torque
        if torque:
            self._write(m, "torque_enable", 0, tries=self.safety_retries)
            self._torque[m.name] = False
        try:
            yield
        except Exception as err:
            try:
                self._restore_torque(m, torque, settle_goal, goal_within)
            except Exception as again:  # noqa: BLE001 - the first error is the one to raise
                err.add_note(f"motor {m.name!r}: torque left off ({again})")
            raise
        self._restore_torque(m, torque, settle_goal, goal_within)

    def _restore_torque(
        self,
        m: MotorConfig,
        torque: bool,
        settle_goal: bool,
        goal_within: tuple[int, int] | None,
    ) -> None:
        if settle_goal:
            goal = self._read(m, "present_position", allow_alert=True)
            if goal_within is not None:
                goal = min(max(goal, goal_within[0]), goal_within[1])
            self._write(m, "goal_position", goal)
        if torque:
            self._write(m, "torque_enable", 1, allow_alert=False)
            self._torque[m.name] = True

    def read_register(self, name: str, field: str) -> int:
        """Raw (sign-decoded) value of any control-table field, for diagnostics."""
        return self._read(self._motor(name), field, allow_alert=True)

    # --- recovery and end state -------------------------------------------------------
    def reconnect(
        self,
        port: str | None = None,
        *,
        baudrate: int | None = None,
        latency_ms: float | None = None,
    ) -> None:
        """Reopen the port and connect again, all or nothing; restore the modes set before.

        Without ``port``, the adapter is looked up by its serial number when that is
        known (a replugged adapter may come back as another ``ttyUSB`` index, and
        another adapter may have taken the old one); the old path is used only when no
        serial number is known.

        Raises
        ------
        DisconnectedError
            No adapter with the known serial number is plugged in.
        """
        if port is not None:
            path = port
        elif self.adapter_serial:
            path = find_port_by_serial(self.adapter_serial)
        else:
            path = self.port_name
        baud = (
            int(getattr(self._port, "baudrate", 57600))
            if baudrate is None
            else _check_baudrate(baudrate)
        )
        latency = getattr(self._port, "latency_ms", None) if latency_ms is None else latency_ms
        with self._lock:
            try:
                self._port.closePort()
            except Exception:  # noqa: BLE001 - the old port is gone anyway
                pass
            handler = open_port_handler(path, baud, latency_ms=latency)
            self._port = handler
            self._disconnected = None
            self._closed = False
        modes = dict(self._modes)
        self._modes.clear()
        try:
            self.connect()
            for name, mode in modes.items():
                self.set_operating_mode(name, mode)
        except BaseException:
            self.close()
            raise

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
        if failures:
            detail = ", ".join(f"{n} ({type(e).__name__}: {e})" for n, e in failures.items())
            message = f"end policy {self.end_policy.value} not applied to: {detail}"
            if exc is None:
                raise HardwareFault(message) from next(iter(failures.values()))
            exc.add_note(message)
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
