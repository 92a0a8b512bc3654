"""The study's page (benchmarks/run_experiments.py): the two generated blocks of docs/results.md, the
study (``run_experiments.study``) and the planning factors (``run_experiments.planning``), from the tidy
tables of their sweeps. Each section opens with how it was made (commit, machine, time, seeds, the
commands); the tables come from _study_tables and _study_claims."""

from __future__ import annotations

from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd
from _pages import ROOT
from _study_claims import claims
from _study_tables import (
    all_pairs,
    med_iqr,
    outcome_table,
    paired_tests,
    planning_tables,
    power_section,
    regret_table,
)

from metaopt import docblocks
from metaopt.machine import machine_line

PAGE = ROOT / "docs" / "results.md"
RESULTS = ROOT / "docs" / "results"
REPORT_SEEDS = (1000, 1100)
TUNING_SEEDS = "100-149"


def figure(name: str, file: str, caption: str) -> list[str]:
    """A figure of the report ``docs/results/NAME`` with its caption, nothing when the report lacks it."""
    if not (RESULTS / name / file).exists():
        return []
    return [f"![{caption}](results/{name}/{file})", "", f"*{caption}*", ""]


def header(minutes: float, commands: list[str], job_minutes: float, ceiling: bool = False,
           run: bool = True, seeds: tuple[int, int] = REPORT_SEEDS) -> list[str]:
    """How a section was made: machine (with metaopt's commit, ``+dirty`` for uncommitted changes) and
    date; the jobs' time and this invocation's; the seeds; the commands."""
    ceiling_note = " and the ceiling's search time" if ceiling else ""
    invocation = (f"This invocation of `python benchmarks/run_experiments.py` took {minutes:.1f} minutes; "
                  "jobs that an earlier, interrupted invocation had finished are resumed, not rerun, so "
                  "that figure alone can understate a run from nothing" if run else
                  f"This page was written with `--no-sweeps` from the finished sweeps ({minutes:.1f} "
                  "minutes of reporting)")
    return [f"- {machine_line(['scipy', 'pandas'])}; date: {date.today().isoformat()}",
            f"- time: the jobs of this part (each mission's wall time{ceiling_note}, summed; process "
            f"start-up not counted) add up to {job_minutes:.1f} minutes of one core; they "
            f"run two at a time through hydra/launcher=parallel, so wall times per replan include that "
            f"contention. {invocation}",
            f"- scenario seeds: as stated in each section, all within {seeds[0]}-"
            f"{seeds[1] - 1}; the planning model was tuned on {TUNING_SEEDS}; the two sets are "
            "disjoint",
            "- commands:", "", "```bash", *commands, "```", ""]


def job_minutes(frames: list[pd.DataFrame], ceiling_summary: Path | None = None) -> float:
    """One core's minutes spent by the jobs behind ``frames`` (and the ceiling's searches)."""
    seconds = sum(float(np.nansum(f["mission_wall_s"].to_numpy(float))) for f in frames)
    if ceiling_summary is not None and ceiling_summary.exists():
        seconds += float(pd.read_csv(ceiling_summary)["search_seconds"].sum())
    return seconds / 60


def study_section(head: list[str], ceiling: pd.DataFrame, t1: pd.DataFrame, bud: pd.DataFrame,
                  dl: pd.DataFrame, ceiling_summary: Path, nevergrad_s: float) -> list[str]:
    """The study's block: the ceiling, Table 1 under both models, equal evaluations, equal deadline,
    the paper's claims. ``t1``, ``bud``, ``dl``: tidy tables with a ``label`` per arm; ``nevergrad_s``:
    the seconds of one nevergrad replan at 20 000 evaluations, measured by the caller."""
    found = int(ceiling.success.sum())
    return ["## The study: how close to the best possible, and are the differences real?", "",
            *head,
            "### The clairvoyant ceiling", "",
            f"The ceiling (docs/ceiling.md) knows the enemies' future and searches UAV0's flyable "
            f"controls for the earliest success. It found one on {found} of {len(ceiling)} report seeds; a "
            "seed it did not win is \"not found\", not proven impossible. Its time to success: "
            f"{med_iqr(ceiling[ceiling.success == 1].terminal_time_s)} s (median [IQR]). Its thoroughness "
            "per seed (resolution, states explored, time): [summary](results/ceiling_summary.md). "
            f"{_ceiling_effort(ceiling_summary)}", "",
            "### WPA and IWPA at Table 1, under the default planning model and the paper's", "",
            *outcome_table(t1), "Regret against the ceiling:", "", *regret_table(t1, ceiling),
            *paired_tests(t1, [("iwpa (paper)", "wpa (paper)"),
                               ("iwpa (paper_literal)", "wpa (paper_literal)"),
                               ("iwpa (paper)", "iwpa (paper_literal)")]),
            *power_section(t1, "iwpa (paper)", "wpa (paper)"),
            "Full report: [study_table1](results/study_table1/report.md).", "",
            *figure("study_table1", "success_rate.png", "success rate per arm with its Wilson 95 % interval"),
            *figure("study_table1", "paths.png", "every mission's flown path, per arm, coloured by outcome"),
            "### Every optimizer at 20 000 evaluations per replan (default planning model)", "",
            *outcome_table(bud), "Regret against the ceiling:", "", *regret_table(bud, ceiling),
            *paired_tests(bud, all_pairs(bud)),
            f"`nevergrad` is not among the mission arms: with its default NGOpt, one replan at 20 000 "
            f"evaluations took {nevergrad_s:.1f} s on this machine (nevergrad's own work per point), so a "
            f"hundred missions of about 45 replans would take about {nevergrad_s * 45 * 100 / 3600:.0f} "
            "hours of one core; it is compared with nevergrad itself on benchmark functions in "
            "[Baselines](baselines.md). `cmaes` runs with "
            f"{_cmaes_population(bud)} points per generation on {int((bud.optimizer == 'cmaes').sum())} "
            "seeds (conf/experiment/study_cmaes.yaml; fewer seeds for time). `convex` flies only the "
            "paper's static model (docs/convex.md).", "",
            "Full report: [study_budget](results/study_budget/report.md).", "",
            *figure("study_budget", "success_rate.png", "success rate per arm with its Wilson 95 % interval"),
            "### Every optimizer with the same deadline per replan (0.02 s, default planning model)", "",
            *outcome_table(dl), "Regret against the ceiling:", "", *regret_table(dl, ceiling),
            *paired_tests(dl, all_pairs(dl)),
            "Full report: [study_deadline](results/study_deadline/report.md).", "",
            *figure("study_deadline", "success_rate.png",
                    "success rate per arm with its Wilson 95 % interval"),
            "### What the paper claimed, tested", "", *claims(t1)]


def _ceiling_effort(summary: Path) -> str:
    s = pd.read_csv(summary)
    t = s["search_seconds"].to_numpy(float)
    slow = ", ".join(map(str, s.loc[t > 60.0, "scenario_seed"]))
    at_bound = int((s["proven_earliest"] == "yes").sum())
    return (f"Search time per seed: median {np.median(t):.2f} s, max {t.max():.1f} s, "
            f"{int((t > 60.0).sum())} seed(s) above the 60 s target{f' ({slow})' if slow else ''}; "
            f"{at_bound} seeds were won at their lower bound, i.e. at the earliest time possible.")


def _cmaes_population(df: pd.DataFrame) -> str:
    col = "optimizer_params_population_size"
    values = df.loc[df.optimizer == "cmaes", col].dropna().unique() if col in df else []
    return ", ".join(f"{int(v)}" for v in values) or "its default number of"


def planning_section(head: list[str], df: pd.DataFrame, hz: pd.DataFrame) -> list[str]:
    """The planning factors' block: ``df`` the factor sweeps' tidy table, ``hz`` the horizon sweeps' with
    the default horizon's cell of ``df`` added."""
    seeds = f"{int(df.scenario_seed.min())}-{int(df.scenario_seed.max())}"
    return ["## Planning models (issue 9): which factor makes missions survive", "",
            *head,
            f"Scenario seeds {seeds} ({df.scenario_seed.nunique()} seeds per cell); IWPA at Table 1 (no "
            "evaluation cap) and DE at 20 000 evaluations per replan (as in the study's equal-budget "
            "arms); every cell flies the other settings of `problem=paper` (robust disks grow for 10 s, "
            "evasive fallback over 5 s, 8 km horizon). UAV0's heading changes by at most 30 degrees a second "
            "in every cell (turn-limit violations are flown seconds above it); the plan departure is how "
            "far the flown track strayed from the path it followed. The cell `equal_step, robust, "
            "predicted` is `problem=paper` itself.", "",
            *planning_tables(df), "### The planning horizon", "",
            "The 8000 m rows are the cell `equal_step, robust, predicted` above (the same jobs).", "",
            *planning_tables(hz),
            "Full reports: [planning](results/planning/report.md), "
            "[planning_horizon](results/planning_horizon/report.md) (without its 8000 m rows).", ""]


def write_section(part: str, body: list[str]) -> None:
    """Block ``run_experiments.PART`` of docs/results.md becomes ``body`` (trailing blank lines dropped)."""
    docblocks.replace_block(PAGE, f"run_experiments.{part}", "\n".join(body).rstrip() + "\n")
    print(f"wrote the {part} part of docs/results.md")
