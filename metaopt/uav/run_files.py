"""The files of a mission run (the UAV plug-in's run-file schema), on the engine of
:mod:`metaopt.run_files`: a writer and a reader for each.

- ``trajectory.csv`` (:data:`TRAJECTORY`): the aircraft, one row per time step per aircraft;
- ``plans.csv`` (:data:`PLANS`): the replans, one row per waypoint of each plan;
- ``convergence.csv``: the best-so-far record of the plan at t = 0 (the generic format);
- ``result.json``: the run's settings (generic) and the mission's figures (:data:`RESULT_FIELDS`).

``result.json`` is written after the CSV files, so a directory with a ``result.json`` holds a complete
run. :class:`MissionRun` is a mission read back, with the views the figures and the report use.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from metaopt.run_files import (
    BOOL,
    DICT,
    INT,
    LIST,
    NUMBER,
    STR,
    Column,
    CsvFormat,
    Run,
    RunFileError,
    check_fields,
    finite,
    read_table,
    write_convergence,
    write_f6,
    write_full,
    write_g,
    write_result,
    write_table,
)

if TYPE_CHECKING:
    import pandas as pd

    from metaopt.problems.uav import MissionResult, PlanRecord, Scenario

TRAJECTORY = CsvFormat("trajectory.csv", (
    Column("t", float, "time (s) since the start of the mission", write=write_g),
    Column("aircraft", str, "aircraft name (UAV0 first, then the target, then the threats)"),
    Column("x", float, "east position (m)", write=write_f6),
    Column("y", float, "north position (m)", write=write_f6),
    Column("heading_deg", float, "track angle flown into this instant, counter-clockwise from +x (deg)",
           write=write_f6),
    Column("plan_deviation_m", float, "UAV0's distance from the path it was following (m); empty for the "
           "other aircraft", required=False, write=write_f6),
))

PLANS = CsvFormat("plans.csv", (
    Column("t", float, "time of the replan (s)", write=write_g),
    Column("index", int, "waypoint number: 0 is UAV0's position, the last is the target's"),
    Column("x", float, "waypoint east position (m)", write=write_f6),
    Column("y", float, "waypoint north position (m)", write=write_f6),
    Column("objective", float, "the plan's objective (what the optimizer minimised)", write=write_full),
    Column("paper_cost", float, "the paper's literal cost of the plan (inf when infeasible)",
           write=write_full),
    Column("violation", float, "total constraint violation of the plan (0: feasible)", write=write_full),
    Column("feasible", bool, "1 when the plan satisfies every constraint, else 0",
           write=lambda v: str(int(v))),
    Column("evaluations", int, "objective evaluations spent on this plan"),
    Column("iterations", int, "optimizer iterations spent on this plan"),
    Column("wall_s", float, "wall time of this replan (s)", write=write_f6),
    Column("stop_reason", str, "why the optimizer stopped (max_evaluations, max_iterations, ...)"),
    Column("replan_s", float, "wall time of the whole replan: building the plan, the optimizer, the checks "
           "and the fallback (s)", required=False, write=write_f6),
    Column("flown", str, "what UAV0 followed until the next replan: plan, or the evasive manoeuvre that "
           "replaced it (e.g. left_60)", required=False),
    Column("robust_feasible", bool, "1 when the plan is feasible under the robust threat model too",
           required=False, write=lambda v: str(int(v))),
    Column("hit_probability", float, "the risk model's estimated probability that the plan is hit within its "
           "check horizon (empty under the other threat models)", required=False, write=write_full),
    Column("realised_hit", float, "1 when the true enemies would have hit UAV0 flying the plan as planned "
           "over its check horizon, else 0", required=False, write=write_g),
    Column("check_horizon_s", float, "the plan time the hit probability and the realised hit count: the risk "
           "horizon, or less when the target's prediction comes in range sooner (s)", required=False,
           write=write_g),
    Column("escape_passed", bool, "under the escape fallback: 1 when some escape manoeuvre stayed clear from "
           "where the plan leaves UAV0 after the control period (empty: not checked)", required=False,
           write=lambda v: str(int(v))),
))
# plans.csv continues with one column per key of the plans' PlanRecord.extra (e.g. lower_bound from the
# convex reference), in first-seen order, empty where a plan has no such value.

def write_trajectory(out_dir: Path, rows: Iterable[Sequence[Any]]) -> Path:
    """trajectory.csv from ``(t_s, aircraft, x_m, y_m, heading_deg, plan_deviation_m)`` rows (a NaN
    deviation is written as an empty cell)."""
    return write_table(out_dir, TRAJECTORY, ((*r[:5], None if math.isnan(r[5]) else r[5]) for r in rows))


def write_plans(out_dir: Path, plans: Sequence[PlanRecord]) -> Path:
    """plans.csv: one row per waypoint of every plan; every key of the plans' ``extra`` (floats) is a
    column of its own."""
    extra: list[str] = []
    for p in plans:
        extra.extend(k for k in p.extra if k not in extra)
    rows = []
    for p in plans:
        head = [p.t_s]
        tail = [p.objective, p.paper_cost, p.violation, p.feasible, p.evaluations, p.iterations, p.wall_s,
                p.stop_reason, p.replan_s, p.flown, p.robust_feasible,
                None if math.isnan(p.hit_probability) else p.hit_probability,
                None if math.isnan(p.realised_hit) else p.realised_hit,
                None if math.isnan(p.check_horizon_s) else p.check_horizon_s,
                p.escape_passed if p.escape_checked else None] + [p.extra.get(k) for k in extra]
        rows.extend([*head, i, x, y, *tail] for i, (x, y) in enumerate(p.waypoints_m))
    return write_table(out_dir, PLANS, rows, extra)


def read_trajectory(path: Path) -> pd.DataFrame:
    """trajectory.csv (see :data:`TRAJECTORY`)."""
    return read_table(path, TRAJECTORY)


def read_plans(path: Path) -> pd.DataFrame:
    """plans.csv (see :data:`PLANS`), one row per waypoint, extra columns as floats."""
    return read_table(path, PLANS)



# --- result.json ---------------------------------------------------------------------------------------

# The mission's own fields of result.json, with their types (the generic ones: metaopt.run_files).
RESULT_FIELDS: dict[str, tuple[str, bool]] = {
    "mission_wall_s": (NUMBER, False),
    "outcome": (STR, False), "terminal_time_s": (NUMBER, False), "replans": (INT, False),
    "min_threat_clearance_m": (NUMBER, True), "max_turn_deg": (NUMBER, False),
    "turn_violations": (INT, False), "flown_length_m": (NUMBER, False), "evaluations": (INT, False),
    "evaluations_per_plan_median": (NUMBER, False), "plan_seconds_median": (NUMBER, False),
    "plan_seconds_max": (NUMBER, False), "infeasible_plans": (INT, False), "deadline_hits": (INT, False),
    "first_plan": (DICT, True), "scenario": (DICT, False), "seconds_outside_airspace": (NUMBER, False),
    "viability_overrides": (INT, False), "escape_checked_plans": (INT, False),
    "escape_passed_plans": (INT, False),
}
FIRST_PLAN_FIELDS: dict[str, tuple[str, bool]] = {
    "objective": (NUMBER, True), "paper_cost": (NUMBER, True), "feasible": (BOOL, False),
    "evaluations": (INT, False), "iterations": (INT, False), "wall_s": (NUMBER, False),
    "x": (LIST, False), "lower_bound": (NUMBER, True),
}
SCENARIO_FIELDS: dict[str, tuple[str, bool]] = {
    "half_width_m": (NUMBER, False), "threat_radius_m": (DICT, False), "uav": (STR, False),
    "target": (STR, False), "uav_range_m": (NUMBER, False), "max_turn_deg": (NUMBER, False),
}


def mission_summary(result: MissionResult, scenario: Scenario, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The content of result.json for a mission: ``meta`` (optimizer, seeds, config), the mission's
    figures, and what the figures need to know of the scenario (disks, airspace, roles, limits)."""
    walls = [p.wall_s for p in result.plans]
    evals = [p.evaluations for p in result.plans]
    fp, fprob = result.first_plan, result.first_problem
    first = None
    if fp is not None and fprob is not None:
        x = np.asarray(fp.x, dtype=float).reshape(1, -1)
        first = {
            "objective": finite(fp.objective),
            "paper_cost": finite(float(fprob.paper_cost(x)[0])),
            "feasible": bool(fp.feasible),
            "evaluations": int(fp.evaluations),
            "iterations": int(fp.iterations),
            "wall_s": float(result.plans[0].wall_s),
            "x": [float(v) for v in x[0]],
        }
        if "lower_bound" in result.plans[0].extra:  # the reference ran beside the optimizer
            first["lower_bound"] = finite(float(result.plans[0].extra["lower_bound"]))
    options = getattr(fprob, "options", {}) or {}
    scen: dict[str, Any] = {
        "half_width_m": float(scenario.half_width_m),
        "threat_radius_m": {a.name: float(a.radius_m) for a in scenario.threats},
        "uav": scenario.uav.name, "target": scenario.target.name,
        "uav_range_m": float(scenario.uav.radius_m),
    }
    if "max_turn_deg" in options:
        scen["max_turn_deg"] = float(options["max_turn_deg"])
    return {
        **meta,
        "outcome": result.outcome,
        "terminal_time_s": float(result.terminal_time_s),
        "replans": result.replans,
        "min_threat_clearance_m": finite(result.min_threat_clearance_m),
        "max_turn_deg": float(result.max_turn_deg),
        "turn_violations": int(result.turn_violations),
        "flown_length_m": float(result.flown_length_m),
        "max_plan_deviation_m": float(result.max_plan_deviation_m),
        "mean_plan_deviation_m": float(result.mean_plan_deviation_m),
        "guidance_saturated_s": int(result.guidance_saturated_s),
        "fallback_plans": int(result.fallbacks),
        "robust_feasible_plans": sum(p.robust_feasible for p in result.plans),
        "seconds_outside_airspace": float(result.seconds_outside_airspace),
        "viability_overrides": int(result.viability_overrides),
        "escape_checked_plans": int(result.escape_checks),
        "escape_passed_plans": int(result.escape_passes),
        "planning": dict(result.planning),
        "evaluations": int(result.evaluations),
        "evaluations_per_plan_median": float(statistics.median(evals)) if evals else 0.0,
        "plan_seconds_median": float(statistics.median(walls)) if walls else 0.0,
        "plan_seconds_max": float(max(walls)) if walls else 0.0,
        "replan_seconds_median": float(statistics.median(p.replan_s for p in result.plans))
        if result.plans else 0.0,
        "replan_seconds_max": float(max(p.replan_s for p in result.plans)) if result.plans else 0.0,
        "infeasible_plans": sum(not p.feasible for p in result.plans),
        "deadline_hits": sum(p.stop_reason == "max_seconds" for p in result.plans),
        "first_plan": first,
        "scenario": scen,
    }


def write_mission(out_dir: Path, result: MissionResult, scenario: Scenario,
                  meta: Mapping[str, Any]) -> dict[str, Any]:
    """Every data file of a mission run into ``out_dir`` (result.json last); returns result.json's
    content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_trajectory(out_dir, result.trajectory)
    write_plans(out_dir, result.plans)
    if result.first_plan is not None:
        write_convergence(out_dir, result.first_plan.history)
    summary = mission_summary(result, scenario, meta)
    write_result(out_dir, summary)
    return summary


@dataclass(frozen=True)
class Plan:
    """One replan read back: its time (s), waypoints ``(K, 2)`` in metres, and whether it was feasible."""

    t_s: float
    waypoints_m: NDArray[np.float64]
    feasible: bool


class MissionRun(Run):
    """A mission run read back (:func:`read_mission`): :attr:`trajectory` and :attr:`plans` are its CSV
    files (``plans`` is ``None`` for a replayed path that has no plans, such as the ceiling's), and the
    views below are what the figures and the report use."""

    @property
    def trajectory(self) -> pd.DataFrame:
        return self.tables[TRAJECTORY.file_name]

    @property
    def plans(self) -> pd.DataFrame | None:
        return self.tables.get(PLANS.file_name)

    @property
    def scenario(self) -> dict[str, Any]:
        return self.result.get("scenario") or {}

    @property
    def aircraft(self) -> list[str]:
        """Aircraft names in file order (UAV0, target, threats)."""
        return list(dict.fromkeys(self.trajectory["aircraft"])) if self.trajectory is not None else []

    @property
    def uav(self) -> str:
        """UAV0's name (result.json's ``scenario.uav``; older runs: the first aircraft)."""
        return str(self.scenario.get("uav") or self.aircraft[0])

    @property
    def target(self) -> str:
        return str(self.scenario.get("target") or self.aircraft[1])

    def tracks(self) -> dict[str, NDArray[np.float64]]:
        """Every aircraft's rows ``(t_s, x_m, y_m, heading_deg)``, sorted by time, in file order."""
        if self.trajectory is None:
            return {}
        df = self.trajectory
        return {name: g.sort_values("t", kind="stable")[["t", "x", "y", "heading_deg"]].to_numpy(float)
                for name, g in df.groupby("aircraft", sort=False)}

    def plan_list(self) -> list[Plan]:
        """The replans in time order, waypoints in index order."""
        if self.plans is None:
            return []
        out = []
        for t, g in self.plans.groupby("t", sort=True):
            g = g.sort_values("index", kind="stable")
            out.append(Plan(float(t), g[["x", "y"]].to_numpy(float), bool(g["feasible"].iloc[0])))
        return out

    def replans(self) -> pd.DataFrame:
        """plans.csv reduced to one row per replan (the waypoint columns dropped)."""
        if self.plans is None:
            import pandas as pd

            return pd.DataFrame()
        df = self.plans.drop(columns=["index", "x", "y"])
        return df.groupby("t", sort=True, as_index=False).first()


def check_mission_result(path: Path, data: Mapping[str, Any]) -> None:
    """:class:`RunFileError` naming the first mission field of result.json with another type."""
    check_fields(path, data, RESULT_FIELDS)
    if isinstance(data.get("first_plan"), dict):
        check_fields(path, data["first_plan"], FIRST_PLAN_FIELDS, "first_plan.")
    if isinstance(data.get("scenario"), dict):
        check_fields(path, data["scenario"], SCENARIO_FIELDS, "scenario.")
        for k, v in (data["scenario"].get("threat_radius_m") or {}).items():
            if not (isinstance(v, int | float) and not isinstance(v, bool)):
                raise RunFileError(path, f"field 'scenario.threat_radius_m.{k}' is {v!r}; expected a number")


def read_mission(run: Run) -> MissionRun:
    """The mission's own files of a run read generically (:func:`metaopt.run_files.read_run`), checked:
    trajectory.csv (required), plans.csv where it exists."""
    path = run.path / "result.json"
    check_mission_result(path, run.result)
    tables = {}
    traj = run.path / TRAJECTORY.file_name
    if not traj.exists():
        raise RunFileError(traj, "no such file (result.json is a mission's)")
    tables[TRAJECTORY.file_name] = read_trajectory(traj)
    if (run.path / PLANS.file_name).exists():
        tables[PLANS.file_name] = read_plans(run.path / PLANS.file_name)
    return MissionRun(run.path, run.result, run.convergence, tables)
