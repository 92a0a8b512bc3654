"""A non-editable ``pip install .`` works, and ``python -m metaopt`` then runs from outside the source
tree: the Hydra configs (``metaopt.conf``) and the problems (``metaopt.problems``) ship inside the wheel,
which installs the one top-level import package ``metaopt`` (the repository's ``problems/`` and ``conf/``
folders are mapped into it by ``package-dir`` in pyproject.toml).

The source is copied to a temporary directory first (``pip install .`` builds in place and would leave
``build/`` and ``*.egg-info`` in the repository). The fresh venv gets no copies of the dependencies:
after the install, a ``.pth`` line puts the test environment's site-packages *after* its own, so
numpy, hydra... come from there while metaopt comes from the installed wheel. (A
``.pth`` line is not a site directory, so the editable install of metaopt that lives there, a
``.pth`` hook of its own, stays inactive.) The ``.pth`` is written after ``pip install`` so that pip
never sees, and never tries to replace, the editable install.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path
from types import SimpleNamespace

import pytest
from repo_paths import ROOT as REPO

pytestmark = pytest.mark.slow  # every test here starts subprocesses


def _venv_python(venv: Path) -> Path:
    return venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _run(cmd, cwd, env=None, timeout=300):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, f"{cmd}\nexit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp("install")
    src = root / "src"
    src.mkdir()
    for name in ("metaopt", "problems", "conf"):
        shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (REPO / name).exists():
            shutil.copy2(REPO / name, src / name)

    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=root)
    py = _venv_python(venv)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    # `pip install .` (non-editable), run by the test environment's pip on the new interpreter
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-cache-dir", "."],
         cwd=src, env=env)
    site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=root, env=env).stdout.strip())
    (site / "_metaopt_test_parent.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    outside = root / "elsewhere"
    outside.mkdir()
    return SimpleNamespace(py=py, site=site, env=env, cwd=outside)


def test_packages_come_from_the_wheel(installed):
    out = _run([installed.py, "-c",
                "import metaopt, metaopt.conf, metaopt.problems.uav, importlib.resources as r; "
                "print(metaopt.__file__); print(metaopt.conf.__file__); print(metaopt.problems.uav.__file__); "
                "print(sorted(p.name for p in r.files('metaopt.conf').iterdir())); "
                "print(metaopt.available(), metaopt.available_problems()); "
                "import metaopt.problems.uav.convex.reference, metaopt.problems.uav.ceiling.kernels, "
                "metaopt.app.cli, metaopt.uav.report_figures, metaopt.report.cli"],
               cwd=installed.cwd, env=installed.env).stdout.splitlines()
    for line in out[:3]:
        assert Path(line).resolve().is_relative_to(installed.site.resolve()), line
        assert not Path(line).resolve().is_relative_to(REPO), line
    assert "'config.yaml'" in out[3] and "'experiment'" in out[3], out[3]
    assert "'iwpa'" in out[4] and "'wpa'" in out[4] and "'paper_literal'" in out[4], out[4]


def test_the_wheel_installs_metaopt_alone(installed):
    """Only ``metaopt`` at the top level of site-packages (besides its dist-info): no ``problems`` or
    ``conf`` package that could collide with a user's."""
    mine = sorted(p.name for p in installed.site.iterdir()
                  if not p.name.startswith(("_", "pip")) and not p.name.endswith((".pth", ".dist-info")))
    assert mine == ["metaopt"], mine
    top = (installed.site / "metaopt-0.1.0.dist-info" / "top_level.txt")
    if top.exists():
        assert top.read_text().split() == ["metaopt"]


def test_cli_runs_outside_the_repo(installed):
    run_dir = installed.cwd / "run"
    _run([installed.py, "-m", "metaopt", "+optimizer=iwpa", "budget.max_iterations=1",
          "optimizer.pack_size=10", "problem.max_time_s=2", f"hydra.run.dir={run_dir}"],
         cwd=installed.cwd, env=installed.env)
    res = json.loads((run_dir / "result.json").read_text())
    assert res["optimizer"] == "iwpa" and res["optimizer_params"]["pack_size"] == 10
    assert res["outcome"] == "timeout" and res["replans"] == 2
    for name in ("trajectory.csv", "plans.csv", "convergence.csv", "mission.png", "convergence.png"):
        assert (run_dir / name).is_file(), name
    # user errors stay one line and write nothing
    bad = subprocess.run([str(installed.py), "-m", "metaopt", "+optimizer=wpx",
                          f"hydra.run.dir={installed.cwd / 'bad'}"],
                         cwd=installed.cwd, env=installed.env, capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and len(bad.stderr.splitlines()) == 1 and "'wpx'" in bad.stderr
    assert not (installed.cwd / "bad").exists()


def test_console_script_installed(installed):
    script = installed.py.parent / ("metaopt.exe" if os.name == "nt" else "metaopt")
    assert script.is_file()
    proc = subprocess.run([str(script), "+optimizer=wpx"], cwd=installed.cwd, env=installed.env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "'wpx' is not registered" in proc.stderr
