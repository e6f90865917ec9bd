"""Simulation: what stands in for the world, not for a device.

* :class:`SimClock` - a manually advanced clock (callable like ``time.monotonic``) whose
  :meth:`~SimClock.sleep` advances it; listeners are told of every advance.
* :class:`Plant` - the seam to an object's physics: ``step(dt, actuators)`` updates the
  object from the true actuator state (:class:`ActuatorState`). Plants live in
  :mod:`ihmkit.sim.plants`; a physics engine's plant implements the same protocol.
* :class:`SimulatedHand` - the fakes of :mod:`ihmkit.hw.fakes`, a plant and a
  :class:`SimClock` stepped together, so that a controller handed its devices cannot
  tell it from hardware.
* :func:`t42_hand` - a simulated Yale OpenHand T42 (:class:`~ihmkit.sim.plants.T42Plant`,
  two position-only servos, the paper's camera as a :class:`T42Camera`).
"""

from ihmkit.sim._clock import SimClock
from ihmkit.sim._hand import SimulatedHand
from ihmkit.sim._plant import ActuatorState, Plant

# T42 (t42)
from ihmkit.sim._t42_hand import T42_SERVOS, T42Camera, t42_hand, t42_pinch_angle
from ihmkit.sim.plants import RigidObjectPlant

__all__ = [
    "SimClock",
    "ActuatorState",
    "Plant",
    "RigidObjectPlant",
    "SimulatedHand",
    # T42 (t42)
    "T42Camera",
    "t42_hand",
    "t42_pinch_angle",
    "T42_SERVOS",
]
