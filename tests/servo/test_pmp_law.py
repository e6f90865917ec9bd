import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.servo import (
    PAPER_CAMERA,
    PMPGains,
    jacobian_xy,
    limit_squeeze,
    pmp_velocity_command,
    saturate_rate,
)

GAINS = PMPGains(0.03, -0.035, 0.6, -9.0)


def test_eq16_is_the_product_of_its_factors():
    m = PAPER_CAMERA.image_to_hand()
    j = jacobian_xy(GAINS)
    e = np.array([12.0, -7.0, 0.3])
    qdot = pmp_velocity_command(e, m, j, "xy", 0.5)
    np.testing.assert_allclose(qdot, -0.5 * j @ (m @ e)[:2], rtol=1e-14)


def test_eq20_applies_h_between_the_hand_velocity_and_the_jacobian():
    m = PAPER_CAMERA.image_to_hand()
    j = jacobian_xy(GAINS)
    e = np.array([12.0, -7.0, 0.3])
    h = np.array([[0.0, -1.0], [1.0, 0.0]])
    qdot = pmp_velocity_command(e, m, j, "xy", 0.5, correction=h)
    np.testing.assert_allclose(qdot, -0.5 * j @ h @ (m @ e)[:2], rtol=1e-14)
    ff = np.array([3.0, 1.0, 0.0])
    qdot = pmp_velocity_command(e, m, j, "xy", 0.5, feedforward=ff)
    np.testing.assert_allclose(qdot, j @ (m @ (ff - 0.5 * e))[:2], rtol=1e-14)


def test_law_drives_the_pmp_model_to_the_set_point():
    """On a plant that is exactly the PMP model, Eq. (16) makes the error decay as
    exp(-lambda t)."""
    m = PAPER_CAMERA.image_to_hand()
    j = jacobian_xy(GAINS)
    target = np.array([300.0, 250.0, 0.0])
    s = np.array([340.0, 200.0, 0.0])
    dt, lam = 0.01, 0.8
    for _ in range(300):
        qdot = pmp_velocity_command(s - target, m, j, "xy", lam)
        a, b = 0.5 * (qdot[0] - qdot[1]), 0.5 * (qdot[0] + qdot[1])
        v_hand = np.array([GAINS.k_x * a, GAINS.k_y * b, 0.0])
        s = s + np.linalg.inv(m) @ v_hand * dt
    err0 = np.hypot(40, 50)
    assert np.hypot(*(s - target)[:2]) == pytest.approx(err0 * np.exp(-lam * 3.0), rel=0.02)


def test_squeeze_limit_cuts_pmp2_only():
    q = np.array([1.0, 0.9])  # q1 + q2 = 1.9
    out = limit_squeeze(q, [0.3, 0.5], 0.1, (1.0, 1.95))
    assert out[0] + out[1] == pytest.approx((1.95 - 1.9) / 0.1)
    assert out[0] - out[1] == pytest.approx(-0.2)  # PMP1 part untouched
    # inside the band nothing changes
    np.testing.assert_allclose(limit_squeeze(q, [0.1, -0.05], 0.1, (1.0, 2.5)), [0.1, -0.05])
    # outside the band it may only move back
    out = limit_squeeze([1.5, 1.5], [0.2, 0.2], 0.1, (1.0, 2.5))
    assert out[0] + out[1] == pytest.approx(0.0)
    out = limit_squeeze([1.5, 1.5], [-0.2, -0.2], 0.1, (1.0, 2.5))
    assert out[0] + out[1] == pytest.approx(-0.4)
    with pytest.raises(ConfigurationError, match="lo < hi"):
        limit_squeeze(q, [0, 0], 0.1, (2.0, 1.0))


def test_saturate_keeps_direction():
    out = saturate_rate([0.6, -0.3], 0.2)
    np.testing.assert_allclose(out, [0.2, -0.1])
    np.testing.assert_allclose(saturate_rate([0.1, 0.05], 0.2), [0.1, 0.05])
