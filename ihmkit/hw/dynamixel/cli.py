"""``ihmkit hw scan`` and ``ihmkit hw doctor``: find and diagnose Dynamixel servos.

Both exit 0 when servos answered and 1 when none did (or the port is missing, busy or
unusable), so that a script can tell a healthy bus from none.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from ihmkit._optional import require
from ihmkit.errors import CommunicationError, ConfigurationError, PortBusyError

__all__ = ["register", "run_scan", "run_doctor", "DOCTOR_BAUDS"]

DOCTOR_BAUDS = (57600, 1000000, 115200, 2000000, 3000000, 4000000, 9600)
"""Baud rates ``doctor`` tries, most common first."""

Printer = Callable[[str], None]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hw scan`` and ``hw doctor`` to the ``ihmkit`` command line."""
    hw = subparsers.add_parser(
        "hw",
        help="servo bus tools (scan, doctor)",
        description="Tools for the Dynamixel servo bus of a real hand.",
    )
    sub = hw.add_subparsers(dest="hw_command", metavar="HW_COMMAND")
    hw.set_defaults(handler=lambda args: _help(hw))

    scan = sub.add_parser(
        "scan",
        help="list the servos on a bus",
        description="Find the Dynamixel servos on a bus and print one line per servo: "
        "its id and model name (e.g. '20 XM430-W350'). Protocol 2.0 uses one "
        "broadcast ping; Protocol 1.0 pings ids 0-252 with a short timeout.",
    )
    scan.add_argument("--port", required=True, help="serial port, e.g. /dev/ttyUSB0")
    scan.add_argument("--baud", type=int, default=57600, help="baud rate (default 57600)")
    scan.add_argument(
        "--protocol",
        type=float,
        choices=(2.0, 1.0),
        default=2.0,
        help="Dynamixel protocol version (default 2.0)",
    )
    scan.set_defaults(handler=_scan_command)

    doctor = sub.add_parser(
        "doctor",
        help="diagnose a port: protocols, baud rates, latency timer",
        description="Try both protocols at the common baud rates (57600, 1000000, 115200, "
        "2000000, 3000000, 4000000, 9600), report what answers and what to fix "
        "(permissions, a busy port, the USB latency timer, power and wiring).",
    )
    doctor.add_argument("--port", required=True, help="serial port, e.g. /dev/ttyUSB0")
    doctor.add_argument(
        "--baud",
        type=int,
        action="append",
        dest="bauds",
        help="only try this baud rate (repeatable)",
    )
    doctor.add_argument(
        "--all",
        action="store_true",
        help="keep trying after the first baud rate / protocol that answers",
    )
    doctor.set_defaults(handler=_doctor_command)


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _scan_command(args: argparse.Namespace) -> int:
    return run_scan(args.port, args.baud, args.protocol)


def _doctor_command(args: argparse.Namespace) -> int:
    bauds = tuple(args.bauds) if args.bauds else DOCTOR_BAUDS
    return run_doctor(args.port, bauds=bauds, stop_at_first=not args.all)


def run_scan(
    port: str,
    baud: int,
    protocol: float = 2.0,
    *,
    out: Printer = print,
    err: Printer | None = None,
    latency_reader: Callable[[str], int | None] | None = None,
) -> int:
    """Print ``<id> <model>`` for every servo found; return 0, or 1 when none answered.

    ``latency_reader`` reads the adapter's latency timer (sysfs by default).
    """
    from ihmkit.hw.dynamixel import read_latency_timer_ms, scan

    err = err or _stderr
    reader = latency_reader or read_latency_timer_ms
    found = scan(port, baud, protocol, latency_reader=reader)
    timer = reader(port)
    if timer is not None and timer > 1:
        err(
            f"note: the adapter's latency timer is {timer} ms; set it to 1 ms "
            f"(ihmkit hw doctor --port {port} says how)"
        )
    for dxl_id, model in found.items():
        out(f"{dxl_id} {model}")
    if not found:
        err(
            f"no servos answered on {port} at {baud} baud, protocol {protocol}; "
            f"try: ihmkit hw doctor --port {port}"
        )
        return 1
    return 0


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


def _available_ports() -> list[str]:
    try:
        list_ports = require("serial.tools.list_ports")
    except ImportError:  # pragma: no cover
        return []
    return sorted(info.device for info in list_ports.comports())


def run_doctor(
    port: str,
    *,
    bauds: Sequence[int] = DOCTOR_BAUDS,
    protocols: Sequence[float] = (2.0, 1.0),
    stop_at_first: bool = True,
    out: Printer = print,
    latency_reader: Callable[[str], int | None] | None = None,
) -> int:
    """Diagnose ``port``; print findings and advice.

    Returns 0 when servos answered and 1 otherwise (no servo, a missing, busy or
    unusable port), so that a script can tell a healthy bus from none.
    ``latency_reader`` reads the adapter's latency timer (sysfs by default).
    """
    from ihmkit.hw.dynamixel import SYSFS_USB_SERIAL, read_latency_timer_ms, scan

    reader = latency_reader or read_latency_timer_ms

    advice: list[str] = []
    out(f"port: {port}")
    if not os.path.exists(port):
        ports = _available_ports()
        out("  does not exist")
        out(
            "fix: plug in the adapter (U2D2 / USB2Dynamixel) and check the path; "
            f"ports present: {', '.join(ports) or 'none'}"
        )
        return 1
    real = os.path.realpath(port)
    if real != port:
        out(f"  -> {real}")
    timer = reader(port)
    if timer is None:
        out("  latency timer: unknown (not a USB-serial adapter known to sysfs)")
    elif timer > 1:
        out(f"  latency timer: {timer} ms (too high: each transaction waits for it)")
        advice.append(
            f"set the latency timer to 1 ms: echo 1 | sudo tee "
            f"{SYSFS_USB_SERIAL}/{Path(real).name}/latency_timer "
            "(make it permanent with the udev rule in the README)"
        )
    else:
        out(f"  latency timer: {timer} ms (good)")
    found_any: list[tuple[int, float, dict[int, str]]] = []
    for baud in bauds:
        for protocol in protocols:
            try:
                found = scan(port, baud, protocol, latency_reader=reader)
            except PortBusyError as error:
                out(f"  {error}")
                advice.append(
                    "close the program holding the port (Dynamixel Wizard, "
                    "another ihmkit, a serial monitor): `fuser " + real + "`"
                )
                return _finish(out, advice, found_any, port)
            except ConfigurationError as error:
                out(f"  {baud} baud: skipped ({error})")
                break
            except CommunicationError as error:
                out(f"  cannot use the port: {error}")
                if "permission" in str(error):
                    advice.append(
                        "add yourself to the dialout group: sudo usermod -aG "
                        "dialout $USER, then log out and back in"
                    )
                return _finish(out, advice, found_any, port)
            shown = ", ".join(f"{i} {m}" for i, m in found.items()) or "nothing"
            out(f"  {baud:>7} baud, protocol {protocol}: {shown}")
            if found:
                found_any.append((baud, protocol, found))
                unknown = [i for i, m in found.items() if m.startswith("model ")]
                if unknown:
                    advice.append(f"ids {unknown} are models ihmkit has no control table for")
                if stop_at_first:
                    return _finish(out, advice, found_any, port)
    return _finish(out, advice, found_any, port)


def _finish(
    out: Printer,
    advice: list[str],
    found: list[tuple[int, float, dict[int, str]]],
    port: str = "PORT",
) -> int:
    if found:
        for baud, protocol, servos in found:
            out(f"found: {len(servos)} servo(s) at {baud} baud on protocol {protocol}")
            out(f"use: DynamixelBus.open({port!r}, {baud}, motors, protocol={protocol})")
    else:
        advice.append(
            "no servo answered: check the servo power supply (12 V for XM430 / "
            "MX-28, 12-18 V for RX; USB does not power servos), the cable (3-pin "
            "TTL for X/MX/AX, 4-pin RS-485 for RX on a U2D2), that every servo "
            "has a unique id, and the adapter's TTL/485 switch"
        )
    for line in advice:
        out(f"fix: {line}")
    if found and not advice:
        out("ok: nothing to fix")
    return 0 if found else 1
