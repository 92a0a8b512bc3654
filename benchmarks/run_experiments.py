"""Run the study, report it, and write docs/results.md from the reports.

    python benchmarks/run_experiments.py [--only study,planning] [--launcher parallel] [--no-sweeps]

Parts (``--only``; the page states the job time each took):

- ``risk`` (issue 17, the default): the clairvoyant ceiling on the report seeds 1000-1199 and the sweeps
  ``study_risk`` (IWPA at Table 1 under problem=paper, the risk model, on 1000-1199),
  ``study_risk_budget`` and ``study_risk_cmaes`` (every optimizer at 20 000 evaluations per replan on
  1000-1099; CMA-ES with 100 points per generation),
  ``study_risk_robust`` (IWPA at 20 000 under problem=paper_robust, the former default, on 1000-1099)
  and ``study_risk_lattice`` (the exhaustive lattice reference at 20 000 on 1000-1199); the issue's
  targets measured;
- ``study`` (issue 10, under problem=paper_robust's model as it was then; about an hour on two
  cores): the clairvoyant ceiling and the sweeps ``study_table1`` (WPA and IWPA at Table 1
  under the default planning model and the paper's), ``study_budget`` and ``study_cmaes`` (every
  optimizer at 20 000 evaluations per replan) and ``study_deadline`` (every optimizer with the same
  0.02 s deadline per replan), all on the report seeds 1000-1099; then the regret against the ceiling,
  the power of the comparisons, and the paper's claims tested;
- ``planning`` (issue 9): the planning model's factors, ``planning`` (IWPA) and ``planning_de`` (DE),
  then ``planning_horizon_de`` and ``planning_horizon``, on seeds 1000-1049 (well over an hour on two
  cores).

``--no-sweeps`` writes the pages from the sweeps as they stand, launching nothing.

Each sweep is ``python -m metaopt -m +experiment=NAME`` into ``sweeps/NAME`` with ``resume=true``, so an
interrupted run picks up where it stopped; each report is ``python -m metaopt.report`` into
``docs/results/NAME``. The page states the commands, the commit, the machine and the time it took; the
planning model was tuned on scenario seeds 100-149, and no seed of this page is among them.

This script launches and times; the page is written by _study_page.py (the blocks ``run_experiments.study``
and ``run_experiments.planning`` of docs/results.md) from the tables of _study_tables.py and the claims of
_study_claims.py; the statistics are metaopt.stats'.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time

import pandas as pd
from _pages import ROOT
from _study_page import (
    REPORT_SEEDS,
    RESULTS,
    header,
    job_minutes,
    planning_section,
    study_section,
    write_section,
)
from _study_risk import risk_section
from _study_tables import arm_label, load

PARTS = {
    "risk": ["study_risk", "study_risk_budget", "study_risk_cmaes", "study_risk_robust",
             "study_risk_lattice"],
    "study": ["study_table1", "study_budget", "study_cmaes", "study_deadline"],
    "planning": ["planning", "planning_de", "planning_horizon_de", "planning_horizon"],
}


def sh(args: list[str]) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run(args, cwd=ROOT, check=True)


def sweep(name: str, launcher: str, run: bool = True) -> str:
    """``python -m metaopt -m +experiment=NAME`` into ``sweeps/NAME``, resumed (run only if ``run``);
    returns the command."""
    args = [sys.executable, "-m", "metaopt", "-m", f"+experiment={name}", f"hydra/launcher={launcher}",
            f"hydra.sweep.dir=sweeps/{name}", "resume=true"]
    if run:
        sh(args)
    return " ".join(["python", *args[1:]])


def report(name: str, dirs: list[str], arm_by: str | None = None) -> str:
    """``python -m metaopt.report DIRS --out docs/results/NAME``; returns the command."""
    shutil.rmtree(RESULTS / name, ignore_errors=True)  # no file of an older report may linger
    args = [sys.executable, "-m", "metaopt.report", *dirs, "--out", f"docs/results/{name}"]
    if arm_by:
        args += ["--arm-by", arm_by]
    sh(args)
    return " ".join(["python", *args[1:]])


def run_study(launcher: str, run: bool = True) -> None:
    started = time.perf_counter()
    commands = []
    ceiling_cmd = [sys.executable, "-m", "metaopt.uav.ceiling", "--scenario-seeds",
                   f"{REPORT_SEEDS[0]}-{REPORT_SEEDS[1] - 1}", "--out", "sweeps/ceiling"]
    if run:
        sh(ceiling_cmd)
    commands.append(" ".join(["python", *ceiling_cmd[1:]]))
    for name in PARTS["study"]:
        commands.append(sweep(name, launcher, run))
    commands.append(report("study_table1", ["sweeps/study_table1", "sweeps/ceiling"], "optimizer,problem"))
    commands.append(report("study_budget", ["sweeps/study_budget", "sweeps/study_cmaes", "sweeps/ceiling"],
                           "optimizer"))
    commands.append(report("study_deadline", ["sweeps/study_deadline", "sweeps/ceiling"], "optimizer"))
    ceiling = load(["sweeps/ceiling"])
    t1 = load(["sweeps/study_table1"])
    bud = load(["sweeps/study_budget", "sweeps/study_cmaes"])
    dl = load(["sweeps/study_deadline"])
    for d in (t1, bud, dl):
        d["label"] = d.apply(arm_label, axis=1)
    nevergrad_s = _nevergrad_replan_seconds()
    minutes = (time.perf_counter() - started) / 60
    summary = ROOT / "sweeps" / "ceiling" / "summary.csv"
    head = header(minutes, commands, job_minutes([t1, bud, dl], summary), ceiling=True, run=run)
    body = study_section(head, ceiling, t1, bud, dl, summary, nevergrad_s)
    shutil.copy(ROOT / "sweeps" / "ceiling" / "summary.md", RESULTS / "ceiling_summary.md")
    write_section("study", body)


def _nevergrad_replan_seconds() -> float:
    """Seconds of one nevergrad (NGOpt) replan at 20 000 evaluations: the paper's plan at t = 0."""
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem

    import metaopt

    mission = UavOnlinePathProblem(Scenario.paper())
    problem = mission.instance(*mission.initial_state())
    t0 = time.perf_counter()
    metaopt.make("nevergrad").minimize(problem, metaopt.Budget(max_evaluations=20_000), 0)
    return time.perf_counter() - t0


def run_risk(launcher: str, run: bool = True) -> None:
    """Issue 17's study: the ceiling on 1000-1199, the four risk sweeps, their reports, the page block."""
    started = time.perf_counter()
    ceiling_cmd = [sys.executable, "-m", "metaopt.uav.ceiling", "--scenario-seeds", "1000-1199", "--out",
                   "sweeps/ceiling200"]
    summary = ROOT / "sweeps" / "ceiling200" / "summary.csv"
    if run and not summary.exists():  # the ceiling does not resume; a finished one is kept
        sh(ceiling_cmd)
    commands = [" ".join(["python", *ceiling_cmd[1:]])]
    for name in PARTS["risk"]:
        commands.append(sweep(name, launcher, run))
    commands.append(report("study_risk", ["sweeps/study_risk", "sweeps/ceiling200"], "optimizer,problem"))
    commands.append(report("study_risk_budget", ["sweeps/study_risk_budget", "sweeps/study_risk_cmaes",
                                                 "sweeps/study_risk_robust", "sweeps/study_risk_lattice",
                                                 "sweeps/ceiling200"], "optimizer,problem"))
    ceiling = load(["sweeps/ceiling200"])
    head = load(["sweeps/study_risk"])
    budget = load(["sweeps/study_risk_budget", "sweeps/study_risk_cmaes"])
    lattice = load(["sweeps/study_risk_lattice"])
    robust = load(["sweeps/study_risk_robust"])
    for d in (head, budget, lattice, robust):
        d["label"] = d.apply(arm_label, axis=1)
    headline = pd.concat([head, lattice], ignore_index=True)
    paired = pd.concat([budget, lattice[lattice.scenario_seed < 1100]], ignore_index=True)
    minutes = (time.perf_counter() - started) / 60
    jobs = job_minutes([head, budget, lattice, robust], summary)
    top = header(minutes, commands, jobs, ceiling=True, run=run, seeds=(1000, 1200))
    at = next(i for i, line in enumerate(top) if line.startswith("- scenario seeds")) + 1
    top.insert(at, "- not blind for the second and third rounds: the earlier rounds' lost missions on these "
                   "seeds were read to find the changes (the margin and the per-leg airspace, then the cost "
                   "for hugging the walls; docs/algorithms.md), which were then chosen and measured on "
                   "tuning seeds; the fifth round's change (the detour beyond the horizon) was found on a "
                   "tuning seed's mission and chosen on tuning seeds only")
    write_section("risk", risk_section(top, ceiling, headline, paired, robust, _bench_risk(), jobs))


def _bench_risk() -> dict[str, float]:
    """From docs/performance.md's bench_risk block: the risk kernel's speed-up over its numpy twin at
    problem=paper's sample count (``ratio``: the smallest over its rows at batch 100, where the issue
    asks for 10x) and IWPA's whole replan under problem=paper in one process (``replan_median``,
    ``replan_max``); empty when the block is not there."""
    import re

    from metaopt import docblocks

    page = ROOT / "docs" / "performance.md"
    if "bench_risk" not in docblocks.block_names(page):
        return {}
    text = docblocks.read_block(page, "bench_risk")
    out: dict[str, float] = {}
    ratios = [float(m.group(1)) for m in re.finditer(r"^\| controls \| [^|]+ \| 100 \|.*\| (\d+)x \|$",
                                                       text, re.M)]
    if ratios:
        out["ratio"] = min(ratios)
    m = re.search(r"^\| problem=paper \| \d+ \| ([\d.]+) \| ([\d.]+) \|", text, re.M)
    if m:
        out["replan_median"], out["replan_max"] = float(m.group(1)), float(m.group(2))
    return out


def run_planning(launcher: str, run: bool = True) -> None:
    started = time.perf_counter()
    commands = [sweep(name, launcher, run) for name in PARTS["planning"]]
    commands.append(report("planning", ["sweeps/planning", "sweeps/planning_de"]))
    commands.append(report("planning_horizon", ["sweeps/planning_horizon", "sweeps/planning_horizon_de"]))
    minutes = (time.perf_counter() - started) / 60
    df = load(["sweeps/planning", "sweeps/planning_de"])
    hz_only = load(["sweeps/planning_horizon", "sweeps/planning_horizon_de"])
    # the default horizon is the planning sweeps' cell with problem=paper's other settings (same jobs)
    default = df[(df.planning_encoding == "equal_step") & (df.planning_threat_model == "robust")
                 & (df.planning_target_model == "predicted")]
    hz = pd.concat([hz_only, default], ignore_index=True)
    head = header(minutes, commands, job_minutes([df, hz_only]), run=run)
    write_section("planning", planning_section(head, df, hz))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="risk", help="comma-separated parts: risk, study, planning")
    ap.add_argument("--launcher", default="parallel")
    ap.add_argument("--no-sweeps", action="store_true",
                    help="report the sweeps as they are, without launching them (resume them first)")
    args = ap.parse_args()
    parts = [p for p in args.only.split(",") if p]
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        print(f"run_experiments: error: unknown part {unknown[0]!r}; allowed: {', '.join(PARTS)}",
              file=sys.stderr)
        raise SystemExit(2)
    if "risk" in parts:
        run_risk(args.launcher, not args.no_sweeps)
    if "study" in parts:
        run_study(args.launcher, not args.no_sweeps)
    if "planning" in parts:
        run_planning(args.launcher, not args.no_sweeps)


if __name__ == "__main__":
    main()
