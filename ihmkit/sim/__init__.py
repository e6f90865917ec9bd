"""Simulation: what stands in for the world, not for a device.

* :class:`SimClock` - a manually advanced clock (callable like ``time.monotonic``) whose
  :meth:`~SimClock.sleep` advances it; listeners are told of every advance.
* :class:`Plant` - the seam to an object's physics: ``step(dt, actuators)`` updates the
  object from the true actuator state (:class:`ActuatorState`). Plants live in
  :mod:`ihmkit.sim.plants`; a physics engine's plant implements the same protocol.
* :func:`pivot_hand` - a gripper-only hand with a latent 30 fps camera
  (:class:`LatentPoseSource`) and a :class:`~ihmkit.sim.plants.PivotPlant`.
* :class:`SimulatedHand` - the fakes of :mod:`ihmkit.hw.fakes`, a plant and a
  :class:`SimClock` stepped together, so that a controller handed its devices cannot
  tell it from hardware.
"""

from ihmkit.sim._camera import LatentPoseSource
from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim._pivot_hand import pivot_hand
from ihmkit.sim._plant import ActuatorState, Plant
from ihmkit.sim.plants import PivotPlant, PivotPlantParams, RigidObjectPlant

__all__ = [
    "SimClock",
    "ActuatorState",
    "Plant",
    "RigidObjectPlant",
    "PivotPlant",
    "PivotPlantParams",
    "SimulatedHand",
    "LatentPoseSource",
    "pivot_hand",
]
