"""A simulated camera with latency: frames reach the controller late."""

from __future__ import annotations

from collections import deque

from ihmkit._validation import check_scalar, check_seed
from ihmkit.errors import ConfigurationError
from ihmkit.hw.fakes import FakePoseSource
from ihmkit.hw.interfaces import StampedPose
from ihmkit.state import Pose2D

__all__ = ["LatentPoseSource"]


class LatentPoseSource(FakePoseSource):
    """A :class:`~ihmkit.hw.fakes.FakePoseSource` whose frames arrive ``latency`` s late.

    A frame pushed at ``t`` (the exposure) becomes the latest pose at ``t + latency``.
    With ``stamp="arrival"`` it is stamped with its arrival time, as a tracker that
    timestamps its results on output does: the controller cannot see the delay. With
    ``stamp="exposure"`` it keeps the exposure time, as a camera driver that stamps each
    frame at capture does (a ROS image's header, a V4L2 buffer's timestamp): an
    estimator can then predict over the delay. Either way the pose is ``latency`` old
    when it arrives. Noise (seeded) and faults are the base class's.

    Parameters
    ----------
    clock : callable
        The simulation's clock, s.
    latency : float
        Exposure-to-result delay, s.
    stamp : {"arrival", "exposure"}
        Which time a frame carries.
    **kwargs
        ``noise``, ``seed``, ``max_age`` of :class:`FakePoseSource`.
    """

    def __init__(self, clock, *, latency: float = 0.0, stamp: str = "arrival", **kwargs) -> None:
        if "seed" in kwargs:
            kwargs["seed"] = check_seed("seed", kwargs["seed"])
        super().__init__(clock, **kwargs)
        self.latency = check_scalar("latency", latency, nonnegative=True)
        if stamp not in ("arrival", "exposure"):
            raise ConfigurationError(f"stamp must be 'arrival' or 'exposure', got {stamp!r}")
        self.stamp = stamp
        self._queue: deque[tuple[float, float, Pose2D]] = deque()

    def push(self, pose: Pose2D, stamp: float | None = None) -> None:
        """Expose a frame now; it arrives ``latency`` later."""
        stamp = float(self.clock()) if stamp is None else check_scalar("stamp", stamp)
        if self.latency == 0.0:
            super().push(pose, stamp)
            return
        self._queue.append((stamp + self.latency, stamp, pose))
        self._release()

    def _release(self) -> None:
        now = float(self.clock()) + 1e-12
        while self._queue and self._queue[0][0] <= now:
            arrival, exposed, pose = self._queue.popleft()
            super().push(pose, arrival if self.stamp == "arrival" else exposed)

    def latest(self, max_age: float | None = None) -> StampedPose:
        self._release()
        return super().latest(max_age)
