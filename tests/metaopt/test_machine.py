"""metaopt.machine: the record's fields, where each comes from, the page line, and the cached lookups."""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
from pathlib import Path

import pytest

from metaopt import machine as mm

KEYS = {"cpu_model", "cpu_count", "cpu_affinity", "architecture", "platform", "python", "numpy", "numba",
        "llvmlite", "numba_cpu_name", "numba_cpu_name_env", "numba_cpu_features_env", "metaopt", "git_commit"}


def test_the_record_has_every_field_as_a_string():
    import numba
    import numpy as np

    import metaopt

    m = mm.machine()
    assert set(m) == KEYS
    assert all(isinstance(v, str) for v in m.values())
    assert m["numpy"] == np.__version__ and m["numba"] == numba.__version__
    assert m["metaopt"] == metaopt.__version__ and m["python"] == platform.python_version()
    assert m["architecture"] == platform.machine()
    assert int(m["cpu_count"]) == os.cpu_count() and 1 <= int(m["cpu_affinity"]) <= int(m["cpu_count"])


def test_cpu_model_comes_from_cpuinfo_and_falls_back_to_platform(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: Acme\nmodel name\t: Acme Turbo 9000 @ 3.0GHz\n"
                    "processor\t: 1\nmodel name\t: Acme Turbo 9000 @ 3.0GHz\n")
    assert mm._cpu_model(str(info)) == "Acme Turbo 9000 @ 3.0GHz"
    fallback = platform.processor() or platform.machine()
    assert mm._cpu_model(str(tmp_path / "missing")) == fallback
    (tmp_path / "arm").write_text("processor\t: 0\nBogoMIPS\t: 48.00\n")  # aarch64 kernels give no model
    assert mm._cpu_model(str(tmp_path / "arm")) == fallback


@pytest.mark.skipif(not Path("/proc/cpuinfo").exists(), reason="Linux only")
def test_cpu_model_on_this_machine_is_the_kernels_model_name():
    names = [ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
             if ln.startswith("model name")]
    if not names:
        pytest.skip("this kernel's /proc/cpuinfo has no model name")
    assert mm.machine()["cpu_model"] == names[0]


def test_numba_target_is_the_host_cpu_unless_numba_cpu_name_says_otherwise(monkeypatch):
    import llvmlite.binding as ll

    monkeypatch.delenv("NUMBA_CPU_NAME", raising=False)
    monkeypatch.delenv("NUMBA_CPU_FEATURES", raising=False)
    m = mm.machine()
    assert m["numba_cpu_name"] == ll.get_host_cpu_name()
    assert m["numba_cpu_name_env"] == "unset" and m["numba_cpu_features_env"] == "unset"
    monkeypatch.setenv("NUMBA_CPU_NAME", "generic")
    monkeypatch.setenv("NUMBA_CPU_FEATURES", "")
    m = mm.machine()
    assert m["numba_cpu_name"] == "generic" and m["numba_cpu_name_env"] == "generic"
    assert m["numba_cpu_features_env"] == ""  # set to empty is not unset
    assert "kernels for generic from NUMBA_CPU_NAME" in mm.machine_line()


def test_the_line_names_cpu_cores_versions_and_libraries(monkeypatch):
    monkeypatch.delenv("NUMBA_CPU_NAME", raising=False)
    m = mm.machine()
    line = mm.machine_line(["scipy"])
    from importlib.metadata import version

    assert line.startswith(f"Machine: {m['cpu_model']}, {m['cpu_count']} cores, ")
    for part in (f"numpy {m['numpy']}", f"numba {m['numba']}", f"llvmlite {m['llvmlite']}",
                 f"kernels for {m['numba_cpu_name']})", f"scipy {version('scipy')}", f"Python {m['python']}"):
        assert part in line, part
    assert "\n" not in line and not line.endswith(".")
    assert "not installed" in mm.machine_line(["surely-not-a-package-metaopt"])
    monkeypatch.setattr(mm, "_usable_cores", lambda: 1)
    if (os.cpu_count() or 1) > 1:
        assert f"{m['cpu_count']} cores (1 usable)" in mm.machine_line()


git = shutil.which("git")


@pytest.mark.skipif(git is None, reason="needs git")
def test_commit_of_a_checkout_clean_dirty_and_not_a_checkout(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}

    def run(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=repo, env=env, check=True, capture_output=True,
                              text=True).stdout.strip()

    run("init", "-q")
    (repo / "a.txt").write_text("one\n")
    run("add", "a.txt")
    run("commit", "-q", "-m", "first")
    short = run("rev-parse", "--short", "HEAD")
    assert mm._commit_of(repo) == short
    (repo / "untracked.txt").write_text("not a change of the checkout\n")
    assert mm._commit_of(repo) == short
    (repo / "a.txt").write_text("two\n")
    assert mm._commit_of(repo) == short + "+dirty"
    (repo / "sub").mkdir()
    assert mm._commit_of(repo / "sub") == ""  # inside another checkout: not metaopt's own
    assert mm._commit_of(tmp_path) == ""


def test_git_is_asked_once_per_process(monkeypatch):
    calls = []
    real = subprocess.run

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    mm.git_commit.cache_clear()
    monkeypatch.setattr(subprocess, "run", counting)
    try:
        first = mm.machine()["git_commit"]
        asked = len(calls)
        assert mm.machine()["git_commit"] == first and mm.machine_line().count("Machine:") == 1
        assert len(calls) == asked  # the second and third records asked git nothing
    finally:
        mm.git_commit.cache_clear()
