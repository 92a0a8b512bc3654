"""Run the study, report it, and write docs/results.md from the reports.

    python benchmarks/run_experiments.py [--only study,planning] [--launcher parallel] [--no-sweeps]

Parts (``--only``; the default ``study`` takes about an hour on two cores, over the 45 minutes it was
meant to: the page states the job time it took):

- ``study`` (issue 10): the clairvoyant ceiling and the sweeps ``study_table1`` (WPA and IWPA at Table 1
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
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import shutil
import subprocess
import sys
import time
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from metaopt import docblocks

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
REPORT_SEEDS = (1000, 1100)
TUNING_SEEDS = "100-149"
PARTS = {
    "study": ["study_table1", "study_budget", "study_cmaes", "study_deadline"],
    "planning": ["planning", "planning_de", "planning_horizon_de", "planning_horizon"],
}


def sh(args: list[str]) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run(args, cwd=ROOT, check=True)


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()


def sweep(name: str, launcher: str, run: bool = True) -> str:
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


def embed(path: Path) -> list[str]:
    """A report's markdown file, its headings made sub-headings of this page's section."""
    text = path.read_text().strip()
    return [("##" + ln) if ln.startswith("#") else ln for ln in text.splitlines()] + [""]


def figure(name: str, file: str, caption: str) -> list[str]:
    if not (RESULTS / name / file).exists():
        return []
    return [f"![{caption}](results/{name}/{file})", "", f"*{caption}*", ""]


# ------------------------------------------------------------------------------------------- statistics


def wilson(k: int, n: int) -> str:
    from metaopt.stats import wilson_interval

    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]" if n else "n/a"


def med_iqr(x: Any) -> str:
    v = np.asarray([a for a in x if np.isfinite(a)], dtype=float)
    if v.size == 0:
        return "n/a"
    q1, q2, q3 = np.percentile(v, [25, 50, 75])
    return f"{q2:.1f} [{q1:.1f}, {q3:.1f}]"


def mcnemar_power(n: int, p10: float, p01: float, alpha: float = 0.05, trials: int = 4000,
                  seed: int = 0) -> float:
    """Power of the exact McNemar test on ``n`` pairs whose discordant cells have probabilities ``p10``
    (only A succeeds) and ``p01`` (only B succeeds), by simulation."""
    from scipy.stats import binomtest

    rng = np.random.default_rng(seed)
    cells = rng.multinomial(n, [p10, p01, 1.0 - p10 - p01], size=trials)
    cache: dict[tuple[int, int], bool] = {}
    hits = 0
    for b, c, _ in cells:
        key = (int(b), int(c))
        if key not in cache:
            cache[key] = b + c > 0 and binomtest(int(b), int(b + c), 0.5).pvalue < alpha
        hits += cache[key]
    return hits / trials


def pairs_for_power(p_a: float, p_b: float, power: float = 0.8) -> int:
    """Pairs a McNemar test needs to tell success rates ``p_a`` from ``p_b`` with this power, failures
    being independent between the arms (so the discordant cells are ``p_a (1 - p_b)``, ``p_b (1 - p_a)``)."""
    p10, p01 = p_a * (1 - p_b), p_b * (1 - p_a)
    n = 50
    while mcnemar_power(n, p10, p01) < power and n < 5000:
        n = int(n * 1.15) + 1
    lo, hi = max(n // 1.15 - 1, 10), n
    while hi - lo > 5:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if mcnemar_power(int(mid), p10, p01) < power else (lo, mid)
    return int(hi)


def detectable_difference(n: int, base: float, power: float = 0.8) -> float:
    """Smallest success-rate drop from ``base`` that ``n`` pairs detect with this power (independent
    failures, as in :func:`pairs_for_power`)."""
    for drop in np.arange(0.01, base, 0.01):
        other = base - drop
        if mcnemar_power(n, base * (1 - other), other * (1 - base)) >= power:
            return float(drop)
    return math.nan


# -------------------------------------------------------------------------------------------- the study


def load(dirs: list[str]) -> pd.DataFrame:
    import metaopt.report

    frames = [metaopt.report.load(ROOT / d) for d in dirs]
    df = pd.concat(frames, ignore_index=True)
    return df[df.status == "ok"].copy()


def arm_label(row: pd.Series) -> str:
    budget = ""
    if isinstance(row.get("budget_deadline_s"), float) and math.isfinite(row["budget_deadline_s"]):
        budget = f", deadline {row['budget_deadline_s']:g} s"
    elif isinstance(row.get("budget_max_evaluations"), (int, float)) and row["budget_max_evaluations"] == \
            row["budget_max_evaluations"] and row["budget_max_evaluations"]:
        budget = f", {int(row['budget_max_evaluations']):,} evaluations"
    return f"{row['optimizer']} ({row['problem']}{budget})"


def regret_table(df: pd.DataFrame, ceiling: pd.DataFrame) -> list[str]:
    """Per arm: success over the seeds the ceiling wins, and time to success minus the ceiling's."""
    won = ceiling[ceiling.success == 1].set_index("scenario_seed")["terminal_time_s"]
    lines = ["| arm | missions | success [Wilson 95 %] | success on the seeds the ceiling wins | "
             "regret: time to success - ceiling (s), successful missions | seeds where the planner beat "
             "the ceiling |", "|---|---:|---|---|---|---:|"]
    for label, g in df.groupby("label", sort=False):
        k, n = int(g.success.sum()), len(g)
        on = g[g.scenario_seed.isin(won.index)]
        ok = on[on.success == 1]
        regret = ok.terminal_time_s.to_numpy() - won.loc[ok.scenario_seed].to_numpy()
        beat = int(np.sum(regret < -1e-9))
        lines.append(f"| {label} | {n} | {wilson(k, n)} | {wilson(int(on.success.sum()), len(on))} | "
                     f"{med_iqr(regret)} | {beat} |")
    return [*lines, ""]


def outcome_table(df: pd.DataFrame) -> list[str]:
    lines = ["| arm | success | shot down | timeout | shot down with every plan robust-feasible | "
             "shot down: last replans in a row with no robust-feasible plan, median [IQR] | "
             "time to success (s), median [IQR] | max heading change per second (deg) | "
             "turn-limit violations | plan departure, max (m), median [IQR] | replan wall (s), median |",
             "|---|---:|---:|---:|---:|---|---|---:|---:|---|---:|"]
    for label, g in df.groupby("label", sort=False):
        count = {o: int((g.outcome == o).sum()) for o in ("success", "shot_down", "timeout")}
        shot = g[g.outcome == "shot_down"]
        clean = int((shot.robust_feasible_plans == shot.replans).sum())
        cornered = [_trailing_infeasible(_job_dir(row)) for _, row in shot.iterrows()]
        lines.append(
            f"| {label} | {count['success']} | {count['shot_down']} | {count['timeout']} | {clean} | "
            f"{med_iqr(cornered)} | {med_iqr(g[g.success == 1].terminal_time_s)} | "
            f"{g.max_turn_deg.max():.1f} | "
            f"{int(g.turn_violations.sum())} | {med_iqr(g.max_plan_deviation_m)} | "
            f"{np.median(g.replan_seconds_median):.3f} |")
    return [*lines, "", "Plan departure: the largest distance, over the mission, between UAV0 and the path "
            "it was following, one second after the replan (each plan starts at UAV0, so it cannot exceed "
            "one second of flight, 200 m); it is large when a plan's first leg asks for more than the turn "
            "limit, as infeasible plans do, and the aircraft turns 30 degrees instead. `Last replans in a "
            "row` counts, for the missions shot down, how many replans before the hit in a row found no plan "
            "feasible under the robust threat model (plans.csv `robust_feasible`): UAV0 was then flying the "
            "least violating of the plan and the evasive manoeuvres.", ""]


def _job_dir(row: pd.Series) -> Path:
    """The job directory of a row of the tidy table."""
    sweep_dir = Path(str(row["sweep"]))
    return (sweep_dir if sweep_dir.is_absolute() else ROOT / sweep_dir) / str(row["job"])


def _trailing_infeasible(job_dir: Path) -> float:
    """Replans in a row, up to the last one, whose plan was not feasible under the robust model."""
    from metaopt import run_files

    per = run_files.read_plans(job_dir / "plans.csv").groupby("t")["robust_feasible"].first()
    ok = per.to_numpy(bool)[::-1]
    return float(np.argmax(ok)) if ok.any() else float(ok.size)


def power_section(df: pd.DataFrame, a: str, b: str) -> list[str]:
    from metaopt.stats import mcnemar_exact

    ga = df[df.label == a].set_index("scenario_seed").success
    gb = df[df.label == b].set_index("scenario_seed").success
    seeds = ga.index.intersection(gb.index)
    test = mcnemar_exact(ga.loc[seeds].to_numpy(), gb.loc[seeds].to_numpy())
    n = test.n_pairs
    p10, p01 = test.b / n, test.c / n
    lines = [f"Headline comparison, {a} against {b}, {n} paired missions: success {test.rate_a:.2f} and "
             f"{test.rate_b:.2f}, {test.b} pairs where only the first succeeded and {test.c} where only the "
             f"second did, exact McNemar p = {test.pvalue:.3g}.", ""]
    base = max(test.rate_a, test.rate_b)
    drop = detectable_difference(n, base)
    lines += [f"- With {n} pairs, a difference of {drop * 100:.0f} points below {base:.2f} is detected with "
              "power 0.8 at alpha = 0.05 (McNemar, exact; failures of the two arms taken as independent: "
              "correlated failures need fewer pairs).",
              f"- The observed discordance ({p10:.2f}, {p01:.2f}) gives this comparison a power of "
              f"{mcnemar_power(n, max(p10, p01), min(p10, p01)):.2f} against a true difference of its "
              "observed size.",
              f"- To tell 0.95 from 0.90 success with power 0.8 takes about {pairs_for_power(0.95, 0.90)} "
              f"pairs, 0.90 from 0.80 about {pairs_for_power(0.90, 0.80)}: this study's {n} pairs tell "
              "apart only differences of the size above.", ""]
    return lines


def paired_tests(df: pd.DataFrame, pairs: list[tuple[str, str]]) -> list[str]:
    """McNemar on success, Wilcoxon on time to success and on the plan at t = 0, Holm per metric."""
    from metaopt.stats import holm, mcnemar_exact, wilcoxon_paired

    rows = []
    for a, b in pairs:
        ga = df[df.label == a].set_index("scenario_seed")
        gb = df[df.label == b].set_index("scenario_seed")
        seeds = ga.index.intersection(gb.index)
        if len(seeds) == 0:
            continue
        m = mcnemar_exact(ga.success.loc[seeds].to_numpy(), gb.success.loc[seeds].to_numpy())
        ta = ga.time_to_success_s.loc[seeds].to_numpy(dtype=float)
        tb = gb.time_to_success_s.loc[seeds].to_numpy(dtype=float)
        w = wilcoxon_paired(ta, tb)
        # under different planning models the plans at t = 0 minimise different objectives
        same = set(ga.problem) == set(gb.problem)
        w0 = wilcoxon_paired(_t0(ga.loc[seeds]), _t0(gb.loc[seeds])) if same else None
        rows.append((a, b, len(seeds), m, w, w0))
    if not rows:
        return []
    t0 = [i for i, r in enumerate(rows) if r[5] is not None]
    adj0 = dict(zip(t0, holm([rows[i][5].pvalue for i in t0]), strict=True)) if t0 else {}
    adj = [holm([r[3].pvalue for r in rows]), holm([r[4].pvalue for r in rows])]
    lines = ["| A | B | pairs | success A / B | McNemar p (Holm) | b / c | time to success: Wilcoxon p "
             "(Holm), "
             "effect r | t = 0 plan objective: Wilcoxon p (Holm), effect r |",
             "|---|---|---:|---|---|---|---|---|"]
    for i, (a, b, n, m, w, w0) in enumerate(rows):
        lines.append(f"| {a} | {b} | {n} | {m.rate_a:.2f} / {m.rate_b:.2f} | {_p(m.pvalue)} "
                     f"({_p(adj[0][i])}) "
                     f"| {m.b} / {m.c} | {_p(w.pvalue)} ({_p(adj[1][i])}), {w.effect:+.2f} | "
                     + (f"{_p(w0.pvalue)} ({_p(adj0[i])}), {w0.effect:+.2f} |" if w0 is not None else
                        "n/a (different planning models) |"))
    lines += ["", "Time to success counts a shot-down or timed-out mission as worst (+inf, handled "
                  "exactly by "
              "the rank test); the t = 0 objective counts an infeasible plan as worst. Effect r: "
              "matched-pairs "
              "rank-biserial correlation of A - B (negative: A lower, i.e. better); n/a when no pair "
              "differs. b / c: pairs where only A / only B succeeded.", ""]
    return lines


def all_pairs(df: pd.DataFrame) -> list[tuple[str, str]]:
    labels = list(dict.fromkeys(df.label))
    return [(a, b) for i, a in enumerate(labels) for b in labels[i + 1:]]


def _t0(g: pd.DataFrame) -> np.ndarray:
    obj = g.first_plan_objective.to_numpy(dtype=float)
    feas = g.first_plan_feasible.astype(bool).to_numpy()
    return np.where(feas, obj, np.inf)


def _p(p: float) -> str:
    return "n/a" if not np.isfinite(p) else (f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}")


# ----------------------------------------------------------------------------------- the paper's claims


def _plan_turns(job_dir: Path) -> tuple[bool, int]:
    """Whether any plan of the mission asks for a turn above the limit (at a vertex or at its start), and
    how many plans do."""
    from metaopt import run_files

    plans = run_files.read_plans(job_dir / "plans.csv")
    bad = 0
    for _, p in plans.groupby("t"):
        xy = p[["x", "y"]].to_numpy(float)
        seg = np.diff(xy, axis=0)
        h = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
        turns = np.abs((np.diff(h) + 180.0) % 360.0 - 180.0)
        bad += bool(np.any(turns > 30.0 + 1e-9))
    return bad > 0, bad


def _convergence_at(job_dir: Path, axis: str, points: list[int]) -> list[float]:
    """The best objective (inf while infeasible) of the plan at t = 0 at each iteration / evaluation."""
    from metaopt import run_files

    c = run_files.read_table(job_dir / "convergence.csv", run_files.CONVERGENCE)
    x = c["iteration" if axis == "iteration" else "evaluations"].to_numpy(float)
    f = np.where(c["best_violation"].to_numpy(float) == 0.0, c["best_objective"].to_numpy(float), np.inf)
    out = []
    for p in points:
        k = int(np.searchsorted(x, p, side="right")) - 1
        out.append(float(f[k]) if k >= 0 else math.inf)
    return out


def claims(df: pd.DataFrame) -> list[str]:
    """The paper's claims, each under the paper's planning model and the default one."""
    from scipy.stats import wilcoxon

    from metaopt.stats import mcnemar_exact, wilcoxon_paired

    rows = []
    for problem in ("paper_literal", "paper"):
        iw = df[(df.optimizer == "iwpa") & (df.problem == problem)].set_index("scenario_seed")
        wp = df[(df.optimizer == "wpa") & (df.problem == problem)].set_index("scenario_seed")
        model = "paper's (literal)" if problem == "paper_literal" else "default"
        if iw.empty or wp.empty:
            continue
        # 1. IWPA ends at 38 s
        ok = iw[iw.success == 1].terminal_time_s.to_numpy(float)
        k, n = len(ok), len(iw)
        if k >= 2 and np.any(ok != 38.0):
            p38 = float(wilcoxon(ok - 38.0).pvalue)
        else:
            p38 = math.nan
        holds = k == n and np.isfinite(p38) and p38 >= 0.05
        rows.append(("IWPA reaches the target at t = 38 s", model,
                     "consistent" if holds else "not reproduced",
                     f"success {wilson(k, n)}; time to success of the successful missions {med_iqr(ok)} s; "
                     f"Wilcoxon signed-rank against 38 s: p = {_p(p38)}, n = {k}"))
        # 2. IWPA never enters a threat disk
        hit = int((iw.outcome == "shot_down").sum())
        rows.append(("IWPA never enters a threat disk", model, "holds" if hit == 0 else "refuted",
                     f"shot down in {wilson(hit, n)}; min clearance {med_iqr(iw.min_threat_clearance_m)} m"))
        # 3. WPA breaks the turn limit (its plans ask for turns above 30 degrees); the flight cannot
        seeds = iw.index.intersection(wp.index)
        bw = [_plan_turns(_job_dir(wp.loc[s]))[0] for s in seeds]
        bi = [_plan_turns(_job_dir(iw.loc[s]))[0] for s in seeds]
        m = mcnemar_exact(np.array(bw, float), np.array(bi, float))
        flown = int(wp.turn_violations.sum() + iw.turn_violations.sum())
        rows.append(("WPA breaks the turn limit (IWPA does not)", model,
                     "holds for the plans" if m.rate_a > m.rate_b and m.pvalue < 0.05 else
                     ("both break it" if m.rate_b > 0.5 else "not shown"),
                     f"missions with a plan turning more than 30 deg: WPA {m.rate_a:.2f}, IWPA "
                     f"{m.rate_b:.2f} "
                     f"(McNemar p = {_p(m.pvalue)}, b / c = {m.b} / {m.c}, n = {m.n_pairs}); flown: "
                     f"{flown} seconds above the limit in all {2 * len(seeds)} missions (the aircraft turns "
                     "at most 30 deg a second whatever the plan)"))
        # 4. IWPA converges faster at t = 0, by iteration and by evaluation
        for axis, points in (("iteration", [10, 50, 200]), ("evaluation", [20_000, 50_000, 100_000])):
            cells = []
            better = 0
            ci_all = np.array([_convergence_at(_job_dir(iw.loc[s]), axis, points) for s in seeds])
            cw_all = np.array([_convergence_at(_job_dir(wp.loc[s]), axis, points) for s in seeds])
            for i, p in enumerate(points):
                w = wilcoxon_paired(ci_all[:, i], cw_all[:, i])
                better += w.defined and w.pvalue < 0.05 and w.effect < 0
                cells.append(f"{p:,}: p = {_p(w.pvalue)}, r = {w.effect:+.2f}" if w.defined else f"{p:,}: "
                                                                                                 f"n/a")
            rows.append((f"IWPA converges faster at t = 0, by {axis}", model,
                         "holds" if better == len(points) else ("partly" if better else "not shown"),
                         "Wilcoxon IWPA - WPA on the best objective (infeasible = worst), n = "
                         f"{len(seeds)} runs of the t = 0 plan: " + "; ".join(cells)))
    lines = ["| claim of the paper | planning model | verdict | evidence (test, p, effect size, n) |",
             "|---|---|---|---|"]
    lines += [f"| {c} | {m} | {v} | {e} |" for c, m, v, e in rows]
    lines += ["", "Runs at t = 0: the enemies have not moved yet, so every scenario seed poses the same "
                  "first "
              "plan and the optimizer seed (equal to the scenario seed) makes the runs independent; pairing "
              "them by seed is a convention. Effect r < 0: IWPA's best objective lower (better).", ""]
    return lines


# ---------------------------------------------------------------------------------------------- planning


def planning_tables(df: pd.DataFrame) -> list[str]:
    """Success, time to success, departures and replan time per cell, then each factor's main effect."""
    keys = ["optimizer", "planning_encoding", "planning_threat_model", "planning_target_model",
            "planning_horizon_m"]
    df = df.copy()
    # sorted as numbers, null (all the way) last
    df["planning_horizon_m"] = df["planning_horizon_m"].map(
        lambda h: math.inf if h is None or h != h else float(h))
    lines = ["| optimizer | encoding | threat model | target model | horizon (m) | success [Wilson 95 %] | "
             "time to success (s), median [IQR] | plan departure max (m), median | turn-limit violations | "
             "replan wall (s), median |", "|---|---|---|---|---|---|---|---:|---:|---:|"]
    for cell, g in df.groupby(keys, sort=True):
        lines.append(f"| {' | '.join(_level(c) for c in cell)} | {wilson(int(g.success.sum()), len(g))} | "
                     f"{med_iqr(g[g.success == 1].terminal_time_s)} | "
                     f"{np.median(g.max_plan_deviation_m):.0f} | "
                     f"{int(g.turn_violations.sum())} | {np.median(g.replan_seconds_median):.3f} |")
    lines += ["", "Each factor's share: success rate per level, pooled over the other factors (same seeds "
                  "and "
              "cells for every level, so the levels are compared on equal terms):", "",
              "| optimizer | factor | level | success [Wilson 95 %] | time to success (s) "
              "|", "|---|---|---|---|---|"]
    for opt, go in df.groupby("optimizer"):
        for key in keys[1:]:
            if go[key].nunique() < 2:
                continue
            for level, g in go.groupby(key):
                lines.append(f"| {opt} | {key.removeprefix('planning_')} | {_level(level)} | "
                             f"{wilson(int(g.success.sum()), len(g))} | "
                             f"{med_iqr(g[g.success == 1].terminal_time_s)} |")
    return [*lines, ""]


def _level(value: Any) -> str:
    if isinstance(value, float):
        return "null" if math.isinf(value) else f"{value:g}"
    return str(value)


# ------------------------------------------------------------------------------------------------- main


def write_section(part: str, body: list[str]) -> None:
    block = "\n".join(body).rstrip() + "\n"
    docblocks.replace_block(ROOT / "docs" / "results.md", f"run_experiments.{part}", block)
    print(f"wrote the {part} part of docs/results.md")


def header(minutes: float, commands: list[str], job_minutes: float, ceiling: bool = False,
           run: bool = True) -> list[str]:
    ceiling_note = " and the ceiling's search time" if ceiling else ""
    invocation = (f"This invocation of `python benchmarks/run_experiments.py` took {minutes:.1f} minutes; "
                  "jobs that an earlier, interrupted invocation had finished are resumed, not rerun, so "
                  "that figure alone can understate a run from nothing" if run else
                  f"This page was written with `--no-sweeps` from the finished sweeps ({minutes:.1f} "
                  "minutes of reporting)")
    commit = git("rev-parse", "--short", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    return [f"- commit: `{commit}`{' (with uncommitted changes)' if dirty else ''}; machine: "
            f"{platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, Python "
            f"{platform.python_version()}; date: {date.today().isoformat()}",
            f"- time: the jobs of this part (each mission's wall time{ceiling_note}, summed; process "
            f"start-up not counted) add up to {job_minutes:.1f} minutes of one core; they "
            f"run two at a time through hydra/launcher=parallel, so wall times per replan include that "
            f"contention. {invocation}",
            f"- scenario seeds: as stated in each section, all within {REPORT_SEEDS[0]}-"
            f"{REPORT_SEEDS[1] - 1}; the planning model was tuned on {TUNING_SEEDS}; the two sets are "
            "disjoint",
            "- commands:", "", "```bash", *commands, "```", ""]


def job_minutes(frames: list[pd.DataFrame], ceiling_summary: Path | None = None) -> float:
    """One core's minutes spent by the jobs behind ``frames`` (and the ceiling's searches)."""
    seconds = sum(float(np.nansum(f["mission_wall_s"].to_numpy(float))) for f in frames)
    if ceiling_summary is not None and ceiling_summary.exists():
        seconds += float(pd.read_csv(ceiling_summary)["search_seconds"].sum())
    return seconds / 60


def run_study(launcher: str, run: bool = True) -> None:
    started = time.perf_counter()
    commands = []
    ceiling_cmd = [sys.executable, "-m", "metaopt.ceiling", "--scenario-seeds",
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
    found = int(ceiling.success.sum())
    spent = job_minutes([t1, bud, dl], ROOT / "sweeps" / "ceiling" / "summary.csv")
    body = ["## The study: how close to the best possible, and are the differences real?", "",
            *header(minutes, commands, spent, ceiling=True, run=run),
            "### The clairvoyant ceiling", "",
            f"The ceiling (docs/ceiling.md) knows the enemies' future and searches UAV0's flyable "
            f"controls for "
            f"the earliest success. It found one on {found} of {len(ceiling)} report seeds; a seed it did "
            f"not "
            "win is \"not found\", not proven impossible. Its time to success: "
            f"{med_iqr(ceiling[ceiling.success == 1].terminal_time_s)} s (median [IQR]). Its thoroughness "
            f"per "
            "seed (resolution, states explored, time): [summary](results/ceiling_summary.md). "
            f"{_ceiling_effort(ROOT / 'sweeps' / 'ceiling' / 'summary.csv')}", "",
            "### WPA and IWPA at Table 1, under the default planning model and the paper's", "",
            *outcome_table(t1), "Regret against the ceiling:", "", *regret_table(t1, ceiling),
            *paired_tests(t1, [("iwpa (paper)", "wpa (paper)"), ("iwpa (paper_literal)", "wpa "
                                                                                         "(paper_literal)"),
                               ("iwpa (paper)", "iwpa (paper_literal)")]),
            *power_section(t1, "iwpa (paper)", "wpa (paper)"),
            "Full report: [study_table1](results/study_table1/report.md).", "",
            *figure("study_table1", "success_rate.png", "success rate per arm with its Wilson 95 % interval"),
            *figure("study_table1", "paths.png", "every mission's flown path, per arm, coloured by outcome"),
            "### Every optimizer at 20 000 evaluations per replan (default planning model)", "",
            *outcome_table(bud), "Regret against the ceiling:", "", *regret_table(bud, ceiling),
            *paired_tests(bud, all_pairs(bud)),
            f"`nevergrad` is not among the mission arms: with its default NGOpt, one replan at 20 000 "
            f"evaluations "
            f"took {nevergrad_s:.1f} s on this machine (nevergrad's own work per point), so a hundred "
            f"missions of about 45 replans would take about {nevergrad_s * 45 * 100 / 3600:.0f} hours of one "
            "core; it is compared with nevergrad itself on benchmark functions in "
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
            *figure("study_deadline", "success_rate.png", "success rate per arm with its Wilson 95 % "
                                                          "interval"),
            "### What the paper claimed, tested", "", *claims(t1)]
    shutil.copy(ROOT / "sweeps" / "ceiling" / "summary.md", RESULTS / "ceiling_summary.md")
    write_section("study", body)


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


def _nevergrad_replan_seconds() -> float:
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem

    import metaopt

    mission = UavOnlinePathProblem(Scenario.paper())
    problem = mission.instance(*mission.initial_state())
    t0 = time.perf_counter()
    metaopt.make("nevergrad").minimize(problem, metaopt.Budget(max_evaluations=20_000), 0)
    return time.perf_counter() - t0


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
    seeds = f"{int(df.scenario_seed.min())}-{int(df.scenario_seed.max())}"
    body = ["## Planning models (issue 9): which factor makes missions survive", "",
            *header(minutes, commands, job_minutes([df, hz_only]), run=run),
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
    write_section("planning", body)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="study", help="comma-separated parts: study, planning")
    ap.add_argument("--launcher", default="parallel")
    ap.add_argument("--no-sweeps", action="store_true",
                    help="report the sweeps as they are, without launching them (resume them first)")
    args = ap.parse_args()
    parts = [p for p in args.only.split(",") if p]
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        sys.exit(f"run_experiments: error: unknown part {unknown[0]!r}; allowed: {', '.join(PARTS)}")
    if "study" in parts:
        run_study(args.launcher, not args.no_sweeps)
    if "planning" in parts:
        run_planning(args.launcher, not args.no_sweeps)


if __name__ == "__main__":
    main()
