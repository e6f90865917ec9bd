import math

import numpy as np
import pytest

from ihmkit.errors import ConfigurationError, GraspLostError
from ihmkit.experiments import T42Controller, T42ControlOptions
from ihmkit.hw.fakes import FakeMotor, FakePoseSource, FakeServoBus
from ihmkit.hw.interfaces import OperatingMode
from ihmkit.servo import PAPER_CAMERA, PMPGains, Projection
from ihmkit.sim import SimClock

GAINS = PMPGains(0.03, -0.05, -0.4, -15.0)


def rig(adaptive=False, **opts):
    clock = SimClock()
    motors = [
        FakeMotor(
            n, i, position_limits=(-1.0, 2.0), position=0.5, modes=(OperatingMode.POSITION,)
        )  # fmt: skip
        for n, i in (("left", 1), ("right", 2))
    ]
    bus = FakeServoBus(motors)
    source = FakePoseSource(clock)
    source.push(PAPER_CAMERA.pose([320.0, 240.0, 0.0]), stamp=0.0)
    ctl = T42Controller(bus, source, PAPER_CAMERA, GAINS, T42ControlOptions(**opts),
                        names=("left", "right"), limits={"left": (-1, 2), "right": (-1, 2)},
                        adaptive=adaptive, max_pose_age=1.0)  # fmt: skip
    return clock, bus, source, ctl


def test_the_squeeze_band_holds_whatever_the_error_asks():
    clock, bus, source, ctl = rig(squeeze_band=(-0.2, 0.3))
    ctl.measure()
    ctl.set_target([320.0, 400.0, 0.0])  # far towards the palm: PMP2 closing, forever
    for _ in range(300):
        q = ctl.command(clock())
        assert 1.0 - 0.2 - 1e-9 <= q.sum() <= 1.0 + 0.3 + 1e-9
    assert q.sum() == pytest.approx(1.3)
    goals = {n: bus.true_state(n)["goal_position"] for n in ("left", "right")}
    assert goals["left"] + goals["right"] == pytest.approx(1.3)


def test_the_rate_is_saturated_and_the_law_moves_towards_the_target():
    clock, bus, source, ctl = rig(max_rate=0.2)
    ctl.measure()
    ctl.set_target([400.0, 240.0, 0.0])  # +u: PMP1 with q1 up
    q0 = ctl.q.copy()
    q = ctl.command(clock())
    dq = q - q0
    assert dq[0] > 0 > dq[1]
    assert np.max(np.abs(dq)) == pytest.approx(0.2 / 30.0)


@pytest.mark.parametrize("where", ["outside", "jump"])
def test_a_lost_object_is_seen_in_the_image(where):
    clock, bus, source, ctl = rig()
    ctl.measure()
    clock.advance(1 / 30)
    u = 700.0 if where == "outside" else 390.0
    source.push(PAPER_CAMERA.pose([u, 240.0, 0.0]), stamp=clock())
    with pytest.raises(GraspLostError, match="left the image" if where == "outside" else "jumped"):
        ctl.measure()


def test_adaptation_waits_for_motion_and_a_far_target():
    clock, bus, source, ctl = rig(adaptive=True)
    ctl.measure()
    ctl.set_target([400.0, 240.0, 0.0])
    for _ in range(30):  # the object does not move: no direction to learn from
        clock.advance(1 / 30)
        source.push(PAPER_CAMERA.pose([320.0, 240.0, 0.0]), stamp=clock())
        ctl.measure()
        ctl.command(clock())
    assert ctl.correction.updates == 0 and ctl.correction.angle == 0.0
    # the object moves at 30 deg from where it is sent: H learns to turn the command
    for k in range(90):
        clock.advance(1 / 30)
        s = 2.0 * (k + 1)
        u, v = 320.0 + s * math.cos(math.radians(30)), 240.0 + s * math.sin(math.radians(30))
        source.push(PAPER_CAMERA.pose([u, v, 0.0]), stamp=clock())
        ctl.measure()
        ctl.command(clock())
    assert ctl.correction.updates > 10
    # image +v is hand -y: a motion turned clockwise in the image is turned back
    assert ctl.correction.angle > math.radians(5)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("projection", "bad", r"projection must be one of \['xy', 'x-theta', 'y-theta'\]"),
        ("gain", "x", "gain must be a real number"),
        ("gain", math.nan, "gain must be finite"),
        ("adapt_rate", -0.1, "adapt_rate must be > 0"),
        ("adapt_rate", math.nan, "adapt_rate must be finite"),
        ("adapt_rate", 1.5, r"adapt_rate .* must be in \(0, 1\]"),
        ("adapt_max_angle", -0.1, "adapt_max_angle must be > 0"),
        ("adapt_max_angle", 4.0, r"adapt_max_angle must be in \(0, pi\]"),
        ("adapt_min_error_px", -1.0, "adapt_min_error_px must be >= 0"),
        ("adapt_min_error_px", math.nan, "adapt_min_error_px must be finite"),
        ("min_speed_px", -1.0, "min_speed_px must be >= 0"),
        ("image_margin_px", math.nan, "image_margin_px must be finite"),
        ("image_margin_px", -2.0, "image_margin_px must be >= 0"),
        ("min_axis_distance", 0.0, "min_axis_distance must be > 0"),
        ("min_axis_distance", -0.003, "min_axis_distance must be > 0"),
        ("symmetry_axis_x", math.nan, "symmetry_axis_x must be finite"),
        ("symmetry_axis_x", "x", "symmetry_axis_x must be a real number"),
        ("squeeze_band", (-0.3,), r"squeeze_band must be \(lo, hi\)"),
        ("squeeze_band", (-0.3, math.nan), r"squeeze_band\[1\] must be finite"),
    ],
)
def test_bad_options_are_configuration_errors_naming_the_field(field, value, match):
    with pytest.raises(ConfigurationError, match=match):
        T42ControlOptions(**{field: value})


def test_valid_options_are_kept_and_converted():
    o = T42ControlOptions(
        projection="x-theta",
        gain=1,
        symmetry_axis_x=-0.01,
        image_margin_px=0,
        adapt_min_error_px=0,
        squeeze_band=[-0.2, 0.3],
    )
    assert o.projection is Projection.X_THETA
    assert o.gain == 1.0 and isinstance(o.gain, float)
    assert o.symmetry_axis_x == -0.01 and o.image_margin_px == 0.0
    assert o.squeeze_band == (-0.2, 0.3)
