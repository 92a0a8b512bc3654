"""``tune.metric=NAME``: the one number a job returns to a tuning sweeper (Optuna, Nevergrad).

Hydra's tuning sweepers minimise (or maximise) the float each job returns. With ``tune.metric`` set,
a job returns that metric of its result instead of the result dict. The names are the report's per-job
metrics (:mod:`metaopt.report.metrics`: one definition for the report and for tuning) plus:

- ``objective``: the final objective (a mission: of its plan at t = 0);
- ``t0_gap``: the relative gap ``(cost - bound) / bound`` of the plan at t = 0 (a static plan problem:
  the solution) to a lower bound: ``tune.lower_bound`` if given, else the one the run computed
  (``reference.lower_bound=true`` on a mission). An infeasible plan's gap is ``+inf``.

Continuous metrics are smaller-is-better with ``+inf`` the worst outcome (set
``hydra.sweeper.direction=minimize``); ``success`` and ``feasible`` are 1 or 0 (``maximize``). A metric
that does not apply to the problem (``success`` of a static problem) is refused before the sweep runs;
one that is undefined for a finished run (NaN) fails that job with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from metaopt.core import ConfigError
from metaopt.report.metrics import MISSION, MISSION_METRICS, STATIC, STATIC_METRICS, derive, num

EXTRA = ("objective", "t0_gap")
METRICS: dict[str, tuple[str, ...]] = {
    MISSION: (*(m.name for m in MISSION_METRICS), *EXTRA),
    STATIC: (*(m.name for m in STATIC_METRICS), *EXTRA),
}


def check_metric(metric: str | None, kind: str, *, has_paper_cost: bool, lower_bound: float | None,
                 reference: bool) -> None:
    """Refuse a metric that is not one of ``METRICS[kind]`` or cannot be computed for this run, in one
    line naming ``tune.metric`` and what is allowed."""
    if metric is None:
        return
    allowed = METRICS[kind]
    if metric not in allowed:
        raise ConfigError(f"tune.metric={metric!r}: allowed for a {kind} problem: {', '.join(allowed)}")
    if lower_bound is not None and not (math.isfinite(lower_bound) and lower_bound > 0):
        raise ConfigError(f"tune.lower_bound={lower_bound!r}: must be a finite number > 0 or null")
    if metric == "t0_gap":
        if not has_paper_cost:
            raise ConfigError("tune.metric='t0_gap': needs a UAV plan problem (problem=paper_t0, paper, ...)")
        if lower_bound is None and not (kind == MISSION and reference):
            raise ConfigError("tune.metric='t0_gap': needs tune.lower_bound=NUMBER"
                              + (" or reference.lower_bound=true" if kind == MISSION else ""))


def metric_value(summary: Mapping[str, Any], metric: str, lower_bound: float | None = None,
                 t0_lower_bound: float | None = None) -> float:
    """The value of ``metric`` for a finished run (``summary`` is its result.json content); raises
    ``ValueError`` when it is undefined (NaN). ``t0_lower_bound`` is the bound the run computed for its
    plan at t = 0, if any."""
    mission = "outcome" in summary
    if metric == "objective":
        fp = (summary.get("first_plan") or {}) if mission else summary
        raw = fp.get("objective")
        value = math.inf if raw is None and "objective" in fp else num(raw)  # JSON null: not finite
    elif metric == "t0_gap":
        fp = (summary.get("first_plan") or {}) if mission else summary
        bound = lower_bound if lower_bound is not None else t0_lower_bound
        cost = fp.get("paper_cost")
        if bound is None or not math.isfinite(bound) or bound <= 0:
            raise ValueError(f"tune.metric='t0_gap': no lower bound for the plan at t = 0 (got {bound!r})")
        value = math.inf if not fp.get("feasible") or cost is None else (float(cost) - bound) / bound
    else:
        value = derive(summary)[metric]
    if math.isnan(value):
        raise ValueError(f"tune.metric={metric!r} is undefined (NaN) for this run")
    return float(value)
