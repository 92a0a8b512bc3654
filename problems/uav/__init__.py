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

from importlib import import_module
from typing import Any

from . import numerics  # noqa: F401  (first: before anything below compiles)

# Each name from the module that defines it, imported on first use: a job that only reads a setting of
# the package (the convex reference's, say, for a benchmark function's sweep) does not load the mission.
_HOME = {
    "ControlsProblem": "controls", "UavOnlinePathProblem": "mission", "PAPER_MODEL": "options",
    "ROBUST_MODEL": "options", "MissionOptions": "options", "PlanningModel": "options",
    "PlanOptions": "options", "paper_t0": "paper", "EqualStepProblem": "planning", "Evaluation": "planning",
    "MissionResult": "records", "PlanRecord": "records", "Aircraft": "scenario", "Scenario": "scenario",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        value = getattr(import_module(f"{__name__}.{_HOME[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOME})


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
