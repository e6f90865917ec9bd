import sys

import pytest

from ihmkit._optional import require
from ihmkit.cli import main
from ihmkit.errors import MissingDependencyError


def test_require_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "dynamixel_sdk", None)  # makes the import fail
    with pytest.raises(
        MissingDependencyError, match=r"dynamixel-sdk .* pip install 'ihmkit\[hw\]'"
    ):
        require("dynamixel_sdk")
    assert require("math").sqrt(4.0) == 2.0


def test_hw_scan_without_the_hw_extra_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dynamixel_sdk", None)
    assert main(["hw", "scan", "--port", "/dev/null", "--baud", "57600"]) == 1
    assert "pip install 'ihmkit[hw]'" in capsys.readouterr().err


def test_camera_without_the_vision_extra_is_a_clear_error(monkeypatch):
    from ihmkit.hw.camera import CameraIntrinsics

    monkeypatch.setitem(sys.modules, "cv2", None)
    with pytest.raises(MissingDependencyError, match=r"ihmkit\[vision\]"):
        CameraIntrinsics.from_opencv_file("camera.yaml")
