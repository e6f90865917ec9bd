"""Fake pose source: a camera whose poses are pushed in, stamped and aged."""

from __future__ import annotations

import numpy as np

from ihmkit._validation import check_scalar
from ihmkit.errors import ConfigurationError, StaleFeedbackError
from ihmkit.hw.fakes._base import _Faulty
from ihmkit.hw.fakes._faults import FaultInjector
from ihmkit.hw.interfaces import Clock, StampedPose
from ihmkit.state import Pose2D

__all__ = ["FakePoseSource"]


class FakePoseSource(_Faulty):
    """An in-memory :class:`~ihmkit.hw.interfaces.PoseSource`: poses pushed in, stamped.

    A plant or a test calls :meth:`push`; :meth:`latest` returns the newest pose, or
    raises :class:`StaleFeedbackError` when there is none or it is older than
    ``max_age``. :meth:`go_stale` makes the camera stop updating (pushes are dropped)
    until :meth:`resume`.

    Parameters
    ----------
    clock : callable
        Time source for stamps and ages, s.
    noise : array_like, shape (3,), optional
        Standard deviations of ``(x, y, theta)`` noise added to each pushed pose (m, m,
        rad), drawn from ``numpy.random.default_rng(seed)``.
    seed : int, optional
        Noise seed.
    max_age : float, optional
        Default staleness bound for :meth:`latest`, s.
    """

    def __init__(
        self,
        clock: Clock,
        *,
        noise=(0.0, 0.0, 0.0),
        seed: int | None = None,
        max_age: float | None = None,
    ) -> None:
        self.clock = clock
        self.noise = np.asarray(noise, dtype=np.float64)
        if (
            self.noise.shape != (3,)
            or not np.all(np.isfinite(self.noise))
            or np.any(self.noise < 0)
        ):
            raise ConfigurationError(f"noise must be 3 finite std devs >= 0, got {noise!r}")
        self._rng = np.random.default_rng(seed)
        self.max_age = None if max_age is None else check_scalar("max_age", max_age, positive=True)
        self._latest: StampedPose | None = None
        self.stale = False
        self.faults = FaultInjector("FakePoseSource")

    def push(self, pose: Pose2D, stamp: float | None = None) -> None:
        """Offer a new observation (dropped while :attr:`stale`)."""
        if not isinstance(pose, Pose2D):
            raise ConfigurationError(f"pose must be a Pose2D, got {pose!r}")
        if self.stale:
            return
        stamp = float(self.clock()) if stamp is None else check_scalar("stamp", stamp)
        if np.any(self.noise > 0):
            dx, dy, dt = self._rng.normal(0.0, 1.0, 3) * self.noise
            pose = Pose2D(pose.x + dx, pose.y + dy, pose.theta + dt)
        self._latest = StampedPose(pose, stamp)

    def latest(self, max_age: float | None = None) -> StampedPose:
        """The newest pose; :class:`StaleFeedbackError` when none or older than ``max_age``.

        A ``max_age`` that is not a number >= 0 raises :class:`ConfigurationError`, as
        :meth:`ihmkit.hw.camera.ArucoPoseSource.latest` does.
        """
        bound = (
            self.max_age if max_age is None else check_scalar("max_age", max_age, nonnegative=True)
        )
        self.faults.check("latest", "read")
        if self._latest is None:
            raise StaleFeedbackError("FakePoseSource: no pose observed yet")
        if bound is not None:
            age = float(self.clock()) - self._latest.stamp
            if age > bound:
                raise StaleFeedbackError(
                    f"FakePoseSource: latest pose is {age:.3f} s old, limit {bound:.3f} s"
                )
        return self._latest

    def go_stale(self) -> None:
        """Stop updating: later pushes are dropped until :meth:`resume`."""
        self.stale = True

    def resume(self) -> None:
        """Start updating again."""
        self.stale = False
