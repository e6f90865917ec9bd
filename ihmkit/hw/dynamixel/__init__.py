"""Dynamixel servos: the bus, its transport and protocols, control tables, emulator, tools.

=========================  ===========================================================
module                     what it holds
=========================  ===========================================================
(this package)             :class:`DynamixelBus` (SI units, a ``ServoBus``),
                           :class:`BusOptions`, the port helpers, :func:`scan`
``_bus``                   the public layer, composed of the objects below
``_transport``             :class:`Transport`: port, lock, tries, disconnect latch,
                           counters, injected ``sleep``/``clock``, resynchronisation
``_protocol``              :class:`Protocol2` / :class:`Protocol1`: what differs by
                           protocol version (status layout, error bits, ping, modes)
``_registers``             raw control-table reads and writes, status packets checked
``_modes``                 the mode cache, mode switching and EEPROM writes
``_goals``                 goals in SI units checked and converted (no I/O)
``_limits``                servos outside their limits on connect
``_options``               :class:`BusOptions` (frozen, validated)
``_port``                  port handlers, latency timer, adapters, SDK results
``_scan``                  :func:`scan` (broadcast or per-id ping)
``_wire``                  packet offsets, instruction and error codes, defined once
``control_table``          models, fields, unit conversions, :class:`MotorConfig`
``calibration``            versioned calibration files
``emulator``               :class:`DxlEmulator`: servos on a pty answering real packets
                           (servo model in ``_emulated_servo``)
``cli``                    ``ihmkit hw scan`` and ``ihmkit hw doctor``
=========================  ===========================================================

``dynamixel_sdk`` and ``serial`` are imported only when a bus or port is built;
``import ihmkit.hw.dynamixel`` does not load them. The old module paths
``ihmkit.hw.control_table``, ``ihmkit.hw.dxl_emulator`` and ``ihmkit.hw.calibration``
are deprecated aliases of the modules here (the same module objects; they warn on
import and are removed in the next release).
"""

from ihmkit.hw.dynamixel._bus import DynamixelBus
from ihmkit.hw.dynamixel._options import BusOptions, OutsideLimits
from ihmkit.hw.dynamixel._port import (
    SDK_LATENCY_MS,
    SYSFS_USB_SERIAL,
    LatencyTimerWarning,
    adapter_serial_number,
    find_port_by_serial,
    make_port_handler,
    open_port_handler,
    read_latency_timer_ms,
    system_ports,
)
from ihmkit.hw.dynamixel._protocol import Protocol1, Protocol2, protocol_for
from ihmkit.hw.dynamixel._scan import scan
from ihmkit.hw.dynamixel._transport import Transport
from ihmkit.hw.dynamixel.control_table import MotorConfig

__all__ = [
    "DynamixelBus",
    "BusOptions",
    "OutsideLimits",
    "MotorConfig",
    "Transport",
    "Protocol1",
    "Protocol2",
    "protocol_for",
    "LatencyTimerWarning",
    "read_latency_timer_ms",
    "adapter_serial_number",
    "find_port_by_serial",
    "make_port_handler",
    "open_port_handler",
    "system_ports",
    "scan",
    "SDK_LATENCY_MS",
    "SYSFS_USB_SERIAL",
]

# The public name of these classes is this package, not their private module.
for _cls in (DynamixelBus, BusOptions, OutsideLimits, Transport, Protocol1, Protocol2):
    _cls.__module__ = __name__
del _cls
