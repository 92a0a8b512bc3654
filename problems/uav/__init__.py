"""Online path planning for one UAV chasing a moving target through moving threats.

- :class:`EqualStepProblem`: one plan in the 2D equal-step encoding (docs/problem.md sections 3 and 4);
  :func:`paper_t0` is the paper's plan at t = 0; :class:`ControlsProblem`: one plan of turn commands
  flown exactly (section 10).
- :class:`Scenario`: aircraft and airspace; :meth:`Scenario.paper` is the paper's mission.
- :class:`UavOnlinePathProblem`: the receding-horizon mission (docs/problem.md section 6), set by
  :class:`MissionOptions`, :class:`PlanningModel` (:data:`PAPER_MODEL` is the paper's) and
  :class:`PlanOptions`.

Importing the package pins numba's compilation target first (:mod:`.numerics`), so that every compiled
function computes the same bits on every CPU.
"""

from . import numerics  # noqa: F401  (first: before anything below compiles)
from .controls import ControlsProblem
from .mission import UavOnlinePathProblem
from .options import PAPER_MODEL, ROBUST_MODEL, MissionOptions, PlanningModel, PlanOptions
from .paper import paper_t0
from .planning import EqualStepProblem, Evaluation
from .records import MissionResult, PlanRecord
from .scenario import Aircraft, Scenario

__all__ = [
    "Aircraft",
    "ControlsProblem",
    "EqualStepProblem",
    "Evaluation",
    "MissionOptions",
    "MissionResult",
    "PAPER_MODEL",
    "ROBUST_MODEL",
    "PlanOptions",
    "PlanRecord",
    "PlanningModel",
    "Scenario",
    "UavOnlinePathProblem",
    "paper_t0",
]
