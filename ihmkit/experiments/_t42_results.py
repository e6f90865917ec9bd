"""What a T42 episode returns, and the tracking references it follows (Sec. IV.B)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ihmkit.errors import ConfigurationError
from ihmkit.servo import PMPGains

__all__ = ["TrackingReference", "SetPointResult", "T42EpisodeResult"]


@dataclass(frozen=True, slots=True)
class TrackingReference:
    """A periodic image reference of Sec. IV.B (Fig. 6c).

    ``line``: ``u = u_c + A sin(2 pi f t)``, ``v = v_c``. ``circle``: ``u = u_c + A sin(2 pi
    f t)``, ``v = v_c + A sin(2 pi f t + pi / 2)`` (90 deg apart; it starts at the bottom,
    towards the palm).
    The object is first brought to the reference's start; errors are taken after
    ``settle_cycles`` periods.

    Parameters
    ----------
    kind : str
        ``"line"`` or ``"circle"``.
    centre_px : tuple of float
        ``(u_c, v_c)``, px.
    amplitude_px : float
        ``A``, px (the paper: 60 for the line, 20 for the circle).
    frequency_hz : float
        ``f`` (the paper: 0.25 Hz).
    cycles, settle_cycles : int
        Periods measured, and periods run before measuring.
    """

    kind: str
    centre_px: tuple[float, float]
    amplitude_px: float
    frequency_hz: float = 0.25
    cycles: int = 2
    settle_cycles: int = 1

    def __post_init__(self) -> None:
        if self.kind not in ("line", "circle"):
            raise ConfigurationError(f"kind must be 'line' or 'circle', got {self.kind!r}")
        if not (self.amplitude_px > 0 and self.frequency_hz > 0):
            raise ConfigurationError("amplitude_px and frequency_hz must be > 0")
        if self.cycles < 1 or self.settle_cycles < 0:
            raise ConfigurationError("cycles must be >= 1 and settle_cycles >= 0")

    @property
    def duration(self) -> float:
        """Length of the tracking, s."""
        return (self.cycles + self.settle_cycles) / self.frequency_hz

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired features ``(u, v, 0)`` and their rate at ``t`` s into the tracking."""
        w = 2.0 * math.pi * self.frequency_hz
        a = self.amplitude_px
        uc, vc = self.centre_px
        s = np.array([uc + a * math.sin(w * t), vc, 0.0])
        r = np.array([a * w * math.cos(w * t), 0.0, 0.0])
        if self.kind == "circle":
            s[1] = vc + a * math.sin(w * t + 0.5 * math.pi)
            r[1] = a * w * math.cos(w * t + 0.5 * math.pi)
        return s, r


@dataclass(frozen=True, slots=True)
class SetPointResult:
    """One set point of a regulation episode."""

    index: int
    target: tuple[float, float]
    reached: bool
    time_s: float
    travel_px: float


@dataclass(frozen=True, slots=True)
class T42EpisodeResult:
    """What a T42 episode did.

    ``reached_all``: every set point accepted (regulation) or the whole reference run
    (tracking). ``time_s`` and ``travel_px``: regulation time from the first set point to
    the last acceptance (or the end) and the object's image travel over it (along the
    measured trajectory at 2 Hz, means of 15 frames, so camera noise adds little).
    ``reason``: ``"reached_all"``, ``"tracked"``, ``"timeout"``, ``"grasp_lost"``,
    ``"stale_feedback"`` or ``"hardware_fault"``. Tracking errors in px (None for
    regulation). ``trajectory``: times, features and targets of every new frame.
    """

    reached_all: bool
    time_s: float
    travel_px: float
    reason: str
    message: str
    set_points: tuple[SetPointResult, ...]
    gains: PMPGains | None
    probe_time_s: float
    mean_error_px: float | None = None
    max_error_x_px: float | None = None
    max_error_y_px: float | None = None
    correction_deg: float = 0.0
    trajectory: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def as_record(self) -> dict[str, Any]:
        """The JSON-able summary (no trajectory)."""
        return {
            "reached_all": self.reached_all,
            "time_s": self.time_s,
            "travel_px": self.travel_px,
            "mean_error_px": self.mean_error_px,
            "max_error_x_px": self.max_error_x_px,
            "max_error_y_px": self.max_error_y_px,
            "reason": self.reason,
            "message": self.message,
            "set_points_reached": sum(sp.reached for sp in self.set_points),
            "set_points": [
                {
                    "index": sp.index,
                    "reached": sp.reached,
                    "time_s": sp.time_s,
                    "travel_px": sp.travel_px,
                }  # fmt: skip
                for sp in self.set_points
            ],
            "gains": None
            if self.gains is None
            else {
                "k_x": self.gains.k_x,
                "k_y": self.gains.k_y,
                "k_theta_x": self.gains.k_theta_x,
                "k_theta_y": self.gains.k_theta_y,
            },
            "probe_time_s": self.probe_time_s,
            "correction_deg": self.correction_deg,
        }


def _travel(times, feats, components) -> float:
    """Image travel along the measured path at 2 Hz (means of 15 frames at 30 fps)."""
    if len(times) < 2:
        return 0.0
    pts = feats[:, components]
    n = max(1, len(pts) // 15)
    means = np.array([pts[i * 15 : (i + 1) * 15].mean(axis=0) for i in range(n)])
    if len(pts) > n * 15:
        means = np.vstack([means, pts[n * 15 :].mean(axis=0)])
    means = np.vstack([pts[:1], means, pts[-1:]])
    return float(np.sum(np.linalg.norm(np.diff(means, axis=0), axis=1)))


def _segment(traj_t, traj_s, t_from: float, t_to: float, idx) -> float:
    times = np.array(traj_t)
    feats = np.array(traj_s).reshape(-1, 3)
    sel = (times >= t_from - 1e-9) & (times <= t_to + 1e-9)
    return _travel(times[sel], feats[sel], [i for i in idx if i < 2] or [0])
