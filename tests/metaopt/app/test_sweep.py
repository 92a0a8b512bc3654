"""Sweeps end to end: progress lines, resume, a failing job, user plugins, launchers, experiments; then
their faults: the jobs expanded and checked before launching (metaopt.app.expand), the sweep's log
(metaopt.app.progress), job and sweep folders that cannot be written."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from app_configs import master as _master
from app_configs import run_metaopt as _run

from metaopt.app import expand, progress

SMALL = ["budget.max_iterations=1", "optimizer.pack_size=10", "problem.max_time_s=2"]

PLUGIN = textwrap.dedent(
    """
    from dataclasses import dataclass

    import metaopt


    @metaopt.register("plugin_random")
    @dataclass(kw_only=True)
    class PluginRandom(metaopt.Optimizer):
        pack_size: int = 10

        def _search(self, ev, rng):
            while True:
                ev(ev.uniform(rng, self.pack_size))
                ev.end_iteration()


    @metaopt.register("plugin_broken")
    @dataclass(kw_only=True)
    class PluginBroken(metaopt.Optimizer):
        pack_size: int = 10

        def _search(self, ev, rng):
            raise RuntimeError("this optimizer always fails")
    """
)


def run(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "metaopt", *args], cwd=cwd, capture_output=True,
                          text=True, env={**os.environ, **(env or {})}, timeout=300)


def results(sweep: Path) -> dict[str, dict]:
    return {p.parent.name: json.loads(p.read_text()) for p in sweep.glob("*/result.json")}


def log_lines(sweep: Path) -> list[list[str]]:
    """The sweep's log, one list of fields per job: time, number, status, overrides, detail."""
    return [ln.split("\t") for ln in (sweep / "sweep.log").read_text().splitlines()]


def bar_states(stderr: str) -> list[str]:
    """Every state the progress bar was drawn in (tqdm redraws with carriage returns)."""
    return [s.strip() for s in stderr.replace("\r", "\n").splitlines() if s.strip().startswith("sweep:")]


@pytest.mark.slow
def test_progress_bar_sweep_log_and_resume(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    args = ["-m", "+optimizer=wpa,iwpa", "seed=0,1", *SMALL, f"hydra.sweep.dir={sweep}"]
    first = run(args, tmp_path)
    assert first.returncode == 0, first.stderr
    # no per-replan line and no per-job launch line on the console: one bar, then one summary line
    assert "t=    0 s" not in first.stdout + first.stderr and "#0 :" not in first.stdout
    states = bar_states(first.stderr)
    assert states[-1].startswith("sweep: 100%") and "4/4" in states[-1]
    assert "finished=4, failed=0, skipped=0" in states[-1]
    running = [s for s in states if "finished=" in s and "/4" in s and not s.startswith(("sweep:   0%",
                                                                                         "sweep: 100%"))]
    assert all("<" in s for s in running)  # an ETA while running (drawn at most every 2 s off a terminal)
    assert f"sweep {sweep}: 4 jobs ended in" in first.stdout
    assert "4 finished, 0 failed, 0 skipped" in first.stdout
    rows = log_lines(sweep)
    assert sorted(int(r[1]) for r in rows) == [0, 1, 2, 3] and {r[2] for r in rows} == {"finished"}
    assert all(r[4] == "timeout at t=2.0 s" for r in rows)
    # ... while each job's own log keeps its replan lines
    assert "t=    1 s" in (sweep / "0" / "metaopt.log").read_text()
    before = results(sweep)
    assert len(before) == 4

    # Lose one job's result, as an interrupted sweep would; resume reruns only that one.
    (sweep / "2" / "result.json").unlink()
    stamps = {k: (sweep / k / "result.json").stat().st_mtime_ns for k in before if k != "2"}
    second = run([*args, "resume=true"], tmp_path)
    assert second.returncode == 0, second.stderr
    assert "finished=1, failed=0, skipped=3" in bar_states(second.stderr)[-1]
    assert "1 finished, 0 failed, 3 skipped" in second.stdout
    new_rows = log_lines(sweep)[4:]  # the log keeps the first sweep's lines; the bar counts the new ones
    assert sorted((int(r[1]), r[2]) for r in new_rows) == [(0, "skipped"), (1, "skipped"), (2, "finished"),
                                                           (3, "skipped")]
    assert {k: (sweep / k / "result.json").stat().st_mtime_ns for k in stamps} == stamps
    after = results(sweep)
    assert after["2"]["evaluations"] == before["2"]["evaluations"]
    assert after["2"]["terminal_time_s"] == before["2"]["terminal_time_s"]


@pytest.mark.slow
def test_verbose_sweep_shows_the_replan_lines(tmp_path: Path) -> None:
    proc = run(["-m", "+optimizer=wpa", *SMALL, "hydra.verbose=metaopt", f"hydra.sweep.dir={tmp_path / 's'}"],
               tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "t=    1 s" in proc.stdout + proc.stderr


@pytest.mark.slow
def test_resume_reruns_a_job_whose_config_changed(tmp_path: Path) -> None:
    out = tmp_path / "run"
    base = ["+optimizer=wpa", *SMALL, f"hydra.run.dir={out}"]
    assert run(base, tmp_path).returncode == 0
    first = json.loads((out / "result.json").read_text())
    changed = run([*base, "seed=5", "resume=true"], tmp_path)
    assert changed.returncode == 0, changed.stderr
    second = json.loads((out / "result.json").read_text())
    assert second["seed"] == 5 and second["config_hash"] != first["config_hash"]


@pytest.mark.slow
def test_failing_job_leaves_error_file_and_keeps_the_others(tmp_path: Path) -> None:
    plugin = tmp_path / "my_plugins.py"
    plugin.write_text(PLUGIN)
    sweep = tmp_path / "sweep"
    proc = run(["-m", "+optimizer=plugin_random,plugin_broken", "budget.max_iterations=2",
                "problem.max_time_s=2", f"hydra.sweep.dir={sweep}"], tmp_path,
               env={"METAOPT_PLUGINS": str(plugin)})
    assert proc.returncode != 0  # the sweep reports the failure
    assert json.loads((sweep / "0" / "result.json").read_text())["outcome"] == "timeout"
    error = (sweep / "1" / "error.txt").read_text()
    assert error.splitlines()[0] == "RuntimeError: this optimizer always fails"
    assert not (sweep / "1" / "result.json").exists()
    assert "job #1 failed: RuntimeError: this optimizer always fails" in proc.stderr
    assert "finished=1, failed=1, skipped=0" in bar_states(proc.stderr)[-1]
    assert "1 finished, 1 failed, 0 skipped" in proc.stdout
    assert "Traceback" not in proc.stderr  # it is in error.txt


@pytest.mark.slow
def test_plugin_optimizer_runs_and_is_validated(tmp_path: Path) -> None:
    plugin = tmp_path / "my_plugins.py"
    plugin.write_text(PLUGIN)
    env = {"METAOPT_PLUGINS": str(plugin)}
    ok = run(["+optimizer=plugin_random", "budget.max_evaluations=35", "problem=paper_t0",
              f"hydra.run.dir={tmp_path / 'run'}"], tmp_path, env)
    assert ok.returncode == 0, ok.stderr
    assert json.loads((tmp_path / "run" / "result.json").read_text())["evaluations"] == 35
    bad = run(["+optimizer=plugin_random", "optimizer.pack_size=abc",
               f"hydra.run.dir={tmp_path / 'bad'}"], tmp_path, env)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "pack_size=abc" in bad.stderr and not (tmp_path / "bad").exists()
    missing = run(["+optimizer=wpa"], tmp_path, {"METAOPT_PLUGINS": str(tmp_path / "nope.py")})
    assert missing.returncode == 2 and "nope.py" in missing.stderr


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["submitit_local", "parallel"])
def test_launchers(tmp_path: Path, launcher: str) -> None:
    sweep = tmp_path / "sweep"
    proc = run(["-m", "+optimizer=wpa,iwpa", *SMALL, f"hydra/launcher={launcher}",
                f"hydra.sweep.dir={sweep}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    res = results(sweep)
    assert sorted(r["optimizer"] for r in res.values()) == ["iwpa", "wpa"]


@pytest.mark.slow
def test_ablation_experiment_config(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    proc = run(["-m", "+experiment=ablation", "seed=0", "budget.max_iterations=1", "problem.max_time_s=1",
                f"hydra.sweep.dir={sweep}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    flags = sorted((r["optimizer_params"]["step_phase"], r["optimizer_params"]["direction_phase"])
                   for r in results(sweep).values())
    assert flags == [(False, False), (False, True), (True, False), (True, True)]
    # both factors off is WPA: the same plan as wpa with the same seed
    wpa = run(["+optimizer=wpa", "seed=0", "budget.max_iterations=1", "problem.max_time_s=1",
               f"hydra.run.dir={tmp_path / 'wpa'}"], tmp_path)
    assert wpa.returncode == 0, wpa.stderr
    ref = json.loads((tmp_path / "wpa" / "result.json").read_text())
    off = next(r for r in results(sweep).values()
               if not r["optimizer_params"]["step_phase"] and not r["optimizer_params"]["direction_phase"])
    assert off["first_plan"] == {**ref["first_plan"], "wall_s": off["first_plan"]["wall_s"]}
    assert off["terminal_time_s"] == ref["terminal_time_s"]


@pytest.mark.slow
def test_reference_lower_bound_in_plans_csv(tmp_path: Path) -> None:
    import csv

    out = tmp_path / "run"
    proc = run(["+optimizer=iwpa", "reference.lower_bound=true", "problem=paper_literal", "problem.max_time_s=2",
                "optimizer.pack_size=30", "budget.max_iterations=20", f"hydra.run.dir={out}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader((out / "plans.csv").open()))
    assert {r["t"] for r in rows} == {"0", "1"}
    for r in rows:
        lb = float(r["lower_bound"])
        assert 7000 < lb
        if r["feasible"] == "1":
            assert lb <= float(r["paper_cost"])
    assert json.loads((out / "result.json").read_text())["reference_lower_bound"] is True


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, needle",
    [
        (["+optimizer=convex", "problem=sphere"], "convex solves plans of the UAV problem only"),
        (["+optimizer=wpa", "problem.max_time_s=2.5"], "problem.max_time_s=2.5"),
    ],
)
def test_mismatches_are_one_line_errors_before_running(tmp_path: Path, args: list[str], needle: str) -> None:
    proc = run([*args, f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and needle in proc.stderr
    assert not (tmp_path / "run").exists()


def test_integral_float_budget_is_a_count() -> None:
    import metaopt
    from metaopt import make_problem as make_static

    budget = metaopt.Budget(max_evaluations=130.0)
    assert budget.max_evaluations == 130 and isinstance(budget.max_evaluations, int)
    res = metaopt.make("de").minimize(make_static("sphere", dim=5), budget, 0)
    assert res.evaluations == 130


@pytest.mark.slow
def test_a_sweep_over_problems_sets_their_keys_and_checks_them(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    common = ["-m", "+optimizer=de", "budget.max_evaluations=100"]
    proc = run([*common, "problem=sphere,rastrigin", "problem.dim=10", f"hydra.sweep.dir={sweep}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    got = sorted((r["problem"], r["problem_params"]["dim"], len(r["x"])) for r in results(sweep).values())
    assert got == [("rastrigin", 10, 10), ("sphere", 10, 10)]
    assert not list(sweep.glob("*/*.png"))  # a sweep's jobs draw no figures unless output.plots=true
    for args, needle in [
        (["problem=sphere,paper_t0", "problem.dim=10"], "problem.dim: not a parameter of problem 'paper_t0'"),
        (["problem=sphere,rastrigin", "problem.dim=abc"], "problem.dim=abc: Value 'abc'"),  # still typed
        (["problem=sphere,rastrigin", "problem.dimm=3"], "(did you mean 'dim'?)"),
    ]:
        out = tmp_path / "bad"
        bad = run([*common, *args, f"hydra.sweep.dir={out}"], tmp_path)
        assert bad.returncode == 2, bad.stderr
        assert bad.stderr.strip().splitlines() == [bad.stderr.strip()] and needle in bad.stderr, bad.stderr
        assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("problems, figures", [
    (["problem=sphere,paper_t0"], {"convergence.png"}),
    (["problem=paper", "problem.max_time_s=2", "seed=0,1"], {"convergence.png", "mission.png"}),
])
def test_a_sweeps_figures_are_drawn_on_demand_as_the_job_would_have_drawn_them(tmp_path: Path, problems,
                                                                               figures) -> None:
    from metaopt.app import draw

    common = ["-m", "+optimizer=de", *problems, "budget.max_evaluations=60"]
    drawn, kept = tmp_path / "drawn", tmp_path / "kept"
    plain = run([*common, f"hydra.sweep.dir={drawn}"], tmp_path)
    assert plain.returncode == 0, plain.stderr
    assert not list(drawn.glob("*/*.png"))  # off by default in a sweep
    explicit = run([*common, "output.plots=true", f"hydra.sweep.dir={kept}"], tmp_path)
    assert explicit.returncode == 0, explicit.stderr
    assert draw.main([str(drawn)]) == 0
    for job in ("0", "1"):
        names = sorted(p.name for p in (kept / job).glob("*.png"))
        assert names and names == sorted(p.name for p in (drawn / job).glob("*.png"))
        for name in names:  # the same figures, byte for byte, drawn by the same task from the same files
            assert (kept / job / name).read_bytes() == (drawn / job / name).read_bytes(), (job, name)
    assert {p.name for p in kept.glob("*/*.png")} == figures

    (drawn / "1" / "result.json").write_text("{not json")
    assert draw.main([str(drawn)]) == 1  # one bad job named, the other drawn again
    with pytest.raises(SystemExit) as info:
        draw.main([str(tmp_path / "nope")])
    assert info.value.code == 2
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit) as info:
        draw.main([str(tmp_path / "empty")])
    assert info.value.code == 2


# --- faults: the jobs of a sweep expanded and checked before launching, and the sweep's log -----------------


def test_job_overrides_follow_the_basic_sweeper():
    jobs = expand.job_overrides(_master(["+optimizer=wpa,iwpa", "seed=range(3)", "problem.max_time_s=2"]))
    assert len(jobs) == 6 and jobs[0] == ["+optimizer=wpa", "seed=0", "problem.max_time_s=2"]
    exp = expand.job_overrides(_master(["+experiment=compare", "scenario_seed=0,1"]))
    assert len(exp) == 12  # 6 optimizers from the experiment's params x the command line's 2 seeds
    assert expand.sweep_size(_master(["+experiment=compare"])) == 60


def test_tuning_sweeps_check_both_ends_of_every_interval():
    master = _master(["+experiment=tune_de"])
    jobs = expand.job_overrides(master)
    assert sorted(j[0] for j in jobs) == ["optimizer.mutation=0.1"] * 2 + ["optimizer.mutation=1.0"] * 2
    assert expand.sweep_size(master) == 40 * 3  # n_trials x tune.seeds


def test_representatives_cover_every_config_and_leave_literal_seeds_to_a_number_check():
    jobs = expand.job_overrides(_master(["+optimizer=wpa,iwpa", "seed=range(10)", "scenario_seed=0,1"]))
    reps = expand.representatives(jobs)
    assert len(jobs) == 40 and len(reps) == 2  # one per config: the seeds are plain integers
    assert {j[0] for j in reps} == {"+optimizer=wpa", "+optimizer=iwpa"}
    assert expand.check_literal_seeds(jobs) is None
    # a seed that is not a plain integer is composed with the others (Hydra then checks its type)
    odd = [["+optimizer=de", "seed=0"], ["+optimizer=de", "seed=abc"], ["+optimizer=de", "seed=1"]]
    assert expand.representatives(odd) == odd[:2]
    bad = expand.check_literal_seeds([["+optimizer=de", "seed=0"], ["+optimizer=de", "scenario_seed=-3"]])
    assert bad.startswith("scenario_seed=-3: seeds must be integers >= 0") and "\n" not in bad


def test_sweep_log_lines_and_an_unwritable_log(tmp_path):
    assert progress.record_job(tmp_path, 3, "failed", ["+optimizer=de", "seed=1"], "a\tb\nc")
    (line,) = (tmp_path / progress.SWEEP_LOG).read_text().splitlines()
    assert line.split("\t")[1:] == ["3", "failed", "+optimizer=de seed=1", "a b c"]
    assert not progress.record_job(tmp_path / "missing" / "dir", 1, "finished", [], "x")


# --- faults: sweep folders that cannot be written, and jobs refused before launching (subprocesses) ---------


JOB_DIR_FAULTS = {
    "job_dir_is_a_file": lambda j: j.write_text("x"),
    "hydra_is_a_file": lambda j: (j.mkdir(), (j / ".hydra").write_text("x")),
    "log_is_a_directory": lambda j: (j / "metaopt.log").mkdir(parents=True),
    "result_is_a_directory": lambda j: (j / "result.json" / "x").mkdir(parents=True),
    "error_and_result_are_directories": lambda j: ((j / "result.json" / "x").mkdir(parents=True),
                                                   (j / "error.txt").mkdir()),
}


@pytest.fixture(scope="module")
def job_dir_faults(tmp_path_factory):
    procs = {}
    for case, make in JOB_DIR_FAULTS.items():
        d = tmp_path_factory.mktemp(case)
        (d / "sweep").mkdir()
        make(d / "sweep" / "1")
        procs[case] = (d, _run(["-m", "+optimizer=de", "problem=sphere", "seed=0,1,2",
                                "budget.max_evaluations=50", "output.plots=false",
                                f"hydra.sweep.dir={d / 'sweep'}"], d))
    return {k: (d, *p.communicate(timeout=300), p.returncode) for k, (d, p) in procs.items()}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(JOB_DIR_FAULTS))
def test_a_job_folder_that_cannot_be_written_fails_alone(job_dir_faults, case):
    d, out, err, code = job_dir_faults[case]
    s = d / "sweep"
    assert code == 1  # the sweep says a job failed...
    for ok in ("0", "2"):  # ... and the others ran and kept their results
        assert (s / ok / "result.json").is_file(), (case, err[-2000:])
    rows = [ln.split("\t") for ln in (s / "sweep.log").read_text().splitlines()]
    assert sorted((r[1], r[2]) for r in rows) == [("0", "finished"), ("1", "failed"), ("2", "finished")]
    reason = next(r[4] for r in rows if r[1] == "1")
    error_txt = s / "1" / "error.txt"
    if error_txt.is_file():
        assert reason.split(";")[0] in error_txt.read_text()
    else:  # the reason is in the sweep's log, saying why error.txt could not be written
        assert "error.txt cannot be written" in reason
    assert "job #1 failed" in err and "finished=2, failed=1, skipped=0" in err
    assert "Traceback" not in err


@pytest.mark.slow
def test_an_unwritable_sweep_folder_is_one_line_before_anything_runs(tmp_path):
    (tmp_path / "f").write_text("x")
    p = _run(["-m", "+optimizer=de", "problem=sphere", "seed=0,1", f"hydra.sweep.dir={tmp_path / 'f' / 's'}"],
             tmp_path)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 2 and err.strip().splitlines() == [err.strip()]
    assert "hydra.sweep.dir=" in err and "is not a directory" in err


@pytest.mark.slow
@pytest.mark.parametrize("args, needle", [
    (["+optimizer=de", "problem.max_time_s=inf", "seed=0,1"], "problem.max_time_s=inf"),
    (["+optimizer=de,pso", "optimizer.mutation=5"], "optimizer.mutation=5"),
    (["+optimizer=de", "problem=sphere", "seed=0,-1"], "seed=-1"),
    (["+optimizer=de", "budget.evaluations_per_plan=5,-5"], "budget.evaluations_per_plan=-5"),
    (["optimizer=de", "seed=0,1"], "write +optimizer=de"),
    (["+optimizer=de", "reference.lower_bound=true", "problem.encoding=equal_step",
      "problem.threat_model=static,robust"], "robust"),
])
def test_a_sweep_checks_every_job_before_launching(tmp_path, args, needle):
    p = _run(["-m", *args, f"hydra.sweep.dir={tmp_path / 's'}"], tmp_path)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 2, err
    assert err.strip().splitlines() == [err.strip()] and needle in err
    assert not (tmp_path / "s").exists()  # nothing written
