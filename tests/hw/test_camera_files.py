"""The camera's setup read from the files a script takes: ArucoSetup.from_files and
load_transform (a JSON 4x4 camera-to-hand transform), with errors that name the file."""

import json
import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.hw.camera import ArucoSetup, CameraIntrinsics, load_transform


def rigid(yaw, t):
    c, s = math.cos(yaw), math.sin(yaw)
    mat = np.eye(4)
    mat[:2, :2] = [[c, -s], [s, c]]
    mat[:3, 3] = t
    return mat


def test_load_transform_reads_four_rows_of_four(tmp_path):
    expected = rigid(0.3, [0.03, 0.085, 0.3])
    path = tmp_path / "camera_to_hand.json"
    path.write_text(json.dumps(expected.tolist()))
    got = load_transform(path)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    assert got.dtype == np.float64 and not got.flags.writeable


@pytest.mark.parametrize(
    "text, match",
    [
        ("[[1, 0, 0], [0, 1, 0], [0, 0, 1]]", r"shape \(4, 4\)"),
        ("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 2]]", "last row"),
        ("[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]", "rotation"),
        ('{"camera_to_hand": 1}', "four rows of four|shape"),
        ("[[1, 0, 0, 0], [0, 1, 0", "is not JSON"),
        ('[["a", 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]', "four rows of four"),
    ],
    ids=["3x3", "last-row", "not-a-rotation", "object", "cut-off", "not-numbers"],
)
def test_a_bad_transform_file_is_refused_naming_it(tmp_path, text, match):
    path = tmp_path / "camera_to_hand.json"
    path.write_text(text)
    with pytest.raises(ConfigurationError, match=match) as info:
        load_transform(path, "camera-to-hand transform")
    assert str(path) in str(info.value) and "camera-to-hand transform" in str(info.value)


def test_a_missing_transform_file_is_refused_naming_it(tmp_path):
    with pytest.raises(ConfigurationError, match=r"cannot read transform .*nope\.json"):
        load_transform(tmp_path / "nope.json")


@pytest.fixture
def intrinsics_file(tmp_path):
    pytest.importorskip("cv2")
    intrinsics = CameraIntrinsics.from_focal(810.0, 805.0, 321.0, 239.0, [0.1, -0.05, 0, 0, 0])
    path = tmp_path / "camera.yaml"
    intrinsics.save_opencv_file(str(path))
    return path, intrinsics


def test_from_files_builds_the_setup_a_script_takes(intrinsics_file, tmp_path):
    path, intrinsics = intrinsics_file
    camera_to_hand = rigid(-0.2, [0.0, 0.1, 0.25])
    extrinsics = tmp_path / "camera_to_hand.json"
    extrinsics.write_text(json.dumps(camera_to_hand.tolist()))
    setup = ArucoSetup.from_files(path, 0.02, 7, extrinsics)
    np.testing.assert_allclose(setup.intrinsics.matrix, intrinsics.matrix)
    np.testing.assert_allclose(setup.intrinsics.distortion, intrinsics.distortion)
    np.testing.assert_allclose(setup.camera_to_hand, camera_to_hand, atol=1e-15)
    assert setup.marker_size == 0.02 and list(setup.markers) == [7]
    np.testing.assert_array_equal(setup.markers[7], np.eye(4))
    offset = rigid(0.5, [0.0, 0.0, -0.01])
    other = ArucoSetup.from_files(path, 0.03, {3: offset}, dictionary="DICT_5X5_50")
    np.testing.assert_array_equal(other.camera_to_hand, np.eye(4))  # none given: identity
    np.testing.assert_allclose(other.markers[3], offset)
    assert other.dictionary == "DICT_5X5_50"


def test_from_files_refuses_what_it_cannot_use(intrinsics_file, tmp_path):
    path, _ = intrinsics_file
    with pytest.raises(ConfigurationError, match="marker id or a mapping"):
        ArucoSetup.from_files(path, 0.02, "7")
    with pytest.raises(ConfigurationError, match="marker_size"):
        ArucoSetup.from_files(path, -0.02, 7)
    with pytest.raises(ConfigurationError, match=r"cannot read camera calibration .*: no such"):
        ArucoSetup.from_files(tmp_path / "none.yaml", 0.02, 7)
    junk = tmp_path / "junk.yaml"
    junk.write_text("garbage: [\n")
    with pytest.raises(ConfigurationError, match="is not an OpenCV YAML/XML/JSON file"):
        ArucoSetup.from_files(junk, 0.02, 7)
