"""The report compares like with like: a mixed sweep (3 optimizers x 2 functions x 2 dimensions x 5
seeds, real runs saved with metaopt.save_run) is grouped by problem identity, tested and pooled only
within one, aggregated across problems explicitly, and its tables equal the same tables computed by hand
from the result.json files; targets follow each problem's declared optimum; the IOH export has one
function per problem (stable ids) and is read back by IOHanalyzer's rules; labels never make file names
too long; plus a real command-line sweep over problems (slow)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sst
from sweep_files import write_convergence, write_hydra

import metaopt
import metaopt.report as report
from metaopt import stats
from metaopt.registry import problem_defaults
from metaopt.report import ioh, labels
from metaopt.report.anytime import COCO_TARGETS, DECADE_TARGETS

OPTIMIZERS = ("de", "ga", "pso")  # the arms sort alphabetically (no sweep order is known)
FUNCTIONS = ("sphere", "rastrigin")
DIMS = (2, 5)
SEEDS = range(5)
BUDGET = 300


def _quiet(*args, **kw):
    return report.build_report(*args, echo=lambda s: None, **kw)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    root = tmp_path_factory.mktemp("mixed")
    n = 0
    budget = metaopt.Budget(max_evaluations=BUDGET)
    for fname in FUNCTIONS:
        for dim in DIMS:
            params = {**problem_defaults(fname), "dim": dim}
            problem = metaopt.make_problem(fname, **params)
            for oname in OPTIMIZERS:
                opt = metaopt.make(oname)
                for seed in SEEDS:
                    res = opt.minimize(problem, budget, seed)
                    metaopt.save_run(root / "sweep" / str(n), res, problem, problem_name=fname, optimizer=opt,
                                     seed=seed, budget=budget, problem_params=params)
                    n += 1
    return root / "sweep"


@pytest.fixture(scope="module")
def built(mixed, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    rep = _quiet([mixed], out / "report", ioh=out / "ioh")
    return rep, out


def by_hand(sweep: Path) -> pd.DataFrame:
    """Every result.json as a row: identity (problem and its recorded parameters), optimizer, seed,
    objective (inf where infeasible)."""
    rows = []
    for p in sorted(sweep.rglob("result.json")):
        r = json.loads(p.read_text())
        rows.append({"identity": (r["problem"], json.dumps(r["problem_params"], sort_keys=True)),
                     "problem": r["problem"], "dim": r["problem_params"]["dim"], "optimizer": r["optimizer"],
                     "seed": r["seed"], "objective": r["objective"] if r["feasible"] else math.inf,
                     "optimum": r["optimum_value"], "dir": p.parent})
    return pd.DataFrame(rows)


def test_groups_are_problem_identities_and_arms_repeat_across_them(built):
    rep, _ = built
    # no sweep order is known (save_run): problems alphabetically, dimensions as numbers
    assert list(rep.groups) == ["rastrigin(dim=2)", "rastrigin(dim=5)", "sphere(dim=2)", "sphere(dim=5)"]
    for arms in rep.groups.values():
        assert [a.label for a in arms] == list(OPTIMIZERS)  # names the optimizer alone, never the problem
        assert all(len(a.jobs) == len(SEEDS) for a in arms)
    tidy = rep.tidy
    assert {"problem", "problem.dim", "problem.shifted", "problem.rotated", "problem.instance_seed",
            "problem_identity"} <= set(tidy.columns)
    # one identity per group, one group per identity
    assert (tidy.groupby("group")["problem_identity"].nunique() == 1).all()
    assert (tidy.groupby("problem_identity")["group"].nunique() == 1).all()
    assert sorted(tidy["problem.dim"].unique().tolist()) == [2, 5]
    assert (tidy["problem_params_source"] == "result.json").all()


def test_load_has_the_identity_columns(mixed, built):
    rep, _ = built
    df = report.load(mixed)
    cols = ["group", "problem_identity", "arm", "problem", "problem.dim"]
    assert df[cols].equals(rep.tidy[cols])


def test_no_test_compares_jobs_of_different_problems_and_tables_equal_a_hand_computation(mixed, built):
    rep, _ = built
    hand = by_hand(mixed)
    ident_of_group = rep.tidy.groupby("group")["problem_identity"].first()
    tidy = rep.tidy.set_index(["group", "arm", "seed"]).sort_index()
    # every pairwise row: both arms' jobs are of the row's group, and its numbers are those of that
    # problem's result.json files alone (Wilcoxon on the objectives paired by seed)
    pw = rep.pairwise[rep.pairwise.metric == "final_objective_rank"]
    assert len(pw) == 4 * 3 and len(rep.pairwise) == 4 * 3 * 2  # 4 problems x 3 pairs x (objective, feasible)
    across = 0
    for _, r in pw.iterrows():
        ids = {tidy.loc[(r.group, arm)]["problem_identity"].unique().item() for arm in (r.arm_a, r.arm_b)}
        across += len(ids) > 1 or ids != {ident_of_group[r.group]}
        problem, dim = r.group.split("(dim=")
        h = hand[(hand.problem == problem) & (hand.dim == int(dim[:-1]))]
        a = h[h.optimizer == r.arm_a].sort_values("seed")["objective"].to_numpy()
        b = h[h.optimizer == r.arm_b].sort_values("seed")["objective"].to_numpy()
        ref = sst.wilcoxon(a, b)
        assert r.p == pytest.approx(ref.pvalue) and r.statistic == pytest.approx(ref.statistic)
        assert r.value_a == pytest.approx(np.median(a)) and r.value_b == pytest.approx(np.median(b))
    assert across == 0
    # the summary: medians per problem and optimizer
    s = rep.summary.set_index(["group", "arm"])
    for (ident, opt), h in hand.groupby(["identity", "optimizer"]):
        g = f"{ident[0]}(dim={json.loads(ident[1])['dim']})"
        assert s.loc[(g, opt), "final_objective_rank_median"] == pytest.approx(np.median(h.objective))
        assert s.loc[(g, opt), "jobs_ok"] == len(SEEDS)
    # Friedman within each problem over the three optimizers, blocks = seeds
    fr = rep.friedman.set_index("group")
    for g in rep.groups:
        problem, dim = g.split("(dim=")
        h = hand[(hand.problem == problem) & (hand.dim == int(dim[:-1]))]
        cols = [h[h.optimizer == o].sort_values("seed")["objective"].to_numpy() for o in OPTIMIZERS]
        assert fr.loc[g, "p"] == pytest.approx(sst.friedmanchisquare(*cols).pvalue)


def test_across_problems_ranks_and_friedman_by_hand(mixed, built):
    rep, out = built
    hand = by_hand(mixed)
    (ar,) = rep.across_ranks
    assert ar.kind == "static" and ar.metric.name == "final_objective_rank" and ar.arms == list(OPTIMIZERS)
    assert ar.groups == list(rep.groups) and not ar.left_out
    med = np.array([[np.median(hand[(hand.problem == g.split("(")[0]) & (hand.dim == int(g[-2]))
                                    & (hand.optimizer == o)].objective) for o in OPTIMIZERS] for g in ar.groups])
    assert ar.medians == pytest.approx(med)
    ranks = sst.rankdata(med, axis=1)
    assert ar.result.mean_ranks == pytest.approx(ranks.mean(axis=0))
    assert ar.result.pvalue == pytest.approx(sst.friedmanchisquare(*med.T).pvalue)
    tests = pd.read_csv(out / "report" / "across_problems.csv")
    assert tests.loc[0, "problems"] == 4 and tests.loc[0, "statistic_per_problem"] == "median"
    md = (out / "report" / "report.md").read_text()
    assert "## Across problems" in md and "Friedman test over problems (blocks = problems)" in md
    assert "never paired, tested or pooled together" in md


def test_targets_are_relative_to_each_declared_optimum(mixed, built):
    rep, out = built
    for at in rep.anytime:
        assert at.ref.source == "declared optimum of the problem" and at.ref.value == 0.0
        assert at.targets == DECADE_TARGETS and at.all_targets == COCO_TARGETS
        assert at.targets[0] == 100 and at.targets[-1] == pytest.approx(1e-8) and len(COCO_TARGETS) == 51
    # rastrigin's ECDF is not flat at 0 (the old relative targets 0.1/0.01/0.001 on an optimum of 0 were
    # absolute values nobody reached): every run gets below f - f_opt = 100 in dimension 2
    at = next(a for a in rep.anytime if a.group == "rastrigin(dim=2)")
    assert all(at.ecdf[o][100.0][-1] == 1.0 for o in OPTIMIZERS)
    # a runtime by hand from one convergence.csv: the first record with f - 0 <= 10
    hand = by_hand(mixed)
    row = hand[(hand.problem == "rastrigin") & (hand.dim == 2) & (hand.optimizer == "de") & (hand.seed == 0)]
    conv = pd.read_csv(row.iloc[0]["dir"] / "convergence.csv")
    hit = conv[(conv.best_violation == 0) & (conv.best_objective <= 10.0)]
    expect = float(hit.evaluations.iloc[0]) if len(hit) else math.inf
    assert at.runtimes["de"][10.0][0] == expect
    table = pd.read_csv(out / "report" / "anytime.csv")
    assert set(table.precision) == {"f - f_opt"} and len(table) == 4 * 3 * 11


def test_each_problem_gets_its_own_optimum(tmp_path):
    """Two functions of a plug-in (the issue's f1 and f8) with optima 0 and 5: each is measured against
    its own; the report never takes one problem's optimum for another."""
    for n, (fid, opt) in enumerate([(1, 0.0), (1, 0.0), (8, 5.0), (8, 5.0)]):
        write_result(tmp_path / "s" / str(n), "de", n % 2, "my_bbob", {"fid": fid, "dim": 2},
                     objective=opt + 0.05, optimum=opt)
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    refs = {at.group: at.ref.value for at in rep.anytime}
    assert refs == {"my_bbob(fid=1)": 0.0, "my_bbob(fid=8)": 5.0}
    for at in rep.anytime:
        assert at.runtimes["de"][0.1].tolist() == [20.0, 20.0]  # 0.05 above each optimum reaches 0.1


def test_without_a_declared_optimum_the_report_says_per_problem_what_it_uses(tmp_path):
    for n in range(4):
        write_result(tmp_path / "s" / str(n), "de", n % 2, "user_fn", {"dim": 2 + 3 * (n // 2)}, objective=1.0 + n,
                     optimum=None)
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    assert [at.ref.value for at in rep.anytime] == [1.0, 3.0]
    md = (tmp_path / "out" / "anytime.md").read_text()
    for g in ("user_fn(dim=2)", "user_fn(dim=5)"):
        assert f"`{g}`: reference" in md
    assert md.count("best feasible objective observed") == 2 and md.count("not a lower bound") == 2
    assert set(rep.anytime[0].targets) == {0.1, 0.01, 0.001}  # relative gaps: no exact optimum


def test_lower_bound_for_several_problems_is_refused(mixed, tmp_path, capsys):
    assert report.main([str(mixed), "--out", str(tmp_path / "out"), "--lower-bound", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--lower-bound 0: one reference for 4 problems" in err
    assert not (tmp_path / "out").exists()


def test_arm_by_a_problem_parameter_compares_it_as_an_arm(mixed, tmp_path):
    rep = _quiet([mixed], tmp_path / "out", figures=False, arm_by=["optimizer", "problem.dim"])
    assert list(rep.groups) == ["rastrigin", "sphere"]
    assert [a.label for a in rep.groups["sphere"]] == [f"{o}[problem.dim={d}]" for o in OPTIMIZERS for d in DIMS]


# --- runs that do not record their parameters -------------------------------------------------------------


def write_result(d: Path, optimizer: str, seed: int, problem: str, params: dict | None, objective: float,
                 optimum: float | None = 0.0, hydra_params: dict | None = None, opt_params: dict | None = None):
    """A static job as the app writes it; ``params`` is result.json's problem_params (None: not
    recorded), ``hydra_params`` the Hydra config's problem.* (None: no Hydra files)."""
    d.mkdir(parents=True)
    if hydra_params is not None:
        write_hydra(d, optimizer, seed, {"constraint_rule": "feasibility", **(opt_params or {})}, problem,
                    iters=None, extra_cfg=hydra_params)
        cfg = (d / ".hydra" / "config.yaml").read_text().replace("  n_points: 9\n", "").replace(
            "  max_time_s: 300.0\n", "")
        (d / ".hydra" / "config.yaml").write_text(cfg)
    result = {"optimizer": optimizer, "seed": seed, "scenario_seed": 0, "task": "static", "problem": problem,
              "constraint_rule": "feasibility", "optimizer_params": {"constraint_rule": "feasibility",
                                                                     **(opt_params or {})},
              "budget": {"max_evaluations": 100, "max_iterations": None, "max_seconds": None,
                         "deadline_s": None},
              "objective": objective, "violation": 0.0, "feasible": True, "evaluations": 100, "iterations": 3,
              "stop_reason": "max_evaluations", "wall_s": 0.01, "x": [0.0] * int((params or {}).get("dim", 2))}
    if params is not None:
        result["problem_params"] = params
    if optimum is not None:
        result["optimum_value"] = optimum
    (d / "result.json").write_text(json.dumps(result))
    write_convergence(d, [(10, objective + 10, 0.0), (20, objective, 0.0)])
    return d


def test_older_runs_take_their_parameters_from_hydra_and_missing_ones_from_defaults(tmp_path):
    write_result(tmp_path / "s" / "0", "de", 0, "sphere", None, 1.0, hydra_params={"dim": 3})
    write_result(tmp_path / "s" / "1", "de", 1, "sphere", None, 1.0)  # saved without problem_params
    write_result(tmp_path / "s" / "2", "de", 2, "sphere", {"dim": 3, "shifted": False, "rotated": False,
                                                           "instance_seed": 0}, 1.0)
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    tidy = rep.tidy.set_index("seed")
    assert tidy["problem_params_source"].to_dict() == {0: "hydra config", 1: "none", 2: "result.json"}
    assert tidy.loc[0, "problem_defaults_assumed"] == "shifted,rotated,instance_seed"
    assert tidy.loc[1, "problem_defaults_assumed"] == "dim,shifted,rotated,instance_seed"
    # seeds 0 and 2 ran sphere at dim 3; seed 1 is taken at the default dim 10, and said to be
    assert tidy.loc[0, "problem_identity"] == tidy.loc[2, "problem_identity"] != tidy.loc[1, "problem_identity"]
    assert list(rep.groups) == ["sphere(dim=3)", "sphere(dim=10)"]
    md = (tmp_path / "out" / "report.md").read_text()
    assert "do not record every parameter of their problem" in md and "hydra config (1), result.json (1)" in md


def test_a_mission_compares_its_planning_model_as_arms_but_not_its_time_limit(tmp_path):
    from sweep_files import JOBS, write_job

    n = 0
    for margin in (0.0, 600.0):
        for limit in (300.0, 200.0):
            for seed in (0, 1):
                write_job(tmp_path / "s" / str(n), "iwpa", seed, JOBS[("iwpa", seed)],
                          extra_cfg={"threat_margin_m": margin, "max_time_s": limit})
                n += 1
    rep = _quiet([tmp_path / "s"], tmp_path / "out", figures=False)
    assert list(rep.groups) == ["paper(max_time_s=200)", "paper(max_time_s=300)"]
    for arms in rep.groups.values():
        assert [a.label for a in arms] == ["iwpa[problem.threat_margin_m=0]", "iwpa[problem.threat_margin_m=600]"]
    assert set(rep.pairwise.group) == set(rep.groups)


# --- the IOH export ---------------------------------------------------------------------------------------


def test_ioh_export_has_one_file_per_function_and_dimension_and_reads_back(mixed, built):
    rep, out = built
    root = out / "ioh"
    jsons = sorted(p.relative_to(root).as_posix() for p in root.rglob("*.json"))
    assert jsons == [f"{o}/IOHprofiler_f{fid}_{f}.json" for o in OPTIMIZERS
                     for fid, f in ((101, "sphere"), (102, "rastrigin"))]
    dats = sorted(p.relative_to(root).as_posix() for p in root.rglob("*.dat"))
    assert len(dats) == 3 * 2 * 2 and "de/data_f101_sphere/IOHprofiler_f101_DIM5.dat" in dats
    assert not rep.ioh_left_out
    hand = by_hand(mixed)
    for p in root.rglob("*.json"):
        back = ioh.read_ioh(p)  # IOHanalyzer's rules: blocks match runs, version >= 0.3.3
        meta = back["meta"]
        assert meta["algorithm"]["name"] == p.parent.name and meta["suite"] == "metaopt"
        assert [sc["dimension"] for sc in meta["scenarios"]] == list(DIMS)
        assert all(len(sc["runs"]) == len(SEEDS) and {r["instance"] for r in sc["runs"]} == {1}
                   for sc in meta["scenarios"])
        # each block is the run's feasible improvements, from its convergence.csv
        fn = meta["function_name"]
        h = hand[(hand.problem == fn) & (hand.optimizer == meta["algorithm"]["name"])].sort_values(["dim", "seed"])
        for block, (_, row) in zip(back["runs"], h.iterrows(), strict=True):
            conv = pd.read_csv(row["dir"] / "convergence.csv")
            best, imp = math.inf, []
            for e, f, v in zip(conv.evaluations, conv.best_objective, conv.best_violation, strict=True):
                if v == 0 and f < best:
                    best = f
                    imp.append([e, f])
            assert block.shape == (len(imp), 2)
            assert block == pytest.approx(np.array(imp), rel=1e-12, abs=1e-10)


def test_function_ids_are_stable_across_exports_and_hashed_for_other_problems(tmp_path):
    # rastrigin alone: still f102; a plug-in's problem and a built-in at other parameters: hashed ids
    write_result(tmp_path / "a" / "0", "de", 0, "rastrigin", {"dim": 2, "shifted": False, "rotated": False,
                                                              "instance_seed": 0}, 1.0)
    write_result(tmp_path / "a" / "1", "de", 0, "user_fn", {"dim": 4, "radius": 2.5}, 1.0)
    write_result(tmp_path / "a" / "2", "de", 0, "sphere", {"dim": 2, "shifted": True, "rotated": False,
                                                           "instance_seed": 7}, 1.0)
    write_result(tmp_path / "a" / "3", "de", 0, "bbob", {"function": 8, "instance": 3, "dim": 5}, 1.0)
    _quiet([tmp_path / "a"], tmp_path / "out", figures=False, ioh=tmp_path / "ioh1")
    metas = {json.loads(p.read_text())["function_name"]: json.loads(p.read_text())
             for p in (tmp_path / "ioh1").rglob("*.json")}
    assert metas["rastrigin"]["function_id"] == 102
    assert metas["bbob-f8"]["function_id"] == 8 and metas["bbob-f8"]["suite"] == "BBOB"
    assert metas["bbob-f8"]["scenarios"][0]["runs"][0]["instance"] == 3
    assert metas["sphere-shifted-true"]["scenarios"][0]["runs"][0]["instance"] == 8  # instance_seed + 1
    hashed = {metas["user-fn-radius-2-5"]["function_id"], metas["sphere-shifted-true"]["function_id"]}
    assert all(ioh.HASH_BASE <= f < ioh.HASH_BASE + ioh.HASH_SPAN for f in hashed)
    # the same functions in another export, with others beside them: the same ids
    write_result(tmp_path / "b" / "0", "pso", 1, "user_fn", {"dim": 4, "radius": 2.5}, 2.0)
    write_result(tmp_path / "b" / "1", "pso", 1, "user_fn", {"dim": 4, "radius": 9.0}, 2.0)
    _quiet([tmp_path / "b"], tmp_path / "out2", figures=False, ioh=tmp_path / "ioh2")
    ids = {json.loads(p.read_text())["function_name"]: json.loads(p.read_text())["function_id"]
           for p in (tmp_path / "ioh2").rglob("*.json")}
    assert ids["user-fn-radius-2-5"] == metas["user-fn-radius-2-5"]["function_id"] != ids["user-fn-radius-9"]


def test_a_run_left_out_of_the_export_is_counted_and_said(tmp_path):
    write_result(tmp_path / "s" / "0", "de", 0, "user_fn", {"dim": 2}, 1.0)
    d = write_result(tmp_path / "s" / "1", "de", 1, "user_fn", {"dim": 2}, 1.0)
    write_convergence(d, [(10, 5.0, 1.0), (20, 4.0, 0.5)])  # never feasible
    lines = []
    rep = report.build_report([tmp_path / "s"], tmp_path / "out", figures=False, ioh=tmp_path / "ioh",
                              echo=lines.append)
    assert [(j.result["seed"], why) for j, why in rep.ioh_left_out] == [
        (1, "no feasible point in its convergence record")]
    assert any("1 run(s) left out" in ln for ln in lines)
    assert "1 run(s) left out" in (tmp_path / "out" / "report.md").read_text()


# --- file names -------------------------------------------------------------------------------------------


def test_long_labels_give_short_distinct_file_names_listed_in_report_md(tmp_path):
    long_a, long_b = "a" * 700 + "1", "a" * 700 + "2"
    n = 0
    for note in (long_a, long_b):
        for seed in (0, 1):
            for pname in (long_a, long_b):
                write_result(tmp_path / "s" / str(n), "de", seed, "user_fn", {"dim": 2, "label": pname}, 1.0 + n,
                             opt_params={"note": note})
                n += 1
    rep = _quiet([tmp_path / "s"], tmp_path / "out", ioh=tmp_path / "ioh")
    assert len(rep.groups) == 2 and all(len(arms) == 2 for arms in rep.groups.values())
    names = [p.name for p in (tmp_path / "out").iterdir()] + [p.name for p in (tmp_path / "ioh").rglob("*")]
    assert max(len(x.encode()) for x in names) <= 120
    assert len({p for p in (tmp_path / "out").glob("convergence_median_*.png")}) == 2
    assert len(list((tmp_path / "ioh").iterdir())) == 2  # two arms, two folders
    md = (tmp_path / "out" / "report.md").read_text()
    assert "## Long labels" in md and md.count("(IOH folder)") == 2
    for label, name in rep.file_names.items():
        assert len(name) <= 80 and name in md and label.removesuffix(" (IOH folder)") in md
    for arm in rep.arms:  # each long arm label, as figures show it
        assert f"`{labels.shown(arm.label)}`" in md and len(labels.shown(arm.label)) <= labels.MAX_SHOWN


# --- figures ----------------------------------------------------------------------------------------------


def _capture(monkeypatch, module):
    """Keep the figures ``module.save`` is given (drawn, still open) instead of only their files."""
    kept = []
    real = module.save

    def save(fig, out, name):
        kept.append(fig)
        return real(fig, out, name)

    monkeypatch.setattr(module, "save", save)
    return kept


def _inside(fig, artist) -> bool:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    box = artist.get_window_extent(canvas.get_renderer())
    return box.x0 >= 0 and box.y0 >= 0 and box.x1 <= fig.bbox.x1 + 0.5 and box.y1 <= fig.bbox.y1 + 0.5


def test_unconstrained_problems_get_no_feasibility_panel(built, monkeypatch, tmp_path):
    from metaopt.report import figures

    rep, _ = built
    at = rep.anytime[0]
    assert not at.constrained
    kept = _capture(monkeypatch, figures)
    figures.convergence_median_figure(at, rep.groups[at.group], figures.arm_colours(rep.arms), tmp_path, "c")
    (fig,) = kept
    assert len(fig.axes) == 1 and "counts as worst" not in fig.axes[0].get_title()
    assert fig.axes[0].get_ylabel().startswith("f - f_opt")


def test_mission_figures_titles_fit_and_every_group_keeps_its_own(monkeypatch, tmp_path):
    from sweep_files import JOBS, write_job

    from metaopt.uav import report_figures

    n = 0
    for limit in (300.0, 200.0):
        for (name, seed), spec in JOBS.items():
            write_job(tmp_path / "s" / str(n), name, seed, spec, extra_cfg={"max_time_s": limit})
            n += 1
    kept = _capture(monkeypatch, report_figures)
    rep = _quiet([tmp_path / "s"], tmp_path / "out")
    assert len(rep.groups) == 2
    names = [f for _, f in rep.figures]
    assert len(names) == len(set(names))  # no group's figure overwrites another's
    assert {"mission_seed0_paper_max_time_s_200_wpa.png", "mission_seed0_paper_max_time_s_300_wpa.png",
            "success_rate_paper_max_time_s_200.png"} <= set(names)
    success = [f for f in kept if "Wilson" in f.axes[0].get_title()]
    assert len(success) == 2
    for fig in success:
        assert _inside(fig, fig.axes[0].title), fig.axes[0].get_title()


@pytest.mark.slow
def test_a_real_sweep_over_problems_and_dimensions(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("HYDRA_FULL_ERROR", None)
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "metaopt", "-m", "+optimizer=de,pso,ga", "problem=sphere,rastrigin",
           "++problem.dim=2,5", "seed=range(5)", f"budget.max_evaluations={BUDGET}", "output.plots=false",
           f"hydra.sweep.dir={sweep}"]
    p = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    p = subprocess.run([sys.executable, "-m", "metaopt.report", str(sweep), "--no-figures", "--ioh",
                        str(tmp_path / "ioh")], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "60 ok, 0 failed, 0 unreadable; 4 problem(s)" in p.stdout and "0 run(s) left out" in p.stdout
    pw = pd.read_csv(sweep / "report" / "pairwise.csv")
    tidy = pd.read_csv(sweep / "report" / "tidy.csv")
    assert list(dict.fromkeys(tidy.group)) == ["sphere(dim=2)", "sphere(dim=5)", "rastrigin(dim=2)",
                                               "rastrigin(dim=5)"]
    hand = by_hand(sweep)
    for _, r in pw[pw.metric == "final_objective_rank"].iterrows():
        problem, dim = r.group.split("(dim=")
        h = hand[(hand.problem == problem) & (hand.dim == int(dim[:-1]))]
        a = h[h.optimizer == r.arm_a].sort_values("seed")["objective"].to_numpy()
        b = h[h.optimizer == r.arm_b].sort_values("seed")["objective"].to_numpy()
        assert r.p == pytest.approx(sst.wilcoxon(a, b).pvalue)
    assert len(list((tmp_path / "ioh").rglob("*.dat"))) == 12
    assert stats.quantile(tidy.evaluations, 0.5) == BUDGET


def test_a_run_that_records_no_parameter_joins_the_problem_at_its_defaults(tmp_path):
    """The UAV ceiling's runs have no Hydra files and no problem_params: they are paired with the
    sweep's missions of the same problem at its defaults, and said to rely on them."""
    import shutil

    from sweep_files import JOBS, write_job

    for n, ((name, seed), spec) in enumerate(JOBS.items()):
        write_job(tmp_path / "s" / str(n), name, seed, spec)
    for seed in (0, 1, 2):
        d = write_job(tmp_path / "ceiling" / str(seed), "ceiling", seed, JOBS[("iwpa", seed)],
                      params={"constraint_rule": "feasibility"})
        shutil.rmtree(d / ".hydra")
    rep = _quiet([tmp_path / "s", tmp_path / "ceiling"], tmp_path / "out", figures=False)
    assert list(rep.groups) == ["paper"] and [a.label for a in rep.groups["paper"]] == ["ceiling", "iwpa", "wpa"]
    ceiling = rep.tidy[rep.tidy.optimizer == "ceiling"]
    assert (ceiling.problem_params_source == "none").all() and "max_time_s" in ceiling.iloc[0].problem_defaults_assumed
    assert rep.pairwise[rep.pairwise.arm_a == "ceiling"].n_pairs.min() == 3


def test_arm_by_optimizer_exports_the_same_functions(mixed, built, tmp_path):
    """The issue's case: with --arm-by optimizer, rastrigin's runs went into sphere's file."""
    rep, out = built
    _quiet([mixed], tmp_path / "out", figures=False, arm_by=["optimizer"], ioh=tmp_path / "ioh")
    ours = {p.relative_to(tmp_path / "ioh"): p.read_text() for p in (tmp_path / "ioh").rglob("*") if p.is_file()}
    before = {p.relative_to(out / "ioh"): p.read_text() for p in (out / "ioh").rglob("*") if p.is_file()}
    assert ours == before
