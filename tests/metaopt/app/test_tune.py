"""The tuning sweeper (``hydra/sweeper=tune``, metaopt/app/tuner.py): its search space, what it refuses
before anything runs, and a tuning sweep end to end (several seeds per trial, their mean as the trial's
value, failed trials counted, a SQLite storage that Optuna and optuna-dashboard read back); then the
tuning metrics of finished runs (metaopt.app.tune.metric_value), defined and undefined."""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import textwrap
import wsgiref.util
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from metaopt import ConfigError
from metaopt.app import tuner

optuna = pytest.importorskip("optuna")


def test_search_space_follows_hydras_grammar():
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    space, fixed, prefixes = tuner.search_space([
        "optimizer.mutation=interval(0.1, 1.0)", "++optimizer.step_factor=tag(log, interval(1.0, 1000.0))",
        "optimizer.population_size=range(10, 51, 10)", "optimizer.strategy=rand1bin,best1bin",
        "optimizer.max_iterations=interval(2, 9)", "budget.max_evaluations=500", "seed=3"])
    assert space["optimizer.mutation"] == FloatDistribution(0.1, 1.0)
    assert space["optimizer.step_factor"] == FloatDistribution(1.0, 1000.0, log=True)
    assert prefixes["optimizer.step_factor"] == "++"  # written back as typed, named without it
    assert space["optimizer.population_size"] == IntDistribution(10, 50, step=10)  # range excludes 51
    assert space["optimizer.strategy"] == CategoricalDistribution(["rand1bin", "best1bin"])
    assert space["optimizer.max_iterations"] == IntDistribution(2, 9)
    assert fixed == ["budget.max_evaluations=500", "seed=3"]


@pytest.mark.parametrize("argument, needle", [
    ("seed=0,1", "seed=0,1: a tuning sweep runs tune.seeds seeds per trial"),
    ("optimizer.mutation=glob(*)", "not a search dimension"),
])
def test_what_the_search_space_refuses(argument, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(").replace(")", r"\)").replace("*", r"\*")):
        tuner.search_space([argument])


def _master(**tune):
    sweeper = {"direction": "minimize", "sampler": "tpe", "n_trials": 2, "n_jobs": 1, "params": {}}
    return OmegaConf.create({"hydra": {"sweeper": sweeper},
                             "tune": {"metric": "objective", "seeds": 1, "aggregate": "mean", **tune}})


@pytest.mark.parametrize("change, needle", [
    ({"metric": None}, "hydra/sweeper=tune needs tune.metric=NAME"),
    ({"seeds": 0}, "tune.seeds=0: must be a positive integer"),
    ({"aggregate": "max"}, "tune.aggregate='max': allowed values are mean, median"),
])
def test_a_tuning_sweep_refuses_in_one_line(change, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(")):
        tuner.check(_master(**change), [])
    master = _master()
    master.hydra.sweeper.direction = "up"
    with pytest.raises(ConfigError, match="hydra.sweeper.direction='up': allowed values are minimize, maximize"):
        tuner.check(master, [])


# --- end to end ----------------------------------------------------------------------------------------

HALF = textwrap.dedent("""
    from dataclasses import dataclass
    import metaopt

    @metaopt.register("tune_half")
    @dataclass(kw_only=True)
    class TuneHalf(metaopt.Optimizer):
        pack_size: int = 10

        def _search(self, ev, rng):
            if self.pack_size > 12:
                raise RuntimeError("pack sizes above 12 fail")
            while True:
                ev(ev.uniform(rng, self.pack_size))
                ev.end_iteration()
""")


def _run(args, cwd, env=None):
    full = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    full.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run([sys.executable, "-m", "metaopt", *args], cwd=cwd, env=full, capture_output=True,
                          text=True, timeout=600)


@pytest.mark.slow
def test_a_tuning_sweep_end_to_end(tmp_path: Path):
    plugin = tmp_path / "half.py"
    plugin.write_text(HALF)
    sweep, db = tmp_path / "sweep", tmp_path / "tune.db"
    storage = f"sqlite:///{db}"
    args = ["-m", "+optimizer=tune_half", "problem=sphere", "budget.max_evaluations=60", "hydra/sweeper=tune",
            "tune.metric=objective", "tune.seeds=3", "optimizer.pack_size=range(5, 21)",
            "hydra.sweeper.n_trials=6", "hydra.sweeper.n_jobs=2", "hydra.sweeper.sampler=random",
            "hydra.sweeper.study_name=half", f"hydra.sweeper.storage={storage}", f"hydra.sweep.dir={sweep}"]
    proc = _run(args, tmp_path, {"METAOPT_PLUGINS": str(plugin)})
    assert proc.returncode == 0, proc.stderr[-3000:]

    study = optuna.load_study(study_name="half", storage=storage)
    trials = study.trials
    assert len(trials) == 6
    failed = [t for t in trials if t.state == optuna.trial.TrialState.FAIL]
    complete = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert failed and complete  # the seed of the random sampler draws both sides of 12
    assert all(t.params["optimizer.pack_size"] > 12 for t in failed)
    assert all(t.params["optimizer.pack_size"] <= 12 for t in complete)
    assert f"6 trials, {len(complete)} complete, {len(failed)} failed" in proc.stdout
    assert f"failed={3 * len(failed)}" in proc.stderr  # the progress bar counts the failed jobs

    # three jobs per trial, seeds 0, 1, 2, each with its own files; the value is their mean objective
    for t in complete:
        jobs = t.user_attrs["jobs"]
        results = [json.loads((sweep / str(j) / "result.json").read_text()) for j in jobs]
        assert [r["seed"] for r in results] == [0, 1, 2]
        assert {r["optimizer_params"]["pack_size"] for r in results} == {t.params["optimizer.pack_size"]}
        assert t.user_attrs["values"] == [r["objective"] for r in results]
        assert t.value == pytest.approx(statistics.fmean(r["objective"] for r in results), rel=1e-12)
    for t in failed:
        assert "pack sizes above 12 fail" in t.user_attrs["failure"]
        assert all((sweep / str(j) / "error.txt").is_file() for j in t.user_attrs["jobs"])

    summary = OmegaConf.load(sweep / "optimization_results.yaml")
    assert summary.failed_this_sweep == len(failed) and summary.complete_this_sweep == len(complete)
    assert summary.best_value == study.best_value and summary.seeds_per_trial == 3

    # optuna-dashboard reads the same storage (its WSGI app, no server)
    dashboard = pytest.importorskip("optuna_dashboard")
    app = dashboard.wsgi(storage)
    environ: dict = {}
    wsgiref.util.setup_testing_defaults(environ)
    environ["PATH_INFO"] = "/api/studies"
    status = []
    listed = json.loads(b"".join(app(environ, lambda s, h, *a: status.append(s))))["study_summaries"]
    assert status == ["200 OK"] and [s["study_name"] for s in listed] == ["half"]
    environ["PATH_INFO"] = f"/api/studies/{listed[0]['study_id']}"
    detail = json.loads(b"".join(app(environ, lambda s, h, *a: status.append(s))))
    assert status[-1] == "200 OK" and len(detail["trials"]) == 6
    assert [t["values"] for t in detail["best_trials"]] == [[study.best_value]]


# --- faults: tuning metrics of finished runs ----------------------------------------------------------------


MISSION = {"outcome": "shot_down", "terminal_time_s": 27.0, "first_plan": {
    "objective": 100.0, "paper_cost": 120.0, "feasible": True}}


STATIC = {"objective": 4.0, "feasible": True, "optimum_value": 0.0, "paper_cost": 110.0}


@pytest.mark.parametrize("summary, metric, bound, expected", [
    (MISSION, "objective", None, 100.0),
    (MISSION, "success", None, 0.0),
    (MISSION, "time_to_success_s", None, math.inf),
    (MISSION, "t0_gap", 100.0, 0.2),
    ({**MISSION, "first_plan": {**MISSION["first_plan"], "feasible": False}}, "t0_gap", 100.0, math.inf),
    (STATIC, "objective", None, 4.0),
    (STATIC, "gap_to_optimum", None, 4.0),
    (STATIC, "t0_gap", 100.0, 0.1),
    ({**STATIC, "objective": None}, "objective", None, math.inf),
])
def test_metric_values(summary, metric, bound, expected):
    from metaopt.app.tune import metric_value
    from metaopt.registry import task_for

    assert metric_value(summary, metric, task_for(summary), bound) == pytest.approx(expected)


@pytest.mark.parametrize("summary, metric, bound", [
    ({"outcome": "success", "terminal_time_s": 1.0, "first_plan": None}, "objective", None),
    (MISSION, "t0_gap", None),
    ({**STATIC, "optimum_value": None}, "gap_to_optimum", None),
])
def test_undefined_metrics_fail_the_job_with_the_reason(summary, metric, bound):
    from metaopt.app.tune import metric_value
    from metaopt.registry import task_for

    with pytest.raises(ValueError, match=metric):
        metric_value(summary, metric, task_for(summary), bound)
