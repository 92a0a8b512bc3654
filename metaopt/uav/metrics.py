"""The numbers the report compares per mission job (the mission task's metrics), from result.json.

Conventions (:class:`metaopt.task.Metric`): smaller is better for a ``continuous`` metric and ``+inf`` is
the worst outcome (a mission that did not succeed, an infeasible plan); ``nan`` means "not applicable";
a ``binary`` metric is 1 (success) or 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from metaopt.problems.uav.records import OUTCOMES
from metaopt.task import Metric, num, worst_unless

__all__ = ["MISSION_METRICS", "OUTCOMES", "derive"]

MISSION_METRICS = (
    Metric("success", "success", "binary", "the mission reached the target (1) or not (0)", test=True),
    Metric("terminal_time_s", "terminal time s", "continuous",
           "terminal time as recorded (shot-down missions end early: lower is not better unless every "
           "mission succeeds)", test=True),
    Metric("time_to_success_s", "time to success s (successful)", "continuous",
           "terminal time of successful missions; shot down or timed out = worst", test=True,
           finite_only=True),
    Metric("min_threat_clearance_m", "min threat clearance m", "continuous",
           "closest approach to any threat disk over the mission, in continuous time (negative: inside)"),
    Metric("turn_violations", "turn violations", "continuous",
           "seconds whose heading change exceeded the turn limit"),
    Metric("t0_feasible", "t=0 plan feasible", "binary", "the plan at t = 0 is feasible (1) or not (0)",
           test=True),
    Metric("t0_objective_rank", "t=0 objective (feasible)", "continuous",
           "objective of the plan at t = 0; infeasible plan = worst", test=True, finite_only=True),
    Metric("t0_paper_cost", "t=0 paper cost (feasible)", "continuous",
           "the paper's literal cost of the plan at t = 0, over feasible plans", finite_only=True),
    Metric("evals_per_plan", "evaluations / replan", "continuous",
           "each job's median over its replans"),
    Metric("wall_per_plan_s", "wall s / replan", "continuous", "each job's median over its replans"),
)


def derive(result: Mapping[str, Any]) -> dict[str, float]:
    """Every metric of :data:`MISSION_METRICS` for one mission job (``nan`` where not applicable)."""
    r = result
    outcome = r.get("outcome")
    tt = num(r.get("terminal_time_s"))
    fp = r.get("first_plan") if isinstance(r.get("first_plan"), dict) else {}
    feas = fp.get("feasible")
    return {
        "success": float(outcome == "success"),
        "terminal_time_s": tt,
        "time_to_success_s": tt if outcome == "success" else math.inf,
        "min_threat_clearance_m": num(r.get("min_threat_clearance_m")),
        "turn_violations": num(r.get("turn_violations")),
        "t0_feasible": math.nan if feas is None else float(bool(feas)),
        "t0_objective_rank": worst_unless(feas, num(fp.get("objective"))),
        "t0_paper_cost": num(fp.get("paper_cost")) if feas else math.nan,
        "evals_per_plan": num(r.get("evaluations_per_plan_median")),
        "wall_per_plan_s": num(r.get("plan_seconds_median")),
    }
