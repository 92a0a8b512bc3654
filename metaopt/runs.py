"""Runs made from Python, saved as the command line saves them, so that ``python -m metaopt.report``
reports them like any sweep.

>>> opt = metaopt.make("de")
>>> for seed in range(5):
...     res = opt.minimize(problem, metaopt.Budget(max_evaluations=2000), seed)
...     metaopt.save_run(f"runs/de/{seed}", res, problem, problem_name="my_function", optimizer=opt,
...                      seed=seed, budget=metaopt.Budget(max_evaluations=2000))
>>> # then: python -m metaopt.report runs

A static problem's result is written by :mod:`metaopt.run_files`; any other result by the registered
task that takes it (:meth:`metaopt.task.Task.save`: the UAV mission's ``MissionResult``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from metaopt.core import Budget, ConfigError, Optimizer, OptimizeResult


def run_meta(optimizer: Optimizer, problem_name: str, seed: int, scenario_seed: int = 0,
             budget: Budget | None = None, deadline_s: float | None = None,
             reference_lower_bound: bool = False, task: str = "static",
             problem_params: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What result.json records of a run's settings (the app and :func:`save_run` alike)."""
    b = budget or Budget()
    return {
        "optimizer": optimizer.name,
        "seed": int(seed),
        "scenario_seed": int(scenario_seed),
        "task": task,
        "problem": problem_name,
        "problem_params": dict(problem_params or {}),
        "constraint_rule": optimizer.constraint_rule,
        "reference_lower_bound": bool(reference_lower_bound),
        "optimizer_params": optimizer.params(),
        "budget": {"max_evaluations": b.max_evaluations, "max_iterations": b.max_iterations,
                   "max_seconds": b.max_seconds, "deadline_s": deadline_s},
    }


def save_run(out_dir: str | Path, result: Any, problem: Any, *, problem_name: str, optimizer: Optimizer,
             seed: int, scenario_seed: int = 0, budget: Budget | None = None,
             problem_params: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Write ``result`` into ``out_dir`` as a job directory of a sweep; returns result.json's content.

    ``result`` is an :class:`~metaopt.OptimizeResult` of ``problem`` (a static problem: result.json and
    convergence.csv), or what a registered task's own run returns with the object that ran it (the UAV
    mission's ``MissionResult`` and its ``UavOnlinePathProblem``: every mission file). ``optimizer``,
    ``seed``, ``scenario_seed``, ``budget`` and ``problem_params`` are what the run used (the report pairs
    runs by the seeds and groups them by the problem). A run of ``problem_name`` made from the command line
    and one saved here are reported alike.
    """
    from metaopt import run_files
    from metaopt.registry import task_classes

    if not isinstance(optimizer, Optimizer):
        raise ConfigError(f"optimizer={optimizer!r}: must be the metaopt.Optimizer that made the result")
    if not (isinstance(problem_name, str) and problem_name):
        raise ConfigError(f"problem_name={problem_name!r}: must be a non-empty string")
    for name, value in (("seed", seed), ("scenario_seed", scenario_seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"{name}={value!r}: must be an integer >= 0")
    meta = {**run_meta(optimizer, problem_name, seed, scenario_seed, budget, problem_params=problem_params),
            "saved_by": "metaopt.save_run"}
    out = Path(out_dir)
    if isinstance(result, OptimizeResult):
        return run_files.write_static(out, result, problem, meta)
    for name, task in task_classes().items():
        summary = task.save(out, result, problem, {**meta, "task": name})
        if summary is not None:
            return summary
    raise ConfigError(f"result: a {type(result).__name__}; expected a metaopt.OptimizeResult, or what a "
                      f"registered task runs ({', '.join(sorted(task_classes()))}) with its problem")
