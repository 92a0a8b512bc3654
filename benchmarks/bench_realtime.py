"""Real-time figures of the core: objective throughput, time per replan, whole missions, compile time.

    python benchmarks/bench_realtime.py [--repeats 7] [--write-docs]

Prints every figure; with ``--write-docs`` also rewrites the generated part of docs/performance.md and
of README.md.
Everything is measured side by side in this one run, single-threaded, and reported as medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _pages import provenance, write_blocks
from _timing import alternating_rates
from metaopt.problems.uav import Scenario, UavOnlinePathProblem, paper_t0

import metaopt

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "performance.md"
BLOCK = "bench_realtime"  # the same block in docs/performance.md and README.md


KERNEL_CASES = [("equal_step", "static"), ("equal_step", "predicted"), ("equal_step", "robust"),
                ("heading", "static"), ("heading", "predicted"), ("heading", "robust")]


def preset(name: str) -> dict:
    """The mission options of ``problem=NAME`` (its registered defaults: what it flies)."""
    from metaopt.registry import problem_defaults

    return problem_defaults(name)


def plan_at_t0(encoding: str, model: str, kernel: str):
    """The paper's plan at t = 0 under a planning model (the default horizon and target model)."""
    options = {**preset("paper"), "encoding": encoding, "threat_model": model, "kernel": kernel}
    mission = UavOnlinePathProblem(Scenario.paper(), **options)
    return mission.instance(*mission.initial_state())


def throughput(batch: int, repeats: int, encoding: str = "equal_step",
               model: str = "static") -> tuple[float, float, float]:
    """Evaluations per second of the plan at t = 0 on uniform random batches, numpy and numba.

    The two kernels are timed alternately, repeat by repeat, so that both see the same machine load;
    returns the medians of numpy's and numba's rates and the median of the per-repeat ratios.
    """
    if (encoding, model) == ("equal_step", "static"):
        problems = {k: paper_t0(kernel=k) for k in ("numpy", "numba")}
    else:
        problems = {k: plan_at_t0(encoding, model, k) for k in ("numpy", "numba")}
    p = problems["numpy"]
    rng = np.random.default_rng(0)
    Y = p.lower + rng.random((batch, p.dim)) * (p.upper - p.lower)
    calls = max(3, 200_000 // batch)
    return alternating_rates(problems, Y, repeats, lambda kernel: calls)


def mission(name: str, deadline_s: float | None = None, problem: str = "paper") -> dict:
    m = UavOnlinePathProblem(Scenario.paper(), **preset(problem))
    budget = metaopt.Budget(max_seconds=deadline_s)
    t0 = time.perf_counter()
    r = m.run(metaopt.make(name), budget, seed=0, scenario_seed=0)
    wall = time.perf_counter() - t0
    walls = [p.wall_s for p in r.plans]
    return {
        "wall_s": wall, "outcome": r.outcome, "terminal_time_s": r.terminal_time_s,
        "replans": r.replans, "plan_median_s": statistics.median(walls), "plan_max_s": max(walls),
        "evals_per_plan": statistics.median(p.evaluations for p in r.plans),
        "evals_per_s": sum(p.evaluations for p in r.plans) / sum(walls),
        "replan_median_s": statistics.median(p.replan_s for p in r.plans),
        "deadline_hits": sum(p.stop_reason == "max_seconds" for p in r.plans),
        "realtime_factor": r.replans * m.control_period_s / sum(walls),
    }


def cli_mission(optimizer: str) -> tuple[float, dict]:
    """The README command, start-up included, in a fresh interpreter."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "metaopt", f"+optimizer={optimizer}", "problem=paper",
             f"hydra.run.dir={d}"], check=True, capture_output=True, cwd=d,
        )
        wall = time.perf_counter() - t0
        return wall, json.loads((Path(d) / "result.json").read_text())


def compile_time(cold: bool) -> float:
    """Seconds for a fresh interpreter to import the kernel and evaluate one batch.

    ``cold`` points numba at an empty cache directory, so the kernel is compiled from scratch.
    """
    code = ("import time; t=time.perf_counter(); from metaopt.problems.uav import paper_t0; "
            "import numpy as np; p=paper_t0(kernel='numba'); p.evaluate(np.zeros((1,p.dim))); "
            "print(time.perf_counter()-t)")
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as d:
        if cold:
            env["NUMBA_CACHE_DIR"] = d
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                             text=True, cwd=ROOT)
    return float(out.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--write-docs", action="store_true")
    args = ap.parse_args()

    lines = []

    def emit(s: str = "") -> None:
        print(s, flush=True)
        lines.append(s)

    emit(provenance(f"python benchmarks/bench_realtime.py --repeats {args.repeats}"))
    emit()
    emit("### Objective throughput (the paper's plan at t = 0, D = 9, 3 threats, one thread)")
    emit()
    emit("Every encoding and threat model (`problem=paper`'s horizon and target model), each kernel timed "
         "against its numpy twin in alternating repeats.")
    emit()
    emit("| encoding | threat model | batch | numpy (evals/s) | numba (evals/s) | "
         "numba / numpy (median of paired repeats) |")
    emit("|---|---|---:|---:|---:|---:|")
    for encoding, model in KERNEL_CASES:
        for batch in (100, 10_000):
            a, b, ratio = throughput(batch, args.repeats, encoding, model)
            emit(f"| {encoding} | {model} | {batch:,} | {a:,.0f} | {b:,.0f} | {ratio:.1f}x |")
    emit()
    emit("### Paper mission under RHC (Table 1 parameters, seed 0, scenario_seed 0, in process)")
    emit()
    emit("`optimizer` is the optimizer's own time per replan; `whole replan` adds building the plan, the "
         "checks and the fallback.")
    emit()
    emit("| problem | optimizer | outcome | terminal time (s) | replans | evaluations per replan (median) | "
         "optimizer per replan: median (s) | max (s) | whole replan: median (s) | faster than real time | "
         "mission wall (s) |")
    emit("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for problem in ("paper", "paper_literal"):
        for name in ("wpa", "iwpa"):
            r = mission(name, problem=problem)
            emit(f"| {problem} | {name} | {r['outcome']} | {r['terminal_time_s']:.1f} | {r['replans']} | "
                 f"{r['evals_per_plan']:,.0f} | {r['plan_median_s']:.3f} | {r['plan_max_s']:.3f} | "
                 f"{r['replan_median_s']:.3f} | {r['realtime_factor']:.1f}x | {r['wall_s']:.2f} |")
    emit()
    emit("### The README command, start-up included (fresh interpreter, compiled kernel cached)")
    emit()
    emit("| command | wall (s) | outcome | terminal time (s) |")
    emit("|---|---:|---|---:|")
    for name in ("iwpa", "wpa"):
        wall, res = cli_mission(name)
        emit(f"| `python -m metaopt +optimizer={name} problem=paper` | {wall:.2f} | {res['outcome']} | "
             f"{res['terminal_time_s']:.1f} |")
    emit()
    emit("### Kernel start-up in a fresh interpreter (import, then one evaluation)")
    emit()
    cold = statistics.median(compile_time(True) for _ in range(3))
    warm = statistics.median(compile_time(False) for _ in range(3))
    emit("| numba cache | seconds (median of 3) |")
    emit("|---|---:|")
    emit(f"| empty (compiles) | {cold:.2f} |")
    emit(f"| populated (loads) | {warm:.2f} |")
    emit()
    emit("### A real-time deadline per replan (`planner.deadline_s`)")
    emit()
    emit("| optimizer | deadline (s) | replans cut short | outcome | terminal time (s) | "
         "wall per replan: median (s) |")
    emit("|---|---:|---:|---|---:|---:|")
    for name, deadline in (("iwpa", 0.05), ("wpa", 0.05)):
        r = mission(name, deadline)
        emit(f"| {name} | {deadline} | {r['deadline_hits']} of {r['replans']} | {r['outcome']} | "
             f"{r['terminal_time_s']:.1f} | {r['plan_median_s']:.3f} |")

    if args.write_docs:
        block = "\n".join(lines) + "\n"
        write_blocks({DOC: {BLOCK: block}, ROOT / "README.md": {BLOCK: block}})


if __name__ == "__main__":
    main()
