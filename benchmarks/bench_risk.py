"""Speed of the risk model (issue 17): the compiled risk kernel against its numpy twin, and the replan time
of IWPA at Table 1, side by side in one run.

    python benchmarks/bench_risk.py [--repeats 5] [--seeds 100-104] [--no-missions] [--write-docs]

1. Kernel throughput: evaluations per second of one plan under the risk model at problem=paper's
   sample count, numba against numpy in alternating repeats (so that both see the same machine load),
   for the controls and equal-step encodings, at t = 0 of the paper's mission and in a crowded state
   (UAV0 amid the threats after their first turn, where most candidates pass near a sample).
2. Replan time: IWPA at Table 1 flying problem=paper's missions on tuning seeds, in process, one
   thread: the whole replan (instance, samples, optimizer, checks, fallback) and the optimizer's part,
   median and maximum over every replan; and the same missions under problem=paper_robust (the model
   problem=paper had before the risk model: robust disks, equal steps, evasive fallback), as the scale
   of this machine at the moment of the run.

``--write-docs`` also writes the block ``bench_risk`` of docs/performance.md.

Every figure is this machine's, measured in this run; the ratios are what carries to another machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from _timing import alternating_rates  # noqa: E402
from tune_planning import parse_seeds  # noqa: E402


def preset(name: str) -> dict:
    """The mission options ``problem=NAME`` flies (a registered problem or preset, its defaults)."""
    from metaopt.registry import load_builtins, problem_defaults

    load_builtins()
    return problem_defaults(name)


def plan_problem(encoding: str, kernel: str, crowded: bool):
    """A plan of the paper's mission under problem=paper's risk settings, at t = 0 or in a crowded state
    (UAV0 at (-3000, -3000), t = 13 s, heading 45 degrees: the threats' samples have turned once)."""
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem

    options = {**preset("paper"), "threat_model": "risk", "encoding": encoding, "kernel": kernel,
               "fallback": "none"}
    m = UavOnlinePathProblem(Scenario.paper(), **options)
    pos, vel = m.initial_state()
    t = 0.0
    if crowded:
        pos = pos.copy()
        pos[0] = (-3000.0, -3000.0)
        t = 13.0
    samples = m.sample_threats(pos, vel, t, np.random.default_rng(1))
    return m.instance(pos, vel, 45.0, t, samples=samples)


def throughput(encoding: str, crowded: bool, batch: int, repeats: int) -> tuple[float, float, float]:
    """Median evaluations per second of numpy and numba, and the median of the paired ratios."""
    problems = {k: plan_problem(encoding, k, crowded) for k in ("numpy", "numba")}
    p = problems["numpy"]
    rng = np.random.default_rng(0)
    if encoding == "equal_step":  # near the straight line, where plans are (the box is far wider)
        Y = np.clip(rng.normal(0.0, 300.0, (batch, p.dim)), p.lower, p.upper)
    else:
        Y = p.lower + rng.random((batch, p.dim)) * (p.upper - p.lower)
    return alternating_rates(problems, Y, repeats,
                             lambda kernel: 1 if kernel == "numpy" else max(3, 100_000 // batch))


def missions(options: dict, seeds: list[int]) -> dict:
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem

    import metaopt

    replan, optimizer, evals, outcomes = [], [], [], []
    for s in seeds:
        m = UavOnlinePathProblem(Scenario.paper(), **options)
        r = m.run(metaopt.make("iwpa"), None, seed=s, scenario_seed=s)
        replan += [p.replan_s for p in r.plans]
        optimizer += [p.wall_s for p in r.plans]
        evals += [p.evaluations for p in r.plans]
        outcomes.append(f"{s}: {r.outcome} {r.terminal_time_s:.0f} s")
    return {"replans": len(replan), "replan_median": statistics.median(replan), "replan_max": max(replan),
            "optimizer_median": statistics.median(optimizer), "optimizer_max": max(optimizer),
            "evals_median": statistics.median(evals), "outcomes": outcomes,
            "per_eval_us": 1e6 * sum(optimizer) / sum(evals)}


def main() -> None:
    # the missions' package pins numba's target on import; before the machine line, so that it names it
    import metaopt.problems.uav  # noqa: F401
    from _pages import command, provenance, write_blocks

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seeds", default="100-104")
    ap.add_argument("--no-missions", action="store_true")
    ap.add_argument("--write-docs", action="store_true",
                    help="also write the block bench_risk of docs/performance.md")
    args = ap.parse_args()
    lines: list[str] = []

    def out(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out(f"{provenance(command(drop=['--write-docs']))} Load average at the start {load:.1f}.\n")
    samples = preset("paper")["risk_samples"]
    out(f"Risk kernel against its numpy twin ({samples} samples per threat, problem=paper's horizon):\n")
    out("| encoding | state | batch | numpy (evals/s) | numba (evals/s) | numba / numpy |")
    out("|---|---|---:|---:|---:|---:|")
    for encoding in ("controls", "equal_step"):
        for crowded in (False, True):
            for batch in (100, 10_000):
                a, b, ratio = throughput(encoding, crowded, batch, args.repeats)
                state = "crowded" if crowded else "t = 0"
                out(f"| {encoding} | {state} | {batch:,} | {a:,.0f} | {b:,.0f} | {ratio:.0f}x |")
    if not args.no_missions:
        seeds = parse_seeds(args.seeds)
        out(f"\nReplan time of IWPA at Table 1 (tuning seeds {args.seeds}, in process, one thread):\n")
        out("| planning model | replans | whole replan: median (s) | max (s) | optimizer: median (s) | "
            "max (s) | evaluations per replan (median) | optimizer time per evaluation (us) |")
        out("|---|---:|---:|---:|---:|---:|---:|---:|")
        runs = {"problem=paper": preset("paper"), "problem=paper_robust": preset("paper_robust")}
        outcomes = []
        for name, options in runs.items():
            r = missions(options, seeds)
            out(f"| {name} | {r['replans']} | {r['replan_median']:.3f} | {r['replan_max']:.3f} | "
                f"{r['optimizer_median']:.3f} | {r['optimizer_max']:.3f} | {r['evals_median']:,.0f} | "
                f"{r['per_eval_us']:.2f} |")
            outcomes.append(f"{name}: {'; '.join(r['outcomes'])}")
        out("")
        for o in outcomes:
            out(f"- missions, {o}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    out(f"\nLoad average at the end: {load:.1f}.")
    if args.write_docs:
        write_blocks({ROOT / "docs" / "performance.md": {"bench_risk": "\n".join(lines).rstrip()}})


if __name__ == "__main__":
    main()
