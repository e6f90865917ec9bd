"""Move an object held in a VF hand to a goal: planner, visual servoing or hybrid.

The VF paper's main job (Sec. 2): one episode of :func:`ihmkit.experiments.run_vf_episode`
on a simulated VF hand (the default, with the default imperfections) or, with ``--real``,
on Dynamixel servos, the friction board and an ArUco camera. Only :func:`build_hand`
differs. The run log (JSON lines) is complete however the run ends, and the end policy
(current-limited hold) is applied.

Usage::

    python examples/vf_hand.py --method hybrid --log vf_hand.jsonl
    python examples/vf_hand.py --real --servo-port /dev/u2d2 \\
        --board-port /dev/ihmkit-friction --camera 0 --intrinsics camera.yaml \\
        --camera-to-hand camera_to_hand.json --marker-size 0.02 --marker-id 7 \\
        --object square:0.025 --goal 0.10,0.10,0 --method hybrid --log vf_hand.jsonl

States are ``d_left,d_right,orientation_deg`` (m, m, degrees of the object relative to
the left finger). On the real hand the servos' calibration must make each motor read
its finger angle (VF paper, Fig. 2: rad from the palm's +x axis), and the camera's
calibration must put the marker at the object's centre in the hand frame.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

from ihmkit.experiments import METHODS, object_from_spec, run_vf_episode
from ihmkit.hw.interfaces import FrictionBoard, PoseSource, ServoBus
from ihmkit.kinematics import VFGrasp, VFHand
from ihmkit.state import FingerSpaceState


@dataclass
class Hand:
    """What an episode needs of a hand, real or simulated."""

    bus: ServoBus
    friction_board: FrictionBoard
    pose_source: PoseSource
    clock: Callable[[], float]
    sleep: Callable[[float], None]
    true_pose: Callable[[], object] | None = None

    def close(self) -> None:
        for device in (self.pose_source, self.friction_board, self.bus):
            device.close()


def parse_state(text: str, grasp: VFGrasp, label: str) -> FingerSpaceState:
    try:
        dl, dr, deg = (float(v) for v in text.split(","))
    except ValueError as err:
        raise SystemExit(f"--{label} must be d_left,d_right,orientation_deg, got {text!r}") from err
    return FingerSpaceState(dl, dr, grasp.face_for_orientation(math.radians(deg)))


def build_hand(args: argparse.Namespace, grasp: VFGrasp) -> Hand:
    """The simulated VF hand, or with ``--real`` the hardware."""
    if not args.real:
        from ihmkit.sim import vf_sim_hand

        sim = vf_sim_hand(grasp, parse_state(args.start, grasp, "start"), seed=args.seed)
        return Hand(
            sim.bus,
            sim.friction_board,
            sim.pose_source,
            sim.clock,
            sim.clock.sleep,
            lambda: sim.true_pose,
        )
    import numpy as np

    from ihmkit.hw.board import SerialBoard
    from ihmkit.hw.camera import ArucoPoseSource, ArucoSetup, CameraIntrinsics
    from ihmkit.hw.dynamixel import DynamixelBus
    from ihmkit.hw.dynamixel.control_table import MotorConfig

    hand = grasp.hand
    inside = 0.05  # rad: a servo's range ends at 0 and 2 pi; the finger limits may touch pi

    def servo_limits(lo: float, hi: float) -> tuple[float, float]:
        return max(lo, inside), min(hi, math.pi - inside)

    motors = [
        MotorConfig(
            name,
            motor_id,
            "XM430-W350",
            position_limits=servo_limits(*limits),
            current_limit=args.current_limit,
        )
        for name, motor_id, limits in (
            ("left", args.left_id, hand.theta_left_limits),
            ("right", args.right_id, hand.theta_right_limits),
        )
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", choices=METHODS, default="hybrid", help="default hybrid")
    parser.add_argument("--object", default="square:0.025", help="default %(default)s")
    parser.add_argument(
        "--start", default="0.098,0.098,-90", help="simulated start (default %(default)s)"
    )
    parser.add_argument("--goal", default="0.11,0.1,0", help="goal (default %(default)s)")
    parser.add_argument("--timeout", type=float, default=120.0, help="s (default 120)")
    parser.add_argument("--log", default="vf_hand.jsonl", help="run log path (JSON lines)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated hand")
    parser.add_argument(
        "--max-pose-age", type=float, default=0.25, help="oldest camera pose accepted, s"
    )
    real = parser.add_argument_group("real hand (with --real)")
    real.add_argument("--real", action="store_true", help="run on the hardware below")
    real.add_argument("--servo-port", help="Dynamixel adapter, e.g. /dev/u2d2")
    real.add_argument("--servo-baud", type=int, default=57600, help="default %(default)s")
    real.add_argument("--left-id", type=int, default=20, help="default %(default)s")
    real.add_argument("--right-id", type=int, default=21, help="default %(default)s")
    real.add_argument("--current-limit", type=float, default=1.0, help="A, default %(default)s")
    real.add_argument("--board-port", help="friction board, e.g. /dev/ihmkit-friction")
    real.add_argument("--camera", help="camera index (0) or device/video path")
    real.add_argument("--intrinsics", help="OpenCV camera calibration file (YAML/XML/JSON)")
    real.add_argument("--marker-size", type=float, default=0.02, help="m, default %(default)s")
    real.add_argument("--marker-id", type=int, default=7, help="default %(default)s")
    real.add_argument("--camera-to-hand", help="JSON file with the 4x4 camera-to-hand transform")
    args = parser.parse_args(argv)
    if args.real:
        missing = [
            o for o in ("servo_port", "board_port", "camera", "intrinsics") if not getattr(args, o)
        ]
        if missing:
            parser.error("--real needs " + ", ".join("--" + o.replace("_", "-") for o in missing))
        if args.camera.isdigit():
            args.camera = int(args.camera)

    grasp = VFGrasp(VFHand(), object_from_spec(args.object))
    goal = parse_state(args.goal, grasp, "goal")
    hand = build_hand(args, grasp)
    wall = time.perf_counter()
    try:
        result = run_vf_episode(
            hand, grasp, goal, args.method, log=args.log, timeout=args.timeout,
            max_pose_age=args.max_pose_age,
        )  # fmt: skip
        true_pose = hand.true_pose() if hand.true_pose is not None else None
    finally:
        hand.close()
    wall = time.perf_counter() - wall

    def cm(v):
        return "-" if v is None else f"{v * 100:.2f} cm"

    print(f"run log      {args.log}")
    print(f"method       {args.method} on {'the real' if args.real else 'a simulated'} VF hand")
    print(f"outcome      {result.reason}" + (f" ({result.message})" if result.message else ""))
    print(f"final error  {cm(result.error_m)} (camera)")
    if true_pose is not None and result.goal is not None:
        print(f"true error   {cm(true_pose.distance_to(result.goal))} (simulation)")
    print(f"switches     {result.switches}")
    print(f"path length  {cm(result.path_length_m)}")
    print(f"time         {result.time_s:.1f} s in {wall:.1f} s of wall time")
    print(f"replans      {result.replans}")
    return 0 if result.reached else 1


if __name__ == "__main__":
    sys.exit(main())
