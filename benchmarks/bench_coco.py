"""The baselines on COCO's bbob suite, and our CMA-ES against pycma's ``cma.fmin`` (docs/baselines.md).

    nice -n 10 python benchmarks/bench_coco.py --out /tmp/coco_bench --jobs 2           # the documented run
    python benchmarks/bench_coco.py --out /tmp/coco_quick --quick                       # a smoke run

Each part (the six baselines, cma.fmin, NGOpt per dimension) keeps its rows in ``OUT/<part>.csv``; run the
same command again after an interruption and the finished parts are read back, not run again.

1. The six cheap baselines (PSO, GA, DE, CMA-ES, WPA, IWPA, their default parameters) on bbob: all 24
   functions, instances ``INSTANCES``, dimensions 2, 5 and 10, at 1 000 x dim evaluations, through
   ``python -m metaopt.coco``'s runner (COCO's observer, the Evaluator's exact budgets, one seed per
   problem from ``SeedSequence(0)``).
2. nevergrad's NGOpt on what fits (``NGOPT_DIMS`` and ``NGOPT_INSTANCES`` below): NGOpt costs 10-50 ms per
   evaluation on this (shared) machine (measured: about 95 s for one 2-D run of 2 000 evaluations, 105 s
   for a 5-D run of 5 000, 130 s for a 10-D run of 10 000), about a thousand times the others, so the
   full grid (360 runs) would take about 5 hours of two cores.
3. cocopp on all seven result folders (``OUT/ppdata``); its ECDFs aggregated over the 24 functions, one
   per dimension, copied as PNG into docs/coco/.
4. ``cma.fmin`` (pycma's own IPOP loop: ``restarts=9``, ``incpopsize=2``, ``maxfevals`` the budget, the
   same box, bound handler, initial step and active update as ``cmaes``, pycma's default termination
   criteria, a new uniform initial mean per restart) on the same problems, evaluated directly (no
   observer); its best value within the first ``budget`` evaluations against ours, paired over
   (function, instance) per dimension with a Wilcoxon signed-rank test on log10 of the gap
   (floored at 1e-8, COCO's final target).
5. The generated block of docs/baselines.md (marker ``coco``): what was run, the machine, the compute
   time, the fraction of (function, instance, target) triples solved per optimizer and dimension at the
   end of the budget (COCO's 51 targets f_opt + 10^k, k = 2, 1.8, ..., -8), and the cma.fmin test.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _pages import write_blocks

from metaopt import coco
from metaopt.coco_run import Arm, run_seed
from metaopt.machine import machine_line

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "baselines.md"
FIGURES = ROOT / "docs" / "coco"
MARK = "coco"
CHEAP = ["pso", "ga", "de", "cmaes", "wpa", "iwpa"]
NGOPT = Arm("ngopt", "nevergrad", {"method": "NGOpt"})
# What fits in about 90 minutes of two cores shared with other jobs (cmaes and cma.fmin cost 0.5-5 s per
# run there, NGOpt about 100 s): 3 of the 5 instances COCO uses, and NGOpt on one instance in 2-D and 5-D.
INSTANCES = [1, 2, 3]
NGOPT_DIMS = [2, 5]
NGOPT_INSTANCES = [1]
TARGETS = 10.0 ** np.arange(2.0, -8.01, -0.2)  # COCO's 51 ECDF targets, f - f_opt
FLOOR = 1e-8


def grid(quick: bool) -> dict[str, Any]:
    if quick:
        return {"functions": [1, 8, 15], "instances": [1, 2], "dims": [2], "budget": 100,
                "ngopt_dims": [2], "ngopt_instances": [1]}
    return {"functions": list(range(1, 25)), "instances": INSTANCES, "dims": [2, 5, 10],
            "budget": 1000, "ngopt_dims": NGOPT_DIMS, "ngopt_instances": NGOPT_INSTANCES}


def fmin_run(args: tuple[int, int, int, int, int]) -> dict[str, Any]:
    """One ``cma.fmin`` run on bbob (function, instance, dim) with ``budget`` evaluations."""
    import warnings

    import cma
    from metaopt.problems.bbob import BbobFunction

    function, instance, dim, budget, seed = args
    warnings.simplefilter("ignore")
    problem = BbobFunction(function, instance, dim)
    lower, upper = problem.lower, problem.upper
    rng = np.random.default_rng(run_seed(seed, function, instance, dim))
    best, count = np.inf, 0

    def f(x: np.ndarray) -> float:
        nonlocal best, count
        count += 1
        value = problem(x)
        if count <= budget:  # values past the budget (pycma ends mid-generation) are not counted
            best = min(best, value)
        return value

    opts = {"bounds": [lower.tolist(), upper.tolist()], "BoundaryHandler": "BoundTransform",
            "CMA_stds": (upper - lower).tolist(), "CMA_active": True, "maxfevals": budget,
            "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9, "verb_log": 0, "verb_disp": 0}
    start = time.perf_counter()
    cma.fmin(f, lambda: lower + rng.random(dim) * (upper - lower), 0.25, opts, restarts=9, incpopsize=2)
    return {"optimizer": "cma.fmin", "function": function, "instance": instance, "dim": dim,
            "evaluations": min(count, budget), "gap": best - problem.optimum_value,
            "seconds": time.perf_counter() - start}


def evaluation_cost_us(n: int = 20_000) -> float:
    """Microseconds per point of ``BbobFunction.evaluate`` (f10, 10-D, one batch of ``n`` points)."""
    from metaopt.problems.bbob import BbobFunction

    p = BbobFunction(10, 1, 10)
    X = np.random.default_rng(0).uniform(-5, 5, (n, 10))
    start = time.perf_counter()
    p.evaluate(X)
    return (time.perf_counter() - start) / n * 1e6


def solved_fractions(rows: pd.DataFrame) -> pd.DataFrame:
    """Fraction of (function, instance, target) triples reached at the end of the budget, per optimizer
    and dimension."""
    hit = rows["gap"].to_numpy()[:, None] <= TARGETS[None, :]
    rows = rows.assign(solved=hit.mean(axis=1))
    return rows.pivot_table(index="optimizer", columns="dim", values="solved", aggfunc="mean")


def fmin_comparison(ours: pd.DataFrame, theirs: pd.DataFrame) -> pd.DataFrame:
    from scipy.stats import wilcoxon

    keys = ["function", "instance", "dim"]
    both = ours[keys + ["gap"]].merge(theirs[keys + ["gap"]], on=keys, suffixes=("_ours", "_fmin"))
    out = []
    for dim, g in both.groupby("dim"):
        a = np.log10(np.maximum(g["gap_ours"].to_numpy(), FLOOR))
        b = np.log10(np.maximum(g["gap_fmin"].to_numpy(), FLOOR))
        d = a - b
        p = float(wilcoxon(a, b).pvalue) if np.any(d != 0) else 1.0
        out.append({"dim": dim, "pairs": len(g), "ours better": int(np.sum(d < 0)),
                    "fmin better": int(np.sum(d > 0)), "ties": int(np.sum(d == 0)),
                    "median log10 gap, ours": float(np.median(a)),
                    "median log10 gap, fmin": float(np.median(b)),
                    "Wilcoxon p": p})
    return pd.DataFrame(out)


def copy_figures(pp: Path, dims: list[int]) -> list[Path]:
    """cocopp's ECDF over all functions per dimension (``pprldmany_XXD_noiselessall.png``) into docs/coco."""
    FIGURES.mkdir(parents=True, exist_ok=True)
    copied = []
    for d in dims:
        found = sorted(pp.glob(f"*/pprldmany_{d:02d}D_noiselessall.png"))
        if found:
            target = FIGURES / f"ecdf_{d:02d}D.png"
            shutil.copyfile(found[0], target)
            copied.append(target)
    return copied


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="a new folder for COCO's data and cocopp")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="a few functions at a tiny budget; no docs written")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    g = grid(args.quick)
    args.out.mkdir(parents=True, exist_ok=True)
    base = {"out": args.out, "functions": g["functions"], "budget": g["budget"], "seed": args.seed,
            "jobs": args.jobs, "no_post": False}
    seconds: dict[str, float] = {}

    def part(name: str, compute: Any) -> pd.DataFrame:
        """A part's rows from OUT/<name>.csv if an earlier invocation finished it, else computed (an
        interrupted benchmark resumes at the first unfinished part; a part's folders are removed first)."""
        path = args.out / f"{name}.csv"
        if path.exists():
            done = json.loads((args.out / "seconds.json").read_text())
            seconds[name] = done[name]
            return pd.read_csv(path)
        start = time.perf_counter()
        rows = pd.DataFrame(compute())
        seconds[name] = time.perf_counter() - start
        rows.to_csv(path, index=False)
        (args.out / "seconds.json").write_text(json.dumps(seconds))
        return rows

    def fresh(labels: list[str]) -> None:
        for label in labels:
            shutil.rmtree(args.out / "exdata" / label, ignore_errors=True)

    def cheap() -> list[dict[str, Any]]:
        fresh(CHEAP)
        return coco.run({**base, "arms": [coco.parse_arm(n) for n in CHEAP], "instances": g["instances"],
                         "dims": g["dims"]})

    def fmin_all() -> list[dict[str, Any]]:
        jobs = [(f, i, d, g["budget"] * d, args.seed) for d in sorted(g["dims"], reverse=True)
                for f in g["functions"] for i in g["instances"]]
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            return list(pool.map(fmin_run, jobs, chunksize=4))

    def ngopt(dim: int) -> Any:
        def compute() -> list[dict[str, Any]]:
            for f in g["functions"]:  # this dimension's folders only: the other parts stay
                shutil.rmtree(args.out / "exdata" / NGOPT.label / f"f{f:03d}_d{dim:02d}", ignore_errors=True)
            return coco.run({**base, "arms": [NGOPT], "instances": g["ngopt_instances"], "dims": [dim]})
        return compute

    runs = part("cheap", cheap)
    fmin = part("fmin", fmin_all)
    runs = pd.concat([runs, *(part(f"ngopt_d{d:02d}", ngopt(d)) for d in g["ngopt_dims"])], ignore_index=True)
    start = time.perf_counter()
    shutil.rmtree(args.out / "ppdata", ignore_errors=True)
    pp = coco.postprocess(args.out, [*CHEAP, NGOPT.label])
    seconds["cocopp"] = time.perf_counter() - start
    t_cheap, t_fmin = seconds["cheap"], seconds["fmin"]
    t_ngopt = sum(v for k, v in seconds.items() if k.startswith("ngopt"))
    t_total = sum(seconds.values())
    short = runs[runs["evaluations"] < runs["budget"]]
    fractions = solved_fractions(pd.concat([runs, fmin.assign(optimizer="cma.fmin (reference)")]))
    test = fmin_comparison(runs[runs["optimizer"] == "cmaes"], fmin)
    summary = {"seconds": seconds,
               "runs": len(runs), "short_runs": len(short), "fractions": fractions.to_dict(),
               "fmin": test.to_dict(orient="records")}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    print(fractions.round(3).to_string(), "\n", test.round(4).to_string(), file=sys.stderr)
    if args.quick:
        return 0
    figures = copy_figures(pp, g["dims"])
    table = fractions.rename(columns=lambda d: f"{d}-D").round(3).astype(object)
    table = table.where(fractions.notna().to_numpy(), "not run")
    same = solved_fractions(runs[runs["instance"].isin(g["ngopt_instances"])])
    like = same.rename(columns=lambda d: f"{d}-D").round(3).astype(object)
    like = like.where(same.notna().to_numpy(), "not run")
    per_run = runs.groupby("optimizer")["seconds"].agg(["mean", "sum"])
    restarts = runs[runs["optimizer"] == "cmaes"].groupby("dim")["restarts"].mean()
    lines = [
        "Generated by `nice -n 10 python benchmarks/bench_coco.py --out DIR --jobs 2` "
        f"({time.strftime('%Y-%m-%d')}; cocoex and cocopp from the `coco` extra).",
        "",
        f"- Problems: bbob functions 1-24, instances {g['instances'][0]}-{g['instances'][-1]}, dimensions "
        f"{', '.join(map(str, g['dims']))} (3 of the 5 instances of COCO's experiments, to fit the time "
        f"available); budget {g['budget']} x dim evaluations per run, counted by the "
        "Evaluator (COCO's own count agrees, checked per run); default parameters of every optimizer; "
        f"one seed per problem from `SeedSequence({args.seed})`, the same for every optimizer.",
        f"- NGOpt (`nevergrad`, `method=NGOpt`, 10 workers) only on instance(s) "
        f"{', '.join(map(str, g['ngopt_instances']))} of dimensions {', '.join(map(str, g['ngopt_dims']))}: "
        f"it spent {per_run.loc['ngopt', 'mean']:.1f} s per run here against "
        f"{per_run.loc[CHEAP, 'mean'].max():.2f} s for the slowest other optimizer (cmaes); the full grid "
        "would not fit in the time given to this benchmark.",
        f"- Cost of one bbob evaluation through cocoex (one point per call, f10 in 10-D): "
        f"{evaluation_cost_us():.1f} us.",
        f"- Runs: {len(runs)}; runs that stopped before their budget: {len(short)}"
        + (f" ({', '.join(sorted(short['optimizer'].unique()))})" if len(short) else "")
        + "; cmaes restarted " + ", ".join(f"{r:.2f}" for r in restarts) + " times per run on average "
        f"(dimensions {', '.join(map(str, restarts.index))}).",
        f"- {machine_line(('cma', 'nevergrad'))}, shared with other jobs; 2 processes under `nice -n 10`. "
        f"Compute time (wall): six baselines "
        f"{t_cheap / 60:.1f} min, NGOpt {t_ngopt / 60:.1f} min, cma.fmin {t_fmin / 60:.1f} min, total with "
        f"cocopp {t_total / 60:.1f} min.",
        "",
        "Fraction of (function, instance, target) triples solved at the end of the budget, targets "
        "f_opt + 10^k for k = 2, 1.8, ..., -8 (COCO's 51), per optimizer and dimension (NGOpt over its "
        "instances only; `cma.fmin (reference)` is part 4, not observed by COCO and not in the figures):",
        "",
        table.to_markdown(),
        "",
        f"The same on instance(s) {', '.join(map(str, g['ngopt_instances']))} only, where NGOpt ran too "
        "(like with like for NGOpt; fewer triples, so coarser):",
        "",
        like.to_markdown(),
        "",
        "cocopp's empirical cumulative distributions of run lengths over all 24 functions and all targets "
        "(the full pages: `DIR/ppdata/index.html`). The crosses mark the budget; to their right the "
        "curves are cocopp's simulated restarts of the recorded runs, an extrapolation, not measured; "
        "`best 2009` is COCO's reference, the best result of the BBOB-2009 workshop per problem:",
        "",
        *[f"![ECDF {p.stem[-3:]}](coco/{p.name})" for p in figures],
        "",
        "Our `cmaes` (IPOP, ranks within a generation) against pycma's `cma.fmin` with the same restarts "
        "rule and budget, paired over (function, instance) per dimension; Wilcoxon signed-rank test on "
        "log10 of the final gap floored at 1e-8 (ties at the floor drop out of the test):",
        "",
        test.round(4).to_markdown(index=False),
    ]
    write_blocks({DOC: {MARK: "\n".join(lines)}})
    print(f"bench_coco: {DOC} updated; {len(figures)} figures in {FIGURES}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
