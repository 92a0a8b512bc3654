"""``tune.metric=NAME``: the one number a job returns to a tuning sweeper (Optuna, Nevergrad).

Hydra's tuning sweepers minimise (or maximise) the float each job returns. With ``tune.metric`` set,
a job returns that metric of its result instead of the result dict. The names are the metrics the job's
task declares (:attr:`metaopt.task.Task.metrics`: one definition for the report and for tuning) plus:

- ``objective``: the final objective of the task's first solve (a static problem's solution, a mission's
  plan at t = 0);
- ``t0_gap``: the relative gap ``(cost - bound) / bound`` of that solve's literal cost (``paper_cost``)
  to a lower bound: ``tune.lower_bound`` if given, else the one the run computed (its reference, with
  ``reference.lower_bound=true``). An infeasible solution's gap is ``+inf``.

Continuous metrics are smaller-is-better with ``+inf`` the worst outcome (set
``hydra.sweeper.direction=minimize``); binary ones (``success``, ``feasible``) are 1 or 0 (``maximize``). A
metric the task does not declare is refused before the sweep runs; one that is undefined for a finished run
(NaN) fails that job with the reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from metaopt.core import ConfigError
from metaopt.task import Task, num

EXTRA = ("objective", "t0_gap")


def metric_names(task: type[Task] | Task) -> tuple[str, ...]:
    """The metrics a job of ``task`` can return."""
    return (*(m.name for m in task.metrics), *EXTRA)


def check_metric(metric: str | None, task: Task, *, lower_bound: float | None, reference: bool) -> None:
    """Refuse a metric the task does not have, or one this run cannot compute, in one line naming
    ``tune.metric`` and what is allowed."""
    if lower_bound is not None and not (math.isfinite(lower_bound) and lower_bound > 0):
        raise ConfigError(f"tune.lower_bound={lower_bound!r}: must be a finite number > 0 or null")
    if metric is None:
        return
    allowed = metric_names(task)
    if metric not in allowed:
        raise ConfigError(f"tune.metric={metric!r}: allowed for task {task.name!r}: {', '.join(allowed)}")
    if metric == "t0_gap":
        if not hasattr(task.probe(), "paper_cost"):
            raise ConfigError("tune.metric='t0_gap': needs a problem with a literal cost (paper_cost), such "
                              "as a UAV plan problem")
        if lower_bound is None and not reference:
            raise ConfigError("tune.metric='t0_gap': needs tune.lower_bound=NUMBER or a run that computes "
                              "a bound (reference.lower_bound=true, where the task has a reference)")


def metric_value(summary: Mapping[str, Any], metric: str, task: type[Task], lower_bound: float | None = None,
                 run_bound: float | None = None) -> float:
    """The value of ``metric`` for a finished run of ``task`` (``summary`` is its result.json content);
    raises ``ValueError`` when it is undefined (NaN). ``run_bound`` is the bound the run computed for its
    first solve, if any."""
    first = task.first_solve(summary)
    if metric == "objective":
        raw = first.get("objective")
        value = math.inf if raw is None and "objective" in first else num(raw)  # JSON null: not finite
    elif metric == "t0_gap":
        bound = lower_bound if lower_bound is not None else run_bound
        cost = first.get("paper_cost")
        if bound is None or not math.isfinite(bound) or bound <= 0:
            raise ValueError(f"tune.metric='t0_gap': no lower bound for the first solve (got {bound!r})")
        value = math.inf if not first.get("feasible") or cost is None else (float(cost) - bound) / bound
    else:
        value = task.derive(summary)[metric]
    if math.isnan(value):
        raise ValueError(f"tune.metric={metric!r} is undefined (NaN) for this run")
    return float(value)
