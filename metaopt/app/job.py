"""One job: a composed configuration turned into objects (:func:`build_job`, every check done before
anything is written), then run (:func:`run_job`): the task solves and writes its files, then draws its
figures from them. Also what a job leaves for a rerun: the digest of its config (``resume=true`` skips a
job whose ``result.json`` was made from the same config) and ``error.txt`` when it fails.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.errors import CompactHydraException
from omegaconf import DictConfig, OmegaConf

from metaopt import registry
from metaopt.app.errors import one_line, unknown_key
from metaopt.core import Budget, ConfigError, Optimizer
from metaopt.runs import run_meta
from metaopt.task import Output, Task, task_of


class JobFailed(CompactHydraException):
    """A job of a sweep failed; its one-line reason is what Hydra prints at the end of the sweep (the
    traceback is in the job's error.txt)."""


@dataclass
class Job:
    """Everything a run needs, built from a config and validated before anything is written."""

    task: Task
    optimizer: Optimizer
    budget: Budget
    seed: int
    scenario_seed: int
    meta: dict[str, Any]  # what result.json records of the config
    output: Output = field(default_factory=Output)
    tune_metric: str | None = None  # the job returns this metric of its result (metaopt.app.tune)
    tune_lower_bound: float | None = None


def build_optimizer(cfg: DictConfig) -> tuple[str, Optimizer]:
    """``(name, optimizer)`` from ``cfg.optimizer`` and ``cfg.constraint_rule``."""
    if cfg.optimizer is None:
        raise ConfigError(
            "no optimizer selected: add +optimizer=NAME, NAME one of: " + ", ".join(registry.available())
        )
    params = OmegaConf.to_container(cfg.optimizer, resolve=True)
    assert isinstance(params, dict)
    name = params.pop("name")
    allowed = [f.name for f in dataclasses.fields(registry.optimizer_class(name))
               if f.init and f.name != "constraint_rule"]
    for key in params:  # a key the schema did not have (a sweep's ++optimizer.KEY)
        if key not in allowed:
            raise ConfigError(unknown_key("optimizer", key, f"optimizer {name!r}", allowed))
    try:
        return name, registry.make(name, constraint_rule=cfg.constraint_rule, **params)
    except ConfigError as e:
        msg = one_line(e)
        raise ConfigError(msg if msg.startswith(("optimizer", "unknown", "constraint_rule"))
                          else "optimizer." + msg) from None


def build_task(problem_cfg: DictConfig) -> tuple[str, dict[str, Any], Task]:
    """``(name, parameters, task)`` from ``cfg.problem`` through the problem registry. Every
    ``ValueError`` of the problem's constructor becomes a one-line :class:`ConfigError` prefixed
    ``problem.``."""
    params = OmegaConf.to_container(problem_cfg, resolve=True)
    assert isinstance(params, dict)
    name = params.pop("name")
    allowed = registry.problem_parameters(name)
    for key in params:  # a key the schema did not have (a sweep's ++problem.KEY)
        if key not in allowed:
            raise ConfigError(unknown_key("problem", key, f"problem {name!r}", allowed))
    try:
        built = registry.make_problem(name, **params)
    except ConfigError as e:
        msg = one_line(e)
        raise ConfigError(msg if msg.startswith("problem") else f"problem.{msg}") from None
    except ValueError as e:
        raise ConfigError(f"problem.{one_line(e)}") from None
    return name, params, task_of(built)


def _budget(cfg: DictConfig) -> tuple[Budget, dict[str, Any]]:
    b = cfg.budget
    deadline = cfg.planner.deadline_s
    if deadline is not None and not (0 < deadline < math.inf):
        raise ConfigError(f"planner.deadline_s={deadline!r}: must be a positive finite number or null")
    seconds = b.max_seconds if deadline is None else min(x for x in (b.max_seconds, deadline) if x)
    evaluations, typed = b.max_evaluations, "max_evaluations"
    if b.evaluations_per_plan is not None:
        if evaluations is not None and evaluations != b.evaluations_per_plan:
            raise ConfigError(f"budget.evaluations_per_plan={b.evaluations_per_plan} and "
                              f"budget.max_evaluations={evaluations}: set only one")
        evaluations, typed = b.evaluations_per_plan, "evaluations_per_plan"
    # Each limit is checked as given, so that the message names the key that was typed.
    for key, name, value in ((typed, "max_evaluations", evaluations),
                             ("max_iterations", "max_iterations", b.max_iterations),
                             ("max_seconds", "max_seconds", b.max_seconds)):
        try:
            Budget(**{name: value})
        except ConfigError as e:
            raise ConfigError(f"budget.{key}{one_line(e)[len(name):]}") from None
    budget = Budget(evaluations, b.max_iterations, seconds)
    recorded = {"max_evaluations": evaluations, "max_iterations": b.max_iterations,
                "max_seconds": b.max_seconds, "deadline_s": deadline}
    return budget, recorded


def build_job(cfg: DictConfig, multirun: bool = False) -> Job:
    """Turn a composed config into objects; raises :class:`ConfigError` with a one-line message.
    ``multirun``: the job is one of a sweep's (``output.plots: null`` then draws nothing)."""
    name, optimizer = build_optimizer(cfg)
    problem_name, problem_params, task = build_task(cfg.problem)
    try:
        task.check(optimizer)
    except ConfigError as e:
        raise ConfigError(f"+optimizer={name} problem={problem_name}: {one_line(e)}") from None
    reference = bool(cfg.reference.lower_bound)
    if reference:
        try:
            task.use_reference()
        except ConfigError as e:
            raise ConfigError(f"reference.lower_bound=true with problem={problem_name}: "
                              f"{one_line(e).removeprefix('reference.lower_bound=true: ')}") from None
    budget, recorded_budget = _budget(cfg)
    if cfg.seed < 0 or cfg.scenario_seed < 0:
        raise ConfigError(f"seed={cfg.seed}, scenario_seed={cfg.scenario_seed}: seeds must be >= 0")
    tune = cfg.get("tune")
    metric = tune.metric if tune is not None else None
    lower_bound = tune.lower_bound if tune is not None else None
    if metric is not None or lower_bound is not None:
        from metaopt.app import tune as tuning

        tuning.check_metric(metric, task, lower_bound=lower_bound, reference=reference)
    meta = run_meta(optimizer, problem_name, int(cfg.seed), int(cfg.scenario_seed), budget,
                    recorded_budget["deadline_s"], reference, task=task.name, problem_params=problem_params)
    # the limits as set: the budget's max_seconds may be the deadline, recorded apart
    meta["budget"]["max_seconds"] = recorded_budget["max_seconds"]
    o = cfg.output
    if int(o.plans_shown) < 1:
        raise ConfigError(f"output.plans_shown={o.plans_shown}: must be a positive integer")
    # Figures cost about as much as a small job: a sweep's are drawn on demand (metaopt.app.draw).
    plots = (not multirun) if o.plots is None else bool(o.plots)
    output = Output(plots, int(o.plans_shown), bool(o.animation))
    return Job(task, optimizer, budget, int(cfg.seed), int(cfg.scenario_seed), meta, output=output,
               tune_metric=metric, tune_lower_bound=lower_bound)


def run_job(job: Job, out_dir: Path) -> dict[str, Any]:
    """Run the job's task (which writes its files into ``out_dir``), then draw its figures from those
    files. Returns result.json's content."""
    from metaopt.machine import machine

    summary = job.task.run(job.optimizer, job.budget, job.seed, job.scenario_seed, out_dir,
                           {**job.meta, "machine": machine()})
    if job.output.plots:
        from metaopt.app import figure_worker

        worker = figure_worker.take()  # a single run's second process, matplotlib already imported
        if worker is None or worker.draw(out_dir, job.output) is None:
            job.task.draw(out_dir, job.output)
    return summary


# --- what a job leaves for a rerun --------------------------------------------------------------------


def config_hash(cfg: DictConfig) -> str:
    """A digest of everything that determines a job's result (the task config minus ``resume``,
    output and tuning options)."""
    data = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(data, dict)
    for key in ("resume", "output", "tune"):
        data.pop(key, None)
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def already_done(out_dir: Path, digest: str) -> dict[str, Any] | None:
    """The result.json in ``out_dir`` if it holds a finished result of the same config, else None (a
    result.json that cannot be read is not one: the job runs again)."""
    from metaopt import run_files

    path = out_dir / run_files.RESULT
    if not path.exists():
        return None
    try:
        result = run_files.read_result(path)
    except run_files.RunFileError:
        return None
    return result if result.get("config_hash") == digest else None


def write_error(out_dir: Path, exc: BaseException) -> None:
    """Leave ``error.txt``: the error in one line, then the traceback. Clears a stale result.json.
    Raises ``OSError`` when the directory cannot be written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        (out_dir / "result.json").unlink(missing_ok=True)
    except OSError:  # not a file (a directory in the way): it is no result either, and error.txt says why
        pass
    text = f"{type(exc).__name__}: {exc}\n\n" + "".join(
        traceback.format_exception(type(exc), exc, exc.__traceback__)
    )
    (out_dir / "error.txt").write_text(text)
