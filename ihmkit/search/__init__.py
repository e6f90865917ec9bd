"""Search: weighted A* with the parent-action heuristic (VF paper, Eqs. 3-6).

* :func:`search`, :func:`best_first_search` - the generic core.
* :func:`anytime_search` - improving plans while time remains (ARA*-style).
* :class:`VFPlanner`, :class:`Plan` - the variable-friction hand's planning domain.
"""

from ihmkit.search._anytime import AnytimeResult, Improvement, anytime_search
from ihmkit.search._core import Problem, SearchResult, best_first_search, search
from ihmkit.search._indexed import IndexedSearch
from ihmkit.search._vf_domain import ACTIONS, Plan, VFLattice, VFPlanner, ViaPoint

__all__ = [
    "ACTIONS",
    "AnytimeResult",
    "Improvement",
    "IndexedSearch",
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
