"""Plants: the physics of an object in a simulated hand (:class:`~ihmkit.sim.Plant`).

=====================  ================================================================
``RigidObjectPlant``   an object rigidly tied to the actuators (tests, smoke runs)
``VFPlant``            a polygon in a variable-friction hand: slides, turns, contacts
                       imposed on the fingers, the imperfections of ``VFImperfections``
=====================  ================================================================
"""

from ihmkit.sim.plants._rigid import RigidObjectPlant
from ihmkit.sim.plants._vf import VFPlant
from ihmkit.sim.plants._vf_imperfections import VFImperfections

__all__ = ["RigidObjectPlant", "VFImperfections", "VFPlant"]
