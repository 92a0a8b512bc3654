"""``python -m metaopt.coco``: optimizer specs, ranges, bad input (one line, exit 2, nothing written),
seeds, and a small experiment whose observer data exist and which cocopp post-processes."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("cocoex")
from repo_paths import ROOT

from metaopt import coco  # noqa: E402
from metaopt.coco_run import Arm, run_seed  # noqa: E402


def _cli(args, cwd=ROOT):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "metaopt.coco", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_arm_specs_and_labels():
    assert coco.parse_arm("de") == Arm("de", "de", {})
    a = coco.parse_arm("nevergrad:method=NGOpt,num_workers=4")
    assert a.name == "nevergrad" and a.params == {"method": "NGOpt", "num_workers": 4}
    assert a.label == "nevergrad_method-NGOpt_num_workers-4"
    assert coco.parse_arm("pso:label=fast,max_iterations=20").label == "fast"
    assert coco.parse_arm({"name": "cmaes", "label": "ipop", "params": {"sigma0": 0.3}}) == \
        Arm("ipop", "cmaes", {"sigma0": 0.3})


def test_integer_ranges():
    assert coco.parse_ints(["1-3", "8"], "--functions", 1, 24) == [1, 2, 3, 8]
    assert coco.parse_ints("2,5 10", "--dims", 1, 40) == [2, 5, 10]
    for bad in (["0"], ["3-1"], ["x"], ["25"]):
        with pytest.raises(coco.InputError):
            coco.parse_ints(bad, "--functions", 1, 24)


def test_seeds_depend_on_the_problem_only():
    a = np.random.default_rng(run_seed(0, 3, 1, 2)).random()
    assert a == np.random.default_rng(run_seed(0, 3, 1, 2)).random()
    assert a != np.random.default_rng(run_seed(0, 3, 2, 2)).random()
    assert a != np.random.default_rng(run_seed(1, 3, 1, 2)).random()


@pytest.mark.parametrize("args,needle", [
    (["--optimizers", "nosuch"], "nosuch"),
    (["--optimizers", "de:mutaton=0.5"], "mutaton"),
    (["--optimizers", "de:mutation"], "key=value"),
    (["--optimizers", "de", "--functions", "25"], "--functions: 25"),
    (["--optimizers", "de", "--dims", "4"], "--dims: 4"),
    (["--optimizers", "de", "--instances", "0"], "--instances: 0"),
    (["--optimizers", "de", "--budget", "0"], "--budget=0"),
    (["--optimizers", "de", "de"], "given twice"),
    (["--optimizers", "de:label=a b"], "label"),
    (["--functions", "1"], "--optimizers"),
    (["--optimizers", "de", "--bogus"], "--bogus"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    assert coco.main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not out.exists()


def test_bad_input_exit_status_from_the_command_line(tmp_path):
    res = _cli(["--optimizers", "de", "--dims", "7", "--out", str(tmp_path / "o")])
    assert res.returncode == 2 and res.stderr.startswith("metaopt.coco: error: --dims: 7")
    assert len(res.stderr.splitlines()) == 1 and not (tmp_path / "o").exists()


def test_bad_config_and_occupied_folder(tmp_path):
    cfg = tmp_path / "x.yaml"
    cfg.write_text("optimizers: [de]\nbudgett: 3\n")
    res = _cli(["--config", str(cfg), "--out", str(tmp_path / "o")])
    assert res.returncode == 2 and "budgett" in res.stderr and len(res.stderr.splitlines()) == 1
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("x")
    res = _cli(["--optimizers", "de", "--out", str(tmp_path / "full")])
    assert res.returncode == 2 and "not an empty folder" in res.stderr
    assert os.listdir(tmp_path / "full") == ["keep.txt"]


@pytest.mark.slow
def test_small_experiment_observer_data_and_cocopp(tmp_path):
    """2 functions, 1 instance, dimension 2, two optimizers, a tiny budget, two processes (a YAML file
    with a command-line override); then the same with one process gives the same runs."""
    cfg = tmp_path / "exp.yaml"
    cfg.write_text("optimizers:\n  - cmaes\n  - {name: de, label: de-small, params: {population_size: 10}}\n"
                   "functions: [1, 8]\ninstances: 1\ndims: [2]\nbudget: 30\n")
    out = tmp_path / "run"
    res = _cli(["--config", str(cfg), "--out", str(out), "--jobs", "2"])
    assert res.returncode == 0, res.stderr
    assert "4/4 tasks" in res.stderr and "index.html" in res.stderr
    for label in ("cmaes", "de-small"):
        info = sorted((out / "exdata" / label).rglob("*.info"))
        dat = sorted((out / "exdata" / label).rglob("*.dat"))
        assert len(info) == 2 and len(dat) == 2
        assert f"algId = '{label}'" in info[0].read_text()
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert len(rows) == 4 and all(int(r["evaluations"]) == 60 == int(r["budget"]) for r in rows)
    assert all(float(r["gap"]) >= 0 for r in rows)
    assert (out / "ppdata" / "index.html").exists()
    assert list((out / "ppdata").rglob("pprldmany_02D_noiselessall.png"))
    exp = json.loads((out / "experiment.json").read_text())
    assert exp["budget"] == 30 and exp["optimizers"][1]["params"] == {"population_size": 10}
    again = tmp_path / "again"
    res = _cli(["--config", str(cfg), "--out", str(again), "--jobs", "1", "--no-post"])
    assert res.returncode == 0, res.stderr
    rows2 = list(csv.DictReader((again / "runs.csv").open()))
    assert [(r["best"], r["evaluations"]) for r in rows2] == [(r["best"], r["evaluations"]) for r in rows]
    assert not (again / "ppdata").exists()
