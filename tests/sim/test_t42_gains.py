import numpy as np
import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.sim import t42_gain_map
from ihmkit.sim._plant import ActuatorState
from ihmkit.sim._t42_hand import t42_pinch_angle
from ihmkit.sim.plants import T42Geometry, T42Plant


@pytest.fixture(scope="module")
def gain_map():
    return t42_gain_map("cylinder-3cm", pmp1=np.arange(-1.2, 1.2001, 0.1), pmp2=(-0.2, 0.0, 0.2))


def test_centre_gains_match_a_direct_finite_difference(gain_map):
    m = gain_map
    i = int(np.argmin(np.abs(m.a) + np.abs(m.b)))
    q0 = t42_pinch_angle("cylinder-3cm")
    poses = []
    for dq in ((0.0, 0.0), (0.02, -0.02), (0.02, 0.02)):  # pinch, PMP1, PMP2 steps
        plant = T42Plant("cylinder-3cm", creep=0.0, servo_resolution=0.0, mismatch=0.0)
        plant.step(0.0, ActuatorState(0.0, {"left": q0, "right": q0}, {}, {}, {}))
        plant.step(0.0, ActuatorState(0.0, {"left": q0 + dq[0], "right": q0 + dq[1]}, {}, {}, {}))
        poses.append(np.array([plant.object_pose.x, plant.object_pose.y]))
    assert m.k_x[i] == pytest.approx((poses[1][0] - poses[0][0]) / 0.02, rel=0.02)
    assert m.k_y[i] == pytest.approx((poses[2][1] - poses[0][1]) / 0.02, rel=0.02)


def test_signs_are_those_of_the_reference(gain_map):
    """REFERENCE section 2: in the hand frame K_x > 0, K_y, K_theta_x, K_theta_y < 0."""
    m = gain_map
    centre = np.abs(m.pose[:, 0] - 0.5 * T42Geometry().palm) < 0.01
    assert np.all(m.k_x[centre] > 0) and np.all(m.k_y < 0) and np.all(m.k_theta_x < 0)
    assert np.all(m.k_theta_y[np.isfinite(m.k_theta_y)] < 0)


def test_gains_vary_several_fold_once_a_proximal_joint_rests_on_its_stop(gain_map):
    m = gain_map
    on_axis = m.b == 0.0
    centre = float(np.max(m.k_x[on_axis]))
    inner = on_axis & (np.abs(m.a) < 0.35)
    assert np.all(m.k_x[inner] > 0.9 * centre)  # nearly constant near the centre ...
    outer = on_axis & (np.abs(m.a) > 0.45)
    assert np.median(m.k_x[outer]) < 0.6 * centre  # ... then falls past the stop
    assert centre / np.percentile(m.k_x, 10) > 2.5
    # Eq. (6): before the stop the PMP2 turn is proportional to the distance from the axis
    kty = m.k_theta_y[inner & np.isfinite(m.k_theta_y)]
    assert kty.size >= 2 and np.ptp(kty) < 0.05 * abs(np.mean(kty))


def test_bad_step():
    with pytest.raises(ConfigurationError, match="step"):
        t42_gain_map("cylinder-3cm", step=0.0)
