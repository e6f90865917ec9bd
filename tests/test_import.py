import subprocess
import sys

HEAVY = ("control", "filterpy", "scipy.signal", "matplotlib", "cv2", "dynamixel_sdk", "serial")


def test_import_ihmkit_stays_light():
    code = (
        "import sys, ihmkit, ihmkit.kinematics, ihmkit.search, ihmkit.hw, ihmkit.cli; "
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
