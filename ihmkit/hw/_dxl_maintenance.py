"""Keeping a :class:`~ihmkit.hw.dynamixel.DynamixelBus` going: faults and recovery.

:class:`_Maintenance` reads hardware error bits, reboots a faulted X-series servo
(restoring its mode, watchdog, goal current and torque), checks and re-arms a tripped
Bus Watchdog, reads raw registers for diagnostics, and reconnects after the adapter
was unplugged (found again by its serial number).

The mixin expects the bus's attributes (``protocol``, ``_port``, ``_ph``, ``_lock``,
``_modes``, ``_torque``, ...) and its ``_motor``, ``_select``, ``_read``, ``_write``,
``_run``, ``_ping``, ``_hardware_bits``, ``connect``, ``set_operating_mode``,
``set_torque`` and ``close`` methods.
"""

from __future__ import annotations

from collections.abc import Sequence

from ihmkit.errors import CommunicationError, ConfigurationError
from ihmkit.hw._dxl_modes import _WATCHDOG_MODES
from ihmkit.hw._dxl_port import (
    _COMM_SUCCESS,
    _check_baudrate,
    _comm_failure,
    find_port_by_serial,
    open_port_handler,
)
from ihmkit.hw.control_table import (
    P1_ERROR_BITS,
    X_HARDWARE_ERROR_BITS,
    amps_to_current,
    decode_error_bits,
)


class _Maintenance:
    """Faults and recovery mixed into :class:`~ihmkit.hw.dynamixel.DynamixelBus`."""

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

    def read_register(self, name: str, field: str) -> int:
        """Raw (sign-decoded) value of any control-table field, for diagnostics."""
        return self._read(self._motor(name), field, allow_alert=True)

    # --- reconnecting -----------------------------------------------------------------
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
