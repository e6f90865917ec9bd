"""BusOptions: validated, frozen; the deprecated retries alias."""

import pytest

from ihmkit.errors import (
    ConfigurationError,
)
from ihmkit.hw.dynamixel import DynamixelBus

from .rigs import (
    P1_MOTORS,
    X_MOTORS,
)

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
