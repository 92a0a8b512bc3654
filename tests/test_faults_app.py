"""Fault injection at the app's boundaries, grouped by boundary:

1. a config's values (every planning, mission, plan, budget, seed, output, reference and tuning key):
   one-line ConfigError naming the key, as the command line prints it (in process: compose + build_job);
2. what Hydra refuses while composing (a group without +, an unknown key): one line with a hint;
3. the registries (problems and optimizers): misuse, conflicts, re-registration;
4. plugins: idempotent loading, a broken plugin, a missing file;
5. sweeps: the jobs expanded and checked before launching, the sweep's log;
6. places that cannot be written: the probe, single runs and sweep jobs (subprocesses);
7. tuning metrics of finished runs.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

import metaopt
from metaopt import ConfigError, registry
from metaopt.app import cli, errors, expand, plugins, progress
from metaopt.app.job import build_job
from metaopt.app.schema import register_configs

register_configs()


def _compose(overrides):
    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def _one_line_error(overrides):
    with pytest.raises(ConfigError) as info:
        build_job(_compose(overrides))
    msg = str(info.value)
    assert "\n" not in msg and msg, msg
    return msg


# --- 1. values of a config -----------------------------------------------------------------------------

BAD_VALUES = [
    # the mission's own parameters
    ("problem.max_time_s=inf", "problem.max_time_s=inf"),
    ("problem.max_time_s=nan", "problem.max_time_s=nan"),
    ("problem.max_time_s=-1", "problem.max_time_s=-1"),
    ("problem.max_time_s=0", "problem.max_time_s=0"),
    ("problem.max_time_s=2.5", "problem.max_time_s=2.5"),
    ("problem.control_period_s=0", "problem.control_period_s=0"),
    ("problem.control_period_s=inf", "problem.control_period_s=inf"),
    ("problem.control_period_s=nan", "problem.control_period_s=nan"),
    ("problem.control_period_s=0.5", "problem.control_period_s=0.5"),
    ("problem.n_points=0", "problem.n_points=0"),
    ("problem.n_points=-3", "problem.n_points=-3"),
    # the planning model
    ("problem.threat_margin_m=nan", "problem.threat_margin_m=nan"),
    ("problem.threat_margin_m=inf", "problem.threat_margin_m=inf"),
    ("problem.threat_margin_m=-1", "problem.threat_margin_m=-1"),
    ("problem.horizon_m=-1", "problem.horizon_m=-1"),
    ("problem.horizon_m=0", "problem.horizon_m=0"),
    ("problem.horizon_m=inf", "problem.horizon_m=inf"),
    ("problem.horizon_m=nan", "problem.horizon_m=nan"),
    ("problem.heading_step_m=0", "problem.heading_step_m=0"),
    ("problem.heading_step_m=inf", "problem.heading_step_m=inf"),
    ("problem.fallback_horizon_s=0", "problem.fallback_horizon_s=0"),
    ("problem.fallback_horizon_s=601", "problem.fallback_horizon_s=601"),
    ("problem.fallback_horizon_s=nan", "problem.fallback_horizon_s=nan"),
    ("problem.robust_horizon_s=0", "problem.robust_horizon_s=0"),
    ("problem.robust_horizon_s=inf", "problem.robust_horizon_s=inf"),
    ("problem.threat_model=moving", "problem.threat_model='moving'"),
    ("problem.target_model=x", "problem.target_model='x'"),
    ("problem.encoding=polar", "problem.encoding='polar'"),
    ("problem.fallback=panic", "problem.fallback='panic'"),
    ("problem.fallback_threat_model=x", "problem.fallback_threat_model='x'"),
    # the plan options of the mission
    ("problem.yaw_unit=grad", "problem.yaw_unit='grad'"),
    ("problem.max_turn_deg=0", "problem.max_turn_deg=0"),
    ("problem.max_turn_deg=inf", "problem.max_turn_deg=inf"),
    ("problem.max_turn_deg=nan", "problem.max_turn_deg=nan"),
    ("problem.min_segment_m=0", "problem.min_segment_m=0"),
    ("problem.min_segment_m=-5", "problem.min_segment_m=-5"),
    ("problem.distance_floor_m=0", "problem.distance_floor_m=0"),
    ("problem=paper_robust problem.distance_floor_m=5000", "problem.distance_floor_m=5000"),
    # budgets and the planner
    ("budget.evaluations_per_plan=-5", "budget.evaluations_per_plan=-5"),
    ("budget.evaluations_per_plan=0", "budget.evaluations_per_plan=0"),
    ("budget.max_evaluations=0", "budget.max_evaluations=0"),
    ("budget.max_evaluations=-1", "budget.max_evaluations=-1"),
    ("budget.max_iterations=0", "budget.max_iterations=0"),
    ("budget.max_seconds=inf", "budget.max_seconds=inf"),
    ("budget.max_seconds=nan", "budget.max_seconds=nan"),
    ("budget.max_seconds=0", "budget.max_seconds=0"),
    ("budget.max_seconds=-1", "budget.max_seconds=-1"),
    ("planner.deadline_s=0", "planner.deadline_s=0"),
    ("planner.deadline_s=inf", "planner.deadline_s=inf"),
    ("planner.deadline_s=nan", "planner.deadline_s=nan"),
    ("planner.deadline_s=-1", "planner.deadline_s=-1"),
    # seeds and output
    ("seed=-1", "seed=-1"),
    ("scenario_seed=-2", "scenario_seed=-2"),
    ("output.plans_shown=0", "output.plans_shown=0"),
    # the reference beside the optimizer: only where its bound is certified
    ("reference.lower_bound=true problem.threat_model=robust", "threat_model=static only"),
    ("reference.lower_bound=true problem.threat_model=predicted", "threat_model=static only"),
    ("reference.lower_bound=true problem.encoding=heading", "encoding=equal_step only"),
    ("reference.lower_bound=true problem=sphere", "problem=sphere: task 'static' has no reference"),
    ("reference.lower_bound=true problem=paper_t0", "problem=paper_t0: task 'static' has no reference"),
    # tuning
    ("tune.metric=nope", "tune.metric='nope'"),
    ("tune.metric=success problem=sphere", "tune.metric='success'"),
    ("tune.metric=gap_to_optimum", "tune.metric='gap_to_optimum'"),
    ("tune.metric=t0_gap problem=sphere", "needs a problem with a literal cost"),
    ("tune.metric=t0_gap problem=paper_t0", "needs tune.lower_bound=NUMBER"),
    ("tune.metric=t0_gap", "reference.lower_bound=true"),
    ("tune.metric=objective tune.lower_bound=nan", "tune.lower_bound=nan"),
    ("tune.metric=objective tune.lower_bound=-1", "tune.lower_bound=-1"),
    ("tune.metric=objective tune.lower_bound=inf", "tune.lower_bound=inf"),
    # static problems
    ("problem=paper_t0 problem.n_points=0", "problem.n_points=0"),
    ("problem=paper_t0 problem.max_turn_deg=nan", "problem.max_turn_deg=nan"),
    ("problem=paper_t0 problem.yaw_unit=x", "problem.yaw_unit='x'"),
    ("problem=sphere problem.dim=0", "problem.dim=0"),
    ("problem=rosenbrock problem.dim=1", "problem.dim=1"),
    ("problem=sphere problem.instance_seed=-1", "problem.instance_seed=-1"),
]


@pytest.mark.parametrize("overrides, needle", BAD_VALUES, ids=[c[0] for c in BAD_VALUES])
def test_bad_value_is_one_line_naming_the_key(overrides, needle):
    msg = _one_line_error(["+optimizer=de", *overrides.split()])
    assert needle in msg, msg


@pytest.mark.parametrize("overrides, needle", [
    ("+optimizer=convex problem=sphere", "convex solves plans of the UAV problem only"),
    ("+optimizer=convex problem.threat_model=robust", "threat_model=static only"),
    ("+optimizer=pso optimizer.inertia=inf", "optimizer.inertia=inf"),
    ("+optimizer=de optimizer.mutation=1.5", "mutation_max"),
    ("+optimizer=de budget.evaluations_per_plan=5 budget.max_evaluations=6", "set only one"),
])
def test_optimizer_and_budget_mismatches(overrides, needle):
    assert needle in _one_line_error(overrides.split())


def test_good_values_build():
    job = build_job(_compose(["+optimizer=de", "budget.evaluations_per_plan=50", "problem.max_time_s=3",
                              "problem.threat_model=robust", "problem.horizon_m=4000"]))
    assert job.budget.max_evaluations == 50 and job.meta["budget"]["max_evaluations"] == 50
    assert job.task.mission.planning.threat_model == "robust" and job.task.mission.planning.horizon_m == 4000.0


def test_every_planning_model_field_is_a_problem_key_with_the_models_default():
    """A field added to PlanningModel appears as problem.<field> with its default, in both presets."""
    import dataclasses

    from metaopt.problems.uav.options import PlanningModel

    for preset in ("paper", "paper_literal"):
        cfg = _compose(["+optimizer=de", f"problem={preset}"])
        for f in dataclasses.fields(PlanningModel):
            assert f.name in cfg.problem, (preset, f.name)
        mission = build_job(cfg).task.mission
        assert dataclasses.asdict(mission.planning) == {
            f.name: cfg.problem[f.name] for f in dataclasses.fields(PlanningModel)}


def test_every_problem_composes_to_its_registered_defaults():
    """problem=NAME, for every registered problem and preset, composes to the defaults the registry holds
    (one home for each default: the parameter dataclass, or the preset's values)."""
    register_configs()  # problems that other tests' plug-ins registered in this process too
    for name in metaopt.available_problems():
        cfg = _compose(["+optimizer=de", f"problem={name}"])
        got = OmegaConf.to_container(cfg.problem)
        assert got.pop("name") == name
        want = {k: list(v) if isinstance(v, tuple) else v for k, v in registry.problem_defaults(name).items()}
        assert got == want, name


# --- 2. what composition refuses -----------------------------------------------------------------------


@pytest.mark.parametrize("argv, needles", [
    (["optimizer=iwpa"], ["optimizer=iwpa", "write +optimizer=iwpa"]),
    (["optimizer=de", "seed=1"], ["write +optimizer=de"]),
    (["+optimizer=de", "problem=sphere", "problem.dimm=3"], ["problem.dimm", "allowed: dim, shifted"]),
    (["+optimizer=de", "problem.max_time=3"], ["problem.max_time", "allowed: control_period_s"]),
    (["+optimizer=de", "problem=nope"], ["problem/nope", "available:", "paper_t0", "METAOPT_PLUGINS"]),
    (["+optimizer=de", "problem=spher"], ["problem/spher", "(did you mean 'sphere'?)"]),
    (["+optimizer=de", "optimizer.mutaton=0.5"],
     ["optimizer.mutaton: not a parameter of optimizer 'de' (did you mean 'mutation'?)",
      "allowed: population_size, max_iterations"]),
    (["+optimizer=pso", "optimizer.inertya=0.5"], ["optimizer 'pso' (did you mean 'inertia'?)"]),
    (["+optimizer=de", "problem=sphere", "problem.dimm=3"], ["problem.dimm", "(did you mean 'dim'?)"]),
    (["+optimizer=de", "seed=abc"], ["seed", "abc"]),
    (["+optimizer=de", "problem.horizon_m=abc"], ["horizon_m", "abc"]),
])
def test_composition_errors_are_one_line_with_a_hint(argv, needles):
    from metaopt.app.errors import hydra_message as one_line

    with pytest.raises(Exception) as info:
        _compose(argv)
    line = one_line(info.value, argv)
    assert "\n" not in line
    for n in needles:
        assert n in line, line


def test_keys_a_sweep_adds_are_refused_by_the_job_with_the_closest_match():
    """In a sweep, ``++optimizer.KEY`` / ``++problem.KEY`` reach the job's config unchecked by the schema:
    the job names the key, the closest allowed one and every allowed one."""
    msg = _one_line_error(["+optimizer=de", "++optimizer.recombnation=0.5"])
    assert msg.startswith("optimizer.recombnation: not a parameter of optimizer 'de' (did you mean "
                          "'recombination'?); allowed: population_size"), msg
    msg = _one_line_error(["+optimizer=de", "problem=paper_t0", "++problem.dim=3"])
    assert msg.startswith("problem.dim: not a parameter of problem 'paper_t0'; allowed: n_points"), msg


def test_unknown_names_name_the_closest_and_the_plugin_variable():
    msg = errors.unknown_name("optimizer", "psoo", metaopt.available())
    assert "optimizer='psoo' is not registered (did you mean 'pso'?)" in msg
    assert "available: cmaes" in msg and "METAOPT_PLUGINS" in msg
    assert "did you mean" not in errors.unknown_name("problem", "zzzz", metaopt.available_problems())


def test_a_master_config_without_the_swept_problems_says_how_to_set_their_keys():
    # An experiment may sweep problems in its sweeper's params: the master config has the default one.
    with pytest.raises(Exception) as info:
        _compose(["+optimizer=de", "problem.dim=3"])
    line = errors.hydra_message(info.value, ["+optimizer=de", "problem.dim=3"], multirun=True)
    assert "problem.dim: not a parameter of problem 'paper'" in line and "++problem.dim=VALUE" in line
    chosen = errors.hydra_message(info.value, ["problem=paper", "problem.dim=3"], multirun=True)
    assert "++problem" not in chosen  # the command line chose the problem: the key is wrong for it


# --- 3. registries -------------------------------------------------------------------------------------


def test_register_problem_refuses_what_is_not_a_parameter_dataclass():
    with pytest.raises(TypeError, match="must be a dataclass"):
        metaopt.register_problem("not_a_dataclass")(type("X", (), {}))

    @dataclass
    class HasName:
        name: str = "x"

    with pytest.raises(TypeError, match="may not be called 'name'"):
        metaopt.register_problem("has_name")(HasName)
    with pytest.raises(ValueError, match="must be an identifier"):
        metaopt.register_problem("bad name")


def test_a_taken_name_is_refused_but_the_same_class_again_is_not():
    @dataclass
    class Other:
        dim: int = 1

    with pytest.raises(ValueError, match="'sphere' is already registered"):
        metaopt.register_problem("sphere")(Other)
    cls = metaopt.problem_class("sphere")
    assert metaopt.register_problem("sphere")(cls) is cls
    with pytest.raises(ValueError, match="'de' is already registered"):
        @metaopt.register("de")
        @dataclass(kw_only=True)
        class NotDE(metaopt.Optimizer):
            pass


@pytest.mark.parametrize("name, params, needle", [
    ("nope", {}, "problem='nope': allowed:"),
    (3, {}, "problem=3"),
    ("paper", {"n_point": 9}, "n_point: not a parameter of problem 'paper'; allowed: control_period_s"),
    ("sphere", {"dim": 0}, "dim=0"),
])
def test_make_problem_refuses(name, params, needle):
    with pytest.raises(ValueError) as info:
        metaopt.make_problem(name, **params)
    assert needle in str(info.value)


def test_problem_schema_types_the_planning_fields():
    with pytest.raises(Exception, match="horizon_m"):
        _compose(["+optimizer=de", "problem.horizon_m=abc"])
    cfg = _compose(["+optimizer=de", "problem.horizon_m=null", "problem.warm_start=true"])
    assert cfg.problem.horizon_m is None and cfg.problem.warm_start is True


# --- 4. plugins ----------------------------------------------------------------------------------------

COUNTING = textwrap.dedent("""
    import builtins
    from dataclasses import dataclass
    import metaopt

    builtins.metaopt_plugin_runs = getattr(builtins, "metaopt_plugin_runs", 0) + 1

    @metaopt.register_problem("plugin_counted")
    @dataclass
    class Counted:
        dim: int = 2
        lower = -1.0
        upper = 1.0
        def evaluate(self, X):
            return (X ** 2).sum(axis=1)
""")


def test_plugins_load_once_per_process(tmp_path, monkeypatch):
    import builtins

    path = tmp_path / "counted.py"
    path.write_text(COUNTING)
    monkeypatch.setenv(plugins.PLUGINS_ENV, f"{path}, {path}")
    before = getattr(builtins, "metaopt_plugin_runs", 0)
    plugins.load_plugins()
    plugins.load_plugins()  # a second job in the same worker
    assert builtins.metaopt_plugin_runs == before + 1
    assert metaopt.make_problem("plugin_counted").dim == 2


def test_a_broken_plugin_is_not_left_half_loaded(tmp_path, monkeypatch):
    path = tmp_path / "broken.py"
    path.write_text("raise RuntimeError('broken plugin')\n")
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(path))
    for _ in range(2):  # the next job sees the same error, not a silently empty module
        with pytest.raises(plugins.PluginError, match="broken plugin"):
            plugins.load_plugins()


TAKES_DE = textwrap.dedent("""
    from dataclasses import dataclass
    import metaopt

    @metaopt.register("de")
    @dataclass(kw_only=True)
    class MyDE(metaopt.Optimizer):
        def _search(self, ev, rng):
            pass
""")


def test_a_plugin_taking_a_builtin_name_is_one_line_naming_its_file(tmp_path, monkeypatch):
    path = tmp_path / "takes_de.py"
    path.write_text(TAKES_DE)
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(path))
    with pytest.raises(plugins.PluginError) as info:
        plugins.load_plugins()
    msg = str(info.value)
    assert "\n" not in msg and f"plug-in {path}:" in msg
    assert "'de' is already registered by metaopt.optimizers.de.DE; choose another name for MyDE" in msg
    assert msg.endswith(f"(line 5 of {path})"), msg  # the decorator's line in the plug-in, not ours


def test_a_plugin_whose_import_fails_names_its_file_and_line(tmp_path, monkeypatch):
    path = tmp_path / "bad_import.py"
    path.write_text("import numpy\nimport not_a_module_metaopt_test\n")
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(path))
    with pytest.raises(plugins.PluginError, match=r"No module named 'not_a_module_metaopt_test' "
                                                   rf"\(line 2 of {path}\)"):
        plugins.load_plugins()
    (tmp_path / "plugmod_metaopt_test.py").write_text("\nimport not_a_module_metaopt_test\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(plugins.PLUGINS_ENV, "plugmod_metaopt_test")
    with pytest.raises(plugins.PluginError, match=rf"line 2 of {tmp_path / 'plugmod_metaopt_test.py'}"):
        plugins.load_plugins()
    monkeypatch.setenv(plugins.PLUGINS_ENV, "no_such_plugin_module_metaopt")
    with pytest.raises(plugins.PluginError, match="no module of that name on sys.path"):
        plugins.load_plugins()


def test_missing_plugin_and_relative_paths(tmp_path, monkeypatch):
    monkeypatch.setenv(plugins.PLUGINS_ENV, str(tmp_path / "nope.py"))
    with pytest.raises(plugins.PluginError, match="nope.py"):
        plugins.load_plugins()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(plugins.PLUGINS_ENV, "rel.py,json")
    plugins.absolute_plugin_paths()
    assert os.environ[plugins.PLUGINS_ENV] == f"{tmp_path / 'rel.py'},json"


# --- 5. sweeps before they run, and their log ----------------------------------------------------------


def _master(args):
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        return GlobalHydra.instance().hydra.compose_config("config", args, run_mode=RunMode.MULTIRUN,
                                                           with_log_configuration=False)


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


@pytest.mark.parametrize("exc, needle", [
    (IsADirectoryError(21, "Is a directory", "/x/result.json"), "IsADirectoryError"),
    (RuntimeError(""), "RuntimeError"),
    (RuntimeError("two\nlines"), "RuntimeError: two"),
])
def test_one_line_reasons(exc, needle):
    line = errors.one_line(exc, typed=True)
    assert "\n" not in line and line.startswith(needle)


def test_one_line_reason_names_the_cause_of_a_wrapped_error():
    try:
        try:
            raise IsADirectoryError(21, "Is a directory", "/s/1/metaopt.log")
        except OSError as e:
            raise ValueError("Unable to configure handler 'file'") from e
    except ValueError as e:
        assert "IsADirectoryError" in errors.one_line(e, typed=True) and "metaopt.log" in errors.one_line(e, typed=True)


# --- 6. places that cannot be written ------------------------------------------------------------------


def test_writable_probe(tmp_path):
    (tmp_path / "file").write_text("x")
    assert cli.writable(tmp_path) is None
    assert cli.writable(tmp_path / "new" / "deeper") is None
    assert not (tmp_path / "new").exists()  # nothing is left behind
    assert "is not a directory" in cli.writable(tmp_path / "file")
    assert "is not a directory" in cli.writable(tmp_path / "file" / "sub")
    assert cli.writable(Path("/proc/metaopt_test")) is not None  # no file can be created in /proc


def _run(args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.Popen([sys.executable, "-m", "metaopt", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


RUN_DIR_FAULTS = {
    "under_a_file": (lambda d: (d / "f").write_text("x"), "f/run", "is not a directory"),
    "is_a_file": (lambda d: (d / "run").write_text("x"), "run", "is not a directory"),
    "hydra_is_a_file": (lambda d: ((d / "run").mkdir(), (d / "run" / ".hydra").write_text("x")), "run",
                        "the run folder"),
    "log_is_a_directory": (lambda d: (d / "run" / "metaopt.log").mkdir(parents=True), "run", "the run folder"),
    "result_is_a_directory": (lambda d: (d / "run" / "result.json").mkdir(parents=True), "run",
                              "cannot write"),
    "in_proc": (lambda d: None, "/proc/metaopt_run", "cannot be written"),
}


@pytest.fixture(scope="module")
def run_dir_faults(tmp_path_factory):
    procs = {}
    for case, (make, rel, _) in RUN_DIR_FAULTS.items():
        d = tmp_path_factory.mktemp(case)
        make(d)
        target = rel if rel.startswith("/") else str(d / rel)
        procs[case] = (d, _run(["+optimizer=de", "problem=sphere", "budget.max_evaluations=50",
                                f"hydra.run.dir={target}"], d))
    return {k: (d, *p.communicate(timeout=300), p.returncode) for k, (d, p) in procs.items()}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(RUN_DIR_FAULTS))
def test_an_unwritable_run_folder_is_one_line(run_dir_faults, case):
    d, out, err, code = run_dir_faults[case]
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("metaopt: error: "), err
    assert RUN_DIR_FAULTS[case][2] in lines[0] and "Traceback" not in out + err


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


# --- 7. tuning metrics ---------------------------------------------------------------------------------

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
