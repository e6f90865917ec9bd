"""Regulate an object in a Yale OpenHand T42 through the T42 paper's set points (Fig. 6a).

Probes the PMP gains with four small motions, then drives the object through the set
points with the PMP visual-servoing law (Eq. 16, or Eq. 20 with ``--adaptive``), each
accepted when the image error stays under 3 px for 1 s. Writes a JSON-lines run log and
prints a summary. The same episode runs on a simulated T42 (the default) or on a real
one (``--real``: two RX servos on Protocol 1.0 and an ArUco camera); only
:func:`build_hand` differs.

Usage::

    python examples/t42_servo.py --object cylinder-3cm --log t42.jsonl
    python examples/t42_servo.py --real --servo-port /dev/ttyUSB0 --camera 0 \
        --intrinsics camera.yaml --camera-to-hand camera_to_hand.json \
        --marker-size 0.015 --marker-id 7 --log t42.jsonl

On the real hand each servo's angle (rad from its centre tick, closing positive: set
``--direction`` per servo) pulls its finger's tendon; ``ihmkit hw scan`` finds the ids.
The camera model for the image features is built from the intrinsics, the
camera-to-hand transform and ``--camera-height`` (18.5 cm in the paper).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

from ihmkit.experiments import SET_POINTS_XY, run_t42_episode
from ihmkit.hw.interfaces import PoseSource, ServoBus
from ihmkit.hw.safety import RunLog
from ihmkit.servo import PinholeCamera
from ihmkit.sim import t42_hand

NAMES = ("left", "right")


@dataclass
class Hand:
    """What the episode needs of a hand, real or simulated."""

    bus: ServoBus
    pose_source: PoseSource
    clock: Callable[[], float]
    sleep: Callable[[float], None]
    camera: PinholeCamera

    def close(self) -> None:
        for device in (self.pose_source, self.bus):
            device.close()


def open_camera(args: argparse.Namespace):
    """The real camera: an ArUco pose source and the pinhole model of its features."""
    import numpy as np

    from ihmkit.hw.camera import ArucoPoseSource, ArucoSetup, CameraIntrinsics

    intrinsics = CameraIntrinsics.from_opencv_file(args.intrinsics)
    camera_to_hand = np.eye(4)
    if args.camera_to_hand:
        with open(args.camera_to_hand, encoding="utf-8") as fh:
            camera_to_hand = np.array(json.load(fh), dtype=float)
    setup = ArucoSetup(
        intrinsics, args.marker_size, {args.marker_id: np.eye(4)}, camera_to_hand=camera_to_hand
    )
    source = ArucoPoseSource.open(args.camera, setup)
    source.start()
    m = intrinsics.matrix
    model = PinholeCamera(
        fx=float(m[0, 0]), fy=float(m[1, 1]), cx=float(m[0, 2]), cy=float(m[1, 2]),
        distance=args.camera_height, origin_x=float(camera_to_hand[0, 3]),
        origin_y=float(camera_to_hand[1, 3]),
        yaw=math.atan2(camera_to_hand[1, 0], camera_to_hand[0, 0]),
    )  # fmt: skip
    return source, model


def build_hand(args: argparse.Namespace) -> Hand:
    """A simulated T42, or with ``--real`` two RX servos and the camera."""
    if not args.real:
        sim = t42_hand(args.object, seed=args.seed)
        return Hand(sim.bus, sim.pose_source, sim.clock, sim.clock.sleep, sim.pose_source.camera)
    from ihmkit.hw.dynamixel import DynamixelBus
    from ihmkit.hw.dynamixel.control_table import MotorConfig

    motors = [
        MotorConfig(name, ident, args.model, direction=direction, position_limits=(-1.0, 2.0))
        for name, ident, direction in zip(NAMES, args.ids, args.direction, strict=True)
    ]
    bus = DynamixelBus.open(args.servo_port, args.servo_baud, motors, protocol=1.0)
    try:
        source, model = open_camera(args)
    except BaseException:
        bus.close()
        raise
    return Hand(bus, source, time.monotonic, time.sleep, model)


def _pair(kind):
    def parse(text: str):
        values = [kind(v) for v in text.split(",")]
        if len(values) != 2:
            raise argparse.ArgumentTypeError(f"expected two values, got {text!r}")
        return values

    return parse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", default="t42_servo.jsonl", help="run log path (JSON lines)")
    parser.add_argument("--object", default="cylinder-3cm", help="simulated object")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulation")
    parser.add_argument("--adaptive", action="store_true", help="Eq. (20): adaptive H")
    parser.add_argument(
        "--set-points", type=int, default=10, help="how many of Fig. 6a's set points (1-10)"
    )
    parser.add_argument("--scale", type=float, default=1.0, help="scale of the set points")
    parser.add_argument("--max-pose-age", type=float, default=0.25, help="s, default 0.25")
    real = parser.add_argument_group("real hand (with --real)")
    real.add_argument("--real", action="store_true", help="run on the hardware below")
    real.add_argument("--servo-port", help="Dynamixel adapter, e.g. /dev/ttyUSB0")
    real.add_argument("--servo-baud", type=int, default=57600, help="default %(default)s")
    real.add_argument("--model", default="RX-28", help="servo model, default %(default)s")
    real.add_argument("--ids", type=_pair(int), default=[1, 2], help="q1,q2 ids (1,2)")
    real.add_argument("--direction", type=_pair(int), default=[1, 1], help="+-1 each (1,1)")
    real.add_argument("--camera", help="camera index (0) or device/video path")
    real.add_argument("--intrinsics", help="OpenCV camera calibration file")
    real.add_argument("--camera-to-hand", help="JSON 4x4 camera-to-hand transform")
    real.add_argument("--camera-height", type=float, default=0.185, help="m, default 0.185")
    real.add_argument("--marker-size", type=float, default=0.015, help="m, default 0.015")
    real.add_argument("--marker-id", type=int, default=7, help="default %(default)s")
    args = parser.parse_args(argv)
    if not 1 <= args.set_points <= len(SET_POINTS_XY):
        parser.error(f"--set-points must be in 1..{len(SET_POINTS_XY)}")
    if args.real:
        missing = [o for o in ("servo_port", "camera", "intrinsics") if not getattr(args, o)]
        if missing:
            parser.error("--real needs " + ", ".join("--" + o.replace("_", "-") for o in missing))
        if args.camera.isdigit():
            args.camera = int(args.camera)

    hand = build_hand(args)
    wall0 = time.perf_counter()
    try:
        with RunLog(args.log, clock=hand.clock) as log:
            log.event("config", real=args.real, object=args.object, adaptive=args.adaptive)
            start = _first_features(hand, args.max_pose_age)
            set_points = [
                (start[0] + args.scale * du, start[1] + args.scale * dv)
                for du, dv in SET_POINTS_XY[: args.set_points]
            ]
            result = run_t42_episode(
                hand, set_points, camera=hand.camera, adaptive=args.adaptive, log=log,
                max_pose_age=args.max_pose_age,
            )  # fmt: skip
    finally:
        hand.close()
    wall = time.perf_counter() - wall0
    g = result.gains
    print(f"run log      {args.log}")
    print(f"outcome      {result.reason}{': ' + result.message if result.message else ''}")
    if g is not None:
        print(
            f"PMP gains    K_x={g.k_x * 1e3:.1f} mm/rad K_y={g.k_y * 1e3:.1f} mm/rad "
            f"K_theta_x={g.k_theta_x:.2f} K_theta_y={g.k_theta_y:.1f} 1/m "
            f"(probed in {result.probe_time_s:.1f} s)"
        )
    reached = sum(sp.reached for sp in result.set_points)
    print(f"set points   {reached}/{len(set_points)} reached")
    print(f"time         {result.time_s:.1f} s, travel {result.travel_px:.0f} px")
    print(f"wall time    {wall:.1f} s")
    return 0 if result.reached_all else 1


def _first_features(hand: Hand, max_age: float, wait: float = 2.0):
    deadline = hand.clock() + wait
    while True:
        try:
            return hand.camera.features(hand.pose_source.latest(max_age).pose)
        except Exception:
            if hand.clock() >= deadline:
                raise
            hand.sleep(1.0 / 30.0)


if __name__ == "__main__":
    sys.exit(main())
