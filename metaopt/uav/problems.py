"""The UAV problems of ``problem=NAME``, registered with :func:`metaopt.register_problem`:

- ``paper``: the paper's mission under receding horizon control (docs/problem.md sections 1 and 6), a
  :class:`~metaopt.uav.task.MissionTask`; its parameters are the fields of
  :class:`~metaopt.problems.uav.MissionOptions`, :class:`~metaopt.problems.uav.PlanningModel` and
  :class:`~metaopt.problems.uav.PlanOptions`, with their defaults (a field added there is a parameter
  here);
- ``paper_literal``: a preset of ``paper``, the paper's planning model exactly (``PAPER_MODEL``);
- ``paper_robust``: a preset of ``paper``, worst-case threat disks (``ROBUST_MODEL``, the default before
  the risk model);
- ``paper_t0``: the plan at t = 0 of the paper's mission, a static problem (the paper's figure 6), with
  ``n_points`` and the plan options.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

# the options only: the mission's modules load when a problem is built
from metaopt.problems.uav.options import PAPER_MODEL, ROBUST_MODEL, MissionOptions, PlanningModel, PlanOptions
from metaopt.registry import register_preset, register_problem
from metaopt.uav.task import MissionTask

if TYPE_CHECKING:
    from metaopt.problems.uav import EqualStepProblem


def _values(obj: object, cls: type) -> dict[str, object]:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(cls)}


@register_problem("paper")
@dataclass(frozen=True)
class Paper(PlanOptions, PlanningModel, MissionOptions):  # fields: mission, model, plan options
    """The paper's mission under receding horizon control: mission, planning model and plan options."""

    def __post_init__(self) -> None:
        for part in (MissionOptions, PlanningModel, PlanOptions):
            part.__post_init__(self)  # type: ignore[arg-type]

    def build(self) -> MissionTask:
        from metaopt.problems.uav import Scenario, UavOnlinePathProblem

        mission = UavOnlinePathProblem(Scenario.paper(), **_values(self, MissionOptions),
                                       planning=PlanningModel(**_values(self, PlanningModel)),
                                       **_values(self, PlanOptions))
        return MissionTask(mission)


register_preset("paper_literal", "paper", _values(PAPER_MODEL, PlanningModel),
                "The paper's mission under the paper's planning model exactly.")
register_preset("paper_robust", "paper", _values(ROBUST_MODEL, PlanningModel),
                "The paper's mission under worst-case threat disks (problem=paper's model before the risk "
                "model).")


@dataclass(frozen=True)
class _PlanSize:
    n_points: int = MissionOptions.n_points


@register_problem("paper_t0")
@dataclass(frozen=True)
class PaperT0(PlanOptions, _PlanSize):  # fields: n_points, then the plan options
    """The plan at t = 0 of the paper's mission (a static problem): its dimension and the plan options."""

    def build(self) -> EqualStepProblem:
        from metaopt.problems.uav import paper_t0

        problem = paper_t0(n_points=self.n_points, **_values(self, PlanOptions))
        # compile (or load) the kernel now, so that it is not charged to the solve's wall time
        problem.evaluate(np.zeros((1, problem.dim)))
        return problem
