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
        --calibration hand.json --object square:0.025 --goal 0.10,0.10,0 \\
        --method hybrid --log vf_hand.jsonl

States are ``d_left,d_right,orientation_deg`` (m, m, degrees of the object relative to
the left finger). On the real hand the servos' calibration must make each motor read
its finger angle (VF paper, Fig. 2: rad from the palm's +x axis): ``--calibration
FILE`` loads a versioned calibration file (:mod:`ihmkit.hw.dynamixel.calibration`:
offsets, directions, limits, checked against the adapter's serial number and the
servos' ids and models); without it the finger limits of the VF hand are used. The
camera's calibration must put the marker at the object's centre in the hand frame.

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
from ihmkit.experiments import METHODS, object_from_spec, run_vf_episode
from ihmkit.hw.bundle import (
    DEVICE_KEYS,
    HandDevices,
    SetupStep,
    add_camera_arguments,
    add_vf_servo_arguments,
    check_real_arguments,
    first_pose_step,
    open_devices,
    vf_hand_steps_from_arguments,
)
from ihmkit.hw.safety import RunLog
from ihmkit.kinematics import VFGrasp, VFHand
from ihmkit.sim import SimClock
from ihmkit.state import FingerSpaceState


def parse_state(text: str, grasp: VFGrasp, label: str) -> FingerSpaceState:
    try:
        dl, dr, deg = (float(v) for v in text.split(","))
    except ValueError as err:
        raise SystemExit(f"--{label} must be d_left,d_right,orientation_deg, got {text!r}") from err
    return FingerSpaceState(dl, dr, grasp.face_for_orientation(math.radians(deg)))


def build_hand(args: argparse.Namespace, grasp: VFGrasp, clock, log: RunLog):
    """Set the hand up: the simulated VF hand, or with ``--real`` the hardware.

    Returns the devices and, for the simulation, a function giving the object's true
    pose (None for the real hand). Each step is named
    (:func:`~ihmkit.hw.bundle.open_devices`): a failure says which step failed, is in the
    run log, and closes what was opened (:class:`~ihmkit.errors.SetupError`). The last
    step waits for the camera's first fresh pose.
    """
    if not args.real:
        from ihmkit.sim import vf_sim_hand

        sleep = clock.sleep
        start = parse_state(args.start, grasp, "start")

        def simulate(got):
            sim = vf_sim_hand(grasp, start, seed=args.seed, clock=clock)
            return (*HandDevices.from_hand(sim).parts(), lambda: sim.true_pose)

        steps = [SetupStep((*DEVICE_KEYS, "true_pose"), "simulated VF hand", simulate)]
    else:
        from ihmkit.hw.dynamixel.control_table import MotorConfig

        sleep = time.sleep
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
        steps = vf_hand_steps_from_arguments(args, motors)
    steps.append(first_pose_step(args.max_pose_age, clock=clock, sleep=sleep))
    opened = open_devices(steps, log=log)
    return HandDevices.from_opened(opened, clock=clock, sleep=sleep), opened.get("true_pose")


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
    add_vf_servo_arguments(real, current_limit=1.0)
    add_camera_arguments(real, marker_size=0.02)
    args = parser.parse_args(argv)
    check_real_arguments(parser, args, ("servo_port", "board_port", "camera", "intrinsics"))

    grasp = VFGrasp(VFHand(), object_from_spec(args.object))
    goal = parse_state(args.goal, grasp, "goal")
    clock = time.monotonic if args.real else SimClock()  # the log's clock is the hand's
    try:
        log = RunLog(args.log, clock=clock)  # opened first: it records a failed setup too
    except OSError as err:
        print(f"run log      {args.log} cannot be written: {err.strerror or err}")
        return 1
    hand: HandDevices | None = None
    wall = time.perf_counter()
    try:
        log.event("options", **vars(args))  # the episode logs its own config and result
        hand, true_pose_of = build_hand(args, grasp, clock, log)
        result = run_vf_episode(
            hand, grasp, goal, args.method, log=log, timeout=args.timeout,
            max_pose_age=args.max_pose_age,
        )  # fmt: skip
        true_pose = true_pose_of() if true_pose_of is not None else None
    except SetupError as err:  # the step and its error, in one line; the log is complete
        log.event("end", outcome="error", error_type=type(err).__name__, message=str(err))
        print(f"run log      {args.log}")
        print(f"outcome      FAULT in setup: {err}")
        return 1
    finally:
        if hand is not None:
            hand.close()
        log.close()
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
