"""Deprecated alias of :mod:`ihmkit.sim`; removed in the next release.

Simulation is not a device, so it moved to the top-level :mod:`ihmkit.sim`. Import
``SimClock``, ``SimulatedHand``, ``Plant``, ``ActuatorState`` and ``RigidObjectPlant``
from there; this module re-exports them unchanged and warns (``DeprecationWarning``)
when it is imported. ``from ihmkit.hw import SimClock, SimulatedHand`` is not
deprecated: that facade loads :mod:`ihmkit.sim` without passing through here.
"""

import warnings

from ihmkit.sim import ActuatorState, Plant, RigidObjectPlant, SimClock, SimulatedHand

__all__ = ["SimClock", "ActuatorState", "Plant", "RigidObjectPlant", "SimulatedHand"]

# Warned when this module is first imported (Python caches it); stacklevel 2 names the
# importing line, as the warnings module skips the import machinery's frames.
warnings.warn(
    "ihmkit.hw.sim is deprecated and will be removed in the next release; import ihmkit.sim",
    DeprecationWarning,
    stacklevel=2,
)
