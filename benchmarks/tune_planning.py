"""Tune the planning model on the tuning seeds (issue 17, item 7): missions of IWPA at Table 1 and of DE (and
the study's other optimizers) at the study's equal evaluations (20 000 per replan)
under candidate planning models.

    python benchmarks/tune_planning.py [--cells NAME,...] [--optimizers iwpa,de] [--seeds 100-149]
                                       [--jobs 2] [--out sweeps/tune_planning/results.jsonl] [--table]
                                       [--write-docs [--block tune_planning]]

Every mission is one line of the results file (JSON), keyed by cell, optimizer and scenario seed: an
interrupted run picks up where it stopped, and ``--table`` prints the table from what is there without
running anything. The optimizer's seed is the scenario seed, as in the study's experiments. Only
tuning seeds belong here (100-999); the report seeds (1000 and up) are refused.

The table: success rate and its 95 % Wilson interval, median time to success (s), whole-replan wall time
(median and maximum, s, on this machine), the share of replans that flew a fallback manoeuvre, the share
of checked plans that passed the escape check, the seconds flown outside the airspace (all
missions), and the missions' mean estimated hit probability of their plans against the mean realised
hit (the true enemies replayed over each plan's horizon). ``--write-docs`` rewrites the generated
block ``--block`` (default ``tune_planning``, the first round; ``tune_planning.round2`` and ``.round3`` are
the second and third, ``.round4`` and ``.round4_screen`` the fourth's two tables, ``.round5`` and
``.round5_screen`` the fifth's) of docs/algorithms.md.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "algorithms.md"

# The planning model of problem=paper before issue 17 (robust disks grown for 10 s, predicted target,
# 8 km horizon, equal steps, evasive fallback over 5 s): the baseline.
BASELINE = {"threat_model": "robust", "robust_horizon_s": 10.0, "target_model": "predicted",
            "horizon_m": 8000.0, "encoding": "equal_step", "fallback": "evasive", "fallback_horizon_s": 5.0,
            "threat_margin_m": 0.0, "wall_clearance_m": 0.0, "wall_weight_s": 0.0}
# The key AIRSPACE sets problems.uav.controls.AIRSPACE_SCALE_LEGS for the cell's missions: 50 legs (the
# half width) is how the controls encoding weighed the airspace before the study's first round had shown
# its losses along the walls; 1 leg is today's rule.
AIRSPACE = "airspace_scale_legs"
# The risk model as the prototype had it (48 samples, 15 s, bound 0.1), in the controls encoding
# (2 s commands, 18 s of them) with the escape fallback over 8 s.
RISK = {**BASELINE, "threat_model": "risk", "encoding": "controls", "controls_step_s": 2.0,
        "fallback": "escape", "fallback_horizon_s": 8.0, "risk_samples": 48, "risk_horizon_s": 15.0,
        "risk_bound": 0.1, AIRSPACE: 50.0}
# The same over a 25 s horizon (3 s commands, 27 s of them): the candidate default, and its neighbours.
RISK25 = {**RISK, "risk_horizon_s": 25.0, "controls_step_s": 3.0}
CELLS: dict[str, dict[str, Any]] = {
    "baseline": BASELINE,
    "risk_h15": RISK,
    "risk_h25": RISK25,
    "h25_equal_step": {**RISK25, "encoding": "equal_step"},
    "h25_heading": {**RISK25, "encoding": "heading"},
    "h25_bound_0.05": {**RISK25, "risk_bound": 0.05},
    "h25_bound_0.2": {**RISK25, "risk_bound": 0.2},
    "h25_samples_24": {**RISK25, "risk_samples": 24},
    "h25_samples_96": {**RISK25, "risk_samples": 96},
    "h25_escape_12": {**RISK25, "fallback_horizon_s": 12.0},
    "h25_evasive": {**RISK25, "fallback": "evasive", "fallback_horizon_s": 5.0},
    "h25_weight_20": {**RISK25, "risk_weight_s": 20.0},
    "risk_h20": {**RISK, "risk_horizon_s": 20.0, "controls_step_s": 3.0},
    "risk_h30": {**RISK, "risk_horizon_s": 30.0, "controls_step_s": 3.0, "n_points": 10},
    "h15_margin_250": {**RISK, "threat_margin_m": 250.0},
    # problem=paper of the second round: a 100 m margin on the threats, the airspace weighed per leg
    "paper": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0},
    "h15_margin_100": {**RISK, "threat_margin_m": 100.0},
    "h15_airspace_leg": {**RISK, AIRSPACE: 1.0},
    "paper_weight_30": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "risk_weight_s": 30.0},
    "paper_fresh": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "fallback_samples": "fresh"},
    # round three: a cost for hugging the walls, where the first two rounds' losses were cornered
    "paper_wall_2000_10": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 2000.0,
                           "wall_weight_s": 10.0},
    "paper_wall_3000_10": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 3000.0,
                           "wall_weight_s": 10.0},
    "paper_wall_3000_30": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 3000.0,
                           "wall_weight_s": 30.0},
    "paper_wall_4000_60": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 4000.0,
                           "wall_weight_s": 60.0},
    "paper_escape_16": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "fallback_horizon_s": 16.0},
    # round four, screened on the tuning seeds that the study's other optimizers lost in the third round
    "paper_wall_5000_120": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 5000.0,
                            "wall_weight_s": 120.0},
    "paper_wall_bound_0.05": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 4000.0,
                              "wall_weight_s": 60.0, "risk_bound": 0.05},
    # round five: the bound beyond the commands pays for the threats in its way
    "paper_detour_1": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 4000.0,
                       "wall_weight_s": 60.0, "tail_detour_weight": 1.0},
    "paper_detour_2": {**RISK, "threat_margin_m": 100.0, AIRSPACE: 1.0, "wall_clearance_m": 4000.0,
                       "wall_weight_s": 60.0, "tail_detour_weight": 2.0},
}
# name: (registered optimizer, evaluations per replan (None: the optimizer's own end), its parameters)
OPTIMIZERS: dict[str, tuple[str, int | None, dict[str, Any]]] = {
    "iwpa": ("iwpa", None, {}),
    "de": ("de", 20_000, {}),
    # the study's other optimizers at its equal evaluations (fourth round); an entry with parameters,
    # e.g. "ga_pop50": ("ga", 20_000, {"population_size": 50}), flies a variant under its own name
    "wpa": ("wpa", 20_000, {}),
    "pso": ("pso", 20_000, {}),
    "ga": ("ga", 20_000, {}),
}


def parse_seeds(text: str) -> list[int]:
    """``100-149`` or ``100,101,105``; refuses report seeds (>= 1000)."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds.extend(range(int(lo), int(hi or lo) + 1))
    if any(s >= 1000 for s in seeds):
        raise SystemExit("tune_planning: seeds >= 1000 are the report seeds; tune on 100-999")
    return seeds


def run_one(cell: str, optimizer: str, scenario_seed: int) -> dict[str, Any]:
    """One mission of ``cell`` with ``optimizer``; the figures of the table."""
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem, controls

    import metaopt

    options = dict(CELLS[cell])
    controls.AIRSPACE_SCALE_LEGS = options.pop(AIRSPACE, 1.0)  # a worker runs cells of either rule
    mission = UavOnlinePathProblem(Scenario.paper(), **options)
    name, evals, params = OPTIMIZERS[optimizer]
    budget = metaopt.Budget(max_evaluations=evals) if evals else None
    t0 = time.perf_counter()
    r = mission.run(metaopt.make(name, **params), budget, seed=scenario_seed, scenario_seed=scenario_seed)
    replan = [p.replan_s for p in r.plans]
    return {
        "cell": cell, "optimizer": optimizer, "scenario_seed": scenario_seed, "outcome": r.outcome,
        "terminal_time_s": r.terminal_time_s, "replans": r.replans, "fallbacks": r.fallbacks,
        "escape_checks": r.escape_checks, "escape_passes": r.escape_passes,
        "seconds_outside_airspace": r.seconds_outside_airspace, "turn_violations": r.turn_violations,
        "replan_median_s": statistics.median(replan) if replan else 0.0,
        "replan_max_s": max(replan) if replan else 0.0,
        "evaluations_median": statistics.median(p.evaluations for p in r.plans) if r.plans else 0,
        "hit_probability_last": r.plans[-1].hit_probability if r.plans else math.nan,
        # calibration: the plans' mean estimate against how often the true enemies would have hit them
        "hit_probability_mean": statistics.fmean(p.hit_probability for p in r.plans) if r.plans else math.nan,
        "realised_hit_mean": statistics.fmean(p.realised_hit for p in r.plans) if r.plans else math.nan,
        "mission_wall_s": time.perf_counter() - t0,
    }


def load(path: Path) -> dict[tuple[str, str, int], dict[str, Any]]:
    out: dict[tuple[str, str, int], dict[str, Any]] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                out[(row["cell"], row["optimizer"], int(row["scenario_seed"]))] = row
    return out


def table(rows: dict[tuple[str, str, int], dict[str, Any]], cells: list[str], optimizers: list[str],
          seeds: list[int]) -> str:
    from metaopt.stats import wilson_interval

    lines = ["| cell | optimizer | missions | success | 95 % Wilson | median time to success (s) | "
             "replan median (s) | replan max (s) | fallback share | escape pass share | s outside | "
             "plans' mean hit probability: estimated / realised |",
             "|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---|"]
    for cell in cells:
        for opt in optimizers:
            got = [rows[(cell, opt, s)] for s in seeds if (cell, opt, s) in rows]
            if not got:
                continue
            ok = [r for r in got if r["outcome"] == "success"]
            lo, hi = wilson_interval(len(ok), len(got))
            med_t = statistics.median(r["terminal_time_s"] for r in ok) if ok else math.nan
            replans = sum(r["replans"] for r in got)
            checks = sum(r["escape_checks"] for r in got)
            rate = 100 * len(ok) / len(got)
            lines.append(
                f"| {cell} | {opt} | {len(got)} | {rate:.0f} % | {100 * lo:.0f}-{100 * hi:.0f} % "
                f"| {med_t:.0f} | {statistics.median(r['replan_median_s'] for r in got):.3f} "
                f"| {max(r['replan_max_s'] for r in got):.3f} "
                f"| {sum(r['fallbacks'] for r in got) / replans:.3f} "
                f"| {(sum(r['escape_passes'] for r in got) / checks) if checks else math.nan:.3f} "
                f"| {sum(r['seconds_outside_airspace'] for r in got):g} | {_calibration(got)} |")
    return "\n".join(lines)


def _calibration(got: list[dict[str, Any]]) -> str:
    """The missions' mean of their plans' estimated hit probabilities against the mean realised hit
    (``n/a`` where the plans carry no estimate: the other threat models)."""
    est = [r.get("hit_probability_mean", math.nan) for r in got]
    real = [r.get("realised_hit_mean", math.nan) for r in got]
    if not all(math.isfinite(v) for v in est + real):
        return "n/a"
    return f"{statistics.fmean(est):.3f} / {statistics.fmean(real):.3f}"


def failures(rows: dict[tuple[str, str, int], dict[str, Any]], cells: list[str], optimizers: list[str],
             seeds: list[int]) -> str:
    out = []
    for cell in cells:
        for opt in optimizers:
            got = {s: rows[(cell, opt, s)] for s in seeds if (cell, opt, s) in rows}
            bad = [f"{s} ({r['outcome']} at {r['terminal_time_s']:.0f} s)" for s, r in got.items()
                   if r["outcome"] != "success"]
            if bad:
                out.append(f"- {cell}, {opt}: " + ", ".join(bad))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default=",".join(CELLS))
    ap.add_argument("--optimizers", default="iwpa,de")
    ap.add_argument("--seeds", default="100-149")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=ROOT / "sweeps" / "tune_planning" / "results.jsonl")
    ap.add_argument("--table", action="store_true", help="print the table from the results file only")
    ap.add_argument("--write-docs", action="store_true")
    ap.add_argument("--block", default="tune_planning",
                    choices=["tune_planning", "tune_planning.round2", "tune_planning.round3",
                             "tune_planning.round4", "tune_planning.round4_screen", "tune_planning.round5",
                             "tune_planning.round5_screen"],
                    help="the generated block of docs/algorithms.md that --write-docs rewrites")
    args = ap.parse_args(argv)
    cells = args.cells.split(",")
    optimizers = args.optimizers.split(",")
    unknown = [c for c in cells if c not in CELLS] + [o for o in optimizers if o not in OPTIMIZERS]
    if unknown:
        raise SystemExit(f"tune_planning: unknown {', '.join(unknown)}; cells: {', '.join(CELLS)}; "
                         f"optimizers: {', '.join(OPTIMIZERS)}")
    seeds = parse_seeds(args.seeds)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    rows = load(args.out)
    todo = [(c, o, s) for c in cells for o in optimizers for s in seeds if (c, o, s) not in rows]
    t0 = time.perf_counter()
    if todo and not args.table:
        print(f"{len(todo)} missions to fly ({len(rows)} done) with {args.jobs} job(s)", file=sys.stderr)
        with ProcessPoolExecutor(max_workers=args.jobs) as pool, args.out.open("a") as fh:
            for row in pool.map(run_one, *zip(*todo, strict=True)):
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                rows[(row["cell"], row["optimizer"], row["scenario_seed"])] = row
                print(f"{row['cell']} {row['optimizer']} {row['scenario_seed']}: {row['outcome']} at "
                      f"{row['terminal_time_s']:.0f} s", file=sys.stderr)
    text = table(rows, cells, optimizers, seeds)
    print(text)
    print(failures(rows, cells, optimizers, seeds))
    if args.write_docs:
        # the missions' package pins numba's target on import: imported here too, so that the machine line
        # names the target the workers compiled for, not this process's host default
        import metaopt.problems.uav  # noqa: F401
        from _pages import provenance, write_blocks

        cmd = ("python benchmarks/tune_planning.py --cells " + ",".join(cells) + f" --optimizers "
               f"{','.join(optimizers)} --seeds {args.seeds} --jobs {args.jobs}")
        block = (f"Scenario seeds {args.seeds} (tuning seeds). {provenance(cmd)} Wall times are this shared "
                 f"machine's, {args.jobs} mission(s) at a time.\n\n{text}\n\nMissions lost:\n\n"
                 f"{failures(rows, cells, optimizers, seeds) or '- none'}")
        write_blocks({DOC: {args.block: block}})
    print(f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
