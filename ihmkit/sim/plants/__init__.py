"""Plants: the physics of an object in a simulated hand (:class:`~ihmkit.sim.Plant`).

=====================  ================================================================
``RigidObjectPlant``   an object rigidly tied to the actuators (tests, smoke runs)
=====================  ================================================================
"""

from ihmkit.sim.plants._rigid import RigidObjectPlant

__all__ = ["RigidObjectPlant"]
