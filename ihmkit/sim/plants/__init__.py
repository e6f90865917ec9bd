"""Plants: the physics of an object in a simulated hand (:class:`~ihmkit.sim.Plant`).

=====================  ================================================================
``RigidObjectPlant``   an object rigidly tied to the actuators (tests, smoke runs)
``VFPlant``            a polygon in a variable-friction hand: slides, turns, contacts
                       imposed on the fingers, the imperfections of ``VFImperfections``
``T42Plant``           a Yale OpenHand T42 pinching a cylinder or a prism (T42 paper)
``PivotPlant``         a pinched tool turning under gravity with stick-slip friction
=====================  ================================================================
"""

from ihmkit.sim.plants._pivot import PivotPlant, PivotPlantParams, paper_tool
from ihmkit.sim.plants._rigid import RigidObjectPlant
from ihmkit.sim.plants._t42 import T42Plant
from ihmkit.sim.plants._t42_objects import T42_OBJECTS, T42Geometry, T42Object, t42_object
from ihmkit.sim.plants._vf import VFPlant
from ihmkit.sim.plants._vf_imperfections import VFImperfections

__all__ = [
    "RigidObjectPlant",
    "VFImperfections",
    "VFPlant",
    "T42Plant",
    "T42Geometry",
    "T42Object",
    "T42_OBJECTS",
    "t42_object",
    "PivotPlant",
    "PivotPlantParams",
    "paper_tool",
]
