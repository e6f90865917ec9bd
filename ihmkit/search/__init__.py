"""Search: weighted A* with the parent-action heuristic (VF paper, Eqs. 3-6).

* :func:`search`, :func:`best_first_search` - the generic core.
* :func:`anytime_search` - improving plans while time remains (ARA*-style).
* :class:`VFPlanner`, :class:`Plan` - the variable-friction hand's planning domain.
* :class:`LatticeSearch` - the planner's hand-written inner loop over the VF lattice.
* :data:`HEURISTICS` - ``"turns"`` (the default, exact on most nodes) and ``"manhattan"``
  (the paper's ``|d_L - g_L| + |d_R - g_R|``); both admissible, both searches take either.
"""

from ihmkit.search._anytime import AnytimeResult, Improvement, anytime_search
from ihmkit.search._core import Problem, SearchResult, best_first_search, search
from ihmkit.search._vf_domain import (
    ACTIONS,
    HEURISTICS,
    MAX_NODES,
    Plan,
    VFLattice,
    VFPlanner,
    ViaPoint,
)
from ihmkit.search._vf_search import LatticeSearch

__all__ = [
    "ACTIONS",
    "HEURISTICS",
    "MAX_NODES",
    "AnytimeResult",
    "Improvement",
    "LatticeSearch",
    "Plan",
    "Problem",
    "SearchResult",
    "VFLattice",
    "VFPlanner",
    "ViaPoint",
    "anytime_search",
    "best_first_search",
    "search",
]
