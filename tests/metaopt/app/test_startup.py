"""What a small job costs before it solves (issue 20): the modules it imports, how often its
configuration is composed, and that composing once leaves Hydra's files as Hydra writes them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # every test here starts subprocesses

SPHERE = ["+optimizer=de", "problem=sphere", "problem.dim=5", "budget.max_evaluations=1000"]
#: never needed by a static problem's job; the figures' libraries only when it draws
SOLVERS = ("cma", "nevergrad", "cvxpy", "scipy", "numba", "sklearn", "optuna")
LAUNCHERS = ("joblib", "submitit", "cloudpickle")
FIGURES = ("matplotlib", "pandas")

# Counts Hydra's compositions in the process, then runs the command line.
COUNTING = """
import atexit, json, sys
from hydra._internal import config_loader_impl as impl
calls = []
original = impl.ConfigLoaderImpl.load_configuration
def counted(self, *a, **k):
    calls.append(k.get("run_mode"))
    return original(self, *a, **k)
impl.ConfigLoaderImpl.load_configuration = counted
atexit.register(lambda: print("COMPOSED", json.dumps([str(c) for c in calls]), file=sys.stderr))
sys.argv = ["metaopt", *sys.argv[1:]]
from metaopt.app.cli import main
main()
"""


def _env() -> dict[str, str]:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    return env


def _imported(args: list[str], cwd: Path) -> set[str]:
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "metaopt", *args], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    names = {ln.rsplit("|", 1)[-1].strip() for ln in proc.stderr.splitlines() if ln.startswith("import time:")}
    return {n.split(".")[0] for n in names}


def test_a_static_job_imports_only_what_it_uses(tmp_path):
    quiet = _imported([*SPHERE, "output.plots=false", f"hydra.run.dir={tmp_path / 'a'}"], tmp_path)
    assert "hydra" in quiet and "numpy" in quiet  # the check sees the imports
    assert not quiet & {*SOLVERS, *LAUNCHERS, *FIGURES}, quiet & {*SOLVERS, *LAUNCHERS, *FIGURES}
    drawn = _imported([*SPHERE, f"hydra.run.dir={tmp_path / 'b'}"], tmp_path)  # a single run draws
    assert "matplotlib" in drawn and (tmp_path / "b" / "convergence.png").is_file()
    assert not drawn & {*SOLVERS, *LAUNCHERS}, drawn & {*SOLVERS, *LAUNCHERS}


def _composed(args: list[str], cwd: Path) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", COUNTING, *args], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(ln for ln in proc.stderr.splitlines() if ln.startswith("COMPOSED "))
    return json.loads(line.split(" ", 1)[1])


def test_the_configuration_is_composed_once_per_job(tmp_path):
    assert _composed([*SPHERE, "output.plots=false", f"hydra.run.dir={tmp_path / 'run'}"], tmp_path) == \
        ["RunMode.RUN"]
    # a sweep: its master once, one job of the 5 to check them (the seeds are read as numbers), and each
    # job once where the launcher runs it
    sweep = _composed(["-m", *SPHERE, "seed=range(5)", f"hydra.sweep.dir={tmp_path / 'sweep'}"], tmp_path)
    assert sweep == ["RunMode.MULTIRUN"] + ["RunMode.RUN"] * (1 + 5)
    assert len(list((tmp_path / "sweep").glob("*/result.json"))) == 5


def test_composing_once_writes_the_files_hydra_writes(tmp_path):
    """``-r`` sends the same run through Hydra's own entry point (which composes it twice): the same
    .hydra files, apart from the run folder's name, and the same result."""
    runs = {}
    for name, flag in (("ours", []), ("hydra", ["-r"])):
        out = tmp_path / name
        proc = subprocess.run([sys.executable, "-m", "metaopt", *flag, *SPHERE, "output.plots=false",
                               f"hydra.run.dir={out}"], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        runs[name] = out
    for f in ("config.yaml", "overrides.yaml", "hydra.yaml"):
        ours = (runs["ours"] / ".hydra" / f).read_text().replace(str(runs["ours"]), "RUN")
        theirs = (runs["hydra"] / ".hydra" / f).read_text().replace(str(runs["hydra"]), "RUN")
        assert ours == theirs, f
    a, b = (json.loads((runs[k] / "result.json").read_text()) for k in ("ours", "hydra"))
    assert a["x"] == b["x"] and a["objective"] == b["objective"]
    assert (runs["ours"] / "metaopt.log").read_text().count("\n") == (runs["hydra"] / "metaopt.log").read_text().count("\n")


# Runs the command line, then says (at exit, in the run's own process) whether it imported matplotlib.
PARENT_IMPORTS = """
import atexit, sys
atexit.register(lambda: print("PARENT_MATPLOTLIB", "matplotlib" in sys.modules, file=sys.stderr))
sys.argv = ["metaopt", *sys.argv[1:]]
from metaopt.app.cli import main
main()
"""


def _run_drawn(out: Path, worker: str) -> str:
    proc = subprocess.run([sys.executable, "-c", PARENT_IMPORTS, *SPHERE, f"hydra.run.dir={out}"], cwd=out.parent,
                          env={**_env(), "METAOPT_FIGURE_WORKER": worker}, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return next(ln for ln in proc.stderr.splitlines() if ln.startswith("PARENT_MATPLOTLIB"))


def test_a_single_run_draws_its_figures_in_the_worker_as_it_would_itself(tmp_path):
    from metaopt.app import figure_worker

    if figure_worker._cores() < 2 or sys.platform != "linux":
        pytest.skip("one core: a single run draws in its own process")
    assert _run_drawn(tmp_path / "own", "0") == "PARENT_MATPLOTLIB True"
    assert _run_drawn(tmp_path / "worker", "1") == "PARENT_MATPLOTLIB False"  # drawn by the other process
    own, worker = ((tmp_path / k / "convergence.png").read_bytes() for k in ("own", "worker"))
    assert own == worker and own.startswith(b"\x89PNG")
