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
        --marker-size 0.015 --marker-id 7 --calibration t42.json --log t42.jsonl

On the real hand each servo's angle (rad from its centre tick, closing positive: set
``--direction`` per servo) pulls its finger's tendon; ``ihmkit hw scan`` finds the ids.
``--calibration FILE`` loads a versioned calibration file instead
(:mod:`ihmkit.hw.dynamixel.calibration`: offsets, directions and limits, checked
against the adapter's serial number and the servos' ids and models). The camera model
for the image features is built from the intrinsics, the camera-to-hand transform and
``--camera-height`` (18.5 cm in the paper).

The run log is opened first, so that a setup error (a missing port, a calibration made
for another hand, a camera or file that cannot be opened, no marker seen within
:data:`~ihmkit.hw.bundle.FIRST_POSE_TIMEOUT`) is in it; it is printed as one line naming
the failing step, and the script exits with status 1.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from ihmkit.errors import SetupError
from ihmkit.experiments import SET_POINTS_XY, run_t42_episode
from ihmkit.hw.bundle import (
    DEVICE_KEYS,
    HandDevices,
    SetupStep,
    add_camera_arguments,
    check_real_arguments,
    first_pose_step,
    open_devices,
    servo_bus_steps,
)
from ihmkit.hw.safety import RunLog
from ihmkit.servo import PinholeCamera
from ihmkit.sim import SimClock, t42_hand

NAMES = ("left", "right")


def open_camera(args: argparse.Namespace):
    """The real camera: an ArUco pose source (started) and the pinhole model of its features."""
    from ihmkit.hw.camera import ArucoPoseSource, ArucoSetup

    setup = ArucoSetup.from_files(
        args.intrinsics, args.marker_size, args.marker_id, args.camera_to_hand
    )
    m, camera_to_hand = setup.intrinsics.matrix, setup.camera_to_hand
    model = PinholeCamera(
        fx=float(m[0, 0]), fy=float(m[1, 1]), cx=float(m[0, 2]), cy=float(m[1, 2]),
        distance=args.camera_height, origin_x=float(camera_to_hand[0, 3]),
        origin_y=float(camera_to_hand[1, 3]),
        yaw=math.atan2(camera_to_hand[1, 0], camera_to_hand[0, 0]),
    )  # fmt: skip
    source = ArucoPoseSource.open(args.camera, setup)
    try:
        source.start()
    except BaseException:
        source.close()
        raise
    return source, model


def build_hand(args: argparse.Namespace, clock, log: RunLog) -> tuple[HandDevices, PinholeCamera]:
    """Set the hand up: a simulated T42, or with ``--real`` two RX servos and the camera.

    Returns the devices and the camera model of the image features. Each step is named
    (:func:`~ihmkit.hw.bundle.open_devices`): a failure says which step failed, is in the
    run log, and closes what was opened (:class:`~ihmkit.errors.SetupError`). The last
    step waits for the camera's first fresh pose.
    """
    if not args.real:
        sleep = clock.sleep

        def simulate(got):
            sim = t42_hand(args.object, seed=args.seed, clock=clock)
            return (*HandDevices.from_hand(sim).parts(), sim.pose_source.camera)

        steps = [SetupStep((*DEVICE_KEYS, "camera_model"), "simulated T42", simulate)]
    else:
        from ihmkit.hw.dynamixel.control_table import MotorConfig

        sleep = time.sleep
        motors = [
            MotorConfig(name, ident, args.model, direction=direction, position_limits=(-1.0, 2.0))
            for name, ident, direction in zip(NAMES, args.ids, args.direction, strict=True)
        ]
        steps = [
            *servo_bus_steps(
                args.servo_port, args.servo_baud, motors, calibration=args.calibration,
                protocol=1.0,
            ),
            SetupStep(
                ("pose_source", "camera_model"), f"camera {args.camera!r}",
                lambda got: open_camera(args),
            ),
        ]  # fmt: skip
    steps.append(first_pose_step(args.max_pose_age, clock=clock, sleep=sleep))
    opened = open_devices(steps, log=log)
    return HandDevices.from_opened(opened, clock=clock, sleep=sleep), opened["camera_model"]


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
    real.add_argument(
        "--calibration",
        help="servo calibration file (ihmkit.hw.dynamixel.calibration, versioned JSON): "
        "offsets, directions and limits, instead of --direction and the default limits",
    )
    add_camera_arguments(real, marker_size=0.015)
    real.add_argument("--camera-height", type=float, default=0.185, help="m, default 0.185")
    args = parser.parse_args(argv)
    if not 1 <= args.set_points <= len(SET_POINTS_XY):
        parser.error(f"--set-points must be in 1..{len(SET_POINTS_XY)}")
    check_real_arguments(parser, args, ("servo_port", "camera", "intrinsics"))

    clock = time.monotonic if args.real else SimClock()  # the log's clock is the hand's
    hand: HandDevices | None = None
    wall0 = time.perf_counter()
    try:
        log = RunLog(args.log, clock=clock)
    except OSError as err:
        print(f"run log      {args.log} cannot be written: {err.strerror or err}")
        return 1
    try:
        with log:  # opened first: it records a failure to set the hand up, too
            log.event("config", real=args.real, object=args.object, adaptive=args.adaptive)
            hand, camera = build_hand(args, clock, log)
            start = _first_features(hand, camera, args.max_pose_age)
            set_points = [
                (start[0] + args.scale * du, start[1] + args.scale * dv)
                for du, dv in SET_POINTS_XY[: args.set_points]
            ]
            result = run_t42_episode(
                hand, set_points, camera=camera, adaptive=args.adaptive, log=log,
                max_pose_age=args.max_pose_age,
            )  # fmt: skip
    except SetupError as err:  # the step and its error, in one line; the log is complete
        print(f"run log      {args.log}")
        print(f"outcome      FAULT in setup: {err}")
        return 1
    finally:
        if hand is not None:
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


def _first_features(hand: HandDevices, camera: PinholeCamera, max_age: float):
    """The image features of the object's pose now (the setup waited for the first)."""
    return camera.features(hand.pose_source.latest(max_age).pose)


if __name__ == "__main__":
    sys.exit(main())
