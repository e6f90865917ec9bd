"""The setup steps a script takes from its command line: a Dynamixel bus with its
calibration file, a serial board, an ArUco camera from its files, a simulated hand, and
the wait for the first pose. Each is a list of :class:`~ihmkit.hw.bundle.SetupStep`\\ s
for :func:`~ihmkit.hw.bundle.open_devices`; the drivers are imported when a step runs."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ihmkit.errors import ConfigurationError
from ihmkit.hw._bundle_devices import (
    DEVICE_KEYS,
    FIRST_POSE_TIMEOUT,
    HandDevices,
    wait_for_pose,
)
from ihmkit.hw._bundle_setup import SetupStep
from ihmkit.hw.interfaces import Clock

__all__ = [
    "aruco_camera_steps",
    "board_step",
    "first_pose_step",
    "servo_bus_steps",
    "simulated_hand_step",
]

_BOARD_NAMES = {"friction_board": "friction board", "gripper": "gripper board"}


def servo_bus_steps(
    port: str,
    baudrate: int,
    motors: Sequence[Any],
    *,
    calibration: str | os.PathLike | None = None,
    protocol: float = 2.0,
    key: str = "bus",
    **bus_kwargs: Any,
) -> list[SetupStep]:
    """Load the calibration file (when given), then open the servos on ``port``.

    Parameters
    ----------
    port : str
        The adapter, e.g. ``"/dev/u2d2"``.
    baudrate : int
        Bits per second.
    motors : sequence of MotorConfig
        The motors (:mod:`ihmkit.hw.dynamixel.control_table`); a calibration file
        replaces their offsets, directions and limits.
    calibration : str or Path, optional
        A versioned calibration file (:mod:`ihmkit.hw.dynamixel.calibration`), checked
        against the adapter's serial number and the servos' ids and models; its result
        is kept as ``"calibration"``.
    protocol : float
        2.0 (X series) or 1.0 (AX, RX, MX on 1.0).
    key : str
        Where the bus is kept.
    **bus_kwargs
        Other arguments of :meth:`DynamixelBus.open <ihmkit.hw.dynamixel.DynamixelBus.open>`.

    Returns
    -------
    list of SetupStep
        ``calibration file PATH`` (when given) and ``servo bus on PORT``. The bus
        refuses servos found outside their limits on connect (its default), before any
        torque.
    """
    steps = []
    if calibration is not None:
        path = os.fspath(calibration)

        def load(got: Mapping[str, Any]) -> Any:
            from ihmkit.hw.dynamixel.calibration import load_calibration

            return load_calibration(path)

        steps.append(SetupStep("calibration", f"calibration file {path}", load))

    def open_bus(got: Mapping[str, Any]) -> Any:
        from ihmkit.hw.dynamixel import DynamixelBus

        loaded = got["calibration"] if calibration is not None else None
        return DynamixelBus.open(
            port, baudrate, motors, protocol=protocol, calibration=loaded, **bus_kwargs
        )

    steps.append(SetupStep(key, f"servo bus on {port}", open_bus))
    return steps


def board_step(port: str, *, key: str = "friction_board", **open_kwargs: Any) -> SetupStep:
    """Open the serial board (:class:`~ihmkit.hw.board.SerialBoard`) on ``port``.

    ``key`` is ``"friction_board"`` (named ``friction board on PORT``) or ``"gripper"``
    (``gripper board on PORT``, give it ``separation_range=(d_min, d_max)``); other
    keyword arguments go to :meth:`SerialBoard.open <ihmkit.hw.board.SerialBoard.open>`.
    """
    if key not in _BOARD_NAMES:
        raise ConfigurationError(f"board key must be one of {sorted(_BOARD_NAMES)}, got {key!r}")

    def open_board(got: Mapping[str, Any]) -> Any:
        from ihmkit.hw.board import SerialBoard

        return SerialBoard.open(port, **open_kwargs)

    return SetupStep(key, f"{_BOARD_NAMES[key]} on {port}", open_board)


def aruco_camera_steps(
    device: int | str,
    intrinsics: str | os.PathLike,
    marker_size: float,
    markers: int | Mapping[int, Any],
    camera_to_hand: str | os.PathLike | None = None,
    *,
    key: str = "pose_source",
    open_kwargs: Mapping[str, Any] | None = None,
    **setup_kwargs: Any,
) -> list[SetupStep]:
    """Load the camera's files, open the camera, start its thread.

    Parameters
    ----------
    device : int or str
        Camera index, device path or recorded video file
        (:meth:`ArucoPoseSource.open <ihmkit.hw.camera.ArucoPoseSource.open>`).
    intrinsics, marker_size, markers, camera_to_hand
        As :meth:`ArucoSetup.from_files <ihmkit.hw.camera.ArucoSetup.from_files>`
        (``setup_kwargs`` too); the setup is kept as ``"aruco_setup"``.
    key : str
        Where the pose source is kept.
    open_kwargs : mapping, optional
        Arguments of :meth:`ArucoPoseSource.open` (``width``, ``fps``, ``clock``, ...).

    Returns
    -------
    list of SetupStep
        ``camera files ...``, ``camera DEVICE`` and ``camera DEVICE thread``.
    """
    files = [os.fspath(intrinsics)] + (
        [] if camera_to_hand is None else [os.fspath(camera_to_hand)]
    )
    extra = dict(open_kwargs or {})

    def load(got: Mapping[str, Any]) -> Any:
        from ihmkit.hw.camera import ArucoSetup

        return ArucoSetup.from_files(
            intrinsics, marker_size, markers, camera_to_hand, **setup_kwargs
        )

    def open_camera(got: Mapping[str, Any]) -> Any:
        from ihmkit.hw.camera import ArucoPoseSource

        return ArucoPoseSource.open(device, got["aruco_setup"], **extra)

    return [
        SetupStep("aruco_setup", f"camera files {', '.join(files)}", load),
        SetupStep(key, f"camera {device!r}", open_camera),
        SetupStep(None, f"camera {device!r} thread", lambda got: got[key].start()),
    ]


def simulated_hand_step(name: str, build: Callable[[], Any]) -> SetupStep:
    """Build a simulated hand (anything :meth:`HandDevices.from_hand` takes) and keep
    its devices under :data:`~ihmkit.hw.bundle.DEVICE_KEYS`, so that the rest of a
    script is the same as for the real hand (:meth:`HandDevices.from_opened` with the
    simulation's clock)."""
    return SetupStep(DEVICE_KEYS, name, lambda got: HandDevices.from_hand(build()).parts())


def first_pose_step(
    max_age: float,
    *,
    clock: Clock,
    sleep: Callable[[float], None],
    key: str = "pose_source",
    timeout: float = FIRST_POSE_TIMEOUT,
) -> SetupStep:
    """Wait for the pose source's first fresh pose (:func:`wait_for_pose`), kept as
    ``"first_pose"``; named ``first object pose (within T s)``."""
    return SetupStep(
        "first_pose",
        f"first object pose (within {timeout:g} s)",
        lambda got: wait_for_pose(got[key], max_age, clock=clock, sleep=sleep, timeout=timeout),
    )
