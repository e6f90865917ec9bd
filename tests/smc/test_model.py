"""The model of Eqs. (3), (5) and (7) of the gravity-pivoting paper."""

import math

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.smc import (
    TABLE_I,
    TABLE_II,
    PivotModel,
    drift,
    input_gain,
    normal_force,
    pivot_acceleration,
)


def test_table_ii_in_si_units():
    assert TABLE_II.inertia == pytest.approx(30e-4)  # 30 kg cm^2
    assert TABLE_II.mass == pytest.approx(0.1)
    assert TABLE_II.com_distance == pytest.approx(0.12)
    assert TABLE_II.contact_separation == pytest.approx(175.0 / 3871.0)
    assert TABLE_I["tool3"] == pytest.approx((17.90e-4, 84.17e-3))


def test_normal_force_is_linear_in_separation():
    assert normal_force(TABLE_II, 0.0) == 175.0
    assert normal_force(TABLE_II, 0.01) == pytest.approx(175.0 - 38.71)


@pytest.mark.parametrize("direction", [-1.0, 1.0], ids=["falling", "rising"])
def test_eq6_split_reproduces_eq5(rng, direction):
    """f + b d of Eqs. (6)-(7) equals Eq. (5) whenever sgn(thetadot) = direction."""
    for _ in range(200):
        theta = rng.uniform(-1.5, 1.5)
        omega = direction * rng.uniform(1e-3, 2.0)
        d = rng.uniform(0.03, 0.05)
        want = pivot_acceleration(TABLE_II, theta, omega, d)
        got = drift(TABLE_II, theta, omega, direction) + input_gain(TABLE_II, direction) * d
        assert got == pytest.approx(want, rel=1e-12, abs=1e-9)


def test_eq5_by_hand():
    m = PivotModel(inertia=2.0, mass=1.0, com_distance=0.5, mu=0.1, sigma=0.3, f0=10.0,
                   stiffness=100.0, gravity=10.0)  # fmt: skip
    # I thetaddot = -m g l cos(0) - mu sgn(-1) (f0 - k d) - sigma omega
    want = (-5.0 + 0.1 * (10.0 - 100.0 * 0.05) + 0.3) / 2.0
    assert pivot_acceleration(m, 0.0, -1.0, 0.05) == pytest.approx(want)
    assert pivot_acceleration(m, math.pi / 2, 0.0, 0.05) == pytest.approx(0.0, abs=1e-12)


def test_bad_models_and_directions_are_rejected():
    with pytest.raises(ConfigurationError, match="inertia"):
        PivotModel(inertia=-1.0, mass=1, com_distance=1, mu=1, sigma=0, f0=1, stiffness=1)
    with pytest.raises(ConfigurationError, match="sigma"):
        PivotModel(inertia=1, mass=1, com_distance=1, mu=1, sigma=float("nan"), f0=1, stiffness=1)
    with pytest.raises(ConfigurationError, match="direction"):
        drift(TABLE_II, 0.0, 0.0, 0.5)
