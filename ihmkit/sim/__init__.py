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
* :class:`VFPlant`, :class:`VFImperfections`, :func:`vf_sim_hand` - the variable-friction
  hand's object with the imperfections that make it differ from the controller's model,
  and the whole simulated VF hand around it in one call.
* :func:`t42_hand` - a simulated Yale OpenHand T42 (:class:`~ihmkit.sim.plants.T42Plant`,
  two position-only servos, the paper's camera as a :class:`T42Camera`);
  :func:`t42_gain_map` - its PMP gains over the workspace, by finite differences.
"""

from ihmkit.sim._camera import LatentPoseSource
from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim._pivot_hand import pivot_hand
from ihmkit.sim._plant import ActuatorState, ImposedMotion, Plant
from ihmkit.sim._t42_gains import T42GainMap, t42_gain_map
from ihmkit.sim._t42_hand import T42_SERVOS, T42Camera, t42_hand, t42_pinch_angle
from ihmkit.sim._vf_hand import vf_sim_hand
from ihmkit.sim.plants import (
    PivotPlant,
    PivotPlantParams,
    RigidObjectPlant,
    VFImperfections,
    VFPlant,
)

__all__ = [
    "SimClock",
    "ActuatorState",
    "ImposedMotion",
    "Plant",
    "RigidObjectPlant",
    "SimulatedHand",
    "VFImperfections",
    "VFPlant",
    "vf_sim_hand",
    "PivotPlant",
    "PivotPlantParams",
    "LatentPoseSource",
    "pivot_hand",
    "T42Camera",
    "t42_hand",
    "t42_pinch_angle",
    "T42_SERVOS",
    "T42GainMap",
    "t42_gain_map",
]
