import subprocess
import sys

import pytest

HEAVY = ("control", "filterpy", "scipy.signal", "matplotlib", "cv2", "dynamixel_sdk", "serial")


def test_import_ihmkit_stays_light():
    code = (
        "import sys, ihmkit, ihmkit.kinematics, ihmkit.search, ihmkit.hw, ihmkit.cli; "
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_hw_exports_load_on_first_use():
    import ihmkit.hw as hw

    for name in hw.__all__:
        assert getattr(hw, name) is not None
    assert hw.DynamixelBus.__module__ == "ihmkit.hw.dynamixel"
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        hw.Nope  # noqa: B018
