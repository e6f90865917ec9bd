"""Hardware layer: interfaces, real drivers, device emulators, fakes and simulated hands.

The interfaces (:mod:`ihmkit.hw.interfaces`) are imported here; everything else is
loaded on first use, so ``import ihmkit.hw`` stays cheap and the drivers import
pyserial, dynamixel-sdk and OpenCV only when a device is opened.

=====================  ================================================================
name                   module
=====================  ================================================================
``DynamixelBus``       :mod:`ihmkit.hw.dynamixel` (Protocol 2.0 and 1.0 servos)
``BusOptions``         :mod:`ihmkit.hw.dynamixel`
``MotorConfig``        :mod:`ihmkit.hw.dynamixel.control_table`
``SerialBoard``        :mod:`ihmkit.hw.board` (friction surfaces, parallel gripper)
``ArucoPoseSource``    :mod:`ihmkit.hw.camera`
``DxlEmulator``        :mod:`ihmkit.hw.dynamixel.emulator` (servos on a pty, real packets)
``BoardEmulator``      :mod:`ihmkit.hw.board.emulator` (the board firmware on a pty)
``Fake*``              :mod:`ihmkit.hw.fakes` (in-memory, with fault injection)
``SimulatedHand``      :mod:`ihmkit.sim` (moved there; the old names stay as aliases)
``EndPolicy`` ...      :mod:`ihmkit.hw.safety` (end policies, watchdog, run log)
``run_loop``           :mod:`ihmkit.hw.loop`
``HandDevices`` ...    :mod:`ihmkit.hw.bundle` (a hand's devices, setup steps, first pose)
=====================  ================================================================
"""

import importlib

from ihmkit.hw.interfaces import (
    Clock,
    FrictionBoard,
    GripperBoard,
    OperatingMode,
    PoseSource,
    ServoBus,
    StampedPose,
)

_LAZY = {
    "DynamixelBus": "dynamixel",
    "BusOptions": "dynamixel",
    "MotorConfig": "ihmkit.hw.dynamixel.control_table",
    "SerialBoard": "board",
    "ArucoPoseSource": "camera",
    "ArucoSetup": "camera",
    "CameraIntrinsics": "camera",
    "DxlEmulator": "ihmkit.hw.dynamixel.emulator",
    "BoardEmulator": "board",
    "BoardOptions": "board",
    "FakeServoBus": "fakes",
    "FakeFrictionBoard": "fakes",
    "FakeGripper": "fakes",
    "FakePoseSource": "fakes",
    "SimClock": "ihmkit.sim",
    "SimulatedHand": "ihmkit.sim",
    "EndPolicy": "safety",
    "SafeStateGuard": "safety",
    "Watchdog": "safety",
    "RunLog": "safety",
    "read_run_log": "safety",
    "run_loop": "loop",
    "HandDevices": "bundle",
    "SetupStep": "bundle",
    "open_devices": "bundle",
    "wait_for_pose": "bundle",
    "FIRST_POSE_TIMEOUT": "bundle",
    "load_calibration": "ihmkit.hw.dynamixel.calibration",
    "save_calibration": "ihmkit.hw.dynamixel.calibration",
}

__all__ = [
    "Clock",
    "FrictionBoard",
    "GripperBoard",
    "OperatingMode",
    "PoseSource",
    "ServoBus",
    "StampedPose",
    *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        where = _LAZY[name]
        module = importlib.import_module(where if "." in where else f"ihmkit.hw.{where}")
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ihmkit.hw' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
