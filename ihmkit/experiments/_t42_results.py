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
    """One set point of a regulation episode.

    ``time_s``: from the set point's start to its acceptance (or the end); ``travel_px``:
    the object's image travel over it (:func:`_travel`); ``heading_deg``: the mean angle
    between the object's image motion and the line to the set point (:func:`_heading`),
    deg, None for a projection with one image axis or no motion away from the set point;
    ``distance_px``: the straight line from where the object was at the start to the set
    point, in the projection's image axes (:func:`_distance`); ``approach_s``: from the
    start to the first frame within the tolerance (None if none was), so ``time_s -
    approach_s`` is the settling (leaving the tolerance again restarts the hold) plus the
    hold.
    """

    index: int
    target: tuple[float, float]
    reached: bool
    time_s: float
    travel_px: float
    heading_deg: float | None = None
    distance_px: float | None = None
    approach_s: float | None = None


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
            "mean_heading_deg": _mean_heading(self.set_points),
            "set_points": [
                {
                    "index": sp.index,
                    "reached": sp.reached,
                    "time_s": sp.time_s,
                    "travel_px": sp.travel_px,
                    "heading_deg": sp.heading_deg,
                    "distance_px": sp.distance_px,
                    "approach_s": sp.approach_s,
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


_CHORD_FRAMES = 15  # 2 Hz at the camera's 30 fps
_HEADING_MIN_PX = 6.0  # twice the paper's 3 px acceptance tolerance


def _path(feats, components) -> np.ndarray:
    """The measured path at 2 Hz: the first point, means of 15 frames, the last point."""
    pts = feats[:, components]
    n = max(1, len(pts) // _CHORD_FRAMES)
    means = [pts[i * _CHORD_FRAMES : (i + 1) * _CHORD_FRAMES].mean(axis=0) for i in range(n)]
    if len(pts) > n * _CHORD_FRAMES:
        means.append(pts[n * _CHORD_FRAMES :].mean(axis=0))
    return np.vstack([pts[:1], np.array(means), pts[-1:]])


def _travel(times, feats, components) -> float:
    """Image travel along the measured path at 2 Hz (means of 15 frames at 30 fps)."""
    if len(times) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(_path(feats, components), axis=0), axis=1)))


def _heading(times, feats, target, components) -> float | None:
    """Mean angle between the image motion and the line to the set point, deg.

    Along the 2 Hz path of :func:`_travel`, each chord's angle to the line from its
    midpoint to ``target`` (0: straight at the set point, 90: around it), weighted by the
    chord's length. (From the midpoint, a chord of a circle about the set point reads
    90 deg and one of a logarithmic spiral nearly its constant angle; from the chord's
    start, the spiral of Eq. (16) at 0.6 /s with 35 deg reads about 30.) Chords whose
    midpoint is within 6 px of the set point (twice the paper's 3 px tolerance) are left
    out: there the motion's direction is mostly camera noise and servo steps. A heading
    error ``a`` held all the way in lengthens the path by ``1 / cos a`` (the logarithmic
    spiral) and slows the error's decay under Eq. (16) by ``cos a``.

    Parameters
    ----------
    times : array_like, shape (n,)
        Frame times, s.
    feats : array_like, shape (n, 3)
        Features ``(u, v, alpha)`` px, px, rad.
    target : tuple of float
        The set point's two features, in the order of ``components``.
    components : sequence of int
        The projection's two feature components.

    Returns
    -------
    float or None
        None when ``components`` has fewer than two image axes (``x-theta``,
        ``y-theta``) or no chord's midpoint is farther than 6 px from the set point.
    """
    image = [k for k, i in enumerate(components) if i < 2]
    if len(image) != 2 or len(times) < 2:
        return None
    pts = _path(np.asarray(feats, dtype=float), [components[k] for k in image])
    goal = np.array([target[k] for k in image], dtype=float)
    chords = np.diff(pts, axis=0)
    to_goal = goal - 0.5 * (pts[:-1] + pts[1:])
    length = np.linalg.norm(chords, axis=1)
    dist = np.linalg.norm(to_goal, axis=1)
    keep = (dist > _HEADING_MIN_PX) & (length > 0.0)
    if not np.any(keep):
        return None
    cos = np.sum(chords[keep] * to_goal[keep], axis=1) / (length[keep] * dist[keep])
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return float(np.sum(angle * length[keep]) / np.sum(length[keep]))


def _mean_heading(results) -> float | None:
    """The set points' headings (:func:`_heading`) weighted by their travel, deg (or None)."""
    pairs = [(r.heading_deg, r.travel_px) for r in results if r.heading_deg is not None]
    weight = sum(w for _, w in pairs)
    if not pairs or weight <= 0.0:
        return None
    return float(sum(h * w for h, w in pairs) / weight)


def _segment(traj_t, traj_s, t_from: float, t_to: float, idx, target=None):
    """Travel (:func:`_travel`) and heading (:func:`_heading`, None without ``target``) of
    the frames from ``t_from`` to ``t_to``, s."""
    times = np.array(traj_t)
    feats = np.array(traj_s).reshape(-1, 3)
    sel = (times >= t_from - 1e-9) & (times <= t_to + 1e-9)
    travel = _travel(times[sel], feats[sel], [i for i in idx if i < 2] or [0])
    heading = None if target is None else _heading(times[sel], feats[sel], target, list(idx))
    return travel, heading


def _distance(traj_t, traj_s, t_from: float, target, idx) -> float | None:
    """Straight-line image distance, px, from the first frame at or after ``t_from`` to
    ``target`` (the projection's two features, in the order of ``idx``), over the
    projection's image axes; None without a frame."""
    times = np.array(traj_t)
    after = np.flatnonzero(times >= t_from - 1e-9)
    if after.size == 0:
        return None
    first = np.array(traj_s).reshape(-1, 3)[after[0]]
    d = [first[i] - target[k] for k, i in enumerate(idx) if i < 2]
    return float(np.hypot(*d)) if len(d) == 2 else float(abs(d[0]))
