"""Online path planning for one UAV chasing a moving target through moving threats.

- :class:`EqualStepProblem`: one plan in the 2D equal-step encoding (docs/problem.md sections 3 and 4).
- :class:`Scenario`: aircraft and airspace; :meth:`Scenario.paper` is the paper's mission.
- :class:`UavOnlinePathProblem`: the receding-horizon mission (docs/problem.md section 6).
"""

from .mission import PAPER_MODEL, MissionResult, PlanningModel, PlanRecord, UavOnlinePathProblem
from .planning import EqualStepProblem, Evaluation
from .scenario import Aircraft, Scenario

__all__ = [
    "Aircraft",
    "EqualStepProblem",
    "Evaluation",
    "MissionResult",
    "PAPER_MODEL",
    "PlanRecord",
    "PlanningModel",
    "Scenario",
    "UavOnlinePathProblem",
]
