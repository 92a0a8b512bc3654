"""Tasks: what one job of ``python -m metaopt`` runs, and what the report knows of its results.

A task runs an optimizer under a budget and seeds, writes its run files, draws its figures and declares
its metrics. The app, sweeps, tuning and the report ask the task and know nothing else of the problem:

- :class:`StaticTask` wraps :meth:`metaopt.Optimizer.minimize` on one static problem (a benchmark
  function, a single plan): ``result.json`` and ``convergence.csv``, ``convergence.png``;
- an application registers its own tasks with :func:`metaopt.register_task` (the UAV mission, a
  receding-horizon loop of many solves, is one: :mod:`metaopt.uav.task`).

A registered problem's ``build()`` returns either a problem (the static task then wraps it) or a task.
Every ``result.json`` names its task (``"task"``), so the report finds the task's metrics, tables and
figures by name, from the files alone.

Two sides, in one class so that a new task is one file:

- the job (instance methods): :meth:`Task.probe`, :meth:`Task.check`, :meth:`Task.run`, :meth:`Task.draw`;
- the results (class methods, given result.json's content or a run read back): :meth:`Task.derive`,
  :meth:`Task.describe`, :meth:`Task.first_solve`, :meth:`Task.read_extra`, and the report's hooks
  :meth:`Task.report_tables`, :meth:`Task.report_figures`, :meth:`Task.arm_note`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from metaopt.core import Budget, ConfigError, Optimizer

if TYPE_CHECKING:
    import pandas as pd

    from metaopt.run_files import Run

log = logging.getLogger("metaopt")


@dataclass(frozen=True)
class Metric:
    """A per-job number a task declares. ``kind`` is ``continuous`` (smaller is better; ``+inf`` the worst
    outcome, ``nan`` not applicable) or ``binary`` (1 or 0). ``test``: compared between arms (Wilcoxon /
    McNemar, Friedman); ``log``: drawn on a log scale; ``finite_only``: its summary is over finite values
    (the others are counted apart)."""

    name: str
    label: str
    kind: str
    description: str
    test: bool = False
    log: bool = False
    finite_only: bool = False


@dataclass(frozen=True)
class Output:
    """What a run draws besides its data files (``output.*`` in the config): ``plots`` (the run's figures),
    ``plans_shown`` (how many stages a task with several solves shows, e.g. a mission's map panels) and
    ``animation`` (an animated figure where the task has one)."""

    plots: bool = True
    plans_shown: int = 3
    animation: bool = False


def num(x: Any) -> float:
    """A JSON scalar as a float: ``None`` (JSON's stand-in for inf/nan) and non-numbers give ``nan``."""
    if isinstance(x, bool | int | float):
        return float(x)
    return math.nan


def gap(objective: Any, reference: float) -> Any:
    """``(objective - reference) / |reference|``, the absolute difference when ``reference == 0``."""
    den = abs(reference) if reference != 0 else 1.0
    return (objective - reference) / den


def worst_unless(feasible: Any, value: float) -> float:
    """``value`` for a feasible solution (``+inf`` if it is not finite), ``+inf`` for an infeasible one,
    ``nan`` when feasibility is unknown."""
    if feasible is None:
        return math.nan
    return (value if math.isfinite(value) else math.inf) if feasible else math.inf


class Task:
    """Base of every task; the defaults are those of a single solve (see the module docstring).

    Subclasses set :attr:`metrics` and implement :meth:`probe` and :meth:`run`; ``name`` is set by
    :func:`metaopt.register_task`.
    """

    name: ClassVar[str] = ""
    #: the heading of the task's part of a report's summary
    title: ClassVar[str] = ""
    metrics: ClassVar[tuple[Metric, ...]] = ()
    #: categorical fields of result.json that the report counts per arm (``{field: known values}``)
    categories: ClassVar[dict[str, tuple[str, ...]]] = {}
    #: the task's own fields of result.json and their types (:data:`metaopt.run_files.RESULT_FIELDS`)
    result_fields: ClassVar[Mapping[str, tuple[str, bool]]] = {}
    #: the metric the report aggregates across problems (each arm's per-problem median, ranked); empty:
    #: the first tested continuous metric of :attr:`metrics`
    main_metric: ClassVar[str] = ""
    #: parameters of the task's problem that set how it is solved rather than what is measured (a
    #: mission's planning model): the report compares their values as arms, within one problem, instead
    #: of counting them into the problem's identity (every other parameter is part of it)
    arm_parameters: ClassVar[tuple[str, ...]] = ()

    # --- the job -------------------------------------------------------------------------------------

    def probe(self) -> Any:
        """A problem an optimizer will be handed (a mission's first plan): what :meth:`check` checks."""
        raise NotImplementedError

    def check(self, optimizer: Optimizer) -> None:
        """Refuse, with a one-line :class:`ConfigError`, an optimizer that cannot run this task."""
        optimizer.check_problem(self.probe())

    def use_reference(self) -> None:
        """Run the task's reference beside the optimizer (``reference.lower_bound=true``); a task without
        one refuses it."""
        raise ConfigError(f"reference.lower_bound=true: task '{self.name}' has no reference to run beside "
                          "its optimizer")

    def run(self, optimizer: Optimizer, budget: Budget, seed: int, scenario_seed: int, out_dir: Path,
            meta: Mapping[str, Any]) -> dict[str, Any]:
        """Solve, write the run's data files into ``out_dir`` (``result.json`` last, holding ``meta``) and
        return result.json's content."""
        raise NotImplementedError

    def draw(self, out_dir: Path, output: Output) -> list[Path]:
        """Draw the run's figures into ``out_dir`` from its files; returns the files written."""
        from metaopt import figures

        run = self.read_run(out_dir)
        if run.convergence is None:
            return []
        r = run.result
        title = f"{r.get('problem', '')}, seed {r.get('seed')}"
        fig = figures.convergence_figure({str(r.get("optimizer", "")): run.convergence}, title)
        return [figures.save(fig, out_dir / "convergence.png")]

    # --- its results (result.json's content, or a run read back) -------------------------------------

    @classmethod
    def matches(cls, result: Mapping[str, Any]) -> bool:
        """Whether ``result`` is one of this task's."""
        return result.get("task") == cls.name

    @classmethod
    def derive(cls, result: Mapping[str, Any]) -> dict[str, float]:
        """Every metric of :attr:`metrics` for one job (``nan`` where not applicable)."""
        raise NotImplementedError

    @classmethod
    def describe(cls, result: Mapping[str, Any]) -> str:
        """What a finished job produced, in a few words (the sweep's log)."""
        return f"objective {result.get('objective')}"

    @classmethod
    def first_solve(cls, result: Mapping[str, Any]) -> Mapping[str, Any]:
        """The record of the solve that convergence.csv follows (``objective``, ``feasible``, ``x``, and
        ``paper_cost`` / ``lower_bound`` where the problem has them): the run itself for a single solve."""
        return result

    @classmethod
    def read_run(cls, run_dir: Path, result: dict[str, Any] | None = None) -> Run:
        """A run directory of this task read back and checked (:class:`metaopt.run_files.RunFileError`
        for a file that cannot be used): result.json (read unless given), convergence.csv and the task's
        own files."""
        from metaopt import run_files

        run = run_files.read_run(run_dir, result)
        run_files.check_fields(Path(run_dir) / run_files.RESULT, run.result, cls.result_fields)
        return run

    @classmethod
    def save(cls, out_dir: Path, result: Any, problem: Any, meta: Mapping[str, Any]) -> dict[str, Any] | None:
        """Write a result made from Python (:func:`metaopt.save_run`) if it is this task's, returning
        result.json's content; None when it is not (a single solve's result is the generic case)."""
        return None

    @classmethod
    def convergence_bound(cls, run: Any) -> float:
        """A lower bound the run computed for what convergence.csv records, ``nan`` if none."""
        return num(cls.first_solve(run.result).get("lower_bound"))

    @classmethod
    def report_tables(cls, jobs: Sequence[Any]) -> dict[str, pd.DataFrame]:
        """Extra tables of the report, ``{file name: table}``, from the task's ok jobs."""
        return {}

    @classmethod
    def report_figures(cls, arms: Sequence[Any], context: Any) -> list[tuple[str, str | None]]:
        """Extra figures of one group of arms, ``[(title, png file name or None)]``; ``context`` is a
        :class:`metaopt.report.figures.FigureContext`."""
        return []

    @classmethod
    def arm_note(cls, arm: Any) -> str | None:
        """A short note on an arm for small panels (e.g. its success rate), or None."""
        return None


# --- the static task ----------------------------------------------------------------------------------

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


class StaticTask(Task):
    """One solve of one static problem: ``optimizer.minimize(problem, budget, rng)``, the generator
    seeded from ``seed`` alone (``scenario_seed`` is recorded, not used)."""

    title = "Static problems"
    metrics = STATIC_METRICS
    main_metric = "final_objective_rank"

    def __init__(self, problem: Any) -> None:
        self.problem = problem

    def probe(self) -> Any:
        return self.problem

    def run(self, optimizer: Optimizer, budget: Budget, seed: int, scenario_seed: int, out_dir: Path,
            meta: Mapping[str, Any]) -> dict[str, Any]:
        from metaopt import run_files

        log.info("%s on %s, seed=%d -> %s", meta.get("optimizer"), meta.get("problem"), seed, out_dir)
        rng = np.random.default_rng(np.random.SeedSequence(seed))
        res = optimizer.minimize(self.problem, budget, rng)
        summary = run_files.write_static(out_dir, res, self.problem, meta)
        log.info("%s: objective %.6g, violation %.3g, %d evaluations, %d iterations, %.3f s (%s)",
                 meta.get("optimizer"), res.objective, res.violation, res.evaluations, res.iterations,
                 res.wall_time_s, res.stop_reason)
        return summary

    @classmethod
    def matches(cls, result: Mapping[str, Any]) -> bool:
        return result.get("task", cls.name) == cls.name

    @classmethod
    def derive(cls, result: Mapping[str, Any]) -> dict[str, float]:
        r = result
        feas = r.get("feasible")
        obj = num(r.get("objective"))
        opt = num(r.get("optimum_value"))
        return {
            "feasible": math.nan if feas is None else float(bool(feas)),
            "final_objective_rank": worst_unless(feas, obj),
            "gap_to_optimum": (worst_unless(feas, gap(obj, opt) if math.isfinite(obj) else math.inf)
                               if math.isfinite(opt) else math.nan),
            "evaluations": num(r.get("evaluations")),
            "wall_s": num(r.get("wall_s")),
        }


def task_of(built: Any) -> Task:
    """The task of what a registered problem's ``build()`` returned: a task as it is, a static problem
    wrapped in :class:`StaticTask`."""
    return built if isinstance(built, Task) else StaticTask(built)
