"""``metaopt.report`` on sweeps written by hand (tests/support/sweep_files.py): tables and statistics against
hand-computed values, arms from the sweep's factors with numbers sorted as numbers, metrics by problem
type, the failure counted and reported, figures written, the IOHprofiler export read back (and laid out
as ioh's own logger lays it out), ``load`` for notebooks; plus one real tiny sweep end to end."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from scipy import stats as sst
from sweep_files import JOBS, THIRD, opt_params, write_failed, write_job, write_static, write_sweep

import metaopt.report as report
from metaopt import stats
from metaopt.report import anytime, figures, ioh
from metaopt.report.jobs import read_jobs


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = write_sweep(tmp_path_factory.mktemp("sweep"))
    (root / "multirun.yaml").write_text("hydra: {}\n")
    return root


@pytest.fixture(scope="module")
def built(sweep, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    lines = []
    rep = report.build_report([sweep], out, target_gap=0.01, lower_bound=100.0, echo=lines.append)
    return rep, out, lines


def _summary(rep, label):
    return rep.summary.set_index("arm").loc[label]


def _pw(rep, metric, a=None):
    rows = rep.pairwise[rep.pairwise["metric"] == metric]
    if a is not None:
        rows = rows[(rows["arm_a"] == a[0]) & (rows["arm_b"] == a[1])]
    return rows.iloc[0]


def _quiet(*args, **kw):
    return report.build_report(*args, echo=lambda s: None, **kw)


# --- reading and the tidy table --------------------------------------------------------------------------


def test_jobs_found_failed_counted_and_reported(built):
    rep, out, lines = built
    assert len(rep.jobs) == 7 and sum(j.ok for j in rep.jobs) == 6
    assert "7 jobs" in lines[0] and "6 ok, 1 failed, 0 unreadable" in lines[0]
    assert any("failed" in ln and "RuntimeError: kernel exploded" in ln for ln in lines)
    md = (out / "report.md").read_text()
    assert "6 ok, 1 failed" in md and "RuntimeError: kernel exploded" in md
    assert _summary(rep, "iwpa")["jobs_failed"] == 1 and _summary(rep, "wpa")["jobs_failed"] == 0


def test_tidy_csv_one_row_per_job_flattened(built):
    _, out, _ = built
    rows = list(csv.DictReader((out / "tidy.csv").open()))
    assert len(rows) == 7
    assert [r["status"] for r in rows].count("failed") == 1
    failed = next(r for r in rows if r["status"] == "failed")
    assert failed["optimizer"] == "iwpa" and failed["seed"] == "3" and "kernel exploded" in failed["reason"]
    w1 = next(r for r in rows if r["optimizer"] == "wpa" and r["seed"] == "1")
    assert float(w1["first_plan_objective"]) == 130.0 and w1["first_plan_feasible"] == "true"
    assert float(w1["optimizer_params_pack_size"]) == 20 and w1["budget_max_iterations"] == "3"
    assert w1["overrides"].startswith("+optimizer=wpa seed=1")
    assert w1["scenario_seed"] == "0" and w1["arm"] == "wpa" and w1["group"] == "paper"
    assert float(w1["success"]) == 1.0 and float(w1["t0_objective_rank"]) == 130.0
    w2 = next(r for r in rows if r["optimizer"] == "wpa" and r["seed"] == "2")
    assert w2["first_plan_paper_cost"] == "" and w2["min_threat_clearance_m"] == ""
    assert w2["time_to_success_s"] == "inf" and w2["t0_objective_rank"] == "inf"
    # the study's own flags are not columns: only the factors that define the arms are
    assert "step_phase" not in rows[0] and "optimizer.step_phase" not in rows[0]


def test_load_gives_the_tidy_table_as_a_dataframe(sweep):
    df = report.load(sweep)
    assert isinstance(df, pd.DataFrame) and len(df) == 7
    ok = df[df.status == "ok"]
    assert ok.groupby("arm")["success"].mean().to_dict() == pytest.approx({"wpa": 2 / 3, "iwpa": 2 / 3})
    assert report.load([sweep, sweep]).shape == df.shape  # each job once


def test_replans_table_one_row_per_replan(built):
    _, out, _ = built
    rows = list(csv.DictReader((out / "replans.csv").open()))
    assert len(rows) == 6 * 3 and {r["t"] for r in rows} == {"0", "1", "2"}
    assert {"x", "y", "index"}.isdisjoint(rows[0]) and rows[0]["arm"] in ("wpa", "iwpa")


# --- summary ---------------------------------------------------------------------------------------------


def test_summary_rates_and_wilson(built):
    rep, out, _ = built
    for label in ("wpa", "iwpa"):
        s = _summary(rep, label)
        assert (s["success_k"], s["success_n"]) == (2, 3)
        # Wilson 95 % for 2 of 3, by hand (see test_stats): (0.2077, 0.9385).
        assert s["success_ci_low"] == pytest.approx(0.2076596, abs=1e-6)
        assert s["success_ci_high"] == pytest.approx(0.9385081, abs=1e-6)
    assert _summary(rep, "wpa")["outcome_timeout"] == 1 and _summary(rep, "iwpa")["outcome_shot_down"] == 1
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["arm"] for r in rows] == ["iwpa", "wpa"]  # no sweep order known: alphabetical
    assert float(rows[0]["success_ci_low"]) == pytest.approx(0.2076596, abs=1e-6)
    assert "2/3 = 0.667 [0.208, 0.939]" in (out / "summary.md").read_text()


def test_summary_medians_and_iqr_by_hand(built):
    rep, _, _ = built
    w, i = _summary(rep, "wpa"), _summary(rep, "iwpa")

    def miq(r, k):
        return (r[f"{k}_median"], r[f"{k}_q25"], r[f"{k}_q75"])

    # Terminal time wpa 100, 120, 300: median 120, q25 = 100 + 0.5*20 = 110, q75 = 120 + 0.5*180 = 210.
    assert miq(w, "terminal_time_s") == (120, 110, 210)
    # iwpa 50, 90, 110 -> 90, 70, 100; time to success over the successes (90, 110) -> 100, 95, 105.
    assert miq(i, "terminal_time_s") == (90, 70, 100)
    assert miq(i, "time_to_success_s") == (100, 95, 105)
    # Clearance: the null (wpa seed 2) is left out: 300, 500 -> 400, 350, 450.
    assert miq(w, "min_threat_clearance_m") == (400, 350, 450) and w["min_threat_clearance_m_n"] == 2
    # Turn violations 0, 2, 1 -> 1, 0.5, 1.5.
    assert miq(w, "turn_violations") == (1, 0.5, 1.5)
    # t = 0 paper cost over feasible plans: wpa 110, 130 (150 infeasible, counted apart) -> 120, 115, 125.
    assert miq(w, "t0_paper_cost") == (120, 115, 125)
    assert (w["t0_feasible_k"], w["t0_feasible_n"]) == (2, 3)
    # iwpa 100.5, 115, 120 -> 115, 107.75, 117.5.
    assert miq(i, "t0_paper_cost") == (115, 107.75, 117.5) and i["t0_feasible_k"] == 3
    # Evaluations per replan 400, 500, 600 -> 500, 450, 550; wall time is evaluations / 20000.
    assert miq(w, "evals_per_plan") == (500, 450, 550)
    assert w["wall_per_plan_s_median"] == pytest.approx(0.025)


# --- two arms: Wilcoxon and McNemar ----------------------------------------------------------------------


def test_pairwise_terminal_time_equals_scipy(built):
    rep, _, _ = built
    r = _pw(rep, "terminal_time_s")
    assert (r["arm_a"], r["arm_b"], r["test"], r["n_pairs"], r["n_used"]) == ("iwpa", "wpa", "wilcoxon", 3, 3)
    ref = sst.wilcoxon([90.0, 110.0, 50.0], [100.0, 120.0, 300.0])
    assert r["p"] == pytest.approx(ref.pvalue) and r["statistic"] == pytest.approx(ref.statistic)
    assert r["p_holm"] == pytest.approx(r["p"])  # one comparison per metric: Holm changes nothing
    # d = -10, -10, -250, all negative: r = -1, iwpa lower.
    assert r["effect"] == -1.0 and r["better"] == "iwpa" and r["difference"] == -10.0


def test_pairwise_first_plan_objective_by_hand(built):
    rep, _, _ = built
    # iwpa 115, 100.5, 120; wpa 110, 130, infeasible (worst): d = 5, -29.5, -inf -> ranks 1, 2, 3,
    # R+ = 1, R- = 5: W = 1, r = -2/3, exact two-sided p = 2 * 2/8 = 0.5.
    r = _pw(rep, "t0_objective_rank")
    assert r["statistic"] == 1.0 and r["p"] == pytest.approx(0.5) and r["effect"] == pytest.approx(-2 / 3)


def test_pairwise_time_to_success_ties_and_small_samples(built):
    rep, out, _ = built
    # iwpa 90, 110, shot down; wpa 100, 120, fail: both failed on seed 2 -> a zero difference, dropped.
    r = _pw(rep, "time_to_success_s")
    assert (r["n_pairs"], r["n_used"]) == (3, 2)
    assert r["p"] == pytest.approx(sst.wilcoxon([10.0, 10.0]).pvalue)
    md = (out / "significance.md").read_text()
    assert "(scenario_seed, seed)" in md and "3 distinct pairs" in md


def test_two_arms_get_mcnemar_for_success_and_no_friedman(built):
    rep, out, _ = built
    r = _pw(rep, "success")
    assert r["test"] == "mcnemar" and (r["b"], r["c"]) == (0, 0) and math.isnan(r["p"])
    assert r["note"] == "no discordant pair"
    assert rep.friedman.empty
    md = (out / "significance.md").read_text()
    assert "McNemar" in md and "Wilcoxon" in md and "Friedman" not in md.split("Continuous metrics")[0]


def test_mcnemar_by_hand_on_discordant_pairs(tmp_path):
    # Successes over seeds 0..5: A 1 1 1 1 0 0, B 0 0 0 1 0 1 -> b = 3 (only A), c = 1 (only B):
    # exact two-sided binomial p of 3 in 4 = 2 * (4 + 1) / 16 = 0.625; odds ratio 3.
    a = [1, 1, 1, 1, 0, 0]
    b = [0, 0, 0, 1, 0, 1]
    n = 0
    for name, wins in (("wpa", a), ("iwpa", b)):
        for seed, w in enumerate(wins):
            spec = ("success" if w else "shot_down", 50.0 + seed, 100.0, 0, 120.0, True, 100.0, [(10, 120, 0)])
            write_job(tmp_path / "s" / str(n), name, seed, spec)
            n += 1
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    r = _pw(rep, "success", ("iwpa", "wpa"))
    assert (r["b"], r["c"], r["n_used"]) == (1, 3, 4)
    assert r["p"] == pytest.approx(0.625) and r["p"] == pytest.approx(sst.binomtest(1, 4).pvalue)
    assert r["effect"] == pytest.approx(1 / 3) and r["difference"] == pytest.approx(-2 / 6)
    assert r["better"] == "wpa"


def test_pairwise_with_a_single_pair_reports_na(tmp_path):
    write_job(tmp_path / "s" / "0", "wpa", 0, JOBS[("wpa", 0)])
    write_job(tmp_path / "s" / "1", "iwpa", 0, JOBS[("iwpa", 0)])
    write_job(tmp_path / "s" / "2", "iwpa", 5, JOBS[("iwpa", 1)])  # no partner
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    r = _pw(rep, "terminal_time_s")
    assert r["n_pairs"] == 1 and r["note"] == "n < 2" and math.isnan(r["p"]) and math.isnan(r["p_holm"])
    assert "n/a" in (tmp_path / "out" / "significance.md").read_text()


# --- three arms: Friedman, average ranks, post-hoc --------------------------------------------------------


def test_three_arms_friedman_average_ranks_and_posthoc(tmp_path):
    root = write_sweep(tmp_path / "s", jobs={**JOBS, **THIRD}, failed=False)
    (root / "multirun.yaml").write_text("hydra:\n  sweeper:\n    params:\n      +optimizer: wpa,iwpa,de\n"
                                        "      seed: range(3)\n")
    rep = _quiet([root], tmp_path / "out", figures=False)
    assert [a.label for a in rep.arms] == ["wpa", "iwpa", "de"]  # the sweep's order
    fr = rep.friedman.set_index("metric")
    ranks = rep.ranks[rep.ranks.metric == "terminal_time_s"].set_index("arm")["average_rank"]
    # blocks (wpa, iwpa, de): (100, 90, 95), (120, 110, 130), (300, 50, 60) -> ranks (3,1,2), (2,1,3), (3,1,2)
    assert ranks.to_dict() == pytest.approx({"wpa": 8 / 3, "iwpa": 1.0, "de": 7 / 3})
    ref = sst.friedmanchisquare([100, 120, 300], [90, 110, 50], [95, 130, 60])
    assert fr.loc["terminal_time_s", "p"] == pytest.approx(ref.pvalue)
    assert fr.loc["terminal_time_s", "blocks"] == 3
    # post-hoc: the three pairwise Wilcoxon tests, Holm-corrected together
    rows = rep.pairwise[rep.pairwise.metric == "terminal_time_s"]
    assert len(rows) == 3
    assert rows["p_holm"].tolist() == pytest.approx(stats.holm(rows["p"]).tolist())
    md = (tmp_path / "out" / "significance.md").read_text()
    assert "post-hoc" in md and "average rank" in md


# --- anytime performance ---------------------------------------------------------------------------------


def test_runtimes_and_ecdf_by_hand(built):
    rep, out, _ = built
    at = rep.anytime[0]
    assert at.ref.value == 100.0 and at.ref.source == "--lower-bound"
    # Gap to 100: wpa seed 0 reaches 0.1 at 40 evaluations, seed 1 stops at 0.3, seed 2 is infeasible.
    assert at.runtimes["wpa"][0.1].tolist() == [40.0, math.inf, math.inf]
    assert at.runtimes["wpa"][0.01].tolist() == [math.inf] * 3
    # iwpa seed 1: gap 0.05 at 20 evaluations, 0.005 at 40.
    assert at.runtimes["iwpa"][0.1].tolist() == [math.inf, 20.0, math.inf]
    assert at.runtimes["iwpa"][0.01].tolist() == [math.inf, 40.0, math.inf]
    assert at.runtimes["iwpa"][0.001].tolist() == [math.inf] * 3
    g = at.grid
    assert g[0] == 10.0 and g[-1] == pytest.approx(60.0)
    f = at.ecdf["wpa"][0.1]
    assert f[g < 40].max() == 0.0 and f[-1] == pytest.approx(1 / 3)
    rows = {(r.arm, r.target): r for r in anytime.anytime_table(rep.anytime).itertuples()}
    # aRT: evaluations to the target, or in full when missed, over the runs that reached it.
    assert rows[("wpa", 0.1)].aRT == (40 + 30 + 50) / 1
    assert rows[("iwpa", 0.1)].aRT == (20 + 20 + 60) / 1
    assert rows[("iwpa", 0.001)].aRT == math.inf and rows[("iwpa", 0.001)].reached == 0
    ecdf = list(csv.DictReader((out / "ecdf.csv").open()))
    assert {r["target"] for r in ecdf} == {"0.1", "0.01", "0.001", "all"}
    assert {r["precision"] for r in ecdf} == {"relative gap"}


def test_convergence_median_band_by_hand(built):
    rep, _, _ = built
    c = anytime.arm_curves(rep.arm("wpa"), np.array([5.0, 25.0, 60.0]))
    # Before any record every run is worst; at 25: 150, 150, infeasible; at 60: 110, 130, infeasible.
    assert c["median"][0] == math.inf
    assert (c["median"][1], c["q25"][1], c["q75"][1]) == (150.0, 150.0, math.inf)
    assert (c["median"][2], c["q25"][2], c["q75"][2]) == (130.0, 120.0, math.inf)
    assert c["feasible"].tolist() == pytest.approx([0.0, 2 / 3, 2 / 3])
    g = anytime.arm_curves(rep.arm("wpa"), np.array([60.0]), ref=100.0)
    assert (g["median"][0], g["q25"][0]) == pytest.approx((0.3, 0.2))


def test_reference_from_convex_or_best_observed(sweep, tmp_path):
    # Without a bound: the best feasible objective seen anywhere (iwpa seed 1: 100.5), said to be so.
    jobs = [j for j in read_jobs([sweep]) if j.ok]
    ref = anytime.reference(jobs, None)
    assert ref.value == 100.5 and not ref.is_bound and "best feasible" in ref.source
    # A convex run that records a lower bound in plans.csv provides it.
    for seed, lb in ((0, 99.0), (1, 98.0)):
        write_job(tmp_path / "cvx" / str(seed), "convex", seed, JOBS[("iwpa", 1)],
                  params={"constraint_rule": "feasibility"}, lower_bound=lb)
    rep = _quiet([sweep, tmp_path / "cvx"], tmp_path / "out", figures=False)
    ref = rep.anytime[0].ref
    assert ref.value == 99.0 and ref.is_bound and "convex" in ref.source
    md = (tmp_path / "out" / "anytime.md").read_text()
    assert "convex lower bound" in md and "99" in md
    assert not math.isnan(rep.friedman.set_index("metric").loc["terminal_time_s", "p"])  # three arms


def test_best_observed_reference_is_stated_in_report(sweep, tmp_path):
    _quiet([sweep], tmp_path / "out", figures=False)
    assert "not a lower bound" in (tmp_path / "out" / "report.md").read_text()


# --- static problems: final objective and the gap to the known optimum -----------------------------------


def test_static_problems_get_their_own_metrics_and_the_known_optimum(tmp_path):
    n = 0
    for name, objs in (("de", [0.5, 0.1, 0.2]), ("pso", [2.0, 0.3, 4.0])):
        for seed, o in enumerate(objs):
            write_static(tmp_path / "s" / str(n), name, seed, o, optimum=0.0)
            n += 1
    rep = _quiet([tmp_path / "s"], tmp_path / "out")
    s = rep.summary.set_index("arm")
    assert s.loc["de", "kind"] == "static" and "success_k" not in s.columns
    assert s.loc["de", "gap_to_optimum_median"] == pytest.approx(0.2)
    assert s.loc["pso", "final_objective_rank_median"] == pytest.approx(2.0)
    assert rep.anytime[0].ref.source == "declared optimum of the problem" and rep.anytime[0].ref.value == 0.0
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "gap to the known optimum" in md and "terminal time" not in md and "n/a [" not in md
    r = _pw(rep, "final_objective_rank")
    # de - pso: -1.5, -0.2, -3.8 -> every difference negative: W = 0, r = -1, de lower
    assert (r["arm_a"], r["effect"], r["better"]) == ("de", -1.0, "de")
    names = [f for _, f in rep.figures]
    assert "final_quality.png" in names and not any(f.startswith("mission_") for f in names)


# --- arms: factors from the sweep, numbers as numbers ----------------------------------------------------


def test_numbers_sort_as_numbers_and_factors_name_the_arms(tmp_path):
    n = 0
    for margin in (1000.0, 0.0, 600.0, 300.0):
        for seed in (0, 1):
            write_job(tmp_path / "s" / str(n), "convex", seed, JOBS[("iwpa", seed)],
                      params={"constraint_rule": "feasibility"}, extra_cfg={"threat_margin_m": margin})
            n += 1
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    assert [a.label for a in rep.arms] == [f"convex[problem.threat_margin_m={m}]" for m in (0, 300, 600, 1000)]
    assert rep.factors == ["problem.threat_margin_m"]
    assert list(rep.tidy[rep.tidy.status == "ok"]["problem.threat_margin_m"].unique()) == [1000.0, 0.0, 600.0,
                                                                                           300.0]


def test_arm_by_overrides_the_factors(sweep, tmp_path):
    rep = _quiet([sweep], tmp_path / "out", figures=False, arm_by=["optimizer.step_phase"])
    assert [a.label for a in rep.arms] == ["step_phase=false", "step_phase=true"]
    with pytest.raises(report.ReportError, match="--arm-by nope"):
        _quiet([sweep], tmp_path / "out2", figures=False, arm_by=["nope"])


def test_ablation_arms_follow_the_sweep_order_and_get_the_factor_grid(tmp_path):
    s = tmp_path / "abl"
    n = 0
    for sp in (True, False):
        for dp in (True, False):
            for seed in (0, 1):
                write_job(s / str(n), "iwpa", seed, JOBS[("iwpa", seed)], params=opt_params("iwpa", sp, dp))
                n += 1
    (s / "multirun.yaml").write_text(
        "hydra:\n  sweeper:\n    params:\n      optimizer.step_phase: true,false\n"
        "      optimizer.direction_phase: true,false\n      seed: range(2)\n")
    rep = _quiet([s], tmp_path / "out")
    labels = [a.label for a in rep.arms]
    assert labels == ["iwpa[step_phase=true,direction_phase=true]", "iwpa[step_phase=true,direction_phase=false]",
                      "iwpa[step_phase=false,direction_phase=true]", "iwpa[step_phase=false,direction_phase=false]"]
    assert (tmp_path / "out" / "factor_grid.png").is_file() and (tmp_path / "out" / "factor_grid.svg").is_file()
    assert "factor_grid.png" in (tmp_path / "out" / "report.md").read_text()


def test_budget_settings_split_arms_and_numbers_sort(tmp_path):
    for iters, sub in ((10, "a"), (3, "b")):
        for n, (key, spec) in enumerate(JOBS.items()):
            write_job(tmp_path / sub / str(n), key[0], key[1], spec, iters=iters)
    rep = _quiet([tmp_path / "a", tmp_path / "b"], tmp_path / "out", figures=False)
    assert [a.label for a in rep.arms] == ["iwpa[budget.max_iterations=3]", "iwpa[budget.max_iterations=10]",
                                           "wpa[budget.max_iterations=3]", "wpa[budget.max_iterations=10]"]
    assert len(rep.pairwise[rep.pairwise.metric == "terminal_time_s"]) == 6  # one group, four arms


def test_overlapping_sweep_arguments_read_each_job_once(sweep, tmp_path):
    rep = _quiet([sweep, sweep / "batch"], tmp_path / "out", figures=False)
    assert len(rep.jobs) == 7 and not rep.warnings


# --- figures ---------------------------------------------------------------------------------------------


def test_figures_written(built):
    rep, out, _ = built
    for name in ("mission_seed0_wpa", "mission_seed0_iwpa", "convergence_seed0", "convergence_median",
                 "ecdf", "terminal_time", "success_rate", "paths"):
        for ext in ("png", "svg"):
            f = out / f"{name}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    md = (out / "report.md").read_text()
    assert "](mission_seed0_wpa.png)" in md and "](ecdf.png)" in md and "](success_rate.png)" in md
    assert not (out / "factor_grid.png").exists()  # the arms differ in one factor only
    assert len(rep.figures) == 8


def test_convergence_figure_names_the_feasible_runs_when_the_median_is_not(tmp_path):
    """One run of three feasible: the median is infeasible everywhere, but 'no feasible point in any
    run' would be false (the old figure said it)."""
    convs = [[(10, 200, 1.0), (20, 150, 0)], [(10, 300, 2.0), (20, 250, 1.0)], [(10, 300, 2.0), (20, 250, 1.0)]]
    for seed, conv in enumerate(convs):
        spec = ("timeout", 300.0, 100.0, 0, 150.0, seed == 0, 100.0, conv)
        write_job(tmp_path / "s" / str(seed), "wpa", seed, spec)
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    at = rep.anytime[0]
    fig, ax = plt.subplots()
    figures._curve_axes(ax, at, rep.arms, {"wpa": "k"}, legend=True)
    texts = [t.get_text() for t in ax.texts]
    labels = ax.get_legend_handles_labels()[1]
    plt.close(fig)
    assert "no feasible point in any run" not in texts
    assert labels == ["wpa (n=3, median never feasible; feasible runs: 1 of 3)"]
    # and with no feasible run at all, it says so
    for seed in range(3):
        write_job(tmp_path / "t" / str(seed), "wpa", seed,
                  ("timeout", 300.0, 100.0, 0, 150.0, False, 100.0, convs[1]))
    at = _quiet([tmp_path / "t"], tmp_path / "out2", figures=False).anytime[0]
    fig, ax = plt.subplots()
    figures._curve_axes(ax, at, rep.arms, {"wpa": "k"}, legend=True)
    assert "no feasible point in any run" in [t.get_text() for t in ax.texts]
    plt.close(fig)


def test_report_md_holds_the_tables(built):
    _, out, _ = built
    md = (out / "report.md").read_text()
    for part in ("## Summary per arm", "## Tests of significance", "## Anytime performance", "| `wpa`",
                 "Sweep directories:", "Arms are defined by `optimizer`"):
        assert part in md


# --- the IOHprofiler export ------------------------------------------------------------------------------


def test_ioh_export_reads_back_the_feasible_improvements(built, sweep, tmp_path):
    rep = _quiet([sweep], tmp_path / "out", figures=False, ioh=tmp_path / "ioh")
    files = sorted((tmp_path / "ioh").rglob("*.json"))
    assert [f.relative_to(tmp_path / "ioh").as_posix() for f in files] == [
        "iwpa/IOHprofiler_f202_paper.json", "wpa/IOHprofiler_f202_paper.json"]
    back = ioh.read_ioh(tmp_path / "ioh" / "wpa" / "IOHprofiler_f202_paper.json")
    meta = back["meta"]
    assert meta["algorithm"]["name"] == "wpa" and meta["function_id"] == 202 and meta["maximization"] is False
    assert meta["scenarios"][0]["dimension"] == 9
    # wpa seed 0: (10, 200, infeasible), (20, 150), (40, 110); seed 1: (10, 150), (30, 130); seed 2 never
    # feasible: left out of the export and listed.
    assert [r.tolist() for r in back["runs"]] == [[[20, 150], [40, 110]], [[10, 150], [30, 130]]]
    assert [r["evals"] for r in meta["scenarios"][0]["runs"]] == [40, 30]
    assert [(j.result["seed"], why) for j, why in rep.ioh_left_out] == [
        (2, "no feasible point in its convergence record")]


def test_ioh_export_is_laid_out_as_ioh_writes_it(tmp_path):
    """The same improvements through ioh's own Analyzer logger: same header line, same data lines, the
    same meta-data keys (ioh numbers its functions itself and writes its own version)."""
    ioh_pkg = pytest.importorskip("ioh")
    write_static(tmp_path / "s" / "0", "de", 0, 1.0, conv=[(1, 9.0, 0.0), (20, 9.0, 0.0), (30, 4.0, 0.0),
                                                          (50, 1.0, 0.0)], dim=3)
    _quiet([tmp_path / "s"], tmp_path / "out", figures=False, ioh=tmp_path / "ours")
    ours = next((tmp_path / "ours").rglob("*.json"))
    values = iter([9.0] + [10.0] * 28 + [4.0] + [10.0] * 19 + [1.0])  # improvements at 1, 30 and 50
    p = ioh_pkg.wrap_problem(lambda x: next(values), name="sphere", dimension=3, lb=-1, ub=1)
    logger = ioh_pkg.logger.Analyzer(root=str(tmp_path), folder_name="theirs", algorithm_name="de")
    p.attach_logger(logger)
    for _ in range(50):
        p(np.zeros(3))
    p.reset()
    logger.close()
    theirs = next((tmp_path / "theirs").rglob("*.json"))
    import json

    m_ours, m_theirs = json.loads(ours.read_text()), json.loads(theirs.read_text())
    # every key we write is one ioh writes (ioh versions may add keys), and IOHanalyzer's reader
    # (read_index_file__json) finds every key it reads
    assert set(m_ours) <= set(m_theirs)
    assert {"version", "suite", "function_id", "function_name", "maximization", "algorithm", "attributes",
            "scenarios"} <= set(m_ours) and "name" in m_ours["algorithm"]
    assert set(m_ours["scenarios"][0]) <= set(m_theirs["scenarios"][0]) == {"dimension", "path", "runs"}
    run = m_ours["scenarios"][0]["runs"][0]
    assert set(run) <= set(m_theirs["scenarios"][0]["runs"][0]) and {"instance", "evals", "best"} <= set(run)
    assert {"y", "x"} <= set(run["best"])
    assert m_ours["attributes"] == m_theirs["attributes"]
    dat_ours = (ours.parent / m_ours["scenarios"][0]["path"]).read_text().splitlines()
    dat_theirs = (theirs.parent / m_theirs["scenarios"][0]["path"]).read_text().splitlines()
    assert dat_ours == dat_theirs == ["evaluations raw_y", "1 9.0000000000", "30 4.0000000000",
                                      "50 1.0000000000"]
    assert m_ours["scenarios"][0]["runs"][0]["evals"] == m_theirs["scenarios"][0]["runs"][0]["evals"] == 50


# --- command line ----------------------------------------------------------------------------------------


def test_cli_missing_and_empty_dirs(tmp_path, capsys):
    assert report.main([str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(tmp_path / "nope") in err
    (tmp_path / "empty").mkdir()
    assert report.main([str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(tmp_path / "empty") in err


def test_cli_only_failures_exits_nonzero_but_reports(tmp_path):
    write_failed(tmp_path / "s" / "0", "wpa", 0)
    assert report.main([str(tmp_path / "s"), "--no-figures"]) == 1
    assert "1 failed" in (tmp_path / "s" / "report" / "report.md").read_text()


@pytest.mark.slow
def test_end_to_end_real_sweep(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("HYDRA_FULL_ERROR", None)
    sweep_dir = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "metaopt", "-m", "+optimizer=wpa,iwpa", "seed=0,1", "budget.max_iterations=2",
           "optimizer.pack_size=12", "problem.max_time_s=4", "output.plots=false", f"hydra.sweep.dir={sweep_dir}"]
    p = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    p = subprocess.run([sys.executable, "-m", "metaopt.report", str(sweep_dir), "--seed-for-figures", "1",
                        "--ioh", str(tmp_path / "ioh")],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "4 ok, 0 failed, 0 unreadable" in p.stdout
    md = (sweep_dir / "report" / "report.md").read_text()
    assert "4 ok, 0 failed" in md and "`wpa`" in md and "`iwpa`" in md
    rows = list(csv.DictReader((sweep_dir / "report" / "tidy.csv").open()))
    # the sweep listed wpa first (+optimizer=wpa,iwpa on the command line, saved in multirun.yaml)
    assert len(rows) == 4 and [r["arm"] for r in rows] == ["wpa", "wpa", "iwpa", "iwpa"]
    summary = list(csv.DictReader((sweep_dir / "report" / "summary.csv").open()))
    assert [r["arm"] for r in summary] == ["wpa", "iwpa"]
    assert (sweep_dir / "report" / "convergence_seed1.png").is_file()
    assert (sweep_dir / "report" / "mission_seed1_wpa.png").is_file()
    grid = [float(r["evaluations"]) for r in csv.DictReader((sweep_dir / "report" / "convergence_grid.csv").open())]
    assert min(grid) > 0 and stats.quantile(grid, 0.5) > 0
    assert Path(tmp_path / "ioh").is_dir()
