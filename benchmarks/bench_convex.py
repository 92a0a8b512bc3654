"""The convex reference (issue 5): bounds at t = 0, the optimizers' gaps to them, time per solve.

    python benchmarks/bench_convex.py [--seeds 10] [--budgets 5000 20000] [--repeats 30] [--quick]
                                      [--write-docs]

Prints, as markdown tables; with ``--write-docs`` also rewrites the generated blocks of docs/convex.md:

1. the lower and upper bounds of the paper's t = 0 plan, the classes solved, and the time per solve
   (median over ``--repeats`` re-solves of the same plan, and of the single SOCP solves inside them);
2. the gap (cost - lower bound) / lower bound of every registered optimizer at t = 0 with equal
   evaluation budgets and several seeds (and with each optimizer's own default stopping rule);
3. the time of the reference per replan over a whole mission flown by ``convex``, and, beside each
   other optimizer's mission (``reference=``), the gap of every one of its plans;
4. the reference's own gap on random plans, with the default and the normalised objective.

Single-threaded; one run of the script produces every number side by side.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np
from _pages import command, write_blocks
from metaopt.problems.uav import PAPER_MODEL, EqualStepProblem, Scenario, UavOnlinePathProblem, paper_t0
from metaopt.problems.uav.convex import ConvexReference

import metaopt
from metaopt.machine import machine_line

DOC = Path(__file__).resolve().parent.parent / "docs" / "convex.md"


def pct(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:.3f} %"


def bounds_at_t0(repeats: int) -> tuple[str, float, float]:
    p = paper_t0()
    ref = ConvexReference()
    t0 = time.perf_counter()
    rep = ref.solve(p)
    first = time.perf_counter() - t0
    walls, solves = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = ref.solve(p)
        walls.append(time.perf_counter() - t0)
        solves += r.solve_seconds
    counts = (rep.restriction_classes, rep.pruned_classes, rep.relaxation_classes, rep.empty_classes)
    rows = [
        ("lower bound (certified)", f"{rep.lower_bound:.3f}"),
        ("upper bound (restricted path + sequential steps, truly feasible)", f"{rep.upper_bound:.3f}"),
        ("gap of the reference itself", pct(rep.gap)),
        ("status", rep.status),
        ("classes: restricted / pruned by the upper bound / relaxed / empty", " / ".join(map(str, counts))),
        ("SOCP solves per plan", str(len(rep.solve_seconds))),
        ("true-cost evaluations per plan", str(rep.evaluations)),
        ("first solve, including building the DPP program", f"{first * 1e3:.0f} ms"),
        (f"time per plan, median of {repeats} re-solves", f"{statistics.median(walls) * 1e3:.1f} ms"),
        ("time per SOCP solve, median", f"{statistics.median(solves) * 1e3:.2f} ms"),
    ]
    text = "| quantity | value |\n| --- | --- |\n" + "".join(f"| {a} | {b} |\n" for a, b in rows)
    return text, rep.lower_bound, rep.upper_bound


def gaps_at_t0(lb: float, ub: float, seeds: int, budgets: list[int]) -> str:
    p = paper_t0()
    names = [n for n in metaopt.available() if n != "convex"]
    cols = [f"{b:,} evaluations" for b in budgets] + ["own default stop"]
    out = [f"Gap (paper cost - lower bound) / lower bound over {seeds} seeds: median / best / worst over "
           "the feasible runs; `feas` counts feasible runs; `< UB` counts runs cheaper than the reference "
           "path; the last column adds the median evaluations and wall time of a run.\n",
           "| optimizer | " + " | ".join(cols) + " |", "| --- |" + " --- |" * len(cols)]
    for name in names:
        cells = []
        for b in [*budgets, None]:
            gaps, evals, walls, beat = [], [], [], 0
            for seed in range(seeds):
                res = metaopt.make(name).minimize(p, metaopt.Budget(max_evaluations=b) if b else None,
                                                  np.random.default_rng(seed))
                evals.append(res.evaluations)
                walls.append(res.wall_time_s)
                if res.feasible:
                    gaps.append((res.objective - lb) / lb)
                    beat += res.objective < ub
            if gaps:
                cell = (f"{pct(statistics.median(gaps))} / {pct(min(gaps))} / {pct(max(gaps))}, "
                        f"feas {len(gaps)}/{seeds}, < UB {beat}")
            else:
                cell = f"no feasible run (0/{seeds})"
            if b is None:
                cell += f", {int(statistics.median(evals)):,} evals, {statistics.median(walls) * 1e3:.0f} ms"
            cells.append(cell)
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    res = metaopt.make("convex").minimize(p, None, 0)
    cell = f"{pct((res.objective - lb) / lb)} ({res.evaluations} evaluations"
    out.append(f"| convex | {cell}) | {cell}) | {cell}, {res.wall_time_s * 1e3:.0f} ms) |")
    return "\n".join(out) + "\n"


def missions(budget: int) -> str:
    mission = UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL)
    res = mission.run(metaopt.make("convex"), metaopt.Budget(max_evaluations=budget), seed=0)
    walls = [p.wall_s for p in res.plans]
    solves = [p.extra["solve_s_median"] for p in res.plans]
    gaps = [(p.extra["upper_bound"] - p.extra["lower_bound"]) / p.extra["lower_bound"] for p in res.plans
            if math.isfinite(p.extra["upper_bound"])]
    rows = [
        ("outcome", f"{res.outcome} at t = {res.terminal_time_s:g} s, {res.replans} replans"),
        ("wall time per replan: median / 90th percentile / max",
         f"{statistics.median(walls) * 1e3:.1f} / {np.percentile(walls, 90) * 1e3:.1f} / "
         f"{max(walls) * 1e3:.1f} ms"),
        ("SOCP solve, median of the per-replan medians", f"{statistics.median(solves) * 1e3:.2f} ms"),
        ("reference gap (UB - LB) / LB per replan: median / max",
         f"{pct(statistics.median(gaps))} / {pct(max(gaps))}"),
    ]
    out = ["The paper's mission flown by `convex` (seed 0, scenario_seed 0):\n",
           "| quantity | value |\n| --- | --- |\n" + "".join(f"| {a} | {b} |\n" for a, b in rows),
           f"Beside each other optimizer's mission ({budget:,} evaluations per replan, seed 0, "
           "`reference=lower_bound_reference()`), the gap of its feasible plans to each plan's bound, and "
           "the reference's time per replan:\n",
           "| optimizer | outcome | replans | infeasible plans | gap median | gap max "
           "| reference time, median |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    ref = ConvexReference()
    for name in [n for n in metaopt.available() if n != "convex"]:
        times: list[float] = []

        def reference(problem, times=times):
            t0 = time.perf_counter()
            bounds = ref.bounds(problem)
            times.append(time.perf_counter() - t0)
            return bounds

        r = mission.run(metaopt.make(name), metaopt.Budget(max_evaluations=budget), seed=0,
                        reference=reference)
        g = [(p.paper_cost - p.extra["lower_bound"]) / p.extra["lower_bound"] for p in r.plans if p.feasible]
        med, top = (statistics.median(g), max(g)) if g else (math.nan, math.nan)
        out.append(f"| {name} | {r.outcome} at {r.terminal_time_s:.1f} s | {r.replans} | "
                   f"{sum(not p.feasible for p in r.plans)} | {pct(med)} | {pct(top)} | "
                   f"{statistics.median(times) * 1e3:.1f} ms |")
    return "\n".join(out) + "\n"


def random_plans(n: int) -> str:
    """The reference's own gap on random plans: start, target and 0-4 threats uniform in the airspace."""
    rng = np.random.default_rng(12345)
    ref = ConvexReference()
    out = ["Random plans (start, target and 0 to 4 threats of radius 300-4000 m uniform in the airspace, "
           "current track within 60 deg of ST, 2 to 9 stations, seed 12345):\n",
           "| objective | plans | ok / no feasible found / infeasible "
           "| reference gap: median / 90th pct / max | restriction violations | time per plan, median |",
           "| --- | --- | --- | --- | --- | --- |"]
    for label, opts in (("default (paper)", {}), ("normalized=true", {"normalized": True})):
        gaps, status, viol, walls = [], {"ok": 0, "no_feasible_found": 0, "infeasible": 0}, 0, []
        while sum(status.values()) < n:
            s, t = rng.uniform(-9500, 9500, 2), rng.uniform(-9500, 9500, 2)
            if np.hypot(*(t - s)) < 3000:
                continue
            theta = math.degrees(math.atan2(t[1] - s[1], t[0] - s[0]))
            threats = [(*rng.uniform(-10_000, 10_000, 2), rng.uniform(300, 4000))
                       for _ in range(rng.integers(0, 5))]
            p = EqualStepProblem(s, t, theta + rng.uniform(-60, 60), threats, int(rng.integers(2, 10)),
                                 **opts)
            t0 = time.perf_counter()
            rep = ref.solve(p)
            walls.append(time.perf_counter() - t0)
            status[rep.status] += 1
            viol += rep.restriction_violations
            if math.isfinite(rep.gap):
                gaps.append(rep.gap)
        counts = " / ".join(str(status[k]) for k in ("ok", "no_feasible_found", "infeasible"))
        out.append(f"| {label} | {n} | {counts} "
                   f"| {pct(statistics.median(gaps))} / {pct(float(np.percentile(gaps, 90)))} / "
                   f"{pct(max(gaps))} | {viol} | {statistics.median(walls) * 1e3:.1f} ms |")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--budgets", type=int, nargs="+", default=[5_000, 20_000])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--mission-budget", type=int, default=20_000)
    ap.add_argument("--random-plans", type=int, default=200)
    ap.add_argument("--quick", action="store_true", help="2 seeds, 5 repeats, 20 random plans, no missions")
    ap.add_argument("--write-docs", action="store_true", help="rewrite the generated part of docs/convex.md")
    a = ap.parse_args()
    if a.quick:
        a.seeds, a.repeats, a.random_plans = 2, 5, 20
    start = time.perf_counter()
    blocks: dict[str, str] = {}
    blocks["t0"], lb, ub = bounds_at_t0(a.repeats)
    blocks["gaps"] = gaps_at_t0(lb, ub, a.seeds, a.budgets)
    if not a.quick:
        blocks["missions"] = missions(a.mission_budget)
    blocks["random"] = random_plans(a.random_plans)
    elapsed = time.perf_counter() - start
    blocks["machine"] = (f"Generated by `{command(drop=['--write-docs'])}` in {elapsed:.0f} s. "
                         f"{machine_line(['cvxpy', 'clarabel'])}.\n")
    for key, body in blocks.items():
        print(f"## {key}\n\n{body}")
    if a.write_docs:
        write_blocks({DOC: {f"bench_convex.{key}": body for key, body in blocks.items()}})


if __name__ == "__main__":
    main()
