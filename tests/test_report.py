"""``metaopt.report`` on a synthetic sweep written by hand (two optimizers, three seeds, one failed job):
tables and statistics against hand-computed values, the failure counted and reported, figures written;
plus one real tiny sweep run end to end through both command lines."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats as sst

from metaopt import report, stats

# --- the synthetic sweep ---------------------------------------------------------------------------------
#
# scenario_seed 0 everywhere; per optimizer and seed:
#   outcome, terminal time, min clearance, turn violations, first plan (objective, feasible),
#   evaluations per plan, and the t = 0 convergence records (evaluations, best objective, violation).
JOBS = {
    ("wpa", 0): ("success", 100.0, 500.0, 0, 110.0, True, 400.0, [(10, 200, 1.0), (20, 150, 0), (40, 110, 0)]),
    ("wpa", 1): ("success", 120.0, 300.0, 2, 130.0, True, 500.0, [(10, 150, 0), (30, 130, 0)]),
    ("wpa", 2): ("timeout", 300.0, None, 1, 150.0, False, 600.0, [(10, 300, 2.0), (50, 150, 0.5)]),
    ("iwpa", 0): ("success", 90.0, 800.0, 0, 115.0, True, 1000.0, [(10, 140, 0), (20, 115, 0)]),
    ("iwpa", 1): ("success", 110.0, 600.0, 0, 100.5, True, 1100.0, [(10, 120, 0), (20, 105, 0), (40, 100.5, 0)]),
    ("iwpa", 2): ("shot_down", 50.0, 0.0, 3, 120.0, True, 1200.0, [(10, 130, 0), (60, 120, 0)]),
}
PHASES = {"wpa": (False, False), "iwpa": (True, True)}


def _opt_params(name, step_phase=None, direction_phase=None):
    sp, dp = PHASES[name]
    sp = sp if step_phase is None else step_phase
    dp = dp if direction_phase is None else direction_phase
    return {"constraint_rule": "feasibility", "pack_size": 20, "step_phase": sp, "direction_phase": dp}


def write_job(d: Path, name: str, seed: int, spec, params=None, lower_bound=None, problem="paper", iters=3):
    """One job directory as the app writes it (the fields the report reads)."""
    outcome, tt, clear, tv, obj, feas, epp, conv = spec
    params = params or _opt_params(name)
    (d / ".hydra").mkdir(parents=True)
    ov = [f"+optimizer={name}", f"seed={seed}"] + [f"optimizer.{k}={str(v).lower()}" for k, v in params.items()
                                                   if k in ("step_phase", "direction_phase")]
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(ov))
    cfg = {"optimizer": {"name": name, **{k: v for k, v in params.items() if k != "constraint_rule"}},
           "problem": {"name": problem, "n_points": 9, "max_time_s": 300.0}, "seed": seed, "scenario_seed": 0,
           "constraint_rule": "feasibility", "budget": {"max_evaluations": None, "max_iterations": iters,
                                                        "max_seconds": None}, "planner": {"deadline_s": None}}
    (d / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    result = {
        "optimizer": name, "seed": seed, "scenario_seed": 0, "problem": problem,
        "constraint_rule": "feasibility", "optimizer_params": params,
        "budget": {"max_evaluations": None, "max_iterations": iters, "max_seconds": None, "deadline_s": None},
        "mission_wall_s": 1.0, "machine": {"python": "3.x", "platform": "test", "numpy": "2"},
        "outcome": outcome, "terminal_time_s": tt, "replans": 3, "min_threat_clearance_m": clear,
        "max_turn_deg": 30.0, "turn_violations": tv, "flown_length_m": 1000.0, "evaluations": 3 * epp,
        "evaluations_per_plan_median": epp, "plan_seconds_median": epp / 20000, "plan_seconds_max": 0.1,
        "infeasible_plans": 0 if feas else 1, "deadline_hits": 0,
        "first_plan": {"objective": obj, "paper_cost": obj if feas else None, "feasible": feas,
                       "evaluations": conv[-1][0], "iterations": len(conv) - 1, "wall_s": 0.01},
    }
    (d / "result.json").write_text(json.dumps(result, indent=2))
    with (d / "convergence.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["iteration", "evaluations", "best_objective", "best_violation"])
        for i, (e, o, v) in enumerate(conv):
            w.writerow([i, e, repr(float(o)), repr(float(v))])
    with (d / "plans.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        head = ["t", "index", "x", "y", "objective", "paper_cost", "violation", "feasible", "evaluations",
                "iterations", "wall_s", "stop_reason"] + (["lower_bound"] if lower_bound is not None else [])
        w.writerow(head)
        for t in (0, 1, 2):
            for i, (x, y) in enumerate([(-9000 + 500 * t, -9000), (0, -3000), (9000, 9000)]):
                row = [t, i, x, y, obj, obj if feas else "inf", 0.0, int(feas), 100, 3, 0.01, "max_iterations"]
                w.writerow(row + ([lower_bound] if lower_bound is not None else []))
    with (d / "trajectory.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "aircraft", "x", "y", "heading_deg"])
        for t in (0, 1, 2, 3):
            w.writerow([t, "uav0", -9000 + 500 * t, -9000 + 100 * t, 45.0])
            w.writerow([t, "target", 9000 - 300 * t, 9000, 225.0])
            w.writerow([t, "threat1", 0.0, 200 * t, 90.0])


def write_failed(d: Path, name: str, seed: int):
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump([f"+optimizer={name}", f"seed={seed}"]))
    cfg = {"optimizer": {"name": name, **{k: v for k, v in _opt_params(name).items() if k != "constraint_rule"}},
           "problem": {"name": "paper", "n_points": 9, "max_time_s": 300.0}, "seed": seed, "scenario_seed": 0,
           "constraint_rule": "feasibility", "budget": {"max_evaluations": None, "max_iterations": 3,
                                                        "max_seconds": None}, "planner": {"deadline_s": None}}
    (d / ".hydra" / "config.yaml").write_text(yaml.safe_dump(cfg))
    (d / "error.txt").write_text("Traceback (most recent call last):\n  File x\nRuntimeError: kernel exploded\n")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    n = 0
    for (name, seed), spec in JOBS.items():
        write_job(root / "batch" / str(n), name, seed, spec)  # nested one level, as some launchers do
        n += 1
    write_failed(root / "batch" / str(n), "iwpa", 3)
    (root / "multirun.yaml").write_text("hydra: {}\n")
    return root


@pytest.fixture(scope="module")
def built(sweep, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    lines = []
    res = report.build_report([sweep], out, target_gap=0.01, lower_bound=100.0, echo=lines.append)
    return res, out, lines


def _arm(res, label):
    return next(a for a in res["arms"] if a.label == label)


def _summary(res, label):
    return next(r for r in res["summary"] if r["arm"] == label)


# --- reading and the tidy table --------------------------------------------------------------------------


def test_jobs_found_failed_counted_and_reported(built):
    res, out, lines = built
    assert len(res["jobs"]) == 7 and sum(j.ok for j in res["jobs"]) == 6
    assert "7 jobs" in lines[0] and "6 ok, 1 failed" in lines[0]
    assert any("failed" in ln and "RuntimeError: kernel exploded" in ln for ln in lines)
    md = (out / "report.md").read_text()
    assert "6 ok, 1 failed" in md and "RuntimeError: kernel exploded" in md
    assert _summary(res, "iwpa")["jobs_failed"] == 1 and _summary(res, "wpa")["jobs_failed"] == 0


def test_tidy_csv_one_row_per_job_flattened(built):
    _, out, _ = built
    rows = list(csv.DictReader((out / "tidy.csv").open()))
    assert len(rows) == 7
    assert [r["status"] for r in rows].count("failed") == 1
    failed = next(r for r in rows if r["status"] == "failed")
    assert failed["optimizer"] == "iwpa" and failed["seed"] == "3" and "kernel exploded" in failed["error"]
    w1 = next(r for r in rows if r["optimizer"] == "wpa" and r["seed"] == "1")
    assert float(w1["first_plan_objective"]) == 130.0 and w1["first_plan_feasible"] == "true"
    assert w1["step_phase"] == "false" and w1["direction_phase"] == "false"
    assert float(w1["optimizer_params_pack_size"]) == 20 and w1["budget_max_iterations"] == "3"
    assert w1["overrides"].startswith("+optimizer=wpa seed=1")
    assert w1["scenario_seed"] == "0" and w1["arm"] == "wpa"
    w2 = next(r for r in rows if r["optimizer"] == "wpa" and r["seed"] == "2")
    assert w2["first_plan_paper_cost"] == "" and w2["min_threat_clearance_m"] == ""


# --- summary ---------------------------------------------------------------------------------------------


def test_summary_rates_and_wilson(built):
    res, out, _ = built
    for label in ("wpa", "iwpa"):
        s = _summary(res, label)
        assert (s["success"], s["missions"]) == (2, 3)
        # Wilson 95 % for 2 of 3, by hand (see test_stats): (0.2077, 0.9385).
        assert s["success_ci_low"] == pytest.approx(0.2076596, abs=1e-6)
        assert s["success_ci_high"] == pytest.approx(0.9385081, abs=1e-6)
    assert _summary(res, "wpa")["timeout"] == 1 and _summary(res, "iwpa")["shot_down"] == 1
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["arm"] for r in rows] == ["wpa", "iwpa"]
    assert float(rows[0]["success_ci_low"]) == pytest.approx(0.2076596, abs=1e-6)
    md = (out / "summary.md").read_text()
    assert "2/3 = 0.667 [0.208, 0.939]" in md


def test_summary_medians_and_iqr_by_hand(built):
    res, _, _ = built
    w, i = _summary(res, "wpa"), _summary(res, "iwpa")
    # Terminal time wpa 100, 120, 300: median 120, q25 = 100 + 0.5*20 = 110, q75 = 120 + 0.5*180 = 210.
    assert (w["terminal_time_s_median"], w["terminal_time_s_q25"], w["terminal_time_s_q75"]) == (120, 110, 210)
    # iwpa 50, 90, 110 -> 90, 70, 100; time to success over the successes (90, 110) -> 100, 95, 105.
    assert (i["terminal_time_s_median"], i["terminal_time_s_q25"], i["terminal_time_s_q75"]) == (90, 70, 100)
    assert (i["time_to_success_s_median"], i["time_to_success_s_q25"], i["time_to_success_s_q75"]) == (100, 95, 105)
    # Clearance: the null (wpa seed 2) is left out: 300, 500 -> 400, 350, 450.
    assert (w["min_threat_clearance_m_median"], w["min_threat_clearance_m_q25"],
            w["min_threat_clearance_m_q75"], w["min_threat_clearance_m_n"]) == (400, 350, 450, 2)
    # Turn violations 0, 2, 1 -> 1, 0.5, 1.5; two jobs with any.
    assert (w["turn_violations_median"], w["turn_violations_q25"], w["turn_violations_q75"]) == (1, 0.5, 1.5)
    assert w["jobs_with_turn_violations"] == 2
    # t = 0 paper cost over feasible plans: wpa 110, 130 (150 infeasible, counted apart) -> 120, 115, 125.
    assert (w["t0_paper_cost_median"], w["t0_paper_cost_q25"], w["t0_paper_cost_q75"]) == (120, 115, 125)
    assert (w["t0_infeasible"], w["t0_plans"]) == (1, 3)
    # iwpa 100.5, 115, 120 -> 115, 107.75, 117.5.
    assert (i["t0_paper_cost_median"], i["t0_paper_cost_q25"], i["t0_paper_cost_q75"]) == (115, 107.75, 117.5)
    assert i["t0_infeasible"] == 0
    # Evaluations per replan 400, 500, 600 -> 500, 450, 550; wall time is evaluations / 20000.
    assert (w["evals_per_plan_median"], w["evals_per_plan_q25"], w["evals_per_plan_q75"]) == (500, 450, 550)
    assert w["wall_per_plan_s_median"] == pytest.approx(0.025)


# --- pairwise and Friedman -------------------------------------------------------------------------------


def _pw(res, metric):
    return next(r for r in res["pairwise"] if r["metric"] == metric)


def test_pairwise_terminal_time_equals_scipy(built):
    res, out, _ = built
    r = _pw(res, "terminal_time_s")
    assert (r["arm_a"], r["arm_b"], r["n_pairs"], r["n_nonzero"]) == ("wpa", "iwpa", 3, 3)
    ref = sst.wilcoxon([100.0, 120.0, 300.0], [90.0, 110.0, 50.0])
    assert r["p"] == pytest.approx(ref.pvalue) and r["statistic"] == pytest.approx(ref.statistic)
    assert r["p_holm"] == pytest.approx(r["p"])  # one comparison per metric: Holm changes nothing
    # d = 10, 10, 250, all positive: r = +1, iwpa lower.
    assert r["effect_r"] == 1.0 and r["lower"] == "iwpa"
    assert r["median_diff"] == 10.0


def test_pairwise_first_plan_objective_by_hand(built):
    res, _, _ = built
    # wpa 110, 130, infeasible (worst); iwpa 115, 100.5, 120: d = -5, 29.5, inf -> ranks 1, 2, 3,
    # R+ = 5, R- = 1: W = 1, r = 2/3, exact two-sided p = 2 * 2/8 = 0.5.
    r = _pw(res, "t0_objective_rank")
    assert r["statistic"] == 1.0 and r["p"] == pytest.approx(0.5) and r["effect_r"] == pytest.approx(2 / 3)


def test_pairwise_time_to_success_ties_and_small_samples(built):
    res, out, _ = built
    # wpa 100, 120, fail; iwpa 90, 110, shot down: both failed on seed 2 -> a zero difference, dropped.
    r = _pw(res, "time_to_success_s")
    assert (r["n_pairs"], r["n_nonzero"]) == (3, 2)
    assert r["p"] == pytest.approx(sst.wilcoxon([10.0, 10.0]).pvalue)
    md = (out / "pairwise.md").read_text()
    assert "(scenario_seed, seed)" in md and "3 distinct pairs" in md


def test_friedman_average_ranks_by_hand(built):
    res, out, _ = built
    fr = {r["metric"]: r for r in res["friedman"]}
    # Terminal time: iwpa lower in every block -> wpa 2, iwpa 1.
    assert fr["terminal_time_s"]["mean_ranks"] == [2.0, 1.0]
    # Time to success: (100, 90), (120, 110), (fail, fail) -> wpa (2 + 2 + 1.5)/3, iwpa (1 + 1 + 1.5)/3.
    assert fr["time_to_success_s"]["mean_ranks"] == pytest.approx([5.5 / 3, 3.5 / 3])
    # First plan: (110, 115), (130, 100.5), (inf, 120) -> wpa (1 + 2 + 2)/3, iwpa (2 + 1 + 1)/3.
    assert fr["t0_objective_rank"]["mean_ranks"] == pytest.approx([5 / 3, 4 / 3])
    assert fr["terminal_time_s"]["blocks"] == 3 and math.isnan(fr["terminal_time_s"]["p"])
    assert "needs >= 3 arms" in (out / "friedman.md").read_text()


def test_pairwise_with_a_single_pair_reports_na(tmp_path):
    write_job(tmp_path / "s" / "0", "wpa", 0, JOBS[("wpa", 0)])
    write_job(tmp_path / "s" / "1", "iwpa", 0, JOBS[("iwpa", 0)])
    write_job(tmp_path / "s" / "2", "iwpa", 5, JOBS[("iwpa", 1)])  # no partner
    res = report.build_report([tmp_path / "s"], tmp_path / "out", figures=False, echo=lambda s: None)
    r = _pw(res, "terminal_time_s")
    assert r["n_pairs"] == 1 and r["note"] == "n < 2" and math.isnan(r["p"]) and math.isnan(r["p_holm"])
    assert "n/a" in (tmp_path / "out" / "pairwise.md").read_text()


# --- anytime performance ---------------------------------------------------------------------------------


def test_runtimes_and_ecdf_by_hand(built):
    res, out, _ = built
    at = res["anytime"]
    assert at.refs["paper"].value == 100.0 and at.refs["paper"].source == "--lower-bound"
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
    f = at.ecdf["iwpa"][0.01]
    assert f[g < 40].max() == 0.0 and f[-1] == pytest.approx(1 / 3)
    rows = {(r["arm"], r["target_gap"]): r for r in report.anytime_rows(at)}
    # aRT: evaluations to the target, or in full when missed, over the runs that reached it.
    assert rows[("wpa", 0.1)]["aRT"] == (40 + 30 + 50) / 1
    assert rows[("iwpa", 0.1)]["aRT"] == (20 + 20 + 60) / 1
    assert rows[("iwpa", 0.001)]["aRT"] == math.inf and rows[("iwpa", 0.001)]["reached"] == 0
    ecdf = list(csv.DictReader((out / "ecdf.csv").open()))
    assert {r["target_gap"] for r in ecdf} == {"0.1", "0.01", "0.001"}


def test_convergence_median_band_by_hand(built):
    res, _, _ = built
    c = report.arm_curves(_arm(res, "wpa"), np.array([5.0, 25.0, 60.0]))
    # Before any record every run is worst; at 25: 150, 150, infeasible; at 60: 110, 130, infeasible.
    assert c["median"][0] == math.inf
    assert (c["median"][1], c["q25"][1], c["q75"][1]) == (150.0, 150.0, math.inf)
    assert (c["median"][2], c["q25"][2], c["q75"][2]) == (130.0, 120.0, math.inf)
    assert c["feasible"].tolist() == pytest.approx([0.0, 2 / 3, 2 / 3])


def test_reference_from_convex_or_best_observed(sweep, tmp_path):
    # Without a bound: the best feasible objective seen anywhere (iwpa seed 1: 100.5), said to be so.
    jobs = report.load_jobs([sweep])
    ref = report.references(jobs, None)["paper"]
    assert ref.value == 100.5 and not ref.is_lower_bound and "best feasible" in ref.source
    # A convex run that records a lower bound in plans.csv provides it.
    write_job(tmp_path / "cvx" / "0", "convex", 0, JOBS[("iwpa", 1)],
              params={"constraint_rule": "feasibility"}, lower_bound=99.0)
    write_job(tmp_path / "cvx" / "1", "convex", 1, JOBS[("iwpa", 1)],
              params={"constraint_rule": "feasibility"}, lower_bound=98.0)
    res = report.build_report([sweep, tmp_path / "cvx"], tmp_path / "out", figures=False, echo=lambda s: None)
    ref = res["anytime"].refs["paper"]
    assert ref.value == 99.0 and ref.is_lower_bound and "convex" in ref.source
    md = (tmp_path / "out" / "anytime.md").read_text()
    assert "convex lower bound" in md and "99" in md
    # Three arms now: the Friedman test is defined.
    fr = {r["metric"]: r for r in res["friedman"]}
    assert not math.isnan(fr["terminal_time_s"]["p"])


def test_best_observed_reference_is_stated_in_report(sweep, tmp_path):
    report.build_report([sweep], tmp_path / "out", figures=False, echo=lambda s: None)
    assert "not a lower bound" in (tmp_path / "out" / "report.md").read_text()


# --- arms, ablation, figures -----------------------------------------------------------------------------


def test_ablation_arms_labels_and_grid_figure(tmp_path):
    s = tmp_path / "abl"
    n = 0
    for sp in (True, False):
        for dp in (True, False):
            for seed in (0, 1):
                spec = JOBS[("iwpa", seed)]
                write_job(s / str(n), "iwpa", seed, spec, params=_opt_params("iwpa", sp, dp))
                n += 1
    res = report.build_report([s], tmp_path / "out", echo=lambda x: None)
    labels = [a.label for a in res["arms"]]
    assert "iwpa[step_phase=false,direction_phase=true]" in labels and len(labels) == 4
    assert (tmp_path / "out" / "ablation.png").is_file() and (tmp_path / "out" / "ablation.svg").is_file()
    assert "ablation.png" in (tmp_path / "out" / "report.md").read_text()


def test_conditions_split_arms_and_tests_stay_within_them(tmp_path):
    for iters, sub in ((3, "a"), (10, "b")):
        for n, (key, spec) in enumerate(JOBS.items()):
            write_job(tmp_path / sub / str(n), key[0], key[1], spec, iters=iters)
    res = report.build_report([tmp_path / "a", tmp_path / "b"], tmp_path / "out", figures=False,
                              echo=lambda x: None)
    labels = [a.label for a in res["arms"]]
    assert labels == ["wpa[budget.max_iterations=10]", "wpa[budget.max_iterations=3]",
                      "iwpa[budget.max_iterations=10]", "iwpa[budget.max_iterations=3]"]
    rows = [r for r in res["pairwise"] if r["metric"] == "terminal_time_s"]
    assert len(rows) == 2
    for r in rows:
        assert r["arm_a"].endswith(f"[{r['condition']}]") and r["arm_b"].endswith(f"[{r['condition']}]")
    assert len([r for r in res["friedman"] if r["metric"] == "terminal_time_s"]) == 2


def test_overlapping_sweep_arguments_read_each_job_once(sweep, tmp_path):
    res = report.build_report([sweep, sweep / "batch"], tmp_path / "out", figures=False, echo=lambda x: None)
    assert len(res["jobs"]) == 7 and not res["warnings"]


def test_figures_written(built):
    res, out, _ = built
    for name in ("mission_seed0_wpa", "mission_seed0_iwpa", "convergence_seed0", "convergence_median",
                 "ecdf", "terminal_time"):
        for ext in ("png", "svg"):
            f = out / f"{name}.{ext}"
            assert f.is_file() and f.stat().st_size > 1000, f
    md = (out / "report.md").read_text()
    assert "](mission_seed0_wpa.png)" in md and "](ecdf.png)" in md
    assert not (out / "ablation.png").exists()  # wpa vs iwpa alone is not an ablation
    assert len(res["figures"]) == 6


def test_report_md_holds_the_tables(built):
    _, out, _ = built
    md = (out / "report.md").read_text()
    for part in ("## Summary per arm", "## Pairwise tests", "## Friedman tests", "## Anytime performance",
                 "| `wpa` |", "Sweep directories:"):
        assert part in md


# --- command line ----------------------------------------------------------------------------------------


def test_cli_missing_and_empty_dirs(tmp_path, capsys):
    assert report.main([str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(tmp_path / "nope") in err
    (tmp_path / "empty").mkdir()
    assert report.main([str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(tmp_path / "empty") in err


def test_cli_only_failures_exits_nonzero_but_reports(tmp_path, capsys):
    write_failed(tmp_path / "s" / "0", "wpa", 0)
    assert report.main([str(tmp_path / "s"), "--no-figures"]) == 1
    assert "1 failed" in (tmp_path / "s" / "report" / "report.md").read_text()


def test_end_to_end_real_sweep(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("HYDRA_FULL_ERROR", None)
    sweep_dir = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "metaopt", "-m", "+optimizer=wpa,iwpa", "seed=0,1", "budget.max_iterations=2",
           "optimizer.pack_size=12", "problem.max_time_s=4", "output.plots=false", f"hydra.sweep.dir={sweep_dir}"]
    p = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    p = subprocess.run([sys.executable, "-m", "metaopt.report", str(sweep_dir), "--seed-for-figures", "1"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "4 ok, 0 failed" in p.stdout
    md = (sweep_dir / "report" / "report.md").read_text()
    assert "4 ok, 0 failed" in md and "`wpa`" in md and "`iwpa`" in md
    rows = list(csv.DictReader((sweep_dir / "report" / "tidy.csv").open()))
    assert len(rows) == 4 and {r["arm"] for r in rows} == {"wpa", "iwpa"}
    assert (sweep_dir / "report" / "convergence_seed1.png").is_file()
    # Every job's t = 0 record is read: the median curve spans the evaluations of all runs.
    grid = [float(r["evaluations"]) for r in csv.DictReader((sweep_dir / "report" / "convergence_grid.csv").open())]
    assert min(grid) > 0
    assert stats.quantile(grid, 0.5) > 0
