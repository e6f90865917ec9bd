"""Servo calibration files: per-motor offset, direction and limits, versioned JSON.

A calibration belongs to one physical hand: it is keyed by the USB adapter's serial
number and, per motor, by the servo's id and model. :meth:`Calibration.apply` checks
those keys against the motor configs (and :class:`~ihmkit.hw.dynamixel.DynamixelBus`
then checks the servos answer with those ids and models on connect), so a file made
for another hand, or a servo swapped for another model, is refused instead of used.

File format (``version`` 1)::

    {
      "format": "ihmkit-dynamixel-calibration",
      "version": 1,
      "adapter_serial": "FT4NQ3A1",
      "motors": [
        {"name": "left", "id": 20, "model": "XM430-W350",
         "offset": 0.0, "direction": 1, "position_limits": [-1.2, 1.2]}
      ]
    }

Angles are in radians.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ihmkit.errors import ConfigurationError
from ihmkit.hw.dynamixel.control_table import MotorConfig

__all__ = [
    "CALIBRATION_FORMAT",
    "CALIBRATION_VERSION",
    "MotorCalibration",
    "Calibration",
    "load_calibration",
    "save_calibration",
]

CALIBRATION_FORMAT = "ihmkit-dynamixel-calibration"
CALIBRATION_VERSION = 1


@dataclass(frozen=True, slots=True)
class MotorCalibration:
    """Calibration of one motor, keyed by ``(id, model)``.

    Parameters
    ----------
    name : str
        Motor name.
    id : int
        Servo id the calibration was made with.
    model : str
        Servo model the calibration was made with.
    offset : float
        Joint angle at the motor's centre tick, rad.
    direction : int
        ``+1`` or ``-1``.
    position_limits : tuple of float
        ``(lo, hi)`` joint limits, rad.
    """

    name: str
    id: int
    model: str
    offset: float
    direction: int
    position_limits: tuple[float, float]

    def __post_init__(self) -> None:
        # Validate by building the motor config it describes.
        self.to_config()

    def to_config(self, base: MotorConfig | None = None) -> MotorConfig:
        """A :class:`MotorConfig` with this calibration (other fields from ``base``)."""
        if base is None:
            return MotorConfig(
                self.name,
                self.id,
                self.model,
                direction=self.direction,
                offset=self.offset,
                position_limits=tuple(self.position_limits),
            )
        return dataclasses.replace(
            base,
            direction=self.direction,
            offset=self.offset,
            position_limits=tuple(self.position_limits),
        )

    @classmethod
    def from_config(cls, motor: MotorConfig) -> MotorCalibration:
        return cls(
            motor.name, motor.id, motor.model, motor.offset, motor.direction, motor.position_limits
        )


@dataclass(frozen=True, slots=True)
class Calibration:
    """The calibration of one hand.

    Parameters
    ----------
    adapter_serial : str or None
        USB serial number of the adapter (None when it has none, e.g. a pty).
    motors : tuple of MotorCalibration
        One entry per motor, unique names.
    version : int
        File format version.
    """

    adapter_serial: str | None
    motors: tuple[MotorCalibration, ...]
    version: int = CALIBRATION_VERSION

    def __post_init__(self) -> None:
        object.__setattr__(self, "motors", tuple(self.motors))
        names = [m.name for m in self.motors]
        if len(set(names)) != len(names):
            raise ConfigurationError(f"calibration has duplicate motor names: {names}")

    @classmethod
    def from_motors(
        cls, motors: Sequence[MotorConfig], adapter_serial: str | None = None
    ) -> Calibration:
        """The calibration the given motor configs describe."""
        return cls(adapter_serial, tuple(MotorCalibration.from_config(m) for m in motors))

    def apply(
        self, motors: Sequence[MotorConfig], *, adapter_serial: str | None = None
    ) -> tuple[MotorConfig, ...]:
        """Return ``motors`` with this calibration's offsets, directions and limits.

        Raises
        ------
        ConfigurationError
            The adapter serial number differs, a motor has no entry, or an entry was
            made for another id or model.
        """
        if self.adapter_serial != adapter_serial:
            raise ConfigurationError(
                f"calibration is for adapter {self.adapter_serial!r}, this port's adapter is "
                f"{adapter_serial!r}: recalibrate, or use that hand's file"
            )
        entries = {m.name: m for m in self.motors}
        out = []
        for motor in motors:
            entry = entries.get(motor.name)
            if entry is None:
                raise ConfigurationError(f"calibration has no entry for motor {motor.name!r}")
            if (entry.id, entry.model) != (motor.id, motor.model):
                raise ConfigurationError(
                    f"calibration of motor {motor.name!r} was made for id {entry.id} "
                    f"({entry.model}), the motor is id {motor.id} ({motor.model})"
                )
            out.append(entry.to_config(motor))
        return tuple(out)

    def to_json(self) -> dict[str, Any]:
        """The file contents as plain JSON types."""
        return {
            "format": CALIBRATION_FORMAT,
            "version": self.version,
            "adapter_serial": self.adapter_serial,
            "motors": [
                {
                    "name": m.name,
                    "id": m.id,
                    "model": m.model,
                    "offset": m.offset,
                    "direction": m.direction,
                    "position_limits": list(m.position_limits),
                }
                for m in self.motors
            ],
        }

    @classmethod
    def from_json(cls, data: Any) -> Calibration:
        """Parse file contents; raise ConfigurationError naming what is wrong."""
        if not isinstance(data, dict) or data.get("format") != CALIBRATION_FORMAT:
            raise ConfigurationError(f"not an ihmkit calibration (format {CALIBRATION_FORMAT!r})")
        version = data.get("version")
        if version != CALIBRATION_VERSION:
            raise ConfigurationError(
                f"calibration version {version!r} not supported (this ihmkit reads "
                f"version {CALIBRATION_VERSION})"
            )
        serial = data.get("adapter_serial")
        if serial is not None and not isinstance(serial, str):
            raise ConfigurationError("adapter_serial must be a string or null")
        motors = data.get("motors")
        if not isinstance(motors, list):
            raise ConfigurationError("calibration 'motors' must be a list")
        parsed = []
        for i, entry in enumerate(motors):
            try:
                limits = entry["position_limits"]
                parsed.append(
                    MotorCalibration(
                        name=str(entry["name"]),
                        id=int(entry["id"]),
                        model=str(entry["model"]),
                        offset=float(entry["offset"]),
                        direction=int(entry["direction"]),
                        position_limits=(float(limits[0]), float(limits[1])),
                    )
                )
            except (KeyError, TypeError, ValueError, IndexError) as err:
                raise ConfigurationError(f"calibration motor #{i} is malformed: {err!r}") from err
        return cls(serial, tuple(parsed), version)


def save_calibration(path: str | os.PathLike, calibration: Calibration) -> None:
    """Write ``calibration`` to ``path`` atomically (a crash never leaves half a file)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    text = json.dumps(calibration.to_json(), indent=2, allow_nan=False) + "\n"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_calibration(path: str | os.PathLike) -> Calibration:
    """Read a calibration file written by :func:`save_calibration`.

    Raises
    ------
    ConfigurationError
        The file does not exist (or is a directory), is not valid UTF-8 JSON, not a
        calibration, or of an unknown version.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError) as err:
        raise ConfigurationError(f"cannot read calibration file {path}: {err.strerror}") from err
    except UnicodeDecodeError as err:
        raise ConfigurationError(f"{path}: not UTF-8 text ({err})") from err
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigurationError(f"{path}: not valid JSON ({err})") from err
    try:
        return Calibration.from_json(data)
    except ConfigurationError as err:
        raise ConfigurationError(f"{path}: {err}") from err
