"""Start-up per job and the solving share of sweeps, side by side in one run (issue 20, item 5).

- A single run of the small sphere job (fresh interpreter each time; median of --repeats), with its figures
  (drawn by the figure worker, metaopt.app.figure_worker, and drawn in the run's own process) and without.
- Sweeps of --jobs such jobs (one seed each) through each launcher: basic (one process), parallel (joblib,
  --workers processes) with figures on and off, and ray_cluster (a local Ray cluster started on demand by
  the sweep; needs the cluster extra). Each is also run with --workers jobs, and the two sizes give the
  model docs/cluster.md uses: a sweep's wall = overhead + jobs x per-job core-seconds / workers.
- The solving share: the jobs' own solve time (result.json's ``wall_s``) summed, over the sweep's
  core-seconds (wall x workers).
- The mission study's job (IWPA on problem=paper): the share of the process's wall spent in the mission
  (result.json's ``mission_wall_s``), with figures and without; and the same job as a study runs it, a
  sweep of --mission-jobs scenario seeds through the parallel launcher: the missions' share of the
  sweep's core-seconds.

``python benchmarks/bench_sweep.py [--jobs 100] [--workers 2] [--repeats 5] [--mission-jobs 20]
[--write-docs]``; --write-docs puts the tables into docs/performance.md between the bench_sweep markers,
and the wall-time model built from them into docs/cluster.md between its markers. ``--model-only
--write-docs`` rebuilds the model from the tables already in docs/performance.md, measuring nothing.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _pages import write_blocks

from metaopt import docblocks
from metaopt.machine import machine_line

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance.md"
CLUSTER_DOC = ROOT / "docs" / "cluster.md"
BLOCK, MODEL_BLOCK = "bench_sweep", "bench_sweep.model"  # the generated blocks of the two pages
STUDY_JOBS = 400  # study_table1: 2 optimizers x 2 planning models x 100 scenario seeds
JOB = ["+optimizer=de", "problem=sphere", "problem.dim=5", "budget.max_evaluations=1000"]
MISSION = ["+optimizer=iwpa", "problem=paper"]
MISSION_SEED = 100  # the mission sweep's first scenario seed (tuning seeds: this measures time, not outcomes)
# Ray on loopback only (it would otherwise register the node under the first interface's address), and
# a cluster of its own: no RAY_ADDRESS, so the sweep starts one.
RAY_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def run(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> tuple[float, float]:
    """Run ``python -m metaopt ARGS``; returns (wall s, CPU s of it and the processes it waited for)."""
    full_env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    full_env.update({"MPLBACKEND": "Agg", **(env or {})})
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "metaopt", *args], cwd=cwd, capture_output=True, text=True,
                          env=full_env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"bench_sweep: python -m metaopt {' '.join(args)} failed:\n{proc.stderr[-3000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def solve_seconds(sweep: Path) -> float:
    return sum(json.loads(p.read_text())["wall_s"] for p in sweep.glob("*/result.json"))


def sweep(work: Path, name: str, jobs: int, workers: int, launcher: list[str], plots: bool) -> dict:
    folder = work / f"{name}_{jobs}"
    args = ["-m", *JOB, f"seed=range({jobs})", f"output.plots={str(plots).lower()}", *launcher,
            f"hydra.sweep.dir={folder}"]
    wall, cpu = run(args, work, RAY_ENV if "hydra/launcher=ray_cluster" in launcher else None)
    done = len(list(folder.glob("*/result.json")))
    if done != jobs:
        sys.exit(f"bench_sweep: {name}: {done} of {jobs} jobs wrote a result")
    return {"wall": wall, "cpu": cpu, "solve": solve_seconds(folder), "jobs": jobs, "workers": workers}


def _rows(lines: list[str], first_cell: str) -> list[list[str]]:
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in lines
            if ln.startswith("| ") and ln.split("|")[1].strip().startswith(first_cell)]


def model_lines(lines: list[str]) -> list[str]:
    """The wall-time model of a study on N cores, from the printed tables: wall = overhead + jobs x
    (start-up + solve) / N, with each launcher's fitted per-job core-seconds of the sphere job as the
    start-up, the mission's own time as the solve, and the figures' extra process wall when drawn."""
    machine = next(ln for ln in lines if ln.startswith("Machine: "))
    fits = {r[0]: (float(r[5]), float(r[6])) for r in _rows(lines, "") if len(r) == 8 and r[1].isdigit()}
    after = next(i for i, ln in enumerate(lines) if ln.startswith("### The mission study's job"))
    mission = {r[0]: (float(r[1]), float(r[2])) for r in _rows(lines[after:], "o") if len(r) == 4}
    solve = mission["off"][1]
    figures = mission["on"][0] - mission["off"][0]
    out = [f"From the tables of docs/performance.md ({machine[len('Machine: '):].rstrip('.')}): "
           f"start-up per job = the launcher's per-job core-seconds of the sphere job (fit), solve = "
           f"{solve:.1f} s (one paper mission's own time), figures = {figures:.1f} s (the mission job's "
           f"process wall with figures minus without); wall = overhead + {STUDY_JOBS} jobs "
           "(`+experiment=study_table1`) x (start-up + solve [+ figures]) / N.", "",
           "| launcher | start-up per job (core-s) | overhead (s) | figures | N = 2 (h) | N = 16 (h) | "
           "N = 64 (h) | N = 256 (h) |", "|---|---:|---:|---|---:|---:|---:|---:|"]
    for name, (per, over) in fits.items():
        if name == "basic" or "figures on" in name:  # one process; the figures are counted separately
            continue
        for label, extra in (("off", 0.0), ("on", figures)):
            cells = [(over + STUDY_JOBS * (per + solve + extra) / n) / 3600 for n in (2, 16, 64, 256)]
            out.append(f"| {name} | {per:.3f} | {over:.1f} | {label} | "
                       + " | ".join(f"{c:.2f}" for c in cells) + " |")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=100, help="jobs of each large sweep (default 100)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of parallel and ray (default 2)")
    ap.add_argument("--repeats", type=int, default=5, help="single runs per variant (default 5)")
    ap.add_argument("--mission-jobs", type=int, default=20,
                    help="scenario seeds of the mission sweep (default 20)")
    ap.add_argument("--no-ray", action="store_true", help="leave out the ray_cluster launcher")
    ap.add_argument("--write-docs", action="store_true",
                    help="write the tables into docs/performance.md and the model into docs/cluster.md")
    ap.add_argument("--model-only", action="store_true",
                    help="measure nothing: the model from the tables already in docs/performance.md")
    args = ap.parse_args()
    if args.model_only:
        model = model_lines(docblocks.read_block(DOC, BLOCK).splitlines())
        print("\n".join(model))
        if args.write_docs:
            write_blocks({CLUSTER_DOC: {MODEL_BLOCK: "\n".join(model)}})
        return
    if args.jobs <= args.workers or args.workers < 1 or args.repeats < 1 or args.mission_jobs < 1:
        sys.exit("bench_sweep: need --jobs > --workers >= 1, --repeats >= 1 and --mission-jobs >= 1")
    ray = not args.no_ray and importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is not None
    lines: list[str] = []

    def emit(s: str = "") -> None:
        print(s, flush=True)
        lines.append(s)

    command = " ".join(["python benchmarks/bench_sweep.py", *sys.argv[1:]]).replace(" --write-docs", "")
    # The machine may be shared: its load says how far the walls are from a quiet machine's.
    # the mission jobs pin numba's target when they import the missions' package: imported here as well,
    # so that the machine line names the target their kernels run on, not this process's host default
    import metaopt.problems.uav.numerics  # noqa: F401

    emit(f"{machine_line()}; run on {datetime.date.today()}, `{command}`; "
         f"load average (1 min) {os.getloadavg()[0]:.1f} at the start.")
    emit()
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        work = Path(tmp)
        emit(f"### A single run: `python -m metaopt {' '.join(JOB)}`")
        emit()
        emit(f"Fresh interpreter each time, median of {args.repeats} (min to max). CPU counts the figure "
             "worker's too (the run waits for it).")
        emit()
        emit("| figures | wall (s) | CPU (s) | solving (s) |")
        emit("|---|---:|---:|---:|")
        own = "on, in the run's own process (`METAOPT_FIGURE_WORKER=0`)"
        variants = [("on", True, "1"), (own, True, "0"),
                    ("off", False, "1")]
        for label, plots, worker in variants:
            walls, cpus, solves = [], [], []
            for i in range(args.repeats):
                out = work / f"single_{plots}_{worker}_{i}"
                w, c = run([*JOB, f"output.plots={str(plots).lower()}", f"hydra.run.dir={out}"], work,
                           {"METAOPT_FIGURE_WORKER": worker})
                walls.append(w)
                cpus.append(c)
                solves.append(json.loads((out / "result.json").read_text())["wall_s"])
            emit(f"| {label} | {statistics.median(walls):.2f} ({min(walls):.2f} to "
                 f"{max(walls):.2f}) | {statistics.median(cpus):.2f} | {statistics.median(solves):.4f} |")
        emit()

        w = args.workers
        joblib = ["hydra/launcher=parallel", f"hydra.launcher.n_jobs={w}"]
        launchers = [("basic", "basic", 1, [], False), ("parallel", "parallel, figures on", w, joblib, True),
                     ("parallel", "parallel", w, joblib, False)]
        if ray:
            local = ["hydra/launcher=ray_cluster", f"+hydra.launcher.ray.init.num_cpus={w}"]
            launchers.append(("ray", "ray_cluster (local cluster started by the sweep)", w, local, False))
        emit(f"### Sweeps of that job, one seed per job ({args.jobs} jobs and {w})")
        emit()
        emit("Core-seconds are the sweep's wall x its workers. Per job and overhead: the line through the "
             f"two sweep sizes (wall = overhead + jobs x per-job / workers). Solving share: the {args.jobs} "
             "jobs' own solve time (result.json's wall_s) over the large sweep's core-seconds. CPU per job "
             "counts the processes the sweep waited for (not the Ray cluster's workers).")
        emit()
        emit(f"| launcher | workers | wall, {args.jobs} jobs (s) | core-s per job | CPU s per job | "
             "per-job core-s (fit) | overhead per sweep (s, fit) | solving share |")
        emit("|---|---:|---:|---:|---:|---:|---:|---:|")
        for key, label, workers, launcher, plots in launchers:
            name = f"{key}_{'fig' if plots else 'nofig'}"
            big = sweep(work, name, args.jobs, workers, launcher, plots)
            small = sweep(work, name, w, workers, launcher, plots)
            per_job = (big["wall"] - small["wall"]) * workers / (args.jobs - w)
            overhead = small["wall"] - w * per_job / workers
            core_s = big["wall"] * workers
            cpu = f"{big['cpu'] / args.jobs:.3f}" if key != "ray" else "n/a"
            emit(f"| {label} | {workers} | {big['wall']:.1f} | {core_s / args.jobs:.3f} | {cpu} | "
                 f"{per_job:.3f} | {overhead:.1f} | {100 * big['solve'] / core_s:.2f} % |")
        if not ray:
            emit()
            emit("(ray_cluster left out: the cluster extra is not installed, or --no-ray.)")
        emit()

        emit(f"### The mission study's job: `python -m metaopt {' '.join(MISSION)}`")
        emit()
        emit("Figures drawn in the job's own process (`METAOPT_FIGURE_WORKER=0`), as a sweep's jobs "
             "draw them.")
        emit()
        emit("| figures | process wall (s) | in the mission (s) | share |")
        emit("|---|---:|---:|---:|")
        for plots in (True, False):
            out = work / f"mission_{plots}"
            # drawn in the process, as a sweep's job draws them: the model's figures cost per job
            wall, _ = run([*MISSION, f"output.plots={str(plots).lower()}", f"hydra.run.dir={out}"], work,
                          {"METAOPT_FIGURE_WORKER": "0"})
            inside = json.loads((out / "result.json").read_text())["mission_wall_s"]
            emit(f"| {'on' if plots else 'off'} | {wall:.2f} | {inside:.2f} | {100 * inside / wall:.1f} % |")
        emit()
        k = args.mission_jobs
        emit(f"### The mission study's jobs in a sweep: {k} scenario seeds through the parallel launcher")
        emit()
        emit("A study runs its missions as a sweep, whose workers keep their imports and compiled kernels "
             "from job to job. Share: the jobs' missions (result.json's mission_wall_s, summed) over the "
             "sweep's core-seconds (wall x workers), so start-up, each job's config and files and the "
             "workers' idle ends all count against it. Figures are off, the sweeps' default.")
        emit()
        emit("| workers | jobs | wall (s) | missions (s, summed) | share of core-seconds |")
        emit("|---:|---:|---:|---:|---:|")
        folder = work / "mission_sweep"
        wall, _ = run(["-m", *MISSION, f"scenario_seed=range({MISSION_SEED},{MISSION_SEED + k})", *joblib,
                       f"hydra.sweep.dir={folder}"], work)
        results = [json.loads(p.read_text()) for p in folder.glob("*/result.json")]
        if len(results) != k:
            sys.exit(f"bench_sweep: mission sweep: {len(results)} of {k} jobs wrote a result")
        inside = sum(r["mission_wall_s"] for r in results)
        emit(f"| {w} | {k} | {wall:.1f} | {inside:.1f} | {100 * inside / (wall * w):.1f} % |")
        emit()
        emit(f"Load average (1 min) at the end: {os.getloadavg()[0]:.1f}.")

    model = model_lines(lines)
    print("\n".join(["", *model]))
    if args.write_docs:
        write_blocks({DOC: {BLOCK: "\n".join(lines)}, CLUSTER_DOC: {MODEL_BLOCK: "\n".join(model)}})


if __name__ == "__main__":
    main()
