"""Job directories written by hand, as the app writes them, for the report's tests: two optimizers over
three seeds (scenario_seed 0), a failed job, and helpers for other sweeps.

Per optimizer and seed: outcome, terminal time, min clearance, turn violations, first plan (objective,
feasible), evaluations per plan, and the t = 0 convergence records (evaluations, best objective, violation).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import yaml

JOBS = {
    ("wpa", 0): ("success", 100.0, 500.0, 0, 110.0, True, 400.0, [(10, 200, 1.0), (20, 150, 0), (40, 110, 0)]),
    ("wpa", 1): ("success", 120.0, 300.0, 2, 130.0, True, 500.0, [(10, 150, 0), (30, 130, 0)]),
    ("wpa", 2): ("timeout", 300.0, None, 1, 150.0, False, 600.0, [(10, 300, 2.0), (50, 150, 0.5)]),
    ("iwpa", 0): ("success", 90.0, 800.0, 0, 115.0, True, 1000.0, [(10, 140, 0), (20, 115, 0)]),
    ("iwpa", 1): ("success", 110.0, 600.0, 0, 100.5, True, 1100.0, [(10, 120, 0), (20, 105, 0), (40, 100.5, 0)]),
    ("iwpa", 2): ("shot_down", 50.0, 0.0, 3, 120.0, True, 1200.0, [(10, 130, 0), (60, 120, 0)]),
}
# A third arm for the Friedman test: terminal times 95, 130, 60 (ranks by hand in test_report).
THIRD = {
    ("de", 0): ("success", 95.0, 400.0, 0, 112.0, True, 900.0, [(10, 160, 0), (30, 112, 0)]),
    ("de", 1): ("success", 130.0, 350.0, 1, 125.0, True, 900.0, [(10, 140, 0), (30, 125, 0)]),
    ("de", 2): ("shot_down", 60.0, -5.0, 0, 118.0, True, 900.0, [(10, 150, 0), (30, 118, 0)]),
}
PHASES = {"wpa": (False, False), "iwpa": (True, True)}


def opt_params(name, step_phase=None, direction_phase=None):
    sp, dp = PHASES.get(name, (None, None))
    sp = sp if step_phase is None else step_phase
    dp = dp if direction_phase is None else direction_phase
    p = {"constraint_rule": "feasibility", "pack_size": 20}
    if sp is not None:
        p.update({"step_phase": sp, "direction_phase": dp})
    return p


def write_hydra(d: Path, name: str, seed: int, params: dict, problem="paper", iters=3, extra_cfg=None,
                scenario_seed=0):
    (d / ".hydra").mkdir(parents=True)
    ov = [f"+optimizer={name}", f"seed={seed}"] + [f"optimizer.{k}={str(v).lower()}" for k, v in params.items()
                                                   if k in ("step_phase", "direction_phase")]
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(ov))
    cfg = {"optimizer": {"name": name, **{k: v for k, v in params.items() if k != "constraint_rule"}},
           "problem": {"name": problem, "n_points": 9, "max_time_s": 300.0, **(extra_cfg or {})}, "seed": seed,
           "scenario_seed": scenario_seed, "constraint_rule": "feasibility",
           "budget": {"max_evaluations": None, "max_iterations": iters, "max_seconds": None},
           "planner": {"deadline_s": None}}
    (d / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))


def write_job(d: Path, name: str, seed: int, spec, params=None, lower_bound=None, problem="paper", iters=3,
              extra_cfg=None, scenario_seed=0):
    """One mission job directory as the app writes it (the fields the report reads)."""
    outcome, tt, clear, tv, obj, feas, epp, conv = spec
    params = params or opt_params(name)
    write_hydra(d, name, seed, params, problem, iters, extra_cfg, scenario_seed)
    result = {
        "optimizer": name, "seed": seed, "scenario_seed": scenario_seed, "problem": problem,
        "constraint_rule": "feasibility", "optimizer_params": params,
        "budget": {"max_evaluations": None, "max_iterations": iters, "max_seconds": None, "deadline_s": None},
        "mission_wall_s": 1.0, "machine": {"python": "3.x", "platform": "test", "numpy": "2"},
        "outcome": outcome, "terminal_time_s": tt, "replans": 3, "min_threat_clearance_m": clear,
        "max_turn_deg": 30.0, "turn_violations": tv, "flown_length_m": 1000.0, "evaluations": int(3 * epp),
        "evaluations_per_plan_median": epp, "plan_seconds_median": epp / 20000, "plan_seconds_max": 0.1,
        "infeasible_plans": 0 if feas else 1, "deadline_hits": 0,
        "first_plan": {"objective": obj, "paper_cost": obj if feas else None, "feasible": feas,
                       "evaluations": conv[-1][0], "iterations": len(conv) - 1, "wall_s": 0.01,
                       "x": [0.0] * 9},
        "scenario": {"half_width_m": 10000.0, "threat_radius_m": {"threat1": 3000.0}, "uav": "uav0",
                     "target": "target", "uav_range_m": 5000.0, "max_turn_deg": 30.0},
    }
    (d / "result.json").write_text(json.dumps(result, indent=2))
    write_convergence(d, conv)
    with (d / "plans.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        head = ["t", "index", "x", "y", "objective", "paper_cost", "violation", "feasible", "evaluations",
                "iterations", "wall_s", "stop_reason"] + (["lower_bound"] if lower_bound is not None else [])
        w.writerow(head)
        for t in (0, 1, 2):
            for i, (x, y) in enumerate([(-9000 + 500 * t, -9000), (0, -3000), (9000, 9000)]):
                row = [t, i, x, y, obj, obj if feas else "inf", 0.0, int(feas), 100, 3, 0.01, "max_iterations"]
                w.writerow(row + ([lower_bound] if lower_bound is not None else []))
    end = min(tt, 3.0)
    with (d / "trajectory.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "aircraft", "x", "y", "heading_deg"])
        for t in (0, 1, 2, 3):
            if t > end + 1:
                break
            w.writerow([t, "uav0", -9000 + 500 * t, -9000 + 100 * t, 45.0])
            w.writerow([t, "target", 9000 - 300 * t, 9000, 225.0])
            w.writerow([t, "threat1", 0.0, 200 * t, 90.0])
    return d


def write_convergence(d: Path, conv):
    with (d / "convergence.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["iteration", "evaluations", "best_objective", "best_violation"])
        for i, (e, o, v) in enumerate(conv):
            w.writerow([i, e, repr(float(o)), repr(float(v))])


def write_static(d: Path, name: str, seed: int, objective: float, feasible=True, optimum=0.0, conv=None,
                 problem="sphere", dim=5):
    """One static job (a benchmark function with a known optimum unless ``optimum`` is None)."""
    params = {"constraint_rule": "feasibility", "population_size": 12}
    write_hydra(d, name, seed, params, problem, iters=None,
                extra_cfg={"dim": dim, "shifted": False, "rotated": False, "instance_seed": 0})
    result = {
        "optimizer": name, "seed": seed, "scenario_seed": 0, "problem": problem, "constraint_rule": "feasibility",
        "optimizer_params": params, "budget": {"max_evaluations": 100, "max_iterations": None,
                                               "max_seconds": None, "deadline_s": None},
        "machine": {"python": "3.x"}, "objective": objective, "violation": 0.0 if feasible else 1.0,
        "feasible": feasible, "evaluations": 100, "iterations": 9, "stop_reason": "max_evaluations",
        "wall_s": 0.01, "x": [0.5] * dim,
    }
    if optimum is not None:
        result["optimum_value"] = optimum
    (d / "result.json").write_text(json.dumps(result, indent=2))
    write_convergence(d, conv or [(10, objective * 4 + 1, 0.0 if feasible else 1.0), (100, objective,
                                                                                       0.0 if feasible else 1.0)])
    return d


def write_failed(d: Path, name: str, seed: int):
    write_hydra(d, name, seed, opt_params(name))
    (d / "error.txt").write_text("Traceback (most recent call last):\n  File x\nRuntimeError: kernel exploded\n")
    return d


def write_sweep(root: Path, jobs=None, failed=True, nested="batch") -> Path:
    """The two-optimizer sweep (plus a failed iwpa job with seed 3) below ``root``."""
    n = 0
    for (name, seed), spec in (jobs or JOBS).items():
        write_job(root / nested / str(n), name, seed, spec)  # nested one level, as some launchers do
        n += 1
    if failed:
        write_failed(root / nested / str(n), "iwpa", 3)
    return root
