"""Plants: the physics of an object in a simulated hand (:class:`~ihmkit.sim.Plant`).

=====================  ================================================================
``RigidObjectPlant``   an object rigidly tied to the actuators (tests, smoke runs)
``T42Plant``           a Yale OpenHand T42 pinching a cylinder or a prism (T42 paper)
=====================  ================================================================
"""

from ihmkit.sim.plants._rigid import RigidObjectPlant
from ihmkit.sim.plants._t42 import T42Plant
from ihmkit.sim.plants._t42_objects import T42_OBJECTS, T42Geometry, T42Object, t42_object

__all__ = [
    "RigidObjectPlant",
    # T42 (t42)
    "T42Plant",
    "T42Geometry",
    "T42Object",
    "T42_OBJECTS",
    "t42_object",
]
