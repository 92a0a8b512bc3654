"""The study's tables (benchmarks/run_experiments.py): per-arm outcomes, regret against the clairvoyant
ceiling, paired tests with Holm's correction, the power of the headline comparison, the planning
factors; and the cell formats every part of the study page shares. Each function returns markdown lines.
The statistics themselves are metaopt.stats'; this module reads the study's tidy tables and job
directories and lays the numbers out."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _pages import ROOT

from metaopt.stats import (
    holm,
    mcnemar_detectable_difference,
    mcnemar_exact,
    mcnemar_pairs_for_power,
    mcnemar_power,
    median_iqr,
    wilcoxon_paired,
    wilson_interval,
)

# ------------------------------------------------------------------------------------------ cell formats


def wilson(k: int, n: int) -> str:
    """``k/n = rate [low, high]`` with the Wilson 95 % interval, ``n/a`` without trials."""
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]" if n else "n/a"


def med_iqr(x: Any) -> str:
    """``median [q25, q75]`` of the finite values of ``x`` to 0.1, ``n/a`` when there are none."""
    v = np.asarray([a for a in x if np.isfinite(a)], dtype=float)
    if v.size == 0:
        return "n/a"
    q2, q1, q3 = median_iqr(v)
    return f"{q2:.1f} [{q1:.1f}, {q3:.1f}]"


def fmt_p(p: float) -> str:
    """A p-value to two significant digits, ``n/a`` when undefined."""
    return "n/a" if not np.isfinite(p) else (f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}")



# ------------------------------------------------------------------------------------------- the study


def load(dirs: list[str]) -> pd.DataFrame:
    """The ok jobs of the sweep folders ``dirs`` (relative to the repository) as one tidy table."""
    import metaopt.report

    frames = [metaopt.report.load(ROOT / d) for d in dirs]
    df = pd.concat(frames, ignore_index=True)
    return df[df.status == "ok"].copy()


def arm_label(row: pd.Series) -> str:
    """``optimizer (problem[, budget])``: the arm of a tidy row, its budget per replan when it has one."""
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
    """Per arm: outcomes, how the missions shot down ended, time to success, turns, departures, replans."""
    lines = ["| arm | success | shot down | timeout | shot down with every plan robust-feasible | "
             "shot down: last replans in a row with no robust-feasible plan, median [IQR] | "
             "time to success (s), median [IQR] | max heading change per second (deg) | "
             "turn-limit violations | plan departure, max (m), median [IQR] | replan wall (s), median |",
             "|---|---:|---:|---:|---:|---|---|---:|---:|---|---:|"]
    for label, g in df.groupby("label", sort=False):
        count = {o: int((g.outcome == o).sum()) for o in ("success", "shot_down", "timeout")}
        shot = g[g.outcome == "shot_down"]
        clean = int((shot.robust_feasible_plans == shot.replans).sum())
        cornered = [_trailing_infeasible(job_dir(row)) for _, row in shot.iterrows()]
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


def job_dir(row: pd.Series) -> Path:
    """The job directory of a row of the tidy table."""
    sweep_dir = Path(str(row["sweep"]))
    return (sweep_dir if sweep_dir.is_absolute() else ROOT / sweep_dir) / str(row["job"])


def _trailing_infeasible(directory: Path) -> float:
    """Replans in a row, up to the last one, whose plan was not feasible under the robust model."""
    from metaopt.uav import run_files as mission_files

    per = mission_files.read_plans(directory / "plans.csv").groupby("t")["robust_feasible"].first()
    ok = per.to_numpy(bool)[::-1]
    return float(np.argmax(ok)) if ok.any() else float(ok.size)


def power_section(df: pd.DataFrame, a: str, b: str) -> list[str]:
    """Arms ``a`` against ``b`` on success: the test, then what this many pairs can and cannot detect."""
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
    drop = mcnemar_detectable_difference(n, base)
    lines += [f"- With {n} pairs, a difference of {drop * 100:.0f} points below {base:.2f} is detected with "
              "power 0.8 at alpha = 0.05 (McNemar, exact; failures of the two arms taken as independent: "
              "correlated failures need fewer pairs).",
              f"- The observed discordance ({p10:.2f}, {p01:.2f}) gives this comparison a power of "
              f"{mcnemar_power(n, max(p10, p01), min(p10, p01)):.2f} against a true difference of its "
              "observed size.",
              f"- To tell 0.95 from 0.90 success with power 0.8 takes about "
              f"{mcnemar_pairs_for_power(0.95, 0.90)} pairs, 0.90 from 0.80 about "
              f"{mcnemar_pairs_for_power(0.90, 0.80)}: this study's {n} pairs tell "
              "apart only differences of the size above.", ""]
    return lines


def paired_tests(df: pd.DataFrame, pairs: list[tuple[str, str]]) -> list[str]:
    """McNemar on success, Wilcoxon on time to success and on the plan at t = 0, Holm per metric."""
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
             "(Holm), effect r | t = 0 plan objective: Wilcoxon p (Holm), effect r |",
             "|---|---|---:|---|---|---|---|---|"]
    for i, (a, b, n, m, w, w0) in enumerate(rows):
        lines.append(f"| {a} | {b} | {n} | {m.rate_a:.2f} / {m.rate_b:.2f} | {fmt_p(m.pvalue)} "
                     f"({fmt_p(adj[0][i])}) | {m.b} / {m.c} | {fmt_p(w.pvalue)} ({fmt_p(adj[1][i])}), "
                     f"{w.effect:+.2f} | "
                     + (f"{fmt_p(w0.pvalue)} ({fmt_p(adj0[i])}), {w0.effect:+.2f} |" if w0 is not None else
                        "n/a (different planning models) |"))
    lines += ["", "Time to success counts a shot-down or timed-out mission as worst (+inf, handled "
              "exactly by the rank test); the t = 0 objective counts an infeasible plan as worst. Effect r: "
              "matched-pairs rank-biserial correlation of A - B (negative: A lower, i.e. better); n/a when "
              "no pair differs. b / c: pairs where only A / only B succeeded.", ""]
    return lines


def all_pairs(df: pd.DataFrame) -> list[tuple[str, str]]:
    """Every pair of the arms' labels, in the order the arms first appear."""
    labels = list(dict.fromkeys(df.label))
    return [(a, b) for i, a in enumerate(labels) for b in labels[i + 1:]]


def _t0(g: pd.DataFrame) -> np.ndarray:
    obj = g.first_plan_objective.to_numpy(dtype=float)
    feas = g.first_plan_feasible.astype(bool).to_numpy()
    return np.where(feas, obj, np.inf)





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
              "and cells for every level, so the levels are compared on equal terms):", "",
              "| optimizer | factor | level | success [Wilson 95 %] | time to success (s) |",
              "|---|---|---|---|---|"]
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

