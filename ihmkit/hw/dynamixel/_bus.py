"""Dynamixel servos over ``dynamixel_sdk``: :class:`DynamixelBus`, a :class:`ServoBus`.

The bus is the public layer, in SI units (rad, rad/s, A) for named motors, over three
objects it composes and owns:

* a :class:`~._transport.Transport` (the port, the lock, the tries, the disconnect
  latch, the failed-try counters, the injected ``sleep`` and ``clock``);
* a protocol object, :class:`~._protocol.Protocol2` or :class:`~._protocol.Protocol1`
  (status layout, error and alert bits, ping, mode switching, what the version has);
* :class:`~._registers.Registers` (raw control-table reads and writes, every status
  packet checked).

Every goal is checked against the motor's limits before a byte is sent. Whatever goes
wrong on the wire becomes one typed exception from :mod:`ihmkit.errors` naming the
motors and the number of tries:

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
servo outside its limits on connect    :class:`~ihmkit.errors.SafetyLimitError`
=====================================  ==============================================

After any exception inside a transaction (``KeyboardInterrupt`` included) the SDK's
busy flag is cleared and the bus is marked out of step: the next transaction first
waits one reply window and flushes the input, so it never takes the late reply of the
interrupted request as its own (see :mod:`._transport` for the window and its limit).
The end policy run by ``__exit__`` after an interrupt therefore reads fresh values.

Logging: the ``ihmkit.hw.dynamixel`` logger gets a debug record for each failed try
and a warning on each reconnect.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import Any

from ihmkit._optional import require
from ihmkit.errors import (
    CommTimeoutError,
    CommunicationError,
    ConfigurationError,
    DisconnectedError,
    HardwareFault,
    SafetyLimitError,
    ServoHardwareError,
)
from ihmkit.hw.dynamixel import _goals, _limits
from ihmkit.hw.dynamixel._modes import Modes
from ihmkit.hw.dynamixel._options import (
    BusOptions,
    OutsideLimits,
    check_motors,
    options_from_keywords,
)
from ihmkit.hw.dynamixel._port import (
    LatencyReader,
    PortLister,
    _check_baudrate,
    adapter_serial_number,
    find_port_by_serial,
    open_port_handler,
    read_latency_timer_ms,
    system_ports,
)
from ihmkit.hw.dynamixel._protocol import POSITION_MODES, WATCHDOG_MODES, protocol_for
from ihmkit.hw.dynamixel._registers import Registers
from ihmkit.hw.dynamixel._transport import Transport
from ihmkit.hw.dynamixel.control_table import (
    MotorConfig,
    amps_to_current,
    current_to_amps,
    decode_error_bits,
    model_by_number,
    velocity_to_rad_s,
)
from ihmkit.hw.interfaces import Clock, OperatingMode
from ihmkit.hw.safety import EndPolicy, report_failures

__all__ = ["DynamixelBus"]

_REBOOT_POLL_S = 0.05


class DynamixelBus:
    """Named Dynamixel servos on one port, in SI units (a :class:`ServoBus`).

    The bus owns the port handler it is given and closes it on :meth:`close` or when
    connecting fails. Connecting (done by the constructor unless ``connect=False``) is
    all or nothing: every configured id must answer with its configured model, or the
    port is closed and the error names what was expected and what was found. A motor
    reporting a hardware error makes connecting fail unless ``reboot_faulted``; a
    motor found outside its ``position_limits`` (in a position default mode) makes it
    fail unless ``outside_limits=OutsideLimits.BRING_INSIDE``. Each motor is then put
    in its default mode (current-based position on the X series, joint mode on
    Protocol 1.0); on the X series its Current Limit register (EEPROM, written only
    when it differs) and its goal current are set to ``current_limit``.

    Use it as a context manager: leaving the ``with`` block, normally or by any
    exception (``KeyboardInterrupt`` included), applies the end policy motor by motor
    and closes the port.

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
    options : BusOptions, optional
        Tries, watchdog, modes, end policy, ... validated and frozen.
    **option_keywords
        Instead of ``options``, the fields of :class:`BusOptions` as keywords
        (``tries=5, end_policy=EndPolicy.HOLD``).
    calibration : ihmkit.hw.dynamixel.calibration.Calibration, optional
        Checked on connect (adapter serial number, ids, models) and applied to the
        motor configs (offsets, directions, limits).
    adapter_serial : str, optional
        Serial number of the USB adapter, checked against ``calibration`` and used by
        :meth:`reconnect` to find the adapter again.
    list_ports : callable
        Lists the serial ports for :meth:`reconnect` (pyserial's by default).
    latency_reader : callable
        Reads an adapter's latency timer for :meth:`reconnect`.
    clock : callable
        Monotonic time source, s.
    sleep : callable
        Sleep function, s; every wait of the bus goes through it (inject one that
        really waits when the servos answer in wall time, as the pty emulator does).
    connect : bool
        Ping and configure the motors now (default True).

    ``retries`` and ``safety_retries`` are deprecated aliases of ``tries`` and
    ``safety_tries`` (they always counted tries): they warn with DeprecationWarning and
    will be removed in the next release.

    Notes
    -----
    After any failed try or exception inside a transaction (``KeyboardInterrupt``
    included) the next transaction first waits one reply window (twice the latency
    allowance, the return delay and the longest status packet: about 40 ms at 57600
    baud with the SDK's 16 ms allowance, through ``sleep``) and flushes the input, so it never
    takes the late reply of the earlier request as its own; a call that succeeds costs
    nothing extra. Dynamixel packets carry no sequence number, so a reply later than
    every try *and* that window (a servo whose Return Delay Time was raised, an adapter
    buffering beyond its latency timer) can still be taken by the next call of the same
    length. Keep the Return Delay Time low (``write_eeprom(name, "return_delay_time",
    0)``), keep ``latency_ms`` at least the adapter's latency timer (the default), and
    after a fault read back what matters (``read_positions()``) before commanding from
    it; the end policies do.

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
        options: BusOptions | None = None,
        calibration: Any = None,
        adapter_serial: str | None = None,
        list_ports: PortLister = system_ports,
        latency_reader: LatencyReader = read_latency_timer_ms,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        connect: bool = True,
        **option_keywords: Any,
    ) -> None:
        self._transport: Transport | None = None
        self._port_handler = port_handler
        try:
            opts = options_from_keywords(options, option_keywords)
            self._protocol = protocol_for(protocol)
            if packet_handler is None:
                dynamixel_sdk = require("dynamixel_sdk")

                packet_handler = dynamixel_sdk.PacketHandler(self._protocol.version)
            if calibration is not None:
                motors = calibration.apply(tuple(motors), adapter_serial=adapter_serial)
            motors = check_motors(motors, self._protocol.version)
            self._motors: dict[str, MotorConfig] = {m.name: m for m in motors}
            self._options = opts.check_for(motors)
            self._check_default_mode(self._options)
            self._transport = Transport(
                port_handler,
                {m.id: m.name for m in motors},
                tries=opts.tries,
                safety_tries=opts.safety_tries,
                clock=clock,
                sleep=sleep,
            )
            self._registers = Registers(self._transport, self._protocol, packet_handler, motors)
            self._adapter_serial = adapter_serial
            self._list_ports = list_ports
            self._latency_reader = latency_reader
            self._modes = Modes(self._registers, self._protocol)
            self._found_models: dict[int, str | None] = {}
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
        list_ports: PortLister = system_ports,
        latency_reader: LatencyReader = read_latency_timer_ms,
        **kwargs: Any,
    ) -> DynamixelBus:
        """Open ``port`` exclusively at ``baudrate`` and connect to ``motors``.

        Warns with :class:`LatencyTimerWarning` when the adapter's latency timer (read
        by ``latency_reader``) is above 1 ms. ``list_ports`` finds the adapter's serial
        number. Other keyword arguments go to the constructor.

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
        handler = open_port_handler(
            port,
            baudrate,
            latency_ms=latency_ms,
            exclusive=exclusive,
            latency_reader=latency_reader,
        )
        try:
            if "adapter_serial" not in kwargs:
                kwargs["adapter_serial"] = adapter_serial_number(port, list_ports=list_ports)
        except BaseException:
            handler.closePort()
            raise
        return cls(
            handler,
            motors,
            protocol=protocol,
            list_ports=list_ports,
            latency_reader=latency_reader,
            **kwargs,
        )

    def _check_default_mode(self, options: BusOptions) -> None:
        mode = options.default_mode
        if mode is not None and mode not in self._protocol.modes:
            raise ConfigurationError(
                f"default_mode: Protocol {self.protocol} servos have no {mode.value} mode"
            )

    def connect(self) -> None:
        """Check every motor answers with its model and is inside its limits, then
        configure it (all or nothing)."""
        regs = self._registers
        expected = {m.id: m.model for m in self._motors.values()}
        found: dict[int, str | None] = {}
        wrong = False
        for m in self._motors.values():
            try:
                number = regs.ping(m)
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
        self._found_models = found
        if wrong or None in found.values():
            shown = {i: ("no answer" if v is None else v) for i, v in found.items()}
            message = f"connecting on {self.port_name} failed: expected {expected}, found {shown}"
            missing = tuple(i for i, v in found.items() if v is None)
            if wrong:
                raise ConfigurationError(message)
            raise CommTimeoutError(message, ids=missing, tries=self.tries)
        faulted = {n: bits for n, bits in self.read_hardware_errors().items() if bits}
        if faulted and not self._options.reboot_faulted:
            detail = "; ".join(
                f"motor {n!r} (id {self._motors[n].id}): {', '.join(b)}" for n, b in faulted.items()
            )
            raise ServoHardwareError(
                f"connecting on {self.port_name}: hardware error on {detail} (pass "
                "reboot_faulted=True to reboot them on connect)",
                ids=tuple(self._motors[n].id for n in faulted),
            )
        for name in faulted:
            self.reboot(name)
        motors = tuple(self._motors.values())
        outside = {}
        if self.default_mode in POSITION_MODES:  # a wheel has no position limits
            outside = _limits.outside_limits(self._registers, motors)
        if outside and self._options.outside_limits is OutsideLimits.REFUSE:
            raise SafetyLimitError(
                _limits.refusal(self.port_name, self._motors, outside, self._options)
            )
        for m in motors:
            self._configure(m)
        if outside:
            _limits.bring_inside(self, self._registers, outside, self._options)

    def _configure(self, m: MotorConfig) -> None:
        regs = self._registers
        regs.torque[m.name] = bool(regs.read(m, "torque_enable"))
        if m.spec.has_current:
            # The servo's own Current Limit (EEPROM) bounds current and current-based
            # position modes even if a bad goal ever got through; written only on change,
            # and before the mode, whose goal current must not exceed it.
            units = amps_to_current(m.current_limit, m.spec)
            if regs.read(m, "current_limit", allow_alert=True) != units:
                self.write_eeprom(m.name, "current_limit", units)
        self.set_operating_mode(m.name, self.default_mode)
        if m.spec.has_current:
            regs.write(m, "goal_current", amps_to_current(m.current_limit, m.spec))

    # --- properties -------------------------------------------------------------------
    @property
    def motor_names(self) -> tuple[str, ...]:
        return tuple(self._motors)

    @property
    def motors(self) -> Mapping[str, MotorConfig]:
        """The motor configs by name (after any calibration)."""
        return dict(self._motors)

    @property
    def protocol(self) -> float:
        """The Dynamixel protocol version, 2.0 or 1.0."""
        return self._protocol.version

    @property
    def options(self) -> BusOptions:
        """The bus's frozen options; assign a new :class:`BusOptions` to change them."""
        return self._options

    @options.setter
    def options(self, options: BusOptions) -> None:
        if not isinstance(options, BusOptions):
            raise ConfigurationError(f"options must be a BusOptions, got {options!r}")
        self._check_default_mode(options)
        self._options = options.check_for(tuple(self._motors.values()))
        self._transport.tries = options.tries
        self._transport.safety_tries = options.safety_tries

    def replace_options(self, **changes: Any) -> None:
        """``bus.options = dataclasses.replace(bus.options, **changes)`` (validated).

        Changing ``tries`` without ``safety_tries`` sets the latter back to its default,
        twice the new ``tries``.
        """
        if "tries" in changes and "safety_tries" not in changes:
            changes["safety_tries"] = None
        self.options = dataclasses.replace(self._options, **changes)

    @property
    def tries(self) -> int:
        """Tries of each read or plain write."""
        return self._options.tries

    @property
    def safety_tries(self) -> int:
        """Tries of each safety write (torque off, hold)."""
        return self._options.safety_tries

    @property
    def retries(self) -> int:
        """Deprecated alias of :attr:`tries` (it always counted tries)."""
        import warnings

        warnings.warn(
            "DynamixelBus.retries is deprecated; use DynamixelBus.tries",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.tries

    @property
    def safety_retries(self) -> int:
        """Deprecated alias of :attr:`safety_tries` (it always counted tries)."""
        import warnings

        warnings.warn(
            "DynamixelBus.safety_retries is deprecated; use DynamixelBus.safety_tries",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.safety_tries

    @property
    def reboot_timeout(self) -> float:
        """How long a reboot of a faulted servo may take, s (``options.reboot_timeout``)."""
        return self._options.reboot_timeout

    @property
    def reboot_faulted(self) -> bool:
        """Whether connect reboots servos that report a hardware error."""
        return self._options.reboot_faulted

    @property
    def default_mode(self) -> OperatingMode:
        """The mode set on connect."""
        return self._options.default_mode or self._protocol.default_mode

    @property
    def end_policy(self) -> EndPolicy:
        return self._options.end_policy

    @property
    def park_positions(self) -> dict[str, float] | None:
        parks = self._options.park_positions
        return None if parks is None else dict(parks)

    @property
    def hold_current(self) -> float | None:
        return self._options.hold_current

    @property
    def adapter_serial(self) -> str | None:
        """USB serial number of the adapter (None for ptys and unknown adapters)."""
        return self._adapter_serial

    @property
    def found_models(self) -> dict[int, str | None]:
        """Model name found at each id on the last connect (None: no answer)."""
        return dict(self._found_models)

    @property
    def port_name(self) -> str:
        return self._transport.port_name if self._transport else "?"

    @property
    def closed(self) -> bool:
        return self._transport is None or self._transport.closed

    @property
    def error_counts(self) -> dict[str, int]:
        """Failed tries per motor since the bus was built."""
        return self._transport.error_counts

    @property
    def resyncs(self) -> int:
        """How many times the bus waited out a reply window and flushed after a fault."""
        return self._transport.resyncs

    @property
    def torque(self) -> dict[str, bool]:
        """The torque state this bus last set or read, per motor."""
        return dict(self._registers.torque)

    @property
    def port_handler(self) -> Any:
        """The SDK port handler (for diagnostics; the bus owns it)."""
        return self._transport.port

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
        raw = self._registers.read_many(motors, "present_position")
        return {m.name: m.ticks_to_joint(raw[m.id]) for m in motors}

    def read_velocities(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Joint velocities, rad/s."""
        motors = self._select(names)
        proto = self._protocol
        raw = self._registers.read_many(motors, proto.present_velocity_field)
        return {
            m.name: m.direction * velocity_to_rad_s(proto.decode_velocity(raw[m.id]), m.spec)
            for m in motors
        }

    def read_currents(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """Motor currents, A (sign of the joint direction)."""
        motors = self._select(names)
        for m in motors:
            if not m.spec.has_current:
                raise ConfigurationError(f"motor {m.name!r}: {m.model} has no current sensing")
        raw = self._registers.read_many(motors, "present_current")
        return {m.name: m.direction * current_to_amps(raw[m.id], m.spec) for m in motors}

    def write_goal_positions(self, goals: Mapping[str, float]) -> None:
        """Command joint angles, rad; every goal is checked against its limits first.

        Raises
        ------
        SafetyLimitError
            A goal is outside its motor's ``position_limits`` (nothing is sent).
        """
        ticks = _goals.position_ticks(_goals.checked_goals(goals, "position", self._motor))
        self._registers.write_many("goal_position", ticks)

    def write_goal_currents(self, goals: Mapping[str, float]) -> None:
        """Command currents, A (X series); each is checked against ``current_limit`` first.

        In current mode the sign follows the joint direction. In the other modes
        (current-based position) the goal current is the limit of the position loop's
        current: a magnitude, and a negative goal is refused.

        Raises
        ------
        SafetyLimitError
            A goal exceeds its motor's current limit, or is negative outside current
            mode (nothing is sent).
        ConfigurationError
            A motor has no current control (Protocol 1.0 models).
        """
        checked = _goals.checked_goals(goals, "current", self._motor)
        self._registers.write_many(
            "goal_current", _goals.current_units(checked, self._modes.current)
        )

    def write_goal_velocities(self, goals: Mapping[str, float]) -> None:
        """Command joint velocities, rad/s, of motors in ``VELOCITY`` mode (wheel mode on
        Protocol 1.0).

        Raises
        ------
        SafetyLimitError
            A goal exceeds its motor's velocity limit (nothing is sent).
        ConfigurationError
            A motor is not in ``VELOCITY`` mode (nothing is sent).
        """
        checked = _goals.checked_goals(goals, "velocity", self._motor)
        units = _goals.velocity_units(checked, self._modes.current)
        encode = self._protocol.encode_velocity
        self._registers.write_many(
            self._protocol.velocity_field, {m: encode(u) for m, u in units.items()}
        )

    def set_torque(self, enabled: bool, names: Sequence[str] | None = None) -> None:
        """Torque on or off, motor by motor: one failure never skips the others.

        Torque off is a safety write (``safety_tries`` tries, hardware alerts
        ignored). Torque on refuses a motor with a hardware error.

        Raises
        ------
        ConfigurationError
            ``enabled`` is not a bool (nothing is sent).
        """
        if not isinstance(enabled, bool):
            raise ConfigurationError(f"enabled must be True or False, got {enabled!r}")
        regs = self._registers
        errors: list[Exception] = []
        for m in self._select(names):
            try:
                if enabled:
                    regs.write(m, "torque_enable", 1, allow_alert=False)
                else:
                    regs.write(m, "torque_enable", 0, tries=self.safety_tries)
                regs.torque[m.name] = enabled
            except (CommunicationError, HardwareFault) as err:
                errors.append(err)
        if errors:
            first = errors[0]
            for other in errors[1:]:
                first.add_note(f"also: {other}")
            raise first

    # --- modes and EEPROM -------------------------------------------------------------
    def mode(self, name: str) -> OperatingMode:
        """The operating mode this bus last set on motor ``name``."""
        return self._modes.of(self._motor(name))

    def set_operating_mode(self, name: str, mode: OperatingMode, *, force: bool = False) -> None:
        """Set a motor's mode (torque off while the EEPROM changes, then restored).

        The X series Bus Watchdog is armed in velocity, current and PWM modes (so a dead
        host stops the motor) and disarmed in the position modes. On Protocol 1.0 the
        position modes are joint mode with CW/CCW limits from ``position_limits`` and
        velocity is wheel mode.

        Changing into a position mode writes goal position = present position before
        the torque comes back on, so the servo holds where it is instead of moving to
        an old goal; if that write fails the torque stays off. Changing into
        current-based position mode also sets the goal current to the motor's
        ``current_limit``, never the last goal of current mode.
        """
        watchdog = self._options.watchdog_units
        self._modes.set(self._motor(name), mode, watchdog=watchdog, force=force)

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
        self._modes.write_eeprom(self._motor(name), field, value)

    # --- faults and recovery ----------------------------------------------------------
    def read_hardware_errors(
        self, names: Sequence[str] | None = None
    ) -> dict[str, tuple[str, ...]]:
        """Hardware error bits of each motor by name (empty tuple: no error).

        X series: the Hardware Error Status register (address 70); Protocol 1.0: the
        error byte of a status packet.
        """
        table = self._protocol.error_bit_names
        return {
            m.name: decode_error_bits(self._registers.hardware_bits(m), table)
            for m in self._select(names)
        }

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
        regs = self._registers
        self._protocol.reboot(regs, m)
        clock, sleep = self._transport.clock, self._transport.sleep
        deadline = clock() + self._options.reboot_timeout
        while True:
            try:
                regs.ping(m)
                break
            except CommunicationError:
                if clock() >= deadline:
                    raise
                sleep(_REBOOT_POLL_S)
        mode = self._modes.forget(m.name) or self.default_mode
        torque = regs.torque.get(m.name, False)
        regs.torque[m.name] = False
        self.set_operating_mode(m.name, mode, force=True)
        if m.spec.has_current:
            regs.write(m, "goal_current", amps_to_current(m.current_limit, m.spec))
        if torque:
            self.set_torque(True, [m.name])

    def watchdog_tripped(self, names: Sequence[str] | None = None) -> dict[str, bool]:
        """Whether each X-series motor's Bus Watchdog has tripped (host was silent too
        long). A tripped servo has stopped and ignores goal writes until re-armed."""
        out = {}
        for m in self._select(names):
            if not self._protocol.has_watchdog:
                out[m.name] = False
                continue
            value = self._registers.read(m, "bus_watchdog", allow_alert=True)
            out[m.name] = value == -1  # the register reads 0xFF (-1) once tripped
        return out

    def rearm_watchdog(self, names: Sequence[str] | None = None) -> None:
        """Clear a tripped Bus Watchdog and arm it again (motors in velocity, current or
        PWM mode); goal writes are accepted again afterwards."""
        for m in self._select(names):
            if not self._protocol.has_watchdog:
                continue
            self._registers.write(m, "bus_watchdog", 0)
            if self._modes.current.get(m.name) in WATCHDOG_MODES:
                self._registers.write(m, "bus_watchdog", self._options.watchdog_units)

    def read_register(self, name: str, field: str) -> int:
        """Raw (sign-decoded) value of any control-table field, for diagnostics."""
        return self._registers.read(self._motor(name), field, allow_alert=True)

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
        serial number is known. The baud rate is the one the port was opened at; a port
        handler that does not say needs ``baudrate`` (no default is guessed).

        Raises
        ------
        DisconnectedError
            No adapter with the known serial number is plugged in.
        ConfigurationError
            The baud rate is unknown and not given.
        """
        transport = self._transport
        if port is not None:
            path = port
        elif self.adapter_serial:
            path = find_port_by_serial(self.adapter_serial, list_ports=self._list_ports)
        else:
            path = self.port_name
        if baudrate is None:
            baud = transport.baudrate
            if baud is None:
                raise ConfigurationError(
                    f"reconnect: the port handler of {self.port_name} does not say its baud "
                    "rate; pass baudrate=..."
                )
        else:
            baud = _check_baudrate(baudrate)
        latency = getattr(transport.port, "latency_ms", None) if latency_ms is None else latency_ms
        handler = open_port_handler(
            path, baud, latency_ms=latency, latency_reader=self._latency_reader
        )
        transport.replace_port(handler)
        modes = self._modes.forget_all()
        try:
            self.connect()
            for name, mode in modes.items():
                self.set_operating_mode(name, mode)
        except BaseException:
            self.close()
            raise

    # --- end state --------------------------------------------------------------------
    def apply_end_policy(self) -> dict[str, BaseException]:
        """Apply the end policy motor by motor; return the motors it could not treat."""
        from ihmkit.hw.safety import apply_end_policy

        hold = self.hold_current if self._protocol.has_current_control else None
        return apply_end_policy(
            self,
            self.end_policy,
            park_positions=self.park_positions,
            hold_current=hold,
            tries=2,
            clock=self._transport.clock,
            sleep=self._transport.sleep,
        )

    def __enter__(self) -> DynamixelBus:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            failures = self.apply_end_policy() if not self.closed else {}
        finally:
            self.close()
        report_failures(failures, f"end policy {self.end_policy.value} not applied to", exc)
        return False

    def close(self) -> None:
        """Close the port (idempotent). Motors keep their last state; use ``with bus:``
        to apply the end policy first."""
        if self._transport is not None:
            self._transport.close()
            return
        handler, self._port_handler = self._port_handler, None
        try:  # failed before the transport was built: close the handler directly
            if handler is not None:
                handler.closePort()
        except Exception:  # noqa: BLE001 - closing a vanished port
            pass

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        motors = ", ".join(f"{m.name}={m.id}" for m in self._motors.values())
        return f"DynamixelBus({self.port_name!r}, protocol={self.protocol}, [{motors}], {state})"
