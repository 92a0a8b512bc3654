"""The cluster route, tested for real: a local Ray cluster started on this machine (``ray start --head``,
its own processes, directory and environment), a sweep through ``hydra/launcher=ray_cluster`` with a plugin
optimizer, a rerun with ``resume=true``, and every result.json equal to the basic launcher's bit for bit
but for the fields that measure the machine (``wall_s``, ``machine``). The cluster is stopped by its
process group whatever happens. Needs the cluster extra (``pip install -e ".[test,cluster]"``)."""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from repo_paths import ROOT

EXAMPLES = ROOT / "docs" / "examples"
PLUGIN = EXAMPLES / "my_optimizer.py"
RAY = Path(sys.executable).with_name("ray")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None or not RAY.exists(),
                       reason='the cluster extra is not installed (pip install -e ".[test,cluster]")'),
]
SWEEP = ["-m", "+optimizer=de,pso,one_plus_lambda", "problem=sphere", "problem.dim=3", "seed=0,1",
         "budget.max_evaluations=300", "output.plots=false"]
MACHINE_FIELDS = {"wall_s", "machine"}  # wall-clock time and the host's description
# Loopback only: Ray would otherwise register the node under the first network interface's address.
LOOPBACK = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(pgid: int) -> None:
    """End the cluster's processes (one process group: ``ray start`` ran in a session of its own)."""
    for sig, wait_s in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        end = time.monotonic() + wait_s
        while time.monotonic() < end:
            try:
                os.killpg(pgid, 0)
            except ProcessLookupError:
                return
            time.sleep(0.2)


@pytest.fixture(scope="module")
def cluster():
    """A two-CPU Ray head on 127.0.0.1, started from a directory of its own, without METAOPT_PLUGINS
    in its environment and with a token of this test's; yields (address, its log folder, the env a
    driver needs)."""
    temp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # Ray's socket paths must stay short
    auth = {"RAY_AUTH_TOKEN": secrets.token_hex(16), **LOOPBACK}
    env = {k: v for k, v in os.environ.items() if k not in ("METAOPT_PLUGINS", "RAY_ADDRESS")} | auth
    address = f"127.0.0.1:{_free_port()}"
    with open(temp / "start.log", "w") as log:
        proc = subprocess.Popen([str(RAY), "start", "--head", "--node-ip-address=127.0.0.1",
                                 f"--port={address.split(':')[1]}", "--num-cpus=2", "--include-dashboard=false",
                                 "--disable-usage-stats", f"--temp-dir={temp}"],
                                cwd=temp, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert proc.wait(timeout=120) == 0, (temp / "start.log").read_text()[-3000:]
        yield address, temp / "session_latest" / "logs", auth
    finally:
        _stop(proc.pid)
        shutil.rmtree(temp, ignore_errors=True)


def _sweep(cwd: Path, extra: list[str], env: dict[str, str]) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "metaopt", *SWEEP, *extra], cwd=cwd, capture_output=True,
                          text=True, timeout=300,
                          env={**os.environ, "METAOPT_PLUGINS": str(PLUGIN), "MPLBACKEND": "Agg", **env})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _results(sweep: Path) -> dict[str, dict]:
    return {p.parent.name: json.loads(p.read_text()) for p in sorted(sweep.glob("*/result.json"))}


def _tasks_run(logs: Path) -> int:
    """How many tasks the cluster's worker processes ran (each starts its .out log with a task line)."""
    return sum(f.read_text().count(":task_name:_run_job") for f in logs.glob("worker-*.out"))


def test_ray_cluster_sweep_matches_basic_launcher_and_resumes(tmp_path, cluster):
    address, logs, env = cluster
    _sweep(tmp_path, ["hydra.sweep.dir=basic"], {})
    # A relative sweep folder: the jobs must write it here, not where the cluster was started.
    ray_args = ["hydra.sweep.dir=ray", "hydra/launcher=ray_cluster", f"hydra.launcher.ray.init.address={address}"]
    first = _sweep(tmp_path, ray_args, env)
    assert "6 finished, 0 failed, 0 skipped" in first.stdout + first.stderr
    assert _tasks_run(logs) == 6  # in the cluster's own workers
    basic, ray = _results(tmp_path / "basic"), _results(tmp_path / "ray")
    assert sorted(ray) == [str(i) for i in range(6)] == sorted(basic)
    assert {r["optimizer"] for r in ray.values()} == {"de", "pso", "one_plus_lambda"}  # the plugin reached them
    for num in basic:
        assert basic[num].keys() == ray[num].keys()
        assert {k: v for k, v in ray[num].items() if k not in MACHINE_FIELDS} == \
            {k: v for k, v in basic[num].items() if k not in MACHINE_FIELDS}, num
    assert (tmp_path / "ray" / "0" / ".hydra" / "hydra.yaml").read_text().count("id: job_id_for_0") == 1

    written = {p: p.read_bytes() for p in (tmp_path / "ray").glob("*/result.json")}
    again = _sweep(tmp_path, [*ray_args, "resume=true"], env)
    assert "0 finished, 0 failed, 6 skipped" in again.stdout + again.stderr
    assert _tasks_run(logs) == 12
    assert {p: p.read_bytes() for p in written} == written
    skipped = [ln.split("\t")[2] for ln in (tmp_path / "ray" / "sweep.log").read_text().splitlines()]
    assert skipped == ["finished"] * 6 + ["skipped"] * 6
