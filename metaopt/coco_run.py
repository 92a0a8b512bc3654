"""The worker side of ``python -m metaopt.coco``: one task is one optimizer on one bbob function and
dimension, over the chosen instances, observed by COCO.

A task runs in a worker process whose working directory is the output folder, because COCO's observer
writes under ``exdata/`` of the working directory and nowhere else (cocoex 2.8 has no option for it).
Its observer's result folder is ``exdata/<label>/f<FFF>_d<DD>``: one folder per task, so that tasks of
one optimizer can run in parallel, and ``exdata/<label>`` holds the optimizer's whole experiment for
``cocopp``, which reads the data of all subfolders.

Every evaluation goes through :class:`metaopt.Evaluator` (``Optimizer.minimize``), which counts and limits
it; the observer sees exactly the evaluations the Evaluator counted (checked per run: COCO's own count
must agree).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import metaopt
from metaopt.problems.bbob import BbobFunction


@dataclass(frozen=True)
class Arm:
    """One optimizer of the experiment: its label (COCO's algorithm name), registered name and
    parameters."""

    label: str
    name: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CocoBatch:
    """One unit of work of a process: one optimizer (arm) on one bbob function and dimension, over the
    given instances, at ``budget_per_dim`` x dim evaluations each."""

    arm: Arm
    function: int
    dim: int
    instances: tuple[int, ...]
    budget_per_dim: int
    seed: int


def run_seed(seed: int, function: int, instance: int, dim: int) -> np.random.SeedSequence:
    """The random stream of one run: a child of the experiment's ``SeedSequence(seed)`` keyed by the bbob
    problem, the same for every optimizer (common random numbers) and for any subset or order of tasks."""
    return np.random.SeedSequence(seed, spawn_key=(function, instance, dim))


def result_folder(task: CocoBatch) -> str:
    """The observer's result folder of ``task``, relative to ``exdata/``."""
    return f"{task.arm.label}/f{task.function:03d}_d{task.dim:02d}"


def init_worker(out_dir: str) -> None:
    """Worker initialiser: work in the output folder (COCO writes under ./exdata)."""
    os.chdir(out_dir)
    import warnings

    import cocoex

    cocoex.log_level("warning")  # not one "Results will be output to" line per task
    warnings.simplefilter("ignore")  # nevergrad's advice on settings, printed per run otherwise


def run_task(task: CocoBatch) -> list[dict[str, Any]]:
    """Run ``task``: every instance in order, each observed, each from its own seed; one row per run."""
    import cocoex

    observer = cocoex.Observer("bbob", f"result_folder: {result_folder(task)} "
                                       f"algorithm_name: {task.arm.label}")
    opt = metaopt.make(task.arm.name, **task.arm.params)
    rows = []
    budget = metaopt.Budget(max_evaluations=task.budget_per_dim * task.dim)
    for instance in task.instances:
        problem = BbobFunction(task.function, instance, task.dim)
        problem.observe(observer)
        start = time.perf_counter()
        try:
            res = opt.minimize(problem, budget, np.random.default_rng(
                run_seed(task.seed, task.function, instance, task.dim)))
            coco_count = problem.coco_evaluations
        finally:
            problem.free()
        if coco_count != res.evaluations:
            raise RuntimeError(f"{task.arm.label} on {problem.name}: COCO counted {coco_count} evaluations, "
                               f"the Evaluator {res.evaluations}")
        rows.append({
            "optimizer": task.arm.label, "function": task.function, "instance": instance, "dim": task.dim,
            "evaluations": res.evaluations, "budget": budget.max_evaluations,
            "best": res.objective, "f_opt": problem.optimum_value,
            "gap": res.objective - problem.optimum_value, "seconds": time.perf_counter() - start,
            "restarts": res.extra.get("restarts", 0.0),
        })
    return rows
