import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.servo import (
    PMPGains,
    Projection,
    estimate_pmp_gains,
    jacobian_xtheta,
    jacobian_xy,
    jacobian_ytheta,
    pmp_components,
    pmp_jacobian,
)

# chosen so that every entry of the paper's matrices is a distinct number
KX, KY, KTX, KTY, P = 0.025, -0.04, 0.5, -8.0, 0.0125
GAINS = PMPGains(KX, KY, KTX, KTY)


def test_eq12_symbol_for_symbol():
    want = np.array([[1 / KX, 1 / KY], [-1 / KX, 1 / KY]])
    np.testing.assert_array_equal(jacobian_xy(GAINS), want)


def test_eq13_symbol_for_symbol():
    want = np.array([[1 / KX, -1 / (P * KTY)], [-1 / KX, -1 / (P * KTY)]])
    np.testing.assert_allclose(jacobian_xtheta(GAINS, P), want, rtol=1e-15)


def test_eq14_symbol_for_symbol():
    want = np.array([[1 / KY, -1 / KTX], [1 / KY, 1 / KTX]])
    np.testing.assert_array_equal(jacobian_ytheta(GAINS), want)


@pytest.mark.parametrize(
    "projection, fn",
    [
        ("xy", jacobian_xy),
        ("x-theta", lambda g: jacobian_xtheta(g, P)),
        ("y-theta", jacobian_ytheta),
    ],
    ids=["xy", "x-theta", "y-theta"],
)
def test_dispatch(projection, fn):
    np.testing.assert_array_equal(pmp_jacobian(projection, GAINS, P), fn(GAINS))


def forward(gains, p, dq):
    """The PMP model of Eqs. (1)-(6): object motion of an actuator increment."""
    a, b = pmp_components(dq)
    return np.array([gains.k_x * a, gains.k_y * b, -gains.k_theta_x * a - p * gains.k_theta_y * b])


def test_jacobians_invert_the_primitives_on_their_own_motions():
    # Eq. (12) inverts Eqs. (1) and (5) exactly (x and y are each moved by one primitive)
    v = np.array([0.003, -0.002])
    dq = jacobian_xy(GAINS) @ v
    np.testing.assert_allclose(forward(GAINS, P, dq)[:2], v, rtol=1e-12)
    # Eq. (14): y by PMP2 (Eq. 5), theta by PMP1 (Eq. 3); off the axis the PMP2 turn of
    # Eq. (6) is what the paper neglects
    dq = jacobian_ytheta(GAINS) @ np.array([0.002, 0.1])
    out = forward(GAINS, 0.0, dq)
    np.testing.assert_allclose(out[1:], [0.002, 0.1], rtol=1e-12)


def test_primitive_directions():
    a, b = pmp_components([0.1, -0.1])
    assert (a, b) == pytest.approx((0.1, 0.0))
    a, b = pmp_components([0.1, 0.1])
    assert (a, b) == pytest.approx((0.0, 0.1))
    assert pmp_components(np.ones((4, 2))).shape == (4, 2)


def test_estimate_recovers_gains_from_noisy_probes(rng):
    dq = []
    p = []
    for _ in range(12):
        d = rng.uniform(0.01, 0.03) * rng.choice([-1, 1])
        dq.append([d, -d])  # PMP1 probe
        p.append(rng.uniform(-0.01, 0.01))
        dq.append([d, d])  # PMP2 probe
        p.append(rng.uniform(0.005, 0.015))
    dq, p = np.array(dq), np.array(p)
    dpose = np.array([forward(GAINS, pi, d) for d, pi in zip(dq, p, strict=True)])
    dpose += rng.normal(0.0, [2e-6, 2e-6, 2e-4], dpose.shape)
    est = estimate_pmp_gains(dq, dpose, p)
    assert est.k_x == pytest.approx(KX, rel=0.02)
    assert est.k_y == pytest.approx(KY, rel=0.02)
    assert est.k_theta_x == pytest.approx(KTX, rel=0.05)
    assert est.k_theta_y == pytest.approx(KTY, rel=0.1)


def test_estimate_refuses_unobservable_probes():
    dq = np.array([[0.02, -0.02], [0.02, 0.02]])
    dpose = np.array([[5e-4, 0, -0.01], [0, 8e-4, 0.0]])
    with pytest.raises(ConfigurationError, match="symmetry axis"):
        estimate_pmp_gains(dq, dpose, [0.0, 0.0])
    with pytest.raises(ConfigurationError, match="PMP2"):
        estimate_pmp_gains(dq[:1], dpose[:1], [0.01])
    with pytest.raises(ConfigurationError, match="one row per probe"):
        estimate_pmp_gains(dq, dpose, [0.01])


def test_gains_are_validated():
    with pytest.raises(ConfigurationError, match="k_y"):
        PMPGains(0.02, 0.0, 0.1, 1.0)
    with pytest.raises(ConfigurationError, match="finite"):
        PMPGains(math.inf, 0.02, 0.1, 1.0)
    with pytest.raises(ConfigurationError, match="p must be non-zero"):
        jacobian_xtheta(GAINS, 0.0)
    with pytest.raises(ValueError):
        Projection("xyz")


@pytest.mark.parametrize("bad", ["bad", "XY", 2, None])
def test_an_unknown_projection_is_a_configuration_error_naming_the_choices(bad):
    with pytest.raises(ConfigurationError, match=r"projection must be one of \['xy'"):
        Projection(bad)
    with pytest.raises(ConfigurationError, match=r"projection must be one of .*got"):
        pmp_jacobian(bad, GAINS, P)
    assert Projection("y-theta") is Projection.Y_THETA  # the values still work
