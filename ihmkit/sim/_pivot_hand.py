"""A simulated gravity-pivoting hand: a parallel gripper, a camera and a pinched tool."""

from __future__ import annotations

import math

from ihmkit._validation import check_scalar, check_seed
from ihmkit.errors import ConfigurationError
from ihmkit.hw.fakes import FakeGripper
from ihmkit.sim._camera import LatentPoseSource
from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim._plant import Plant
from ihmkit.sim.plants import PivotPlant, paper_tool

__all__ = ["pivot_hand"]


def pivot_hand(
    plant: Plant | None = None,
    *,
    separation: float = 0.040,
    gripper_limits: tuple[float, float] = (0.0, 0.1),
    gripper_max_rate: float = 0.02,
    angle_noise: float = math.radians(0.15),
    latency: float = 1.0 / 30.0,
    stamp: str = "arrival",
    frame_rate: float = 30.0,
    seed: int | None = None,
    clock: SimClock | None = None,
    max_substep: float = 0.002,
    on_grasp_lost: str = "raise",
) -> SimulatedHand:
    """A gripper-only :class:`SimulatedHand` watching a pinched tool with a camera.

    Parameters
    ----------
    plant : Plant, optional
        The tool's physics (any :class:`~ihmkit.sim.Plant` reading
        ``actuators.separation``); default: the paper's tool 1 at 45 deg.
    separation : float
        The gripper's initial separation, m.
    gripper_limits, gripper_max_rate : tuple of float, float
        The gripper's travel, m, and speed limit, m/s.
    angle_noise : float
        Standard deviation of the camera's angle, rad (seeded by ``seed``).
    latency : float
        Exposure-to-result delay of the tracker, s.
    stamp : {"arrival", "exposure"}
        Whether a frame carries its arrival or its exposure time
        (:class:`~ihmkit.sim.LatentPoseSource`).
    frame_rate : float
        Camera frames per second (30 in the paper).
    seed : int, optional
        Seeds the camera noise (anything :func:`numpy.random.default_rng` takes).
    on_grasp_lost : {"raise", "observe"}
        The :class:`SimulatedHand`'s: ``"raise"`` raises a dropped tool's
        :class:`~ihmkit.errors.GraspLostError` from the clock advance, ``"observe"`` only
        records it in ``hand.lost``; either way the camera exposes no frame of the tool
        after the drop (frames already in the tracker still arrive), so its pose goes stale.
    """
    clock = clock if clock is not None else SimClock()
    rate = check_scalar("frame_rate", frame_rate, positive=True)
    noise = check_scalar("angle_noise", angle_noise, nonnegative=True)
    seed = check_seed("seed", seed)
    if plant is None:
        plant = PivotPlant(paper_tool("tool1"), math.radians(45.0))
    if not isinstance(plant, Plant):
        raise ConfigurationError(f"plant must implement Plant, got {plant!r}")
    gripper = FakeGripper(separation, limits=gripper_limits, max_rate=gripper_max_rate)
    camera = LatentPoseSource(
        clock, latency=latency, stamp=stamp, noise=(0.0, 0.0, noise), seed=seed
    )
    return SimulatedHand(
        None,
        clock=clock,
        plant=plant,
        gripper=gripper,
        pose_source=camera,
        max_substep=max_substep,
        pose_period=1.0 / rate,
        on_grasp_lost=on_grasp_lost,
    )
