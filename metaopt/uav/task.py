"""The UAV mission as a task (:mod:`metaopt.task`): receding horizon control of
:class:`metaopt.problems.uav.UavOnlinePathProblem`, one solve per replan.

How a mission job runs, what it writes (:mod:`metaopt.uav.run_files`), what it draws
(:mod:`metaopt.uav.figures`) and what the report compares (:mod:`metaopt.uav.metrics`, figures and the
replans table in :mod:`metaopt.uav.report`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from metaopt.core import Budget, Optimizer
from metaopt.problems.uav.options import PlanningModel, PlanOptions
from metaopt.registry import register_task
from metaopt.task import Output, Task, num
from metaopt.uav import metrics as mission_metrics

if TYPE_CHECKING:
    import pandas as pd

    from metaopt.problems.uav import PlanRecord, UavOnlinePathProblem
    from metaopt.run_files import Run

log = logging.getLogger("metaopt")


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


@register_task("mission")
class MissionTask(Task):
    """Fly ``mission`` with the optimizer replanning every control period; ``seed`` drives the optimizer
    (one stream per replan), ``scenario_seed`` the enemies. With :meth:`use_reference`, the convex
    reference runs beside every replan and its lower bound goes into plans.csv."""

    title = "Missions"
    metrics = mission_metrics.MISSION_METRICS
    categories = {"outcome": mission_metrics.OUTCOMES}
    main_metric = "time_to_success_s"
    # How the planner plans (its model, plan options, waypoints and replan period) is compared as arms on
    # the same missions; the mission itself (scenario, time limit) is the problem.
    arm_parameters = (*(f.name for f in dataclasses.fields(PlanningModel)),
                      *(f.name for f in dataclasses.fields(PlanOptions)), "n_points", "control_period_s")

    def __init__(self, mission: UavOnlinePathProblem) -> None:
        self.mission = mission
        self.reference = False

    def probe(self) -> Any:
        return self.mission.instance(*self.mission.initial_state())

    def use_reference(self) -> None:
        from metaopt.uav.convex import Convex

        # The bound is certified for some planning models only: the reference's own check says which.
        Convex.check_model(self.probe())
        self.reference = True

    def run(self, optimizer: Optimizer, budget: Budget, seed: int, scenario_seed: int, out_dir: Path,
            meta: Mapping[str, Any]) -> dict[str, Any]:
        from metaopt.uav import run_files

        t0 = time.perf_counter()
        log.info("%s on %s, seed=%d, scenario_seed=%d -> %s", meta.get("optimizer"), meta.get("problem"),
                 seed, scenario_seed, out_dir)
        reference = None
        if self.reference:
            from metaopt.problems.uav.convex import lower_bound_reference

            reference = lower_bound_reference()
        result = self.mission.run(optimizer, budget, seed=seed, scenario_seed=scenario_seed,
                                  on_plan=_log_plan, reference=reference)
        from metaopt.problems.uav.numerics import numeric_settings

        # what the mission's arithmetic was compiled and dispatched for (docs/reproducibility.md)
        summary = run_files.write_mission(out_dir, result, self.mission.scenario,
                                          {**meta, "mission_wall_s": time.perf_counter() - t0,
                                           "numerics": numeric_settings(probe=False)})
        log.info("%s: %s at t=%.1f s after %d replans, %d evaluations, min clearance %s m, max turn %.1f deg",
                 meta.get("optimizer"), result.outcome, result.terminal_time_s, result.replans,
                 result.evaluations, summary["min_threat_clearance_m"], result.max_turn_deg)
        return summary

    def draw(self, out_dir: Path, output: Output) -> list[Path]:
        from metaopt.uav.figures import draw_mission

        return draw_mission(self.read_run(out_dir), output.plans_shown, output.animation)

    # --- its results ---------------------------------------------------------------------------------

    @classmethod
    def matches(cls, result: Mapping[str, Any]) -> bool:
        # runs written before result.json named its task: a mission's has an outcome
        return result.get("task") == cls.name or ("task" not in result and "outcome" in result)

    @classmethod
    def derive(cls, result: Mapping[str, Any]) -> dict[str, float]:
        return mission_metrics.derive(result)

    @classmethod
    def describe(cls, result: Mapping[str, Any]) -> str:
        return f"{result.get('outcome')} at t={num(result.get('terminal_time_s')):.1f} s"

    @classmethod
    def first_solve(cls, result: Mapping[str, Any]) -> Mapping[str, Any]:
        fp = result.get("first_plan")
        return fp if isinstance(fp, dict) else {}

    @classmethod
    def read_run(cls, run_dir: Path, result: dict[str, Any] | None = None) -> Run:
        from metaopt import run_files
        from metaopt.uav.run_files import read_mission

        return read_mission(run_files.read_run(run_dir, result))

    @classmethod
    def save(cls, out_dir: Path, result: Any, problem: Any, meta: Mapping[str, Any]) -> dict[str, Any] | None:
        from metaopt.problems.uav import MissionResult, UavOnlinePathProblem
        from metaopt.uav import run_files

        if not (isinstance(result, MissionResult) and isinstance(problem, UavOnlinePathProblem)):
            return None
        return run_files.write_mission(out_dir, result, problem.scenario, meta)

    @classmethod
    def convergence_bound(cls, run: Any) -> float:
        """The convex lower bound of the first replan (plans.csv's ``lower_bound``), ``nan`` if none."""
        plans = getattr(run, "plans", None)
        if plans is None or "lower_bound" not in plans or plans.empty:
            return math.nan
        first = plans[plans["t"] == plans["t"].min()]["lower_bound"].to_numpy(float)
        fin = first[np.isfinite(first)]
        return float(fin[0]) if fin.size else math.nan

    @classmethod
    def report_tables(cls, jobs: Sequence[Any]) -> dict[str, pd.DataFrame]:
        from metaopt.uav.report import calibration_table, replan_table

        replans = replan_table(jobs)
        tables = {"replans.csv": replans}
        calibration = calibration_table(jobs, replans)
        if not calibration.empty:  # plans that estimated their hit probability (threat_model=risk)
            tables["calibration.csv"] = calibration
        return tables

    @classmethod
    def report_figures(cls, arms: Sequence[Any], context: Any) -> list[tuple[str, str | None]]:
        from metaopt.uav.report_figures import mission_figures

        return mission_figures(arms, context)

    @classmethod
    def arm_note(cls, arm: Any) -> str | None:
        from metaopt import stats

        d = [mission_metrics.derive(j.result) for j in arm.jobs]
        k = int(sum(v["success"] for v in d))
        tt = stats.quantile([v["terminal_time_s"] for v in d], 0.5)
        return f"success {k}/{len(arm.jobs)}\nmedian terminal time {tt:.1f} s"

