"""BusOptions: validated, frozen; the deprecated retries alias."""

import pytest

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel import DynamixelBus
from ihmkit.hw.safety import EndPolicy

from .rigs import P1_MOTORS, X_MOTORS, X_ONLY

pytest.importorskip("dynamixel_sdk")


def test_protocol_mismatch_and_retry_config():
    with pytest.raises(ConfigurationError, match="protocol"):
        DynamixelBus(None, P1_MOTORS, protocol=2.0, connect=False)
    with pytest.raises(ConfigurationError, match="safety_tries"):
        DynamixelBus(None, X_MOTORS, tries=3, safety_tries=2, connect=False)
    with pytest.raises(ConfigurationError, match="unique"):
        DynamixelBus(None, X_MOTORS + X_MOTORS[:1], connect=False)


@pytest.mark.parametrize(
    ("kwargs", "shown"),
    [
        (dict(default_mode="bogus"), "'bogus'"),
        (dict(end_policy="bogus"), "'bogus'"),
    ],
)
def test_bad_bus_options_raise_configuration_error(kwargs, shown):
    with pytest.raises(ConfigurationError, match=shown):
        DynamixelBus(None, X_MOTORS, connect=False, **kwargs)


def test_options_are_frozen_and_validated():
    import dataclasses

    from ihmkit.hw.dynamixel import BusOptions

    options = BusOptions(tries=2)
    assert options.safety_tries == 4  # twice the tries by default
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.tries = 5
    for bad in (dict(tries=0), dict(tries=True), dict(watchdog=3.0), dict(hold_current=-1.0)):
        with pytest.raises(ConfigurationError):
            BusOptions(**bad)
    with pytest.raises(ConfigurationError, match="PARK_THEN_RELEASE needs park positions"):
        DynamixelBus(None, X_MOTORS, connect=False, end_policy=EndPolicy.PARK_THEN_RELEASE)
    with pytest.raises(ConfigurationError, match="not both"):
        DynamixelBus(None, X_MOTORS, connect=False, options=options, tries=3)


@X_ONLY
def test_options_replaced_as_a_whole_and_checked(rig):
    _, bus = rig
    with pytest.raises(AttributeError):
        bus.end_policy = EndPolicy.HOLD  # no mutable public attributes
    bus.replace_options(tries=5, end_policy="hold")
    assert bus.tries == 5 and bus.safety_tries == 10 and bus.end_policy is EndPolicy.HOLD
    assert bus._transport.tries == 5  # the transport follows
    with pytest.raises(ConfigurationError, match="park positions"):
        bus.replace_options(end_policy=EndPolicy.PARK_THEN_RELEASE)
    assert bus.end_policy is EndPolicy.HOLD  # a refused change leaves the options as they were


def test_retries_is_a_deprecated_alias_of_tries():
    with pytest.warns(DeprecationWarning, match="retries=.*deprecated.*tries"):
        bus = DynamixelBus(None, X_MOTORS, connect=False, retries=4, safety_retries=5)
    assert bus.tries == 4 and bus.safety_tries == 5
    with pytest.warns(DeprecationWarning, match="DynamixelBus.retries is deprecated"):
        assert bus.retries == 4
    with pytest.raises(ConfigurationError, match="not both"), pytest.warns(DeprecationWarning):
        DynamixelBus(None, X_MOTORS, connect=False, retries=4, tries=4)
