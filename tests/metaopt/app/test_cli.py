"""``python -m metaopt`` end to end, in subprocesses: the files of a mission run and of a static run,
one-line user errors that write nothing, multirun sweeps and reproducibility; then the run folders that
cannot be written (``cli.writable`` and single runs).

The runs are launched concurrently by module-scoped fixtures (they are independent processes) to keep
the wall time down."""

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
from app_configs import run_metaopt as _run

from metaopt.app import cli

pytestmark = pytest.mark.slow  # every test here starts subprocesses

SMALL = ["budget.max_iterations=2", "optimizer.pack_size=20", "problem.max_time_s=4"]
AIRCRAFT = ["uav0", "target", "threat1", "threat2", "threat3"]
PNG = b"\x89PNG\r\n\x1a\n"
WALL_KEYS = {"mission_wall_s", "plan_seconds_median", "plan_seconds_max", "replan_seconds_median",
             "replan_seconds_max", "wall_s"}


def _env():
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)
    env["MPLBACKEND"] = "Agg"
    return env


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "metaopt", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _run_all(jobs, cwd, timeout=240):
    """Start every ``{key: args}`` at once; returns ``{key: CompletedProcess}``."""
    procs = {k: _start(a, cwd) for k, a in jobs.items()}
    out = {}
    for k, p in procs.items():
        stdout, stderr = p.communicate(timeout=timeout)
        out[k] = subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr)
    return out


def _ok(proc):
    assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    dirs = {k: root / k for k in ("iwpa", "iwpa_again", "wpa", "static")}
    jobs = {
        "iwpa": ["+optimizer=iwpa", *SMALL, f"hydra.run.dir={dirs['iwpa']}"],
        "iwpa_again": ["+optimizer=iwpa", *SMALL, "output.plots=false", f"hydra.run.dir={dirs['iwpa_again']}"],
        "wpa": ["+optimizer=wpa", *SMALL, f"hydra.run.dir={dirs['wpa']}"],
        "static": ["+optimizer=iwpa", "problem=paper_t0", "budget.max_iterations=3",
                   "optimizer.pack_size=20", f"hydra.run.dir={dirs['static']}"],
    }
    procs = _run_all(jobs, cwd=root)
    return {k: (procs[k], dirs[k]) for k in jobs}


def _read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _check_mission_dir(run_dir: Path, optimizer: str):
    for name in ("result.json", "trajectory.csv", "plans.csv", "convergence.csv", "mission.png",
                 "convergence.png"):
        assert (run_dir / name).is_file(), name
    for name in ("mission.png", "convergence.png"):
        data = (run_dir / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 5000
    assert not list(run_dir.glob("*.tmp"))

    res = json.loads((run_dir / "result.json").read_text())
    for key in ("optimizer", "seed", "scenario_seed", "outcome", "terminal_time_s", "replans",
                "min_threat_clearance_m", "max_turn_deg", "flown_length_m", "evaluations",
                "plan_seconds_median", "plan_seconds_max", "first_plan"):
        assert key in res, key
    for key in ("objective", "paper_cost", "feasible", "evaluations"):
        assert key in res["first_plan"], key
    assert res["optimizer"] == optimizer and res["seed"] == 0 and res["scenario_seed"] == 0
    assert res["problem"] == "paper"
    assert res["optimizer_params"]["pack_size"] == 20
    assert res["optimizer_params"]["step_phase"] is (optimizer == "iwpa")
    assert res["optimizer_params"]["direction_phase"] is (optimizer == "iwpa")
    assert res["budget"]["max_iterations"] == 2
    assert res["outcome"] in {"success", "shot_down", "timeout"}
    # 4 s cannot reach the target (>= 34 s, docs/problem.md section 11) nor a threat (all > 8 km away): a timeout at 4 s
    assert res["outcome"] == "timeout" and res["terminal_time_s"] == 4.0
    assert res["replans"] == 4  # t = 0, 1, 2, 3 with a 1 s control period
    assert res["flown_length_m"] == pytest.approx(800.0, abs=1e-6)  # 200 m/s for 4 s
    assert 0.0 <= res["plan_seconds_median"] <= res["plan_seconds_max"] < 10.0
    fp = res["first_plan"]
    assert isinstance(fp["objective"], float) and math.isfinite(fp["objective"])
    assert isinstance(fp["feasible"], bool)
    assert (fp["paper_cost"] is not None) == fp["feasible"]  # +inf (null) exactly when infeasible
    if fp["feasible"] and res["planning"]["encoding"] == "controls":
        assert fp["paper_cost"] >= 34.0  # its cost is the time to the target in range: >= 34 s
    elif fp["feasible"]:
        assert fp["paper_cost"] > 7800.0  # eq. 8: at least the straight line's 7800 m

    # trajectory.csv: one row per second per aircraft
    header, rows = _read_csv(run_dir / "trajectory.csv")
    assert header == ["t", "aircraft", "x", "y", "heading_deg", "plan_deviation_m"]
    assert all((r[5] == "") == (r[1] != "uav0") for r in rows)  # the departure from the plan: UAV0 only
    assert {r[1] for r in rows} == set(AIRCRAFT)
    assert [r[1] for r in rows[:5]] == AIRCRAFT
    track = {a: np.array([[float(r[0]), float(r[2]), float(r[3]), float(r[4])] for r in rows if r[1] == a])
             for a in AIRCRAFT}
    for a in AIRCRAFT:
        assert track[a][:, 0].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0], a
    assert len(rows) == 5 * 5
    assert track["uav0"][0].tolist() == [0.0, -9000.0, -9000.0, 45.0]
    assert track["target"][0].tolist() == [0.0, 9000.0, 9000.0, 225.0]
    assert track["threat2"][0].tolist() == [0.0, 0.0, 0.0, 225.0]
    step = {a: np.hypot(*np.diff(track[a][:, 1:3], axis=0).T) for a in AIRCRAFT}
    np.testing.assert_allclose(step["target"], 400.0, atol=1e-5)
    for a in ("threat1", "threat2", "threat3"):
        np.testing.assert_allclose(step[a], 200.0, atol=1e-5)
    assert np.all(step["uav0"] <= 200.0 + 1e-5)
    # the reported figures agree with the trajectory
    turns = np.abs((np.diff(track["uav0"][:, 3]) + 180.0) % 360.0 - 180.0)
    assert res["max_turn_deg"] == pytest.approx(turns.max(), abs=1e-4)
    sampled = min(np.hypot(*(track[a][:, 1:3] - track["uav0"][:, 1:3]).T).min() - 3000.0
                  for a in ("threat1", "threat2", "threat3"))
    assert sampled - 400.0 <= res["min_threat_clearance_m"] <= sampled + 1e-6

    # plans.csv: one polyline S, P1..P9, T per replan, starting at UAV0 and ending at the target
    header, rows = _read_csv(run_dir / "plans.csv")
    assert header[:12] == ["t", "index", "x", "y", "objective", "paper_cost", "violation", "feasible",
                           "evaluations", "iterations", "wall_s", "stop_reason"]
    planning = res["planning"]
    # the start and 9 stations and the end; or the start and a vertex per second of 9 held commands
    waypoints = 9 * round(planning["controls_step_s"]) + 1 if planning["encoding"] == "controls" else 11
    plan_times = sorted({float(r[0]) for r in rows})
    assert plan_times == [0.0, 1.0, 2.0, 3.0]
    total = 0
    for t in plan_times:
        plan = [r for r in rows if float(r[0]) == t]
        assert [int(r[1]) for r in plan] == list(range(waypoints))
        assert {r[8] for r in plan} == {plan[0][8]} and {r[11] for r in plan} == {"max_iterations"}
        assert {int(r[9]) for r in plan} == {2}
        total += int(plan[0][8])
        i = int(t)
        np.testing.assert_allclose([float(plan[0][2]), float(plan[0][3])], track["uav0"][i, 1:3], atol=1e-6)
        end = np.array([float(plan[-1][2]), float(plan[-1][3])])
        planning = res["planning"]
        if planning["target_model"] == "current" and planning["horizon_m"] is None:  # the paper's plan
            np.testing.assert_allclose(end, track["target"][i, 1:3], atol=1e-6)
        else:  # problem=paper: toward the aim point, at most the horizon away
            assert np.hypot(*(end - track["uav0"][i, 1:3])) <= planning["horizon_m"] + 1e-6
        assert (plan[0][5] != "inf") == bool(int(plan[0][7]))
    assert total == res["evaluations"]
    first = [r for r in rows if float(r[0]) == 0.0]
    assert int(first[0][8]) == res["first_plan"]["evaluations"]
    assert float(first[0][4]) == res["first_plan"]["objective"]

    # convergence.csv: the first plan's best-so-far trace
    header, rows = _read_csv(run_dir / "convergence.csv")
    assert header == ["iteration", "evaluations", "best_objective", "best_violation"]
    assert [int(r[0]) for r in rows] == [0, 1, 2]
    ev = [int(r[1]) for r in rows]
    assert ev[0] == 20 and ev == sorted(ev) and ev[-1] == res["first_plan"]["evaluations"]
    viol = [float(r[3]) for r in rows]
    obj = [float(r[2]) for r in rows]
    for a, b in zip(range(len(rows) - 1), range(1, len(rows)), strict=True):
        assert viol[b] < viol[a] or (viol[b] == viol[a] and obj[b] <= obj[a])  # never gets worse
    assert obj[-1] == res["first_plan"]["objective"]
    return res


@pytest.mark.parametrize("optimizer", ["iwpa", "wpa"])
def test_mission_run_files(runs, optimizer):
    proc, run_dir = runs[optimizer]
    _ok(proc)
    _check_mission_dir(run_dir, optimizer)


def _strip_walls(d):
    if isinstance(d, dict):
        return {k: _strip_walls(v) for k, v in d.items() if k not in WALL_KEYS}
    return d


def test_same_seed_same_results(runs):
    (pa, a), (pb, b) = runs["iwpa"], runs["iwpa_again"]
    _ok(pa)
    _ok(pb)
    ra = json.loads((a / "result.json").read_text())
    rb = json.loads((b / "result.json").read_text())
    assert _strip_walls(ra) == _strip_walls(rb)
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
    assert (a / "convergence.csv").read_bytes() == (b / "convergence.csv").read_bytes()
    ha, rows_a = _read_csv(a / "plans.csv")
    _, rows_b = _read_csv(b / "plans.csv")
    walls = {ha.index(c) for c in ("wall_s", "replan_s") if c in ha}  # wall-clock columns differ by run
    assert [[c for i, c in enumerate(r) if i not in walls] for r in rows_a] == \
        [[c for i, c in enumerate(r) if i not in walls] for r in rows_b]
    assert not (b / "mission.png").exists()  # output.plots=false
    # WPA is another algorithm: same seed, other figures. (In paper mode WPA and IWPA draw the same
    # random numbers, so their best-so-far can coincide; the evaluation counts cannot, h' = 6h.)
    rw = json.loads((runs["wpa"][1] / "result.json").read_text())
    assert rw["first_plan"]["evaluations"] != ra["first_plan"]["evaluations"]


def test_static_run(runs):
    proc, run_dir = runs["static"]
    _ok(proc)
    assert (run_dir / "convergence.png").read_bytes().startswith(PNG)
    res = json.loads((run_dir / "result.json").read_text())
    assert res["optimizer"] == "iwpa" and res["problem"] == "paper_t0" and res["seed"] == 0
    assert res["iterations"] == 3 and res["stop_reason"] == "max_iterations"
    assert len(res["x"]) == 9 and isinstance(res["feasible"], bool)
    assert (res["paper_cost"] is not None) == res["feasible"]
    header, rows = _read_csv(run_dir / "convergence.csv")
    assert [int(r[0]) for r in rows] == [0, 1, 2, 3]
    assert int(rows[-1][1]) == res["evaluations"]

    # the CLI solves exactly what the API solves with the same seed
    from metaopt.problems.uav import paper_t0

    import metaopt

    api = metaopt.make("iwpa", pack_size=20).minimize(paper_t0(), metaopt.Budget(max_iterations=3), 0)
    assert res["x"] == api.x.tolist()
    assert res["objective"] == api.objective and res["evaluations"] == api.evaluations


# --- user errors: one line on stderr, non-zero exit, nothing written -----------------------------------

ERRORS = {
    "unknown_optimizer": (["+optimizer=wpx"], ["'wpx'", "iwpa", "wpa", "(did you mean 'wpa'?)",
                                               "METAOPT_PLUGINS"]),
    "typo_in_a_key": (["+optimizer=de", "optimizer.mutaton=0.5"],
                      ["optimizer.mutaton", "(did you mean 'mutation'?)", "allowed: population_size"]),
    "bad_pack_size": (["+optimizer=iwpa", "optimizer.pack_size=-3"], ["pack_size=-3"]),
    "bad_seed": (["+optimizer=iwpa", "seed=abc"], ["seed", "abc"]),
    "no_optimizer": ([], ["+optimizer", "iwpa", "wpa"]),
    "bad_direction_mode": (["+optimizer=wpa", "optimizer.direction_mode=x"], ["direction_mode='x'"]),
    "unknown_parameter": (["+optimizer=wpa", "optimizer.pack_sise=20"], ["pack_sise"]),
    "bad_budget": (["+optimizer=wpa", "budget.max_evaluations=0"], ["max_evaluations=0"]),
    "unknown_problem": (["+optimizer=wpa", "problem=nope"], ["nope", "paper", "paper_t0"]),
    "negative_seed": (["+optimizer=wpa", "seed=-1"], ["seed=-1"]),
    "bad_problem_option": (["+optimizer=wpa", "problem.max_time_s=-1"], ["max_time_s"]),
    "multirun_unknown_optimizer": (["-m", "+optimizer=wpa,wpx"], ["'wpx'"]),
}


@pytest.fixture(scope="module")
def error_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("errors")
    jobs = {k: [*args, f"hydra.run.dir={root / k}", f"hydra.sweep.dir={root / k}"]
            for k, (args, _) in ERRORS.items()}
    return root, _run_all(jobs, cwd=root)


@pytest.mark.parametrize("case", list(ERRORS))
def test_user_error_is_one_line_and_writes_nothing(error_runs, case):
    root, procs = error_runs
    proc = procs[case]
    assert proc.returncode != 0
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    for needle in ERRORS[case][1]:
        assert needle in lines[0], lines[0]
    assert not (root / case).exists()


# --- multirun ------------------------------------------------------------------------------------------


def _sweep_results(sweep_dir):
    jobs = sorted(p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit())
    return jobs, [json.loads((j / "result.json").read_text()) for j in jobs if (j / "result.json").is_file()]


def test_multirun_sweep(tmp_path):
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, "-m", "metaopt", "-m", "+optimizer=wpa,iwpa", "seed=0,1",
         "budget.max_iterations=1", "problem.max_time_s=2", "output.plots=false",
         f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=240,
    )
    _ok(proc)
    jobs, results = _sweep_results(sweep)
    assert len(jobs) == 4 and len(results) == 4
    assert (sweep / "multirun.yaml").is_file()
    combos = {(r["optimizer"], r["seed"]) for r in results}
    assert combos == {("wpa", 0), ("wpa", 1), ("iwpa", 0), ("iwpa", 1)}
    for r in results:
        assert r["outcome"] == "timeout" and r["replans"] == 2
        assert r["optimizer_params"]["pack_size"] == 100
    by = {(r["optimizer"], r["seed"]): r for r in results}
    # another seed, another first plan (same enemies: scenario_seed is 0 throughout)
    assert by["wpa", 0]["first_plan"]["objective"] != by["wpa", 1]["first_plan"]["objective"]


def test_multirun_sweep_with_optimizer_parameter(tmp_path):
    """``optimizer.pack_size=20`` works in a single run; it must work (or fail in one line) in a sweep
    over ``+optimizer=wpa,iwpa`` too. Hydra composes the sweep's master config without the swept
    group, so the override has no node to land on (hydra issues #283, #2888)."""
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, "-m", "metaopt", "-m", "+optimizer=wpa,iwpa", "optimizer.pack_size=20",
         "budget.max_iterations=1", "problem.max_time_s=1", "output.plots=false",
         f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=240,
    )
    _ok(proc)
    _, results = _sweep_results(sweep)
    assert sorted(r["optimizer"] for r in results) == ["iwpa", "wpa"]
    assert {r["optimizer_params"]["pack_size"] for r in results} == {20}


# --- faults: run folders that cannot be written (the probe, then single runs in subprocesses) ---------------


def test_writable_probe(tmp_path):
    (tmp_path / "file").write_text("x")
    assert cli.writable(tmp_path) is None
    assert cli.writable(tmp_path / "new" / "deeper") is None
    assert not (tmp_path / "new").exists()  # nothing is left behind
    assert "is not a directory" in cli.writable(tmp_path / "file")
    assert "is not a directory" in cli.writable(tmp_path / "file" / "sub")
    assert cli.writable(Path("/proc/metaopt_test")) is not None  # no file can be created in /proc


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
