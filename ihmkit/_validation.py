"""Small checks used at public boundaries: convert, validate, and name the bad value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ihmkit.errors import ConfigurationError

__all__ = ["check_scalar", "check_int", "check_seed", "check_array", "check_range"]


def check_scalar(
    name: str,
    value: Any,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    error: type[Exception] = ConfigurationError,
) -> float:
    """Return ``value`` as a finite float, or raise ``error`` naming it."""
    try:
        out = float(value)
    except (TypeError, ValueError) as err:
        raise error(f"{name} must be a real number, got {value!r}") from err
    if not math.isfinite(out):
        raise error(f"{name} must be finite, got {out!r}")
    if positive and out <= 0.0:
        raise error(f"{name} must be > 0, got {out!r}")
    if nonnegative and out < 0.0:
        raise error(f"{name} must be >= 0, got {out!r}")
    return out


def check_int(
    name: str,
    value: Any,
    *,
    minimum: int | None = None,
    error: type[Exception] = ConfigurationError,
) -> int:
    """Return ``value`` as an int (a bool is not one), at least ``minimum``, or raise."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise error(f"{name} must be an int, got {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise error(f"{name} must be an int >= {minimum}, got {out!r}")
    return out


def check_seed(name: str, value: Any, *, error: type[Exception] = ConfigurationError) -> Any:
    """Return ``value`` unchanged if :func:`numpy.random.default_rng` takes it, else raise.

    None, an int >= 0, a sequence of them, a ``SeedSequence``, ``BitGenerator`` or
    ``Generator``.
    """
    try:
        np.random.default_rng(value)
    except (TypeError, ValueError) as err:
        raise error(
            f"{name} must be None, an int >= 0, a SeedSequence or a numpy Generator, got {value!r}"
        ) from err
    return value


def check_array(
    name: str,
    value: Any,
    shape: tuple[int | None, ...] | None = None,
    *,
    error: type[Exception] = ConfigurationError,
) -> np.ndarray:
    """Return ``value`` as a finite float64 array of ``shape`` (None = any length)."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise error(f"{name} must be numeric, got {value!r}") from err
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            want is None or want == got for want, got in zip(shape, arr.shape, strict=False)
        )
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise error(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {arr!r}")
    return arr


def check_range(name: str, lo: float, hi: float) -> tuple[float, float]:
    """Return a validated ``(lo, hi)`` with ``lo < hi``."""
    lo = check_scalar(f"{name}[0]", lo)
    hi = check_scalar(f"{name}[1]", hi)
    if not lo < hi:
        raise ConfigurationError(f"{name} must satisfy lo < hi, got ({lo!r}, {hi!r})")
    return lo, hi
