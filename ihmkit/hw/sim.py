"""Deprecated alias of :mod:`ihmkit.sim` (kept for one release).

Simulation is not a device, so it moved to the top-level :mod:`ihmkit.sim`. Import
``SimClock``, ``SimulatedHand``, ``Plant``, ``ActuatorState`` and ``RigidObjectPlant``
from there; this module re-exports them unchanged.
"""

from ihmkit.sim import ActuatorState, Plant, RigidObjectPlant, SimClock, SimulatedHand

__all__ = ["SimClock", "ActuatorState", "Plant", "RigidObjectPlant", "SimulatedHand"]
