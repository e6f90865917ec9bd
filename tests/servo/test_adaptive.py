import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.servo import (
    PAPER_CAMERA,
    AdaptiveCorrection,
    adaptive_correction,
    image_velocity,
    unit_hand_velocity,
)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_h_maps_current_exactly_onto_desired(rng, n):
    for _ in range(20):
        d, c = rng.normal(size=n), rng.normal(size=n)
        h = adaptive_correction(d, c)
        np.testing.assert_allclose(h @ (c / np.linalg.norm(c)), d / np.linalg.norm(d), atol=1e-12)
        np.testing.assert_allclose(h.T @ h, np.eye(n), atol=1e-12)
        assert np.linalg.det(h) == pytest.approx(1.0)


@pytest.mark.parametrize("n", [2, 3])
def test_h_is_identity_when_they_agree(rng, n):
    v = rng.normal(size=n)
    np.testing.assert_array_equal(adaptive_correction(v, 3.0 * v), np.eye(n))


def test_h_opposite_and_fraction():
    np.testing.assert_allclose(adaptive_correction([1, 0], [-1, 0]), -np.eye(2), atol=1e-12)
    h3 = adaptive_correction([0, 0, -1.0], [0, 0, 1.0])
    np.testing.assert_allclose(h3 @ [0, 0, 1.0], [0, 0, -1.0], atol=1e-12)
    half = adaptive_correction([0, 1], [1, 0], 0.5)
    np.testing.assert_allclose(half @ [1, 0], [math.sqrt(0.5), math.sqrt(0.5)], atol=1e-12)
    with pytest.raises(ConfigurationError, match="non-zero"):
        adaptive_correction([0, 0], [1, 0])


def test_unit_velocities_of_eqs_18_19():
    m = PAPER_CAMERA.image_to_hand()
    v = unit_hand_velocity(m, [30.0, 40.0, 0.0], (0, 1), min_norm=1e-4)
    # image +u is hand +x, image +v is hand -y
    np.testing.assert_allclose(v, [0.6, -0.8])
    assert unit_hand_velocity(m, [0.1, 0.0, 0.0], (0, 1), min_norm=1e-4) is None


def test_image_velocity_is_the_slope(rng):
    t = np.linspace(0.0, 0.3, 10)
    f = np.column_stack([5 + 20 * t, 7 - 10 * t, np.pi - 0.01 + 0.2 * t])
    f[:, 2] = (f[:, 2] + np.pi) % (2 * np.pi) - np.pi  # wrapped through +-pi
    np.testing.assert_allclose(image_velocity(t, f), [20, -10, 0.2], atol=1e-9)
    with pytest.raises(ConfigurationError, match="times"):
        image_velocity([1.0, 1.0], f[:2])


def test_adaptive_correction_converges_on_a_rotated_plant():
    """A plant that turns every commanded velocity by -25 deg: the accumulated H learns
    +25 deg, so the object moves where it was asked to; stopped motion leaves H alone."""
    turn = math.radians(-25)
    plant = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    adapt = AdaptiveCorrection(rate=0.3)
    desired = np.array([1.0, 0.2])
    for _ in range(60):
        actual = plant @ adapt.matrix @ desired
        assert adapt.update(desired / np.linalg.norm(desired), actual / np.linalg.norm(actual))
    assert adapt.angle == pytest.approx(-turn, abs=1e-6)
    before = adapt.angle
    assert not adapt.update(desired, None)  # near-zero motion: safeguard
    assert adapt.angle == before
    capped = AdaptiveCorrection(rate=1.0, max_angle=0.1)
    capped.update([0, 1], [1, 0])
    assert capped.angle == pytest.approx(0.1)
