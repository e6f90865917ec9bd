"""Command-line options a real-hand script shares (argparse), so that every example
names its camera and servos the same way."""

from __future__ import annotations

import argparse

__all__ = [
    "add_camera_arguments",
    "add_vf_servo_arguments",
    "check_real_arguments",
    "camera_steps_from_arguments",
    "vf_hand_steps_from_arguments",
]


def add_camera_arguments(group: argparse._ActionsContainer, *, marker_size: float) -> None:
    """``--camera``, ``--intrinsics``, ``--camera-to-hand``, ``--marker-size`` (m) and
    ``--marker-id``: what :func:`~ihmkit.hw.bundle.aruco_camera_steps` takes.

    Parameters
    ----------
    group : argparse parser or argument group
        Where the options go.
    marker_size : float
        Default marker side, m (the object's marker differs per hand).
    """
    group.add_argument("--camera", help="camera index (0) or device/video path")
    group.add_argument("--intrinsics", help="OpenCV camera calibration file (YAML/XML/JSON)")
    group.add_argument(
        "--camera-to-hand",
        help="JSON file with the 4x4 camera-to-hand transform (default identity)",
    )
    group.add_argument(
        "--marker-size", type=float, default=marker_size, help="m, default %(default)s"
    )
    group.add_argument("--marker-id", type=int, default=7, help="default %(default)s")


def add_vf_servo_arguments(group: argparse._ActionsContainer, *, current_limit: float) -> None:
    """The VF hand's servo and board options: ``--servo-port``, ``--servo-baud``,
    ``--left-id``, ``--right-id`` (the lab's 20 and 21), ``--current-limit`` (A),
    ``--calibration`` and ``--board-port``.

    Parameters
    ----------
    group : argparse parser or argument group
        Where the options go.
    current_limit : float
        Default current limit of the fingers, A.
    """
    group.add_argument("--servo-port", help="Dynamixel adapter, e.g. /dev/u2d2")
    group.add_argument("--servo-baud", type=int, default=57600, help="default %(default)s")
    group.add_argument("--left-id", type=int, default=20, help="default %(default)s")
    group.add_argument("--right-id", type=int, default=21, help="default %(default)s")
    group.add_argument(
        "--current-limit", type=float, default=current_limit, help="A, default %(default)s"
    )
    group.add_argument(
        "--calibration",
        help="servo calibration file (ihmkit.hw.dynamixel.calibration, versioned JSON)",
    )
    group.add_argument("--board-port", help="friction board, e.g. /dev/ihmkit-friction")


def check_real_arguments(
    parser: argparse.ArgumentParser, args: argparse.Namespace, required: tuple[str, ...]
) -> None:
    """With ``--real``, stop with a usage error naming every option in ``required``
    (``dest`` names, e.g. ``"servo_port"``) that was not given, and read a numeric
    ``--camera`` as a camera index."""
    if not args.real:
        return
    missing = [name for name in required if not getattr(args, name)]
    if missing:
        parser.error("--real needs " + ", ".join("--" + o.replace("_", "-") for o in missing))
    camera = getattr(args, "camera", None)
    if isinstance(camera, str) and camera.isdigit():
        args.camera = int(camera)


def camera_steps_from_arguments(args: argparse.Namespace) -> list:
    """The ArUco camera's setup steps from the options of :func:`add_camera_arguments`."""
    from ihmkit.hw._bundle_steps import aruco_camera_steps

    return aruco_camera_steps(
        args.camera, args.intrinsics, args.marker_size, args.marker_id, args.camera_to_hand
    )


def vf_hand_steps_from_arguments(args: argparse.Namespace, motors) -> list:
    """A real VF hand's setup steps (servo bus with its calibration, friction board, camera)
    from the options of :func:`add_vf_servo_arguments` and :func:`add_camera_arguments`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    motors : sequence of MotorConfig
        The fingers' servos.
    """
    from ihmkit.hw._bundle_steps import board_step, servo_bus_steps

    return [
        *servo_bus_steps(args.servo_port, args.servo_baud, motors, calibration=args.calibration),
        board_step(args.board_port),
        *camera_steps_from_arguments(args),
    ]
