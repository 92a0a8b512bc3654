"""The Hydra application behind ``python -m metaopt``: config in, mission files out.

This module knows Hydra and the config layout; it knows nothing of path geometry, which lives in
:mod:`metaopt.problems.uav`, nor of file formats, which live in :mod:`metaopt.run_files` (the
figures drawn from those files: :mod:`metaopt.run_figures`). :func:`build_job` turns a config into
objects; from there on,
:func:`run_job` sees only those objects.
"""

from __future__ import annotations

import logging
import math
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

import metaopt
from metaopt import catalog
from metaopt.core import Budget, ConfigError, Optimizer
from metaopt.problems.uav import PlanRecord, UavOnlinePathProblem
from metaopt.runs import run_meta

log = logging.getLogger("metaopt")

@dataclass(frozen=True)
class Output:
    """What a run draws besides its data files (``output.*`` in the config)."""

    plots: bool = True
    plans_shown: int = 3  # map panels of mission.png
    animation: bool = False  # mission.gif


@dataclass
class Job:
    """Everything a run needs, built from a config and validated before anything is written."""

    optimizer: Optimizer
    mission: UavOnlinePathProblem | None  # a mission, or else
    problem: Any  # a single static problem
    budget: Budget
    seed: int
    scenario_seed: int
    meta: dict[str, Any]  # what result.json records of the config
    reference_lower_bound: bool = False  # run the convex reference beside a mission's optimizer
    output: Output = field(default_factory=Output)
    tune_metric: str | None = None  # the job returns this metric of its result (metaopt.tune)
    tune_lower_bound: float | None = None


def _message(e: BaseException) -> str:
    """An exception's message on one line (its first line; the type's name if it has none)."""
    lines = str(e).strip().splitlines()
    return lines[0] if lines else type(e).__name__


def build_optimizer(cfg: DictConfig) -> tuple[str, Optimizer]:
    """``(name, optimizer)`` from ``cfg.optimizer`` and ``cfg.constraint_rule``."""
    if cfg.optimizer is None:
        raise ConfigError(
            "no optimizer selected: add +optimizer=NAME, NAME one of: " + ", ".join(metaopt.available())
        )
    params = OmegaConf.to_container(cfg.optimizer, resolve=True)
    assert isinstance(params, dict)
    name = params.pop("name")
    try:
        return name, metaopt.make(name, constraint_rule=cfg.constraint_rule, **params)
    except ConfigError as e:
        msg = _message(e)
        raise ConfigError(msg if msg.startswith(("optimizer", "unknown", "constraint_rule"))
                          else "optimizer." + msg) from None


def build_problem(problem_cfg: DictConfig) -> tuple[str, UavOnlinePathProblem | None, Any]:
    """``(name, mission, static problem)`` from ``cfg.problem`` through the problem registry (one of
    the two is None). Every ``ValueError`` of the problem's constructor becomes a one-line
    :class:`ConfigError` prefixed ``problem.``."""
    params = OmegaConf.to_container(problem_cfg, resolve=True)
    assert isinstance(params, dict)
    name = params.pop("name")
    try:
        built = metaopt.make_problem(name, **params)
    except ConfigError as e:
        msg = _message(e)
        raise ConfigError(msg if msg.startswith("problem") else f"problem.{msg}") from None
    except ValueError as e:
        raise ConfigError(f"problem.{_message(e)}") from None
    if isinstance(built, UavOnlinePathProblem):
        return name, built, None
    if name in catalog.STATIC:  # compile/load the built-in kernels outside the timing
        built.evaluate(np.zeros((1, built.dim)))
    return name, None, built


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
            raise ConfigError(f"budget.{key}{_message(e)[len(name):]}") from None
    budget = Budget(evaluations, b.max_iterations, seconds)
    recorded = {"max_evaluations": evaluations, "max_iterations": b.max_iterations,
                "max_seconds": b.max_seconds, "deadline_s": deadline}
    return budget, recorded


def build_job(cfg: DictConfig) -> Job:
    """Turn a composed config into objects; raises :class:`ConfigError` with a one-line message."""
    name, optimizer = build_optimizer(cfg)
    problem_name, mission, problem = build_problem(cfg.problem)
    try:
        optimizer.check_problem(problem if mission is None else mission.instance(*mission.initial_state()))
    except ConfigError as e:
        raise ConfigError(f"+optimizer={name} problem={problem_name}: {_message(e)}") from None
    reference = bool(cfg.reference.lower_bound)
    if reference:
        if mission is None:
            raise ConfigError(f"reference.lower_bound=true: the convex reference runs beside a mission's "
                              f"replans, and problem={problem_name} is not a mission")
        try:  # the bound is certified for some planning models only: the reference's own check says which
            metaopt.make("convex").check_problem(mission.instance(*mission.initial_state()))
        except ConfigError as e:
            raise ConfigError(f"reference.lower_bound=true with problem={problem_name}: "
                              f"{_message(e)}") from None
    budget, recorded_budget = _budget(cfg)
    deadline = recorded_budget["deadline_s"]
    if cfg.seed < 0 or cfg.scenario_seed < 0:
        raise ConfigError(f"seed={cfg.seed}, scenario_seed={cfg.scenario_seed}: seeds must be >= 0")
    tune = cfg.get("tune")
    metric = tune.metric if tune is not None else None
    lower_bound = tune.lower_bound if tune is not None else None
    if metric is not None or lower_bound is not None:
        from metaopt import tune as tuning  # the report's metric definitions, loaded only when tuning

        tuning.check_metric(metric, "mission" if mission is not None else "static",
                            has_paper_cost=hasattr(problem if mission is None else mission.instance(
                                *mission.initial_state()), "paper_cost"),
                            lower_bound=lower_bound, reference=reference)
    meta = run_meta(optimizer, problem_name, int(cfg.seed), int(cfg.scenario_seed), budget, deadline,
                    reference)
    # the limits as set: the budget's max_seconds may be the deadline, recorded apart
    meta["budget"]["max_seconds"] = recorded_budget["max_seconds"]
    o = cfg.output
    if int(o.plans_shown) < 1:
        raise ConfigError(f"output.plans_shown={o.plans_shown}: must be a positive integer")
    output = Output(bool(o.plots), int(o.plans_shown), bool(o.animation))
    return Job(optimizer, mission, problem, budget, int(cfg.seed), int(cfg.scenario_seed), meta,
               reference_lower_bound=reference, output=output, tune_metric=metric,
               tune_lower_bound=lower_bound)


def _machine() -> dict[str, str]:
    return {"python": sys.version.split()[0], "platform": platform.platform(), "numpy": np.__version__,
            "metaopt": metaopt.__version__, "git_commit": _git_commit()}


def _git_commit() -> str:
    """The checkout's commit (with ``+dirty`` for uncommitted changes), or ``""`` outside a checkout."""
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=5)
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def _log_plan(rec: PlanRecord) -> None:
    lb = rec.extra.get("lower_bound")
    gap = f"  gap to bound={100 * (rec.paper_cost - lb) / lb:.3f}%" if lb and rec.feasible else ""
    # An infeasible plan has no literal cost (it is +inf): show the finite objective, labelled so.
    what, value = ("cost", rec.paper_cost) if rec.feasible else ("objective", rec.objective)
    log.info(
        "t=%5.0f s  distance=%7.0f m  %s=%10.2f  feasible=%-3s  evaluations=%8d  wall=%.3f s%s",
        rec.t_s, rec.distance_to_target_m, what, value, "yes" if rec.feasible else "no",
        rec.evaluations, rec.wall_s, gap,
    )


def run_job(job: Job, out_dir: Path) -> dict[str, Any]:
    """Fly the mission (or solve the static problem), write its files into ``out_dir``, then draw its
    figures from those files. Returns result.json's content."""
    from metaopt import run_figures, run_files

    if job.mission is None:
        log.info("%s on %s, seed=%d -> %s", job.meta["optimizer"], job.meta["problem"], job.seed, out_dir)
        rng = np.random.default_rng(np.random.SeedSequence(job.seed))
        res = job.optimizer.minimize(job.problem, job.budget, rng)
        summary = run_files.write_static(out_dir, res, job.problem, {**job.meta, "machine": _machine()})
        log.info("%s: objective %.6g, violation %.3g, %d evaluations, %d iterations, %.3f s (%s)",
                 job.meta["optimizer"], res.objective, res.violation, res.evaluations, res.iterations,
                 res.wall_time_s, res.stop_reason)
    else:
        t0 = time.perf_counter()
        log.info("%s on %s, seed=%d, scenario_seed=%d -> %s", job.meta["optimizer"], job.meta["problem"],
                 job.seed, job.scenario_seed, out_dir)
        reference = None
        if job.reference_lower_bound:
            from metaopt.problems.uav.convex import lower_bound_reference

            reference = lower_bound_reference()
        result = job.mission.run(job.optimizer, job.budget, seed=job.seed,
                                 scenario_seed=job.scenario_seed, on_plan=_log_plan, reference=reference)
        meta = {**job.meta, "mission_wall_s": time.perf_counter() - t0, "machine": _machine()}
        summary = run_files.write_mission(out_dir, result, job.mission.scenario, meta)
        log.info("%s: %s at t=%.1f s after %d replans, %d evaluations, min clearance %s m, max turn %.1f deg",
                 job.meta["optimizer"], result.outcome, result.terminal_time_s, result.replans,
                 result.evaluations, summary["min_threat_clearance_m"], result.max_turn_deg)
    if job.output.plots:
        run_figures.draw_run(out_dir, job.output.plans_shown, job.output.animation)
    return summary
