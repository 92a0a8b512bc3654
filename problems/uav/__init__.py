"""Online path planning for one UAV chasing a moving target through moving threats.

- :class:`EqualStepProblem`: one plan in the 2D equal-step encoding (SPEC sections 3 and 4).
- :class:`Scenario`: aircraft and airspace; :meth:`Scenario.paper` is the paper's mission.
- :class:`UavOnlinePathProblem`: the receding-horizon mission (SPEC section 6).
"""

from problems.uav.mission import PAPER_MODEL, MissionResult, PlanningModel, PlanRecord, UavOnlinePathProblem
from problems.uav.planning import EqualStepProblem, Evaluation
from problems.uav.scenario import Aircraft, Scenario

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
