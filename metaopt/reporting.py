"""Files a mission run leaves behind: result.json, trajectory.csv, plans.csv, convergence.csv and the
figures (mission.png after the paper's figures 4/5, convergence.png after its figure 6).

Every file is written to a temporary name and renamed into place, and result.json is written last, so a
directory with a result.json holds a complete run.
"""

from __future__ import annotations

import csv
import json
import math
import os
import statistics
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from problems.uav import MissionResult, Scenario


def _finite(x: float) -> float | None:
    """JSON has no inf or nan: such values are written as null."""
    return float(x) if math.isfinite(x) else None


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    os.replace(tmp, path)


def _write_convergence(out_dir: Path, h: Any) -> None:
    """convergence.csv: the best objective and violation after each iteration, against evaluations."""
    _write_csv(
        out_dir / "convergence.csv", ["iteration", "evaluations", "best_objective", "best_violation"],
        zip(h.iteration.tolist(), h.evaluations.tolist(), map(repr, h.best_objective.tolist()),
            map(repr, h.best_violation.tolist()), strict=True),
    )


def _mission_title(meta: dict[str, Any], outcome: str, terminal_time_s: float) -> str:
    return (f"{meta.get('optimizer', '')}: {outcome} at t = {terminal_time_s:.1f} s "
            f"(seed {meta.get('seed')}, scenario_seed {meta.get('scenario_seed')})")


def _save_png(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)


def _save_convergence_png(out_dir: Path, meta: dict[str, Any], h: Any) -> None:
    from metaopt import plots as _plots

    curve = (h.evaluations.astype(float), h.best_objective, h.best_violation)
    fig = _plots.convergence_panels({str(meta.get("optimizer", "")): curve},
                                    title=f"plan at t = 0, seed {meta.get('seed')}")
    _save_png(fig, out_dir / "convergence.png")


def mission_summary(result: MissionResult, meta: dict[str, Any]) -> dict[str, Any]:
    """The content of result.json: ``meta`` (optimizer, seeds, config) and the mission's figures."""
    walls = [p.wall_s for p in result.plans]
    evals = [p.evaluations for p in result.plans]
    fp = result.first_plan
    fprob = result.first_problem
    first = None
    if fp is not None and fprob is not None:
        first = {
            "objective": _finite(fp.objective),
            "paper_cost": _finite(float(fprob.paper_cost(np.asarray(fp.x).reshape(1, -1))[0])),
            "feasible": bool(fp.feasible),
            "evaluations": int(fp.evaluations),
            "iterations": int(fp.iterations),
            "wall_s": float(result.plans[0].wall_s),
        }
    summary = {
        **meta,
        "outcome": result.outcome,
        "terminal_time_s": float(result.terminal_time_s),
        "replans": result.replans,
        "min_threat_clearance_m": _finite(result.min_threat_clearance_m),
        "max_turn_deg": float(result.max_turn_deg),
        "turn_violations": int(result.turn_violations),
        "flown_length_m": float(result.flown_length_m),
        "max_plan_deviation_m": float(result.max_plan_deviation_m),
        "mean_plan_deviation_m": float(result.mean_plan_deviation_m),
        "guidance_saturated_s": int(result.guidance_saturated_s),
        "fallback_plans": int(result.fallbacks),
        "robust_feasible_plans": sum(p.robust_feasible for p in result.plans),
        "planning": result.planning,
        "evaluations": int(result.evaluations),
        "evaluations_per_plan_median": float(statistics.median(evals)) if evals else 0.0,
        "plan_seconds_median": float(statistics.median(walls)) if walls else 0.0,
        "plan_seconds_max": float(max(walls)) if walls else 0.0,
        "infeasible_plans": sum(not p.feasible for p in result.plans),
        "deadline_hits": sum(p.stop_reason == "max_seconds" for p in result.plans),
        "first_plan": first,
    }
    return summary


def write_mission(
    out_dir: Path, result: MissionResult, scenario: Scenario, meta: dict[str, Any],
    plots: bool = True, plans_shown: int = 3,
) -> dict[str, Any]:
    """Write every output of a mission run into ``out_dir``; returns the result.json content."""
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_csv(
        out_dir / "trajectory.csv", ["t", "aircraft", "x", "y", "heading_deg", "plan_deviation_m"],
        ((f"{t:g}", name, f"{x:.6f}", f"{y:.6f}", f"{h:.6f}", "" if math.isnan(d) else f"{d:.6f}")
         for t, name, x, y, h, d in result.trajectory),
    )
    lb = any("lower_bound" in p.extra for p in result.plans)
    header = ["t", "index", "x", "y", "objective", "paper_cost", "violation", "feasible",
              "evaluations", "iterations", "wall_s", "stop_reason", "flown", "robust_feasible"] + (
                  ["lower_bound"] if lb else [])
    rows = []
    for p in result.plans:
        for i, (x, y) in enumerate(p.waypoints_m):
            row = [f"{p.t_s:g}", i, f"{x:.6f}", f"{y:.6f}", repr(p.objective), repr(p.paper_cost),
                   repr(p.violation), int(p.feasible), p.evaluations, p.iterations, f"{p.wall_s:.6f}",
                   p.stop_reason, p.flown, int(p.robust_feasible)]
            if lb:
                row.append(repr(p.extra.get("lower_bound", math.nan)))
            rows.append(row)
    _write_csv(out_dir / "plans.csv", header, rows)
    if result.first_plan is not None:
        _write_convergence(out_dir, result.first_plan.history)
    radii = {a.name: float(a.radius_m) for a in scenario.threats}
    if plots and result.plans:
        from metaopt import plots as _plots

        tracks: dict[str, list[tuple[float, float, float]]] = {}
        for t, name, x, y, *_ in result.trajectory:
            tracks.setdefault(name, []).append((t, x, y))
        fig = _plots.mission_panels(
            {k: np.array(v) for k, v in tracks.items()},
            [(p.t_s, p.waypoints_m, p.feasible) for p in result.plans],
            radii, scenario.half_width_m, _mission_title(meta, result.outcome, result.terminal_time_s),
            panels=plans_shown,
        )
        _save_png(fig, out_dir / "mission.png")
        if result.first_plan is not None:
            _save_convergence_png(out_dir, meta, result.first_plan.history)
    # The figures of metaopt.report are drawn from the files alone: they need the disks' radii too.
    summary = mission_summary(result, {**meta, "scenario": {"half_width_m": scenario.half_width_m,
                                                            "threat_radius_m": radii}})
    _atomic_write_text(out_dir / "result.json", json.dumps(summary, indent=2) + "\n")
    return summary


def write_static(
    out_dir: Path, res: Any, problem: Any, meta: dict[str, Any], plots: bool = True
) -> dict[str, Any]:
    """Outputs of one static run: result.json, convergence.csv and convergence.png."""
    out_dir.mkdir(parents=True, exist_ok=True)
    h = res.history
    _write_convergence(out_dir, h)
    if plots:
        _save_convergence_png(out_dir, meta, h)
    summary = {
        **meta,
        "objective": _finite(res.objective),
        "violation": _finite(res.violation),
        "feasible": bool(res.feasible),
        "evaluations": int(res.evaluations),
        "iterations": int(res.iterations),
        "stop_reason": res.stop_reason,
        "wall_s": float(res.wall_time_s),
        "x": [float(v) for v in res.x],
    }
    if hasattr(problem, "paper_cost"):
        summary["paper_cost"] = _finite(float(problem.paper_cost(np.asarray(res.x).reshape(1, -1))[0]))
    summary.update({k: _finite(float(v)) for k, v in res.extra.items()})
    _atomic_write_text(out_dir / "result.json", json.dumps(summary, indent=2) + "\n")
    return summary
