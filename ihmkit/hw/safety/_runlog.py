"""Run log: JSON-lines records flushed one by one (:class:`RunLog`), read back by
:func:`read_run_log`, which drops a record a crash cut short."""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ihmkit.errors import ConfigurationError
from ihmkit.hw.interfaces import Clock

__all__ = ["RunLog", "read_run_log"]


def _jsonable(obj: Any) -> Any:
    """Convert ``obj`` to plain JSON types: arrays to lists, enums to values, and so on.

    Non-finite floats become None (strict JSON has no NaN).
    """
    if obj is None or isinstance(obj, bool | str | int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, enum.Enum):
        return _jsonable(obj.value)
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()] if obj.ndim else _jsonable(obj.item())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {_key(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set | frozenset):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, BaseException):
        return {"type": type(obj).__name__, "message": str(obj)}
    if isinstance(obj, Path):
        return str(obj)
    return repr(obj)


def _key(key: Any) -> str:
    if isinstance(key, enum.Enum):
        return str(key.value)
    return key if isinstance(key, str) else str(key)


def _ends_mid_line(path: Path) -> bool:
    """True when ``path`` exists, is not empty and does not end with a newline."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return False
            f.seek(-1, os.SEEK_END)
            return f.read(1) != b"\n"
    except FileNotFoundError:
        return False


class RunLog:
    """A JSON-lines run log: one record per line, flushed as it goes.

    Each record is written with one ``write`` call and flushed at once (and
    ``os.fsync``-ed when ``fsync`` is True), so a crash loses at most the record being
    written. Records get a sequence number ``seq`` and, when a clock is given, a time
    stamp ``t`` (both reserved: a record may not carry them). Writes are serialised by
    a lock, so threads may share one log. Numpy arrays and scalars, dataclasses, enums
    and exceptions are stored as plain JSON.

    As a context manager it writes a ``start`` record on entry and an ``end`` record on
    exit with the ``outcome`` (``ok``, ``error`` or ``interrupted``) and, after an
    exception, its ``error_type`` and ``message``; the exception is not swallowed.

    Parameters
    ----------
    path : str or Path
        File to write (truncated unless ``append``).
    clock : callable, optional
        Time source for the ``t`` field.
    fsync : bool
        Also ``os.fsync`` after every record (survives power loss, costs time).
    append : bool
        Append to an existing file instead of truncating it.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        clock: Clock | None = None,
        fsync: bool = False,
        append: bool = False,
    ) -> None:
        self.path = Path(path)
        self.clock = clock
        self.fsync = bool(fsync)
        self._seq = 0
        self._lock = threading.Lock()
        cut_off = append and _ends_mid_line(self.path)
        self._file = open(self.path, "a" if append else "w", encoding="utf-8")  # noqa: SIM115
        if cut_off:  # a crash cut the last record short: never glue the next one onto it
            self._file.write("\n")
            self._file.flush()

    @property
    def closed(self) -> bool:
        return self._file.closed

    def write(self, record: Mapping[str, Any]) -> None:
        """Append one record (a mapping) and flush it."""
        if self._file.closed:
            raise ConfigurationError(f"run log {self.path} is closed")
        if not isinstance(record, Mapping):
            raise ConfigurationError(f"a run-log record must be a mapping, got {record!r}")
        fields = _jsonable(record)
        reserved = [k for k in ("seq", "t") if k in fields]
        if reserved:
            raise ConfigurationError(f"run-log fields {reserved} are reserved for the log itself")
        with self._lock:
            out: dict[str, Any] = {"seq": self._seq}
            if self.clock is not None:
                out["t"] = float(self.clock())
            out.update(fields)
            line = json.dumps(out, allow_nan=False, separators=(",", ":")) + "\n"
            self._file.write(line)
            self._file.flush()
            if self.fsync:
                os.fsync(self._file.fileno())
            self._seq += 1

    def event(self, event: str, **fields: Any) -> None:
        """Write ``{"event": event, **fields}``."""
        self.write({"event": event, **fields})

    def close(self) -> None:
        """Close the file (idempotent)."""
        if not self._file.closed:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> RunLog:
        self.event("start", path=str(self.path))
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            if not self.closed:
                if exc_type is None:
                    self.event("end", outcome="ok")
                else:
                    outcome = "error" if issubclass(exc_type, Exception) else "interrupted"
                    self.event(
                        "end", outcome=outcome, error_type=exc_type.__name__, message=str(exc)
                    )
        finally:
            self.close()
        return False


def _iter_lines(path: Path) -> Iterator[tuple[int, str]]:
    try:
        f = open(path, encoding="utf-8")  # noqa: SIM115 - closed below
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError) as err:
        raise ConfigurationError(f"cannot read run log {path}: {err.strerror}") from err
    with f:
        try:
            yield from enumerate(f, start=1)
        except UnicodeDecodeError as err:
            raise ConfigurationError(f"run log {path} is not UTF-8 text: {err}") from err


def read_run_log(path: str | os.PathLike, *, strict: bool = False) -> list[dict[str, Any]]:
    """Read the records of a run log written by :class:`RunLog`.

    Parameters
    ----------
    path : str or Path
        The log file.
    strict : bool
        When False (default) a record cut off by a crash is dropped: a truncated last
        line, or a bad line directly followed by the ``start`` record of a run appended
        after the crash. When True every bad line raises.

    Returns
    -------
    list of dict
        The records, in order.

    Raises
    ------
    ConfigurationError
        When the file does not exist (or is a directory), or any other line is not a
        JSON object (the file is corrupt).
    """
    path = Path(path)
    records: list[dict[str, Any]] = []
    bad: tuple[int, str, Exception] | None = None

    def corrupt(where: tuple[int, str, Exception]) -> ConfigurationError:
        return ConfigurationError(f"{path}:{where[0]}: not a JSON record: {where[2]}")

    for number, line in _iter_lines(path):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            if not isinstance(record, dict):
                raise ValueError(f"expected an object, got {type(record).__name__}")
        except ValueError as err:
            if bad is not None:
                raise corrupt(bad) from bad[2]
            bad = (number, line, err)
            continue
        if bad is not None:
            if strict or record.get("event") != "start":
                raise corrupt(bad) from bad[2]
            bad = None  # the crashed run's last record; a new run starts here
        records.append(record)
    if bad is not None and (strict or bad[1].endswith("\n")):
        raise corrupt(bad) from bad[2]
    return records
