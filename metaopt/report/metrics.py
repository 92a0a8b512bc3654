"""The numbers compared per job, by problem type: a mission (result.json has an ``outcome``) or a static
problem (a plan, a benchmark function). Every metric has one name, used as the tidy table's column.

Conventions: for a ``continuous`` metric smaller is better and ``+inf`` is the worst outcome (an
infeasible solution, a mission that did not succeed), handled exactly by the rank tests; ``nan`` means
"not applicable" and is left out. A ``binary`` metric is 1 (success) or 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

MISSION, STATIC = "mission", "static"


@dataclass(frozen=True)
class Metric:
    """A per-job number. ``test``: compared between arms (Wilcoxon / McNemar, Friedman); ``log``: drawn
    on a log scale; ``finite_only``: its summary is over finite values (the others are counted apart)."""

    name: str
    label: str
    kind: str  # "continuous" or "binary"
    description: str
    test: bool = False
    log: bool = False
    finite_only: bool = False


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

STATIC_METRICS = (
    Metric("feasible", "feasible", "binary", "the solution is feasible (1) or not (0)", test=True),
    Metric("final_objective_rank", "final objective (feasible)", "continuous",
           "objective of the solution; infeasible = worst", test=True, finite_only=True),
    Metric("gap_to_optimum", "gap to the known optimum (feasible)", "continuous",
           "(objective - optimum) / |optimum| (absolute difference when the optimum is 0), where the "
           "problem's optimum is known; infeasible = worst", log=True, finite_only=True),
    Metric("evaluations", "evaluations", "continuous", "evaluations spent"),
    Metric("wall_s", "wall s", "continuous", "wall time of the solve"),
)

METRICS = {MISSION: MISSION_METRICS, STATIC: STATIC_METRICS}


def kind_of(result: Mapping[str, Any]) -> str:
    """``mission`` or ``static``."""
    return MISSION if "outcome" in result else STATIC


def num(x: Any) -> float:
    """A JSON scalar as a float: ``None`` (JSON's stand-in for inf/nan) and non-numbers give ``nan``."""
    if isinstance(x, bool):
        return float(x)
    if isinstance(x, int | float):
        return float(x)
    return math.nan


def gap(objective: float, reference: float) -> float:
    """``(objective - reference) / |reference|``, the absolute difference when ``reference == 0``."""
    den = abs(reference) if reference != 0 else 1.0
    return (objective - reference) / den


def _worst_unless(feasible: Any, value: float) -> float:
    if feasible is None:
        return math.nan
    return (value if math.isfinite(value) else math.inf) if feasible else math.inf


def derive(result: Mapping[str, Any]) -> dict[str, float]:
    """Every metric of :data:`METRICS` for the job's problem type (``nan`` where not applicable)."""
    r = result
    v: dict[str, float] = {}
    if kind_of(r) == MISSION:
        outcome = r.get("outcome")
        tt = num(r.get("terminal_time_s"))
        v["success"] = float(outcome == "success")
        v["terminal_time_s"] = tt
        v["time_to_success_s"] = tt if outcome == "success" else math.inf
        v["min_threat_clearance_m"] = num(r.get("min_threat_clearance_m"))
        v["turn_violations"] = num(r.get("turn_violations"))
        fp = r.get("first_plan") if isinstance(r.get("first_plan"), dict) else {}
        feas = fp.get("feasible")
        v["t0_feasible"] = math.nan if feas is None else float(bool(feas))
        v["t0_objective_rank"] = _worst_unless(feas, num(fp.get("objective")))
        v["t0_paper_cost"] = num(fp.get("paper_cost")) if feas else math.nan
        v["evals_per_plan"] = num(r.get("evaluations_per_plan_median"))
        v["wall_per_plan_s"] = num(r.get("plan_seconds_median"))
    else:
        feas = r.get("feasible")
        v["feasible"] = math.nan if feas is None else float(bool(feas))
        obj = num(r.get("objective"))
        v["final_objective_rank"] = _worst_unless(feas, obj)
        opt = num(r.get("optimum_value"))
        v["gap_to_optimum"] = (_worst_unless(feas, gap(obj, opt) if math.isfinite(obj) else math.inf)
                               if math.isfinite(opt) else math.nan)
        v["evaluations"] = num(r.get("evaluations"))
        v["wall_s"] = num(r.get("wall_s"))
    return v
