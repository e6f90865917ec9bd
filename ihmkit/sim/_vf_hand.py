"""One call to build the whole simulated VF hand around a :class:`VFPlant`."""

from __future__ import annotations

from ihmkit.hw.fakes import FakeMotor
from ihmkit.kinematics import VFGrasp
from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim.plants import VFImperfections, VFPlant
from ihmkit.state import Finger, FingerSpaceState, FrictionMode

__all__ = ["vf_sim_hand"]


def vf_sim_hand(
    true_grasp: VFGrasp,
    start: FingerSpaceState,
    *,
    imperfections: VFImperfections | None = None,
    seed: int | None = None,
    flat_on: Finger | str = Finger.LEFT,
    clock: SimClock | None = None,
    left: str = "left",
    right: str = "right",
    **kwargs,
) -> SimulatedHand:
    """A simulated VF hand holding ``true_grasp``'s object at ``start``, seeded.

    The servos ``left`` (id 20) and ``right`` (id 21) read the true finger angles (rad
    from the palm's +x axis, VF paper Fig. 2) plus the calibration offsets, stop at the
    true hand's finger limits, and move at the imperfections' speed limit and lag; the
    friction board switches in ``switch_delay`` and starts in the slide mode that holds
    the object on ``flat_on``; the camera sees the plant at ``camera_fps`` with
    ``camera_noise`` and ``camera_latency``. One ``seed`` seeds the plant, the servo bus
    and the camera. ``kwargs`` go to :class:`SimulatedHand` (``max_substep``, a
    ``pose_period`` / ``pose_latency`` that overrides the imperfections', or
    ``on_grasp_lost="observe"`` for a hand that, like a real one, raises nothing when
    the object is lost).

    Parameters
    ----------
    true_grasp : VFGrasp
        The true hand and object (the controller may be told another).
    start : FingerSpaceState
        The object's start on the true grasp.
    imperfections : VFImperfections, optional
        The default imperfections when None.
    seed : int, optional
        Seed of every random imperfection.
    flat_on : Finger or str
        The finger the object starts flat on.
    clock : SimClock, optional
        The simulated clock (a new one at 0 s by default).
    """
    imp = VFImperfections() if imperfections is None else imperfections
    plant = VFPlant(
        true_grasp, start, flat_on=flat_on, imperfections=imp, seed=seed, left=left, right=right
    )
    hand = true_grasp.hand
    motors = []
    for name, sid, limits, offset in (
        (left, 20, hand.theta_left_limits, imp.calibration_offsets[0]),
        (right, 21, hand.theta_right_limits, imp.calibration_offsets[1]),
    ):
        motors.append(
            FakeMotor(
                name,
                sid,
                position_limits=(limits[0] + offset, limits[1] + offset),
                velocity_limit=imp.servo_max_speed,
                time_constant=imp.servo_time_constant,
                position=plant.initial_positions[name],
            )
        )
    friction = (
        FrictionMode.SLIDE_ON_RIGHT if plant.flat_on is Finger.LEFT else FrictionMode.SLIDE_ON_LEFT
    )
    options = {"pose_period": 1.0 / imp.camera_fps, "pose_latency": imp.camera_latency}
    options.update(kwargs)
    return SimulatedHand.vf_hand(
        plant,
        clock=clock,
        seed=seed,
        pose_noise=imp.camera_noise,
        switch_delay=imp.switch_delay,
        left=motors[0],
        right=motors[1],
        friction=friction,
        **options,
    )
