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
    with pytest.warns(DeprecationWarning, match="DynamixelBus.safety_retries is deprecated"):
        assert bus.safety_retries == 5
    with pytest.raises(ConfigurationError, match="not both"), pytest.warns(DeprecationWarning):
        DynamixelBus(None, X_MOTORS, connect=False, retries=4, tries=4)


def test_the_old_bus_keywords_still_configure_it_and_read_back():
    # the keywords of e624c71's DynamixelBus(...), now fields of BusOptions
    from ihmkit.hw.interfaces import OperatingMode

    bus = DynamixelBus(
        None,
        X_MOTORS,
        connect=False,
        watchdog=0.2,
        default_mode=OperatingMode.POSITION,
        end_policy=EndPolicy.HOLD,
        hold_current=0.3,
        reboot_timeout=3.5,
        reboot_faulted=True,
    )
    assert (bus.options.watchdog, bus.default_mode) == (0.2, OperatingMode.POSITION)
    assert (bus.end_policy, bus.hold_current) == (EndPolicy.HOLD, 0.3)
    assert (bus.reboot_timeout, bus.reboot_faulted) == (3.5, True)
    with pytest.raises(AttributeError):
        bus.reboot_timeout = 1.0  # read-only as the other options: use replace_options
    bus.replace_options(reboot_timeout=1.0)
    assert bus.reboot_timeout == 1.0
