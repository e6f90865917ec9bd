import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.servo import PAPER_CAMERA, PinholeCamera, feature_error
from ihmkit.state import Pose2D


def numeric_jacobian(camera, pose, h=1e-7):
    """d(features)/d(x, y, theta) of a hand-frame pose, central differences."""
    out = np.zeros((3, 3))
    base = pose.as_array()
    for j in range(3):
        d = np.zeros(3)
        d[j] = h
        fp = camera.features(Pose2D.from_array(base + d))
        fm = camera.features(Pose2D.from_array(base - d))
        out[:, j] = (fp - fm) / (2 * h)
    return out


def test_paper_camera():
    assert (PAPER_CAMERA.width, PAPER_CAMERA.height, PAPER_CAMERA.distance) == (640, 480, 0.185)
    # the hand's origin under the optical centre is the principal point
    np.testing.assert_allclose(PAPER_CAMERA.features(Pose2D(0.01778, 0.075, 0)), [320, 240, 0])
    # +x right, +y towards the top of the image (away from the palm), theta turns clockwise
    u, v, a = PAPER_CAMERA.features(Pose2D(0.01778 + 0.01, 0.075 + 0.02, 0.3))
    assert u == pytest.approx(320 + 600 * 0.01 / 0.185)
    assert v == pytest.approx(240 - 600 * 0.02 / 0.185)
    assert a == pytest.approx(-0.3)


@pytest.mark.parametrize("yaw", [0.0, 0.4, -2.0])
@pytest.mark.parametrize("fy", [600.0, 640.0])
def test_eq11_chain_is_the_inverse_of_the_feature_jacobian(rng, yaw, fy):
    """J_cam^hand J_int^+ (Eqs. 7-8) maps feature velocities to hand-frame velocities:
    it is the inverse of d(features)/d(pose) (numeric)."""
    camera = PinholeCamera(fx=600.0, fy=fy, origin_x=0.01, origin_y=0.08, yaw=yaw)
    for _ in range(5):
        pose = Pose2D(*rng.uniform([-0.02, 0.05, -1.5], [0.03, 0.11, 1.5]))
        feats = camera.features(pose)
        chain = camera.image_to_hand(feats)
        np.testing.assert_allclose(chain @ numeric_jacobian(camera, pose), np.eye(3), atol=1e-6)
        # J_int alone: camera-frame velocity to feature velocity
        j_int = camera.interaction_matrix(feats)
        np.testing.assert_allclose(
            j_int @ np.linalg.inv(camera.camera_to_hand()) @ chain, np.eye(3), atol=1e-12
        )


def test_pose_inverts_features(rng):
    camera = PinholeCamera(fy=620.0, origin_x=0.018, origin_y=0.09, yaw=0.3)
    for _ in range(10):
        pose = Pose2D(*rng.uniform([-0.02, 0.05, -3.0], [0.05, 0.12, 3.0]))
        back = camera.pose(camera.features(pose))
        np.testing.assert_allclose(back.as_array(), pose.as_array(), atol=1e-12)


def test_feature_error_wraps_the_angle():
    e = feature_error([10, 20, math.pi - 0.1], [5, 25, -math.pi + 0.1])
    np.testing.assert_allclose(e, [5, -5, -0.2], atol=1e-12)


def test_in_image_and_validation():
    assert PAPER_CAMERA.in_image([10, 10, 0])
    assert not PAPER_CAMERA.in_image([650, 10, 0])
    assert not PAPER_CAMERA.in_image([10, 10, 0], margin_px=20)
    with pytest.raises(ConfigurationError, match="distance"):
        PinholeCamera(distance=0.0)
    with pytest.raises(ConfigurationError, match="width"):
        PinholeCamera(width=0)
    with pytest.raises(ConfigurationError, match="Pose2D"):
        PAPER_CAMERA.features((0, 0, 0))
