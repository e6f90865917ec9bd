"""Check a VF hand end to end: fingers, friction surfaces, pose, safety, run log.

Runs a 100 Hz loop that cycles the three friction modes of the VF paper and swings
the fingers, writes a JSON-lines run log and prints a summary. The end policy
(current-limited hold) is applied however the run ends. The same loop runs on a
simulated hand (the default) or on a real one (``--real``); only :func:`build_hand`
differs.

Usage::

    python examples/vf_hand_check.py --log run.jsonl --duration 5
    python examples/vf_hand_check.py --real --servo-port /dev/u2d2 \
        --board-port /dev/ihmkit-friction --camera 0 --intrinsics camera.yaml \
        --marker-size 0.02 --marker-id 7 --log run.jsonl --duration 5

On the real hand the servos' calibration must make each motor read its finger angle
(VF paper, Fig. 2: rad from the palm's +x axis); see ``ihmkit hw scan`` and the README.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

from ihmkit.hw.interfaces import FrictionBoard, PoseSource, ServoBus
from ihmkit.hw.loop import run_loop
from ihmkit.hw.safety import EndPolicy, RunLog, SafeStateGuard, Watchdog, read_run_log
from ihmkit.sim import SimulatedHand
from ihmkit.state import Finger, Friction, FrictionMode

RATE_HZ = 100.0
MODE_PERIOD = 1.5  # s between friction-mode changes
MODES = (FrictionMode.SLIDE_ON_RIGHT, FrictionMode.SLIDE_ON_LEFT, FrictionMode.ROTATE)
CENTRE_DEG = {"left": 110.0, "right": 70.0}
SWING = math.radians(8.0)


@dataclass
class Hand:
    """What the loop needs of a hand, real or simulated."""

    bus: ServoBus
    friction_board: FrictionBoard
    pose_source: PoseSource
    clock: Callable[[], float]
    sleep: Callable[[float], None]

    def close(self) -> None:
        for device in (self.pose_source, self.friction_board, self.bus):
            device.close()


def build_hand(args: argparse.Namespace) -> Hand:
    """Construct the hand: a simulated VF hand, or with ``--real`` the hardware."""
    if not args.real:
        sim = SimulatedHand.vf_hand(seed=args.seed, pose_noise=(2e-4, 2e-4, 2e-3))
        return Hand(sim.bus, sim.friction_board, sim.pose_source, sim.clock, sim.clock.sleep)
    import numpy as np

    from ihmkit.hw.board import SerialBoard
    from ihmkit.hw.camera import ArucoPoseSource, ArucoSetup, CameraIntrinsics
    from ihmkit.hw.control_table import MotorConfig
    from ihmkit.hw.dynamixel import DynamixelBus

    motors = [
        MotorConfig(
            name,
            motor_id,
            "XM430-W350",
            position_limits=(
                math.radians(CENTRE_DEG[name] - 30),
                math.radians(CENTRE_DEG[name] + 30),
            ),
            current_limit=args.current_limit,
        )
        for name, motor_id in (("left", args.left_id), ("right", args.right_id))
    ]
    opened = []
    try:
        opened.append(DynamixelBus.open(args.servo_port, args.servo_baud, motors))
        opened.append(SerialBoard.open(args.board_port))
        camera_to_hand = np.eye(4)
        if args.camera_to_hand:
            with open(args.camera_to_hand, encoding="utf-8") as fh:
                camera_to_hand = np.array(json.load(fh), dtype=float)
        setup = ArucoSetup(
            CameraIntrinsics.from_opencv_file(args.intrinsics),
            args.marker_size,
            {args.marker_id: np.eye(4)},
            camera_to_hand=camera_to_hand,
        )
        camera = ArucoPoseSource.open(args.camera, setup)
        opened.append(camera)
        camera.start()
    except BaseException:
        for device in reversed(opened):
            device.close()
        raise
    bus, board, camera = opened
    return Hand(bus, board, camera, time.monotonic, time.sleep)


def set_mode(board: FrictionBoard, mode: FrictionMode) -> None:
    """Switch the surfaces, raising before lowering so the object is never on {low, low}."""
    wanted = {Finger.LEFT: mode.left, Finger.RIGHT: mode.right}
    order = sorted(wanted, key=lambda f: wanted[f] is not Friction.HIGH)
    for finger in order:
        board.set_friction(finger, wanted[finger])


def make_tick(hand: Hand, watchdog: Watchdog, start: float, max_pose_age: float):
    state = {"mode": None}

    def tick(now: float) -> dict:
        t = now - start
        mode = MODES[int(t // MODE_PERIOD) % len(MODES)]
        if mode != state["mode"]:
            set_mode(hand.friction_board, mode)
            state["mode"] = mode
        positions = hand.bus.read_positions()
        stamped = hand.pose_source.latest(max_pose_age)
        watchdog.feed(stamped.stamp)
        swing = SWING * math.sin(2.0 * math.pi * 0.5 * t)
        goals = {n: math.radians(CENTRE_DEG[n]) + swing for n in ("left", "right")}
        hand.bus.write_goal_positions(goals)
        return {"mode": mode, "positions": positions, "goals": goals, "pose": stamped.pose}

    return tick


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", default="vf_hand_check.jsonl", help="run log path (JSON lines)")
    parser.add_argument("--duration", type=float, default=5.0, help="run length, s")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated noise")
    parser.add_argument(
        "--max-pose-age",
        type=float,
        default=0.2,
        help="oldest object pose the loop accepts, s (default %(default)s)",
    )
    real = parser.add_argument_group("real hand (with --real)")
    real.add_argument("--real", action="store_true", help="run on the hardware below")
    real.add_argument("--servo-port", help="Dynamixel adapter, e.g. /dev/u2d2")
    real.add_argument("--servo-baud", type=int, default=57600, help="default %(default)s")
    real.add_argument("--left-id", type=int, default=20, help="default %(default)s")
    real.add_argument("--right-id", type=int, default=21, help="default %(default)s")
    real.add_argument("--current-limit", type=float, default=0.5, help="A, default %(default)s")
    real.add_argument("--board-port", help="friction board, e.g. /dev/ihmkit-friction")
    real.add_argument("--camera", help="camera index (0) or device/video path")
    real.add_argument("--intrinsics", help="OpenCV camera calibration file (YAML/XML/JSON)")
    real.add_argument("--marker-size", type=float, default=0.02, help="m, default %(default)s")
    real.add_argument("--marker-id", type=int, default=7, help="default %(default)s")
    real.add_argument(
        "--camera-to-hand",
        help="JSON file with the 4x4 camera-to-hand transform (default identity)",
    )
    args = parser.parse_args(argv)
    if args.real:
        missing = [
            o for o in ("servo_port", "board_port", "camera", "intrinsics") if not getattr(args, o)
        ]
        if missing:
            parser.error("--real needs " + ", ".join("--" + o.replace("_", "-") for o in missing))
        if args.camera.isdigit():
            args.camera = int(args.camera)

    hand = build_hand(args)
    wall0 = time.perf_counter()
    error: BaseException | None = None
    try:
        with RunLog(args.log, clock=hand.clock) as log:
            log.event("config", duration=args.duration, rate_hz=RATE_HZ, seed=args.seed)
            watchdog = Watchdog(args.max_pose_age, clock=hand.clock, name="object pose")
            guard = SafeStateGuard(
                hand.bus,
                EndPolicy.HOLD,
                log=log,
                hold_current=0.5,
                clock=hand.clock,
                sleep=hand.sleep,
            )
            try:
                hand.bus.set_torque(True)
            except BaseException:  # a motor that got torque must not be left with it
                guard.apply("enabling torque failed")
                raise
            result = run_loop(
                make_tick(hand, watchdog, hand.clock(), args.max_pose_age),
                rate_hz=RATE_HZ,
                duration=args.duration,
                clock=hand.clock,
                sleep=hand.sleep,
                watchdog=watchdog,
                guard=guard,
                log=log,
            )
    except Exception as err:  # report it after the log is complete
        error = err
    finally:
        hand.close()
    wall = time.perf_counter() - wall0

    records = read_run_log(args.log)
    ticks = [r for r in records if r["event"] == "tick"]
    switches = sum(1 for a, b in zip(ticks, ticks[1:], strict=False) if a["mode"] != b["mode"])
    print(f"run log      {args.log} ({len(records)} records)")
    if error is not None:
        print(f"outcome      FAULT {type(error).__name__}: {error}")
        return 1
    pose = ticks[-1]["pose"] if ticks else None
    print("outcome      ok")
    print(
        f"ticks        {result.ticks} at {RATE_HZ:.0f} Hz "
        f"({result.skipped} skipped behind {result.overruns} friction-switch overruns)"
    )
    print(f"sim time     {result.end - result.start:.2f} s in {wall:.2f} s of wall time")
    last = ticks[-1]["mode"] if ticks else None
    last_text = "-" if last is None else f"{{{last['left']}, {last['right']}}}"
    print(f"mode changes {switches} after the first, last mode {last_text}")
    if pose is not None:
        print(
            f"final pose   x={pose['x'] * 1e3:.1f} mm y={pose['y'] * 1e3:.1f} mm "
            f"theta={math.degrees(pose['theta']):.1f} deg"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
