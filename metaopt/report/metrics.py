"""The numbers compared per job: each job's task declares them (:attr:`metaopt.task.Task.metrics`) and
derives them from result.json (:meth:`metaopt.task.Task.derive`); every metric has one name, used as the
tidy table's column.

Conventions: for a ``continuous`` metric smaller is better and ``+inf`` is the worst outcome (an
infeasible solution, a mission that did not succeed), handled exactly by the rank tests; ``nan`` means
"not applicable" and is left out. A ``binary`` metric is 1 (success) or 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from metaopt.registry import task_class, task_for
from metaopt.task import Metric, gap, num

__all__ = ["Metric", "derive", "gap", "kind_of", "metrics_of", "num"]


def kind_of(result: Mapping[str, Any]) -> str:
    """The name of the task a job's result.json belongs to (``static``, ``mission``, a plug-in's)."""
    return task_for(result).name


def metrics_of(kind: str) -> tuple[Metric, ...]:
    """The metrics task ``kind`` declares."""
    return task_class(kind).metrics


def derive(result: Mapping[str, Any]) -> dict[str, float]:
    """Every metric of the job's task (``nan`` where not applicable)."""
    return task_for(result).derive(result)
