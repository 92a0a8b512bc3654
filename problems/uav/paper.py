"""The paper's instances: its plan at t = 0 as a static problem (the paper's figure 6)."""

from __future__ import annotations

from typing import Any

from .planning import EqualStepProblem
from .scenario import Scenario


def paper_t0(**options: Any) -> EqualStepProblem:
    """The plan at t = 0 of the paper's mission: a static 9-dimensional problem (docs/problem.md sections
    1, 3 and 4). ``options`` are :class:`~.options.PlanOptions` fields and ``n_points``."""
    sc = Scenario.paper()
    threats = [(a.x_m, a.y_m, a.radius_m) for a in sc.threats]
    return EqualStepProblem(
        (sc.uav.x_m, sc.uav.y_m), (sc.target.x_m, sc.target.y_m), sc.uav.heading_deg, threats,
        half_width_m=sc.half_width_m, **options,
    )
