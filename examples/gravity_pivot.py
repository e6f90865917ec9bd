"""Gravity pivoting: a parallel gripper lets a pinched tool turn under gravity to a target.

The sliding-mode controller of the gravity-pivoting paper (Table II) opens and closes
the gripper by fractions of a millimetre so that the tool follows the paper's reference
to ``--target``; a JSON-lines run log is written and a summary printed. The same episode
runs on a simulated hand (the default: one of the paper's tools on the stick-slip plant)
or on a real gripper and camera (``--real``); only :func:`build_hand` differs.

Usage::

    python examples/gravity_pivot.py --tool tool2 --target 0 --log pivot.jsonl
    python examples/gravity_pivot.py --real --board-port /dev/ihmkit-gripper \
        --camera 0 --intrinsics camera.yaml --camera-to-hand camera_to_hand.json \
        --marker-size 0.03 --marker-id 7 --d-min 0.0392 --d-max 0.0447 --target 0

On the real hand the camera-to-hand transform must put the hand frame's x axis
horizontal and its y axis up, in the plane the tool turns in, so that the marker's
planar angle is the tool's angle from the horizontal (the paper's ``theta``). Measure
``--d-min`` (a grip that holds the tool firmly) and ``--d-max`` (just before it would
slip out) on your gripper and tool first: the paper's window is 5.5 mm.

The run log is opened first, so that a setup error (a missing port, a camera or file
that cannot be opened, no marker seen within :data:`~ihmkit.hw.bundle.FIRST_POSE_TIMEOUT`)
is in it; it is printed as one line naming the failing step, and the script exits with
status 1.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from ihmkit.errors import SetupError
from ihmkit.experiments import DEFAULT_WINDOW, run_pivot_episode
from ihmkit.hw.bundle import (
    HandDevices,
    add_camera_arguments,
    board_step,
    camera_steps_from_arguments,
    check_real_arguments,
    first_pose_step,
    open_devices,
    simulated_hand_step,
)
from ihmkit.hw.safety import RunLog, read_run_log
from ihmkit.sim import PivotPlant, SimClock, pivot_hand
from ihmkit.sim.plants import paper_tool
from ihmkit.smc import TABLE_II

CONTACT = TABLE_II.contact_separation  # where Table II's fingertips stop pressing, m


def build_hand(args: argparse.Namespace, clock, log: RunLog) -> HandDevices:
    """Set the hand up: a simulated pivoting hand, or with ``--real`` the board and the
    camera.

    Each step is named (:func:`~ihmkit.hw.bundle.open_devices`): a failure says which
    step failed, is in the run log, and closes what was opened
    (:class:`~ihmkit.errors.SetupError`). The last step waits for the camera's first
    fresh pose.
    """
    if not args.real:
        sleep = clock.sleep

        def simulate():
            plant = PivotPlant(
                paper_tool(args.tool, mass_scale=args.mass_scale, friction=args.friction),
                math.radians(args.start_deg),
            )
            return pivot_hand(plant, seed=args.seed, separation=args.d_min, clock=clock)

        steps = [simulated_hand_step(f"simulated hand pinching {args.tool}", simulate)]
    else:
        sleep = time.sleep
        steps = [
            board_step(args.board_port, key="gripper", separation_range=(args.d_min, args.d_max)),
            *camera_steps_from_arguments(args),
        ]
    steps.append(first_pose_step(args.max_pose_age, clock=clock, sleep=sleep))
    return HandDevices.from_opened(open_devices(steps, log=log), clock=clock, sleep=sleep)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", type=float, default=0.0, help="target angle, deg (0)")
    parser.add_argument("--controller", choices=("smc", "pi"), default="smc")
    parser.add_argument("--d-min", type=float, default=DEFAULT_WINDOW[0], help="window, m")
    parser.add_argument("--d-max", type=float, default=DEFAULT_WINDOW[1], help="window, m")
    parser.add_argument("--duration", type=float, help="run length, s (default: reference + 3 s)")
    parser.add_argument("--max-pose-age", type=float, default=0.25, help="s (default 0.25)")
    parser.add_argument("--log", default="gravity_pivot.jsonl", help="run log (JSON lines)")
    sim = parser.add_argument_group("simulated hand (the default)")
    sim.add_argument("--tool", choices=("tool1", "tool2", "tool3"), default="tool1")
    sim.add_argument("--mass-scale", type=float, default=1.0)
    sim.add_argument("--friction", choices=("stribeck", "coulomb"), default="stribeck")
    sim.add_argument("--start-deg", type=float, default=45.0, help="initial angle, deg")
    sim.add_argument("--seed", type=int, default=0, help="camera noise seed")
    real = parser.add_argument_group("real hand (with --real)")
    real.add_argument("--real", action="store_true", help="run on the hardware below")
    real.add_argument("--board-port", help="the gripper board, e.g. /dev/ihmkit-gripper")
    add_camera_arguments(real, marker_size=0.03)
    args = parser.parse_args(argv)
    check_real_arguments(parser, args, ("board_port", "camera", "intrinsics"))
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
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
            log.event("config", **{k: v for k, v in vars(args).items() if k != "camera"})
            hand = build_hand(args, clock, log)
            episode = run_pivot_episode(
                hand,
                math.radians(args.target),
                controller=args.controller,
                d_min=args.d_min,
                d_max=args.d_max,
                duration=args.duration,
                max_pose_age=args.max_pose_age,
                log=log,
            )
            log.event("episode", reason=episode.reason, dropped=episode.dropped,
                      message=episode.message, **episode.errors_deg())  # fmt: skip
    except SetupError as err:  # the step and its error, in one line; the log is complete
        print(f"run log      {args.log} ({len(read_run_log(args.log))} records)")
        print(f"outcome      FAULT in setup: {err}")
        return 1
    finally:
        if hand is not None:
            hand.close()
    wall = time.perf_counter() - wall0
    records = read_run_log(args.log)
    errors = episode.errors_deg()
    traj = episode.trajectory
    print(f"run log      {args.log} ({len(records)} records)")
    print(f"outcome      {episode.reason}{' - ' + episode.message if episode.message else ''}")
    if traj["t"]:
        print(f"ticks        {episode.ticks} in {traj['t'][-1]:.2f} s ({wall:.2f} s of wall time)")
        print(
            f"angle        {math.degrees(traj['theta'][0]):.1f} -> "
            f"{math.degrees(traj['theta'][-1]):.1f} deg (target {args.target:.1f} deg)"
        )
        print(
            "errors       final {final_error_deg:.2f}, rms {rms_error_deg:.2f}, "
            "max {max_error_deg:.2f} deg".format(**errors)
        )
        print(
            f"separation   {1e3 * traj['separation'][-1]:.2f} mm, window "
            f"[{1e3 * episode.d_min:.2f}, {1e3 * episode.d_max:.2f}] mm, "
            f"saturated {100 * episode.saturated_fraction:.0f} % of ticks"
        )
    return 0 if episode.reason == "completed" else 1


if __name__ == "__main__":
    sys.exit(main())
