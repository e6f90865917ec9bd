"""Plants: the physics of an object in a simulated hand (:class:`~ihmkit.sim.Plant`).

=====================  ================================================================
``RigidObjectPlant``   an object rigidly tied to the actuators (tests, smoke runs)
``PivotPlant``         a pinched tool turning under gravity with stick-slip friction
=====================  ================================================================
"""

from ihmkit.sim.plants._pivot import PivotPlant, PivotPlantParams, paper_tool
from ihmkit.sim.plants._rigid import RigidObjectPlant

__all__ = ["RigidObjectPlant", "PivotPlant", "PivotPlantParams", "paper_tool"]
