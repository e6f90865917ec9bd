"""Import an optional dependency, or say which extra installs it."""

from __future__ import annotations

import importlib
from types import ModuleType

from ihmkit.errors import MissingDependencyError

__all__ = ["require"]

# top-level module -> (distribution on PyPI, ihmkit extra that installs it)
_PROVIDERS = {
    "dynamixel_sdk": ("dynamixel-sdk", "hw"),
    "serial": ("pyserial", "hw"),
    "cv2": ("opencv-python-headless", "vision"),
    "matplotlib": ("matplotlib", "plot"),
    "control": ("control", "control"),
    "filterpy": ("filterpy", "filter"),
}


def require(module: str) -> ModuleType:
    """Return the imported ``module``; raise :class:`MissingDependencyError` if absent."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        top = module.split(".")[0]
        dist, extra = _PROVIDERS.get(top, (top, "all"))
        raise MissingDependencyError(
            f"this needs {dist} ({module}), which is not installed: pip install 'ihmkit[{extra}]'"
        ) from err
