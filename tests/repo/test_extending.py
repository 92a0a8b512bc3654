"""docs/extending.md, run: its example files are shown as they are, its Python block and every command
of its bash blocks run (with a small budget appended; the cluster command on submitit_local), and the
plugins load in every kind of job process (this process, joblib workers, submitit jobs)."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from repo_paths import ROOT

PAGE = ROOT / "docs" / "extending.md"
EXAMPLES = ROOT / "docs" / "examples"


def _blocks(kind: str) -> list[str]:
    text = PAGE.read_text()
    return re.findall(rf"```{kind}\n(.*?)```", text, flags=re.S)


def test_the_page_shows_the_example_files_as_they_are():
    from metaopt import docblocks

    names = [n for n in docblocks.block_names(PAGE) if n.startswith("example:")]
    assert names == ["example:docs/examples/my_optimizer.py", "example:docs/examples/my_problem.py",
                     "example:docs/examples/my_task.py"]
    for name in names:
        source = (ROOT / name.removeprefix("example:")).read_text()
        stale = docblocks.check_block(PAGE, name, f"```python\n{source}```\n")
        assert not stale, stale


def _load(path: Path):
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"example_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_optimizer_keeps_the_budget_and_the_seed():
    import metaopt

    _load(EXAMPLES / "my_optimizer.py")
    problem = metaopt.make_problem("rastrigin", dim=4)
    opt = metaopt.make("one_plus_lambda", offspring=7)
    a = opt.minimize(problem, metaopt.Budget(max_evaluations=100), 3)
    b = opt.minimize(problem, metaopt.Budget(max_evaluations=100), 3)
    assert a.evaluations == 100 and a.stop_reason == "max_evaluations"  # 1 + 14 * 7 = 99, then 1 of 7
    assert a.x.tolist() == b.x.tolist() and a.objective == b.objective
    assert a.history.best_objective[-1] < a.history.best_objective[0]  # it improves on its first point
    with pytest.raises(metaopt.ConfigError, match="sigma=0"):
        metaopt.make("one_plus_lambda", sigma=0)
    # the example is registered twice (a plugin module run again): allowed
    _load(EXAMPLES / "my_optimizer.py")


def test_example_problem_is_registered_and_checks_its_parameters():
    import metaopt

    _load(EXAMPLES / "my_problem.py")
    p = metaopt.make_problem("my_function", dim=3, shift=2.0)
    assert p.dim == 3 and "my_function" in metaopt.available_problems()
    out = p.evaluate(p.lower[None, :] * 0 + 2.0)
    assert out.objective.tolist() == [0.0] and out.violation.tolist() == [1.0]  # sum 6 > 5
    with pytest.raises(ValueError, match="dim=0"):
        metaopt.make_problem("my_function", dim=0)
    with pytest.raises(metaopt.ConfigError, match="dimm: not a parameter of problem 'my_function'"):
        metaopt.make_problem("my_function", dimm=3)


def test_example_task_runs_writes_reads_back_and_reports(tmp_path):
    """The user's task through the whole seam: registered, built by its problem, run, its own file read
    back, derived, described, and reported with its own metric."""
    import metaopt
    import metaopt.report as report
    from metaopt.registry import task_class, task_for

    _load(EXAMPLES / "my_task.py")
    task = metaopt.make_problem("moving_sphere", dim=2, stages=3)
    assert isinstance(task, metaopt.Task) and task_class("tracking") is type(task)
    for seed in (0, 1, 2):
        for name in ("de", "pso"):
            out = tmp_path / "sweep" / f"{name}_{seed}"
            summary = task.run(metaopt.make(name), metaopt.Budget(max_evaluations=200), seed, 7, out,
                               {"optimizer": name, "seed": seed, "scenario_seed": 7, "task": "tracking",
                                "problem": "moving_sphere"})
    assert task_for(summary) is type(task) and summary["mean_error"] >= 0
    run = task_for(summary).read_run(out)
    assert len(run.tables["stages.csv"]) == 3 and run.convergence is not None
    assert task.describe(summary).startswith("mean error")
    df = report.load(tmp_path / "sweep")
    assert set(df["kind"]) == {"tracking"} and df["mean_error"].notna().all()
    with pytest.raises(ValueError, match="stages=0"):
        metaopt.make_problem("moving_sphere", stages=0)


SMALL = ["budget.max_evaluations=300", "output.plots=false"]


def _command(line: str, i: int) -> tuple[dict[str, str], list[str]]:
    """The environment and argv of one documented command, made small."""
    words = shlex.split(line)
    env = {}
    while "=" in words[0] and not words[0].startswith("-"):
        k, v = words.pop(0).split("=", 1)
        env[k] = v
    assert words[:2] == ["python", "-m"], line
    words = [sys.executable, *words[1:]]
    if words[2] == "metaopt":
        words = [w.replace("hydra/launcher=slurm", "hydra/launcher=submitit_local") for w in words
                 if not w.startswith("hydra.launcher.partition=")]
        words += SMALL
        if "-m" in words:
            if not any(w.startswith(("hydra.sweep.dir=", "+experiment=")) for w in words):
                words.append(f"hydra.sweep.dir=sweeps/doc{i}")
            if any(w.startswith("+experiment=tune") for w in words):
                words.append("hydra.sweeper.n_trials=2")
        else:
            words.append(f"hydra.run.dir=runs_cli/{i}")
    return env, words


@pytest.mark.slow
def test_every_documented_command_runs(tmp_path):
    shutil.copytree(EXAMPLES, tmp_path / "docs" / "examples")
    commands = [ln.strip() for block in _blocks("bash") for ln in block.splitlines() if ln.strip()]
    assert len(commands) >= 7
    python_blocks = [b for b in _blocks("python") if "save_run" in b]
    assert len(python_blocks) == 1
    base = {**os.environ, "MPLBACKEND": "Agg"}
    base.pop("HYDRA_FULL_ERROR", None)
    # the Python block first: `python -m metaopt.report runs` reads what it saved
    proc = subprocess.run([sys.executable, "-c", python_blocks[0]], cwd=tmp_path, env=base,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert len(list((tmp_path / "runs").glob("*/*/result.json"))) == 6
    for i, line in enumerate(commands):
        env, argv = _command(line, i)
        proc = subprocess.run(argv, cwd=tmp_path, env={**base, **env}, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    # the user's problem is reported like any other: both optimizers, three seeds each, all ok
    import pandas as pd

    df = pd.read_csv(tmp_path / "sweeps" / "my_function" / "report" / "tidy.csv")
    assert sorted(df.groupby("arm").size().tolist()) == [3, 3] and set(df.status) == {"ok"}
    assert set(df.problem) == {"my_function"}
    api = pd.read_csv(tmp_path / "runs" / "report" / "tidy.csv")
    assert len(api) == 6 and set(api.status) == {"ok"} and set(api.problem) == {"sphere"}
    # the tuning sweeps wrote Optuna's best parameters
    for name in ("tune_de", "tune_iwpa"):
        assert (tmp_path / "sweeps" / name / "optimization_results.yaml").is_file(), name


PLUGINS = f"{EXAMPLES / 'my_optimizer.py'},{EXAMPLES / 'my_problem.py'}"


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["basic", "parallel", "submitit_local"])
def test_plugins_load_in_every_job_process(tmp_path, launcher):
    """Three jobs on two workers: a worker runs a second job (the plugin is not loaded twice)."""
    sweep = tmp_path / "sweep"
    args = [sys.executable, "-m", "metaopt", "-m", "+optimizer=one_plus_lambda,de", "problem=my_function",
            "problem.dim=6", "seed=0,1", "budget.max_evaluations=200", "output.plots=false",
            f"hydra/launcher={launcher}", f"hydra.sweep.dir={sweep}"]
    if launcher == "parallel":
        args.append("hydra.launcher.n_jobs=2")
    proc = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "METAOPT_PLUGINS": PLUGINS, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = [json.loads(p.read_text()) for p in sweep.rglob("result.json")]
    assert sorted((r["optimizer"], r["seed"]) for r in res) == [("de", 0), ("de", 1), ("one_plus_lambda", 0),
                                                                ("one_plus_lambda", 1)]
    assert {r["problem"] for r in res} == {"my_function"} and {r["evaluations"] for r in res} == {200}
    assert "finished=4, failed=0, skipped=0" in proc.stderr
