"""Check a friction / gripper board: identify it, time a round trip, cycle the surfaces.

On a real board (by device path, or by the USB adapter's serial number)::

    python examples/firmware/board_check.py --port /dev/ttyACM0
    python examples/firmware/board_check.py --usb-serial 75735353038351C0E1A1

Without hardware, against the emulator on a pseudo-terminal::

    python examples/firmware/board_check.py --emulate

Both surfaces end HIGH (holding), as the board powers up.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time

from ihmkit.hw.board import BoardEmulator, SerialBoard
from ihmkit.state import Finger, Friction


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="device path, e.g. /dev/ttyACM0")
    where.add_argument("--usb-serial", help="the USB adapter's serial number")
    where.add_argument("--emulate", action="store_true", help="use the pty emulator")
    parser.add_argument("--baud", type=int, default=57600)
    parser.add_argument(
        "--dtr",
        action="store_true",
        help="force DTR asserted (the default on Linux/macOS; needed on Windows for a Leonardo)",
    )
    parser.add_argument("--gripper", action="store_true", help="also exercise the gripper")
    parser.add_argument(
        "--switch-time", type=float, default=0.5, help="emulated surface travel time, s"
    )
    args = parser.parse_args(argv)

    with contextlib.ExitStack() as stack:
        if args.emulate:
            emulator = BoardEmulator(switch_time=args.switch_time, baudrate=args.baud)
            emu = stack.enter_context(emulator)
            board = SerialBoard.open(emu.port, args.baud, port_lister=list)
        elif args.usb_serial:
            board = SerialBoard.open_usb(args.usb_serial, args.baud, dtr=True if args.dtr else None)
        else:
            board = SerialBoard.open(args.port, args.baud, dtr=True if args.dtr else None)
        stack.enter_context(board)
        ident = board.identity
        print(f"board: {ident.name} {ident.version} serial {ident.serial}")
        print(f"USB adapter serial: {board.usb_serial or '(none reported)'}")
        rtts = [board.ping() for _ in range(50)]
        print(
            f"PING round trip: median {1e3 * statistics.median(rtts):.2f} ms, "
            f"max {1e3 * max(rtts):.2f} ms"
        )
        print(f"surfaces: {_fmt(board.read_friction())}")
        for finger in (Finger.LEFT, Finger.RIGHT):
            for friction in (Friction.LOW, Friction.HIGH):
                start = time.monotonic()
                board.set_friction(finger, friction)
                took = time.monotonic() - start
                print(f"{finger.value} -> {friction.value}: confirmed after {took:.3f} s")
        print(f"surfaces: {_fmt(board.read_friction())}")
        if args.gripper:
            sep, _ = board.read_separation()
            board.command_separation(max(0.0, sep - 0.005))
            time.sleep(0.5)
            sep2, rate = board.read_separation()
            print(f"gripper: {1e3 * sep:.2f} mm -> {1e3 * sep2:.2f} mm, {1e3 * rate:.1f} mm/s")
            board.stop()
        print(f"retried attempts: {board.error_counts or 'none'}")
    return 0


def _fmt(surfaces: dict[Finger, Friction]) -> str:
    return ", ".join(f"{f.value} {s.value}" for f, s in surfaces.items())


if __name__ == "__main__":
    raise SystemExit(main())
