"""The risk part of the study page (issue 17; benchmarks/run_experiments.py --only risk): the headline
arms on the report seeds 1000-1199, every optimizer at equal evaluations on 1000-1099, the former default
beside the new one, calibration of the hit probability, and the issue's targets measured. Each function
returns markdown lines; the statistics are metaopt.stats'."""

from __future__ import annotations

import numpy as np
import pandas as pd
from _study_page import RESULTS, figure
from _study_tables import arm_label, fmt_p, job_dir, med_iqr, paired_tests, regret_table, wilson

from metaopt.stats import mcnemar_detectable_difference, mcnemar_exact, mcnemar_pairs_for_power

HEADLINE = "iwpa (paper)"
# The study's earlier rounds, as their reports recorded every mission in git (docs/results/NAME/tidy.csv
# at each commit): what changed in problem=paper after each.
ROUNDS = {
    "first": ("1292c01", "before the 100 m margin and the per-leg airspace (docs/algorithms.md, \"Second "
                         "round\")"),
    "second": ("2e5c15b", "before the cost for hugging the walls (docs/algorithms.md, \"Third round\")"),
    "third": ("1a55f23", "before the risk and wall terms moved into the compiled kernel (the same model and "
                         "the same arithmetic, so every flight should be the same)"),
    "fourth": ("58f8061", "before the detour beyond the horizon (docs/algorithms.md, \"Fifth round\")"),
}


def _regret(g: pd.DataFrame, ceiling: pd.DataFrame) -> np.ndarray:
    won = ceiling[ceiling.success == 1].set_index("scenario_seed")["terminal_time_s"]
    ok = g[(g.success == 1) & g.scenario_seed.isin(won.index)]
    return ok.terminal_time_s.to_numpy(float) - won.loc[ok.scenario_seed].to_numpy(float)


def _share(num: pd.Series, den: pd.Series) -> str:
    d = float(den.sum())
    return f"{float(num.sum()) / d:.3f}" if d else "n/a"


def risk_outcomes(df: pd.DataFrame) -> list[str]:
    """Per arm: outcomes, time to success, the flight rules, replan seconds, the fallback's shares."""
    lines = ["| arm | missions | success [Wilson 95 %] | shot down | timeout | time to success (s), median "
             "[IQR] | s above the turn limit | s outside the airspace | replan (s): median of missions' "
             "medians / largest | plans passing the escape check | plans replaced by a manoeuvre |",
             "|---|---:|---|---:|---:|---|---:|---:|---|---:|---:|"]
    for label, g in df.groupby("label", sort=False):
        k, n = int(g.success.sum()), len(g)
        lines.append(
            f"| {label} | {n} | {wilson(k, n)} | {int((g.outcome == 'shot_down').sum())} | "
            f"{int((g.outcome == 'timeout').sum())} | {med_iqr(g[g.success == 1].terminal_time_s)} | "
            f"{int(g.turn_violations.sum())} | {float(g.seconds_outside_airspace.sum()):g} | "
            f"{np.median(g.replan_seconds_median):.3f} / {g.replan_seconds_max.max():.3f} | "
            f"{_share(g.escape_passed_plans, g.escape_checked_plans)} | "
            f"{_share(g.fallback_plans, g.replans)} |")
    return [*lines, "", "The turn limit counts flown seconds in which UAV0's heading changed by more than 30 "
            "degrees; the airspace, seconds flown outside the square (both computed from the flown track, "
            "not from the plans). The escape check passes a plan when, from where the plan leaves UAV0 "
            "after one second, some escape manoeuvre stays clear under the planning model for the fallback "
            "horizon; otherwise UAV0 flies the manoeuvre of lowest estimated hit probability.", ""]


def _cornered(row: pd.Series) -> int:
    """Replans in a row, up to the last one, whose plan's estimated hit probability was at least 0.5 and
    from which no escape manoeuvre passed (plans.csv ``hit_probability``, ``escape_passed``)."""
    from metaopt.uav import run_files as mission_files

    per = mission_files.read_plans(job_dir(row) / "plans.csv").groupby("t").first()
    bad = (per["hit_probability"].to_numpy(float) >= 0.5) & (per["escape_passed"].to_numpy(float) == 0)
    flipped = bad[::-1]
    return int(np.argmin(flipped)) if not flipped.all() else int(flipped.size)


def _wall_distance_m(row: pd.Series) -> float:
    """UAV0's distance to the nearest wall of the airspace at its last recorded second (trajectory.csv)."""
    from metaopt.problems.uav import Scenario

    from metaopt.uav import run_files as mission_files

    traj = mission_files.read_trajectory(job_dir(row) / "trajectory.csv")
    last = traj[traj.aircraft == "uav0"].iloc[-1]
    return Scenario.paper().half_width_m - max(abs(float(last.x)), abs(float(last.y)))


def losses(df: pd.DataFrame, label: str) -> list[str]:
    """The missions ``label`` lost, each with how many of its last replans found it cornered and how far
    from the nearest wall UAV0 was at the end."""
    g = df[(df.label == label) & (df.success != 1)].sort_values("scenario_seed")
    if g.empty:
        return [f"{label} lost no mission.", ""]
    items = ", ".join(f"{int(r.scenario_seed)} ({r.outcome} at {r.terminal_time_s:.0f} s, cornered for the "
                      f"last {_cornered(r)} replans, {_wall_distance_m(r):.0f} m from a wall)"
                      for _, r in g.iterrows())
    return [f"Missions {label} lost: {items}. Cornered: the plan's estimated hit probability at least 0.5 "
            "and no escape manoeuvre passing, in every replan up to the hit; the wall distance is UAV0's "
            "at its last recorded second (the airspace is 20 km wide).", ""]


def earlier_round(commit: str) -> pd.DataFrame:
    """Every mission of an earlier round (ok jobs, with a ``label``), read from the reports' tidy tables
    as committed at ``commit``; empty when git or that commit is not there."""
    import io
    import subprocess

    from _pages import ROOT

    frames = []
    for name in ("study_risk", "study_risk_budget"):
        got = subprocess.run(["git", "show", f"{commit}:docs/results/{name}/tidy.csv"], cwd=ROOT,
                             capture_output=True, text=True)
        if got.returncode == 0:
            frames.append(pd.read_csv(io.StringIO(got.stdout)))
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    df = df[(df.status == "ok") & (df.optimizer != "ceiling")].copy()
    df["label"] = df.apply(arm_label, axis=1)
    return df.drop_duplicates(["label", "scenario_seed"])


def against_round(name: str, now: pd.DataFrame) -> list[str]:
    """Per arm, this round against the earlier round ``name`` (of :data:`ROUNDS`) on the same seeds:
    successes, McNemar, time to success, identical flights."""
    commit, changed = ROUNDS[name]
    before = earlier_round(commit)
    if before.empty:
        return [f"(the {name} round's tables at commit {commit} are not in this checkout)", ""]
    lines = [f"| arm | pairs | success: {name} round / now | won only now / only then | McNemar p | time to "
             f"success (s), median: {name} round / now | the same flight |",
             "|---|---:|---|---|---|---|---:|"]
    flight = ["outcome", "terminal_time_s", "flown_length_m", "min_threat_clearance_m", "replans"]
    now = now.drop_duplicates(["label", "scenario_seed"])  # an arm may come in two of the page's tables
    for label, g in now.groupby("label", sort=False):
        b = before[before.label == label].set_index("scenario_seed")
        g = g.set_index("scenario_seed")
        seeds = g.index.intersection(b.index)
        if len(seeds) == 0:
            continue
        m = mcnemar_exact(g.success.loc[seeds].to_numpy(), b.success.loc[seeds].to_numpy())
        t_now = g.loc[seeds][g.loc[seeds].success == 1].terminal_time_s
        t_then = b.loc[seeds][b.loc[seeds].success == 1].terminal_time_s
        k_now, k_then = int(g.success.loc[seeds].sum()), int(b.success.loc[seeds].sum())
        lines.append(f"| {label} | {len(seeds)} | {k_then} / {k_now} | "
                     f"{m.b} / {m.c} | {fmt_p(m.pvalue) if m.b + m.c else 'n/a (same outcomes)'} | "
                     f"{np.median(t_then):.1f} / {np.median(t_now):.1f} | "
                     f"{int((g.loc[seeds, flight] == b.loc[seeds, flight]).all(axis=1).sum())} |")
    def cpus(df: pd.DataFrame) -> str:
        return ", ".join(dict.fromkeys(df.get("machine_cpu_model", pd.Series(dtype=str)).astype(str))) or "?"

    lines += ["", "The same flight: missions whose outcome, terminal time, flown length, closest approach to "
              "a threat and number of replans are equal in both rounds, to the last digit of the tables. "
              f"The {name} round ran on {cpus(before)}, this one on {cpus(now)}."]
    return [*lines, "", f"The {name} round is the study as run at commit {commit}, {changed}; its "
            "missions are read from that commit's reports. The earlier rounds' losses on these seeds were "
            "examined to find the changes, so this comparison is not blind: it says what the changes did "
            "on the seeds that showed the problem. `problem=paper_robust` did not change, so its row is a "
            "check that nothing else did (and, across CPUs, of docs/reproducibility.md's promise).", ""]


def calibration(name: str) -> list[str]:
    """The reliability table of report ``name`` (its calibration.csv), all arms."""
    path = RESULTS / name / "calibration.csv"
    if not path.exists():
        return [f"(no calibration.csv in docs/results/{name}: no plan carried a hit probability)", ""]
    cal = pd.read_csv(path)
    lines = ["| arm | bin of the estimate | replans | mean estimate | observed hit rate [Wilson 95 %] | "
             "Brier score |", "|---|---|---:|---:|---|---:|"]
    for r in cal.itertuples():
        brier = f"{r.brier:.4f}" if r.bin == "all" and np.isfinite(r.brier) else ""
        lines.append(f"| {r.arm} | {r.bin} | {int(r.n)} | {r.mean_predicted:.3f} | {r.observed:.3f} "
                     f"[{r.observed_ci_low:.3f}, {r.observed_ci_high:.3f}] | {brier} |")
    return [*lines, "", "Each replan's estimate is the plan's hit probability over its check horizon "
            "from the "
            "planner's own sampled futures; the outcome is whether the true enemies (their turns drawn from "
            "the scenario's stream, unknown to the planner) would have hit UAV0 flying that plan as planned "
            "over the same horizon. The plans are not flown to the end (each is replaced one second later), "
            "so this checks the model, not the mission.", ""]


def targets(head: pd.DataFrame, every: pd.DataFrame, equal: pd.DataFrame, ceiling: pd.DataFrame,
            bench: dict[str, float], job_minutes: float) -> list[str]:
    """Issue 17's targets against what this study measured: ``head`` the headline arm, ``every`` every
    mission of the study (the flight rules), ``equal`` the optimizers at equal evaluations."""
    k, n = int(head.success.sum()), len(head)
    tts = float(np.median(head[head.success == 1].terminal_time_s)) if k else float("nan")
    reg = _regret(head, ceiling)
    regret = float(np.median(reg)) if reg.size else float("nan")
    rmed = float(np.median(head.replan_seconds_median))
    rmax = float(head.replan_seconds_max.max())
    turn = int(every.turn_violations.sum())
    outside = float(every.seconds_outside_airspace.sum())
    worst = equal.groupby("label").success.mean().sort_values()
    low_label, low = worst.index[0], float(worst.iloc[0])

    def row(what: str, target: str, got: str, ok: bool) -> str:
        return f"| {what} | {target} | {got} | {'met' if ok else '**missed**'} |"

    lines = ["| target | wanted | measured | |", "|---|---|---|---|",
             row(f"{HEADLINE}: success on {n} seeds", ">= 97 %", f"{k / n:.1%}", k / n >= 0.97),
             row(f"{HEADLINE}: median time to success", "<= 41 s", f"{tts:.1f} s", tts <= 41),
             row(f"{HEADLINE}: median regret to the ceiling", "<= 2 s", f"{regret:.1f} s", regret <= 2),
             row("every arm: seconds above the turn limit", "0", f"{turn}", turn == 0),
             row("every arm: seconds outside the airspace", "0", f"{outside:g}", outside == 0),
             row("every optimizer at equal evaluations: success", ">= 95 %",
                 f"lowest {low:.0%} ({low_label})", low >= 0.95),
             row(f"{HEADLINE}: replan in the study, median of the missions' medians", "<= 0.25 s",
                 f"{rmed:.3f} s", rmed <= 0.25),
             row(f"{HEADLINE}: replan in the study, largest", "<= 0.8 s", f"{rmax:.3f} s", rmax <= 0.8)]
    if "replan_median" in bench:
        lines += [row(f"{HEADLINE}: replan on one core (bench_risk), median", "<= 0.25 s",
                      f"{bench['replan_median']:.3f} s", bench["replan_median"] <= 0.25),
                  row(f"{HEADLINE}: replan on one core (bench_risk), largest", "<= 0.8 s",
                      f"{bench['replan_max']:.3f} s", bench["replan_max"] <= 0.8)]
    lines += [
             row("the study's jobs", "<= 90 min of two cores", f"{job_minutes / 2:.1f} min of two cores",
                 job_minutes / 2 <= 90)]
    if "ratio" in bench:
        lines.append(row("risk kernel against its numpy twin (controls, batch 100, slowest state)",
                         ">= 10x", f"{bench['ratio']:.0f}x", bench["ratio"] >= 10))
    return [*lines, "", "Replan seconds in the study are wall time per replan with two missions running at a "
            "time on two cores shared with other work; on one core, and the kernel ratio, are "
            "benchmarks/bench_risk.py's (docs/performance.md, tuning seeds 100-104). The study's time "
            "sums each mission's wall time and the ceiling's search time, process start-up aside.", ""]


def risk_section(head_lines: list[str], ceiling: pd.DataFrame, headline: pd.DataFrame,
                 budget: pd.DataFrame, robust: pd.DataFrame, bench: dict[str, float],
                 job_minutes: float) -> list[str]:
    """The block ``run_experiments.risk`` of docs/results.md. ``headline``: IWPA at Table 1 and the
    lattice reference on 1000-1199; ``budget``: every optimizer at 20 000 evaluations on 1000-1099;
    ``robust``: IWPA at 20 000 under problem=paper_robust on 1000-1099; each with a ``label`` column;
    ``bench``: bench_risk's figures (see run_experiments._bench_risk)."""
    found = int(ceiling.success.sum())
    every = pd.concat([headline, budget, robust], ignore_index=True)
    n = int((headline.label == HEADLINE).sum())
    drop = mcnemar_detectable_difference(n, 0.95)
    both = pd.concat([budget, robust], ignore_index=True)
    pair_iwpa = [(lab, "iwpa (paper, 20,000 evaluations)") for lab in dict.fromkeys(both.label)
                 if lab != "iwpa (paper, 20,000 evaluations)"]
    return ["## Flying the odds (issue 17): the risk model on 200 report seeds", "",
            *head_lines,
            "`problem=paper` plans against the enemies' known turn distribution (the `risk` threat model: "
            "48 sampled futures per threat, 15 s, hit probability <= 0.1, judged with a 100 m margin on "
            "the threat disks), in the `controls` encoding (leaving the airspace weighed per 200 m leg), "
            "with the escape fallback over 8 s (docs/algorithms.md says why this model and how its second "
            "round was chosen). The lattice reference "
            "(`+optimizer=lattice`) enumerates the turn commands {-30, 0, 30} degrees a second per command "
            "exhaustively, on the same objective and constraint, and spends the rest of its budget refining "
            "around the best point.", "",
            "### Targets", "", *targets(headline[headline.label == HEADLINE], every,
                                        budget[budget.optimizer != "lattice"], ceiling, bench, job_minutes),
            "### The headline arms, report seeds 1000-1199", "",
            f"The clairvoyant ceiling found a success on {found} of {len(ceiling)} seeds, time to success "
            f"{med_iqr(ceiling[ceiling.success == 1].terminal_time_s)} s (median [IQR]).", "",
            *risk_outcomes(headline), "Regret against the ceiling:", "", *regret_table(headline, ceiling),
            *losses(headline, HEADLINE),
            f"With {n} missions, a success rate of 0.95 is told from one {drop * 100:.0f} points lower with "
            f"power 0.8 (exact McNemar, paired, failures independent); telling 0.97 from 0.95 takes about "
            f"{mcnemar_pairs_for_power(0.97, 0.95)} pairs.", "",
            "Full report: [study_risk](results/study_risk/report.md).", "",
            *figure("study_risk", "paths.png", "every mission's flown path, coloured by outcome"),
            "### Every optimizer at 20 000 evaluations per replan, report seeds 1000-1099", "",
            *risk_outcomes(both), "Regret against the ceiling:", "", *regret_table(both, ceiling),
            "Each arm against IWPA at the same budget (McNemar on success, Wilcoxon on time to success; "
            "Holm per metric):", "",
            *paired_tests(both, pair_iwpa),
            "Full report: [study_risk_budget](results/study_risk_budget/report.md).", "",
            *figure("study_risk_budget", "success_rate.png",
                    "success rate per arm with its Wilson 95 % interval"),
            *[line for name in ROUNDS for line in (f"### Against the {name} round", "",
                                                   *against_round(name, pd.concat([headline, both],
                                                                                  ignore_index=True)))],
            "### Calibration of the hit probability", "", *calibration("study_risk"),
            ]

