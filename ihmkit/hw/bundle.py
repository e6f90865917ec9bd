"""A hand as the devices a method drives: :class:`HandDevices`, :func:`open_devices`,
:func:`wait_for_pose`.

A script that runs a method on a hand, simulated or real, does the same three things
around its control loop:

1. it opens the devices in order (a calibration file, the servo bus, a board, the
   camera's files, the camera), and when one fails it closes again what it had opened
   and says which step failed: :func:`open_devices` runs named :class:`SetupStep`\\ s,
   records the outcome in the :class:`~ihmkit.hw.safety.RunLog` (opened before the
   setup, so that a failed setup is in it too) and raises
   :class:`~ihmkit.errors.SetupError`, whose ``__cause__`` is the step's own error;
2. it hands the devices to a method as one bundle: :class:`HandDevices` (``bus``,
   ``friction_board``, ``gripper``, ``pose_source``, each optional since each method
   needs others, and the ``clock`` and ``sleep`` they run on), which closes them in
   reverse order, as a context manager too;
3. it waits for the camera's first fresh pose before anything moves, for at most
   :data:`FIRST_POSE_TIMEOUT`: :func:`wait_for_pose` (and :meth:`HandDevices.wait_for_pose`),
   which raises :class:`~ihmkit.errors.StaleFeedbackError` when none comes.

A simulated hand (:mod:`ihmkit.sim`) has the same parts; :meth:`HandDevices.from_hand`
takes them from it (:func:`simulated_hand_step` in a setup), so one script drives both.
The usual steps are built from a script's options by :func:`servo_bus_steps` (with a
calibration file), :func:`board_step`, :func:`aruco_camera_steps` (intrinsics file,
camera-to-hand file, marker) and :func:`first_pose_step`; the options a script takes
for them by :func:`add_camera_arguments` and :func:`add_vf_servo_arguments`. Example::

    import time
    from ihmkit.errors import SetupError
    from ihmkit.hw import MotorConfig, RunLog
    from ihmkit.hw.bundle import (HandDevices, aruco_camera_steps, board_step,
                                  first_pose_step, open_devices, servo_bus_steps)

    motors = [MotorConfig("left", 20, "XM430-W350"), MotorConfig("right", 21, "XM430-W350")]
    steps = [
        *servo_bus_steps("/dev/u2d2", 57600, motors, calibration="hand.json"),
        board_step("/dev/ihmkit-friction"),
        *aruco_camera_steps(0, "camera.yaml", 0.02, 7, "camera_to_hand.json"),
        first_pose_step(0.2, clock=time.monotonic, sleep=time.sleep),
    ]
    try:
        with RunLog("run.jsonl", clock=time.monotonic) as log:   # first: it logs the setup
            with HandDevices.from_opened(open_devices(steps, log=log)) as hand:
                ...   # the method, on hand.bus, hand.friction_board, hand.pose_source
    except SetupError as err:
        raise SystemExit(f"setup failed: {err}")   # one line: the step and its error
"""

from ihmkit.hw._bundle_args import (
    add_camera_arguments,
    add_vf_servo_arguments,
    camera_steps_from_arguments,
    check_real_arguments,
    vf_hand_steps_from_arguments,
)
from ihmkit.hw._bundle_devices import (
    DEVICE_KEYS,
    FIRST_POSE_POLL,
    FIRST_POSE_TIMEOUT,
    HandDevices,
    wait_for_pose,
)
from ihmkit.hw._bundle_setup import SetupStep, open_devices
from ihmkit.hw._bundle_steps import (
    aruco_camera_steps,
    board_step,
    first_pose_step,
    servo_bus_steps,
    simulated_hand_step,
)

__all__ = [
    "add_camera_arguments",
    "add_vf_servo_arguments",
    "camera_steps_from_arguments",
    "check_real_arguments",
    "vf_hand_steps_from_arguments",
    "DEVICE_KEYS",
    "FIRST_POSE_POLL",
    "FIRST_POSE_TIMEOUT",
    "HandDevices",
    "SetupStep",
    "aruco_camera_steps",
    "board_step",
    "first_pose_step",
    "open_devices",
    "servo_bus_steps",
    "simulated_hand_step",
    "wait_for_pose",
]
