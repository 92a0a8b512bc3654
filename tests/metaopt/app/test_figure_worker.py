"""The single run's figure worker (metaopt.app.figure_worker): it draws a finished run's figures as the
run would, leaves what it cannot draw to the run, and stops when it has nothing to draw."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from metaopt.app import figure_worker
from metaopt.task import Output


def _worker() -> figure_worker.FigureWorker:
    worker = figure_worker.FigureWorker.start()
    if worker is None:
        pytest.skip("no worker on this machine (one core, or no fork)")
    return worker


def _gone(pid: int) -> bool:
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "sphere"
    proc = subprocess.run([sys.executable, "-m", "metaopt", "+optimizer=de", "problem=sphere", "problem.dim=3",
                           "budget.max_evaluations=300", "output.plots=false", f"hydra.run.dir={out}"],
                          capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not (out / "convergence.png").exists()
    return out


def test_the_worker_draws_a_finished_run(finished_run):
    worker = _worker()
    drawn = worker.draw(finished_run, Output(True, 3, False))
    assert drawn == [finished_run.resolve() / "convergence.png"]
    assert drawn[0].read_bytes().startswith(b"\x89PNG")
    assert _gone(worker.pid)
    assert worker.draw(finished_run, Output(True, 3, False)) is None  # used once


def test_a_run_the_worker_cannot_draw_is_left_to_the_run(tmp_path):
    worker = _worker()
    assert worker.draw(tmp_path, Output(True, 3, False)) is None  # no result.json there
    assert _gone(worker.pid)


def test_an_unused_worker_stops(monkeypatch):
    monkeypatch.delenv(figure_worker.ENV, raising=False)
    figure_worker.start()
    worker = figure_worker._worker
    if worker is None:
        pytest.skip("no worker on this machine (one core, or no fork)")
    figure_worker.stop()
    assert _gone(worker.pid) and figure_worker.take() is None


def test_the_switch_turns_it_off(monkeypatch):
    monkeypatch.setenv(figure_worker.ENV, "0")
    assert figure_worker.FigureWorker.start() is None


def test_a_bad_switch_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "metaopt", "+optimizer=de", "problem=sphere",
                           f"hydra.run.dir={tmp_path / 'run'}"], capture_output=True, text=True, timeout=300,
                          env={**os.environ, figure_worker.ENV: "off"})
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "metaopt: error: METAOPT_FIGURE_WORKER='off': allowed values are 1 (the default: a single run draws "
        "its figures in a worker process where it helps) and 0 (in its own process)"]
    assert not (tmp_path / "run").exists()
