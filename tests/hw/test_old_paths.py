"""The module paths of the flat ``ihmkit/hw`` (before issue 7), kept for one release.

Each old path still imports and gives the same objects as its new home, and warns on
import with a ``DeprecationWarning`` that names the new path and points at the importing
line. The facade ``from ihmkit.hw import X`` is not deprecated and stays silent.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import pytest

import ihmkit.hw

# old path -> new module; the old path *is* the new module (same object in sys.modules)
SAME_MODULE = {
    "ihmkit.hw.board_protocol": "ihmkit.hw.board.protocol",
    "ihmkit.hw.board_emulator": "ihmkit.hw.board.emulator",
    "ihmkit.hw.dxl_emulator": "ihmkit.hw.dynamixel.emulator",
    "ihmkit.hw.control_table": "ihmkit.hw.dynamixel.control_table",
    "ihmkit.hw.calibration": "ihmkit.hw.dynamixel.calibration",
}
SIM_NAMES = ("SimClock", "ActuatorState", "Plant", "RigidObjectPlant", "SimulatedHand")
OLD_PATHS = [*SAME_MODULE, "ihmkit.hw.sim"]


@pytest.fixture
def forget():
    """Make the next import of an old path run its module again; restore afterwards."""
    saved: list[tuple[str, object, object]] = []

    def _forget(path: str) -> None:
        child = path.rsplit(".", 1)[1]
        saved.append((path, sys.modules.pop(path, None), ihmkit.hw.__dict__.pop(child, None)))

    yield _forget
    for path, module, attribute in saved:
        child = path.rsplit(".", 1)[1]
        sys.modules.pop(path, None)
        ihmkit.hw.__dict__.pop(child, None)
        if module is not None:
            sys.modules[path] = module
        if attribute is not None:
            ihmkit.hw.__dict__[child] = attribute


@pytest.mark.parametrize("old", OLD_PATHS)
def test_an_old_path_warns_naming_the_new_one_at_the_importer(old, forget):
    new = SAME_MODULE.get(old, "ihmkit.sim")
    forget(old)
    with pytest.warns(DeprecationWarning, match=rf"{old} is deprecated.*import {new}$") as rec:
        module = importlib.__import__(old, fromlist=["__name__"])
    assert len(rec) == 1
    assert rec[0].filename == __file__  # stacklevel: the importing line, not the alias
    if old in SAME_MODULE:
        assert module is importlib.import_module(new)
    else:
        for name in SIM_NAMES:
            assert getattr(module, name) is getattr(importlib.import_module(new), name)
    # once per import: the cached module does not warn again
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert importlib.import_module(old) is sys.modules[old]


@pytest.mark.parametrize("old", OLD_PATHS)
def test_from_hw_import_old_module_warns_too(old, forget):
    forget(old)
    child = old.rsplit(".", 1)[1]
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated"):
        exec(f"from ihmkit.hw import {child}", {})


def test_the_old_names_import_from_the_old_paths(forget):
    for old in ("ihmkit.hw.control_table", "ihmkit.hw.dxl_emulator", "ihmkit.hw.calibration"):
        forget(old)
    with pytest.warns(DeprecationWarning):
        from ihmkit.hw.control_table import MotorConfig
    with pytest.warns(DeprecationWarning):
        from ihmkit.hw.dxl_emulator import DxlEmulator
    with pytest.warns(DeprecationWarning):
        from ihmkit.hw.calibration import load_calibration
    assert MotorConfig is ihmkit.hw.MotorConfig
    assert DxlEmulator is ihmkit.hw.DxlEmulator
    assert load_calibration is ihmkit.hw.load_calibration


def test_the_facade_is_silent():
    # a fresh interpreter with DeprecationWarning as an error: every facade name loads
    code = (
        "import ihmkit.hw as hw\n"
        "for name in hw.__all__:\n"
        "    getattr(hw, name)\n"
        "import sys\n"
        f"print(sorted(set({OLD_PATHS!r}) & set(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-W", "error::DeprecationWarning", "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"  # and no old path was passed through
