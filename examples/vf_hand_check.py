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
        --calibration hand.json --marker-size 0.02 --marker-id 7 --log run.jsonl

On the real hand the servos' calibration must make each motor read its finger angle
(VF paper, Fig. 2: rad from the palm's +x axis): ``--calibration FILE`` loads a
versioned calibration file (:mod:`ihmkit.hw.dynamixel.calibration`: offsets, directions,
limits, checked against the adapter's serial number and the servos' ids and models);
without it the offsets, directions and limits below are used. See ``ihmkit hw scan``.

``--camera`` takes a camera index, a device path, or a recorded video file, which is
played at its own frame rate (as a camera would deliver it).

How a real run fails safe:

* the run log is opened first, so a setup error (a missing port, a camera file that
  cannot be opened, a calibration made for another hand, no marker seen within
  :data:`~ihmkit.hw.bundle.FIRST_POSE_TIMEOUT`) is in it; the error is printed as one
  line naming the failing step, without a traceback, and the script exits with status 1
  (the setup is :func:`ihmkit.hw.bundle.open_devices`);
* a servo found outside its limits on connect is refused before torque is enabled
  (move it inside by hand, torque off, or fix the calibration);
* no command moves a finger faster than ``--max-speed``, the first one included
  (it starts from where the finger is);
* the end policy (current-limited hold) is applied however the run ends, and the
  last line says whether every motor reached it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from ihmkit.errors import SetupError
from ihmkit.hw.bundle import (
    HandDevices,
    add_camera_arguments,
    add_vf_servo_arguments,
    check_real_arguments,
    first_pose_step,
    open_devices,
    simulated_hand_step,
    vf_hand_steps_from_arguments,
)
from ihmkit.hw.interfaces import FrictionBoard
from ihmkit.hw.loop import run_loop
from ihmkit.hw.safety import EndPolicy, RunLog, SafeStateGuard, Watchdog, read_run_log
from ihmkit.sim import SimClock, SimulatedHand
from ihmkit.state import Finger, Friction, FrictionMode

RATE_HZ = 100.0
MODE_PERIOD = 1.5  # s between friction-mode changes
MODES = (FrictionMode.SLIDE_ON_RIGHT, FrictionMode.SLIDE_ON_LEFT, FrictionMode.ROTATE)
CENTRE_DEG = {"left": 110.0, "right": 70.0}
SWING = math.radians(8.0)


def build_hand(args: argparse.Namespace, clock, log: RunLog) -> HandDevices:
    """Set the hand up: a simulated VF hand, or with ``--real`` the hardware.

    Each step is named (:func:`~ihmkit.hw.bundle.open_devices`), so that a failure says
    which one failed and is in the run log; devices already open are closed again if a
    later step fails (:class:`~ihmkit.errors.SetupError`). The last step waits for the
    camera's first fresh pose.
    """
    if not args.real:
        sleep = clock.sleep
        steps = [
            simulated_hand_step(
                "simulated hand",
                lambda: SimulatedHand.vf_hand(
                    seed=args.seed, pose_noise=(2e-4, 2e-4, 2e-3), clock=clock
                ),
            )
        ]
    else:
        from ihmkit.hw.dynamixel.control_table import MotorConfig

        sleep = time.sleep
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
        # The bus refuses a servo found outside its limits before any torque.
        steps = vf_hand_steps_from_arguments(args, motors)
    steps.append(first_pose_step(args.max_pose_age, clock=clock, sleep=sleep))
    return HandDevices.from_opened(open_devices(steps, log=log), clock=clock, sleep=sleep)


def slew(goals: dict, previous: dict, max_step: float) -> dict:
    """Move each goal at most ``max_step`` rad from the previous command."""
    return {
        n: previous[n] + max(-max_step, min(max_step, goal - previous[n]))
        for n, goal in goals.items()
    }


def set_mode(board: FrictionBoard, mode: FrictionMode) -> None:
    """Switch the surfaces, raising before lowering so the object is never on {low, low}."""
    wanted = {Finger.LEFT: mode.left, Finger.RIGHT: mode.right}
    order = sorted(wanted, key=lambda f: wanted[f] is not Friction.HIGH)
    for finger in order:
        board.set_friction(finger, wanted[finger])


def make_tick(
    hand: HandDevices, watchdog: Watchdog, start: float, max_pose_age: float, max_speed: float
):
    state: dict = {"mode": None, "commanded": None}
    max_step = max_speed / RATE_HZ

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
        wanted = {n: math.radians(CENTRE_DEG[n]) + swing for n in ("left", "right")}
        # From where the fingers are on the first tick, from the last command after.
        goals = slew(wanted, state["commanded"] or positions, max_step)
        hand.bus.write_goal_positions(goals)
        state["commanded"] = goals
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
    parser.add_argument(
        "--max-speed",
        type=float,
        default=1.0,
        help="fastest finger command, rad/s, the first one included (default %(default)s)",
    )
    real = parser.add_argument_group("real hand (with --real)")
    real.add_argument("--real", action="store_true", help="run on the hardware below")
    add_vf_servo_arguments(real, current_limit=0.5)
    add_camera_arguments(real, marker_size=0.02)
    args = parser.parse_args(argv)
    if args.max_speed <= 0 or not math.isfinite(args.max_speed):
        parser.error("--max-speed must be a positive number of rad/s")
    check_real_arguments(parser, args, ("servo_port", "board_port", "camera", "intrinsics"))

    wall0 = time.perf_counter()
    clock = time.monotonic if args.real else SimClock()  # the log's clock is the hand's
    hand: HandDevices | None = None
    guard: SafeStateGuard | None = None
    error: BaseException | None = None
    try:
        log = RunLog(args.log, clock=clock)
    except OSError as err:
        print(f"run log      {args.log} cannot be written: {err.strerror or err}")
        return 1
    try:
        # The run log is opened first: it records a failure to set the hand up, too.
        with log:
            log.event("config", duration=args.duration, rate_hz=RATE_HZ, seed=args.seed)
            hand = build_hand(args, clock, log)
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
                make_tick(hand, watchdog, hand.clock(), args.max_pose_age, args.max_speed),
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
        if hand is not None:
            hand.close()
    wall = time.perf_counter() - wall0

    records = read_run_log(args.log)
    ticks = [r for r in records if r["event"] == "tick"]
    switches = sum(1 for a, b in zip(ticks, ticks[1:], strict=False) if a["mode"] != b["mode"])
    print(f"run log      {args.log} ({len(records)} records)")
    if isinstance(error, SetupError):  # the step and its error, in one line
        print(f"outcome      FAULT in setup: {error}")
        print(_safe_state_line(guard))
        return 1
    if error is not None:
        print(f"outcome      FAULT {type(error).__name__}: {_one_line(error)}")
        print(_safe_state_line(guard))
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
    print(_safe_state_line(guard))
    return 0


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or "(no message)"


def _safe_state_line(guard: SafeStateGuard | None) -> str:
    """The final line: whether the end policy made every motor safe."""
    if guard is None or not guard.applied:
        return "safe state   no torque was enabled"
    motors = ", ".join(guard.bus.motor_names)
    if not guard.failures:
        return f"safe state   {guard.policy.value} reached for {motors}"
    failed = ", ".join(
        f"{name} ({type(err).__name__}: {_one_line(err)})" for name, err in guard.failures.items()
    )
    return (
        f"safe state   NOT REACHED ({guard.policy.value}) for {failed}: "
        "the motor may still have torque; switch the servo power off"
    )


if __name__ == "__main__":
    sys.exit(main())
