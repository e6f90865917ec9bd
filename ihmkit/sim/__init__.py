"""Simulation: what stands in for the world, not for a device.

* :class:`SimClock` - a manually advanced clock (callable like ``time.monotonic``) whose
  :meth:`~SimClock.sleep` advances it; listeners are told of every advance.
* :class:`Plant` - the seam to an object's physics: ``step(dt, actuators)`` updates the
  object from the true actuator state (:class:`ActuatorState`). Plants live in
  :mod:`ihmkit.sim.plants`; a physics engine's plant implements the same protocol.
* :class:`SimulatedHand` - the fakes of :mod:`ihmkit.hw.fakes`, a plant and a
  :class:`SimClock` stepped together, so that a controller handed its devices cannot
  tell it from hardware.
* :class:`VFPlant`, :class:`VFImperfections`, :func:`vf_sim_hand` - the variable-friction
  hand's object with the imperfections that make it differ from the controller's model,
  and the whole simulated VF hand around it in one call.
"""

from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim._plant import ActuatorState, ImposedMotion, Plant
from ihmkit.sim._vf_hand import vf_sim_hand
from ihmkit.sim.plants import RigidObjectPlant, VFImperfections, VFPlant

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
]
