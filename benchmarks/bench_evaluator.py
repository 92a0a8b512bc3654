"""What the evaluator and the shared ranking cost on top of the problem, optionally against another commit.

    python benchmarks/bench_evaluator.py [--repeats 7] [--against REV]

Times, single-threaded, on the sphere function (dim 10, batches of 100 and 10 000 uniform points):

- ``evaluate``: ``problem.evaluate(X)`` alone, per call;
- ``overhead``: what :class:`metaopt.Evaluator` adds per call (budget bookkeeping, output checks,
  best-so-far under the ranking), timed on a problem that returns the sphere's outputs for that batch
  without computing them again;
- both for a problem returning a plain objective array and one returning ``objective`` and ``violation``;
- the shared :class:`metaopt.Ranking` on its own (``better`` on two scalars, ``best`` on 100 candidates);
- whole runs of every registered optimizer that accepts the sphere, 20 000 evaluations, wall time, on the
  sphere (where the ranking's share is largest) and on the UAV plan at t = 0 (``paper_t0``, numpy kernel).

With ``--against REV`` the same measurements also run on the tree of git revision ``REV`` (extracted with
``git archive`` into a temporary folder), alternating the two trees repeat by repeat so that both see
the same machine load, and the ratios (this tree / REV) are printed. Every figure is the minimum over
the repeats (the least disturbed one), in microseconds unless stated.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DIM = 10
BATCHES = (100, 10_000)
RUN_EVALUATIONS = 20_000


def _per_call_us(fn: Any, calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls * 1e6


def measure() -> dict[str, float]:
    """One repeat of every figure on the code importable as ``metaopt`` (this process's sys.path)."""
    import numpy as np
    from metaopt.problems.functions import BenchmarkFunction
    from metaopt.problems.uav import paper_t0

    import metaopt

    sphere = BenchmarkFunction("sphere", DIM)

    class ConstrainedSphere:
        """The sphere with the constraint sum(x) <= 0, returning objective and violation."""

        dim, lower, upper = DIM, sphere.lower, sphere.upper

        def evaluate(self, X: Any) -> SimpleNamespace:
            return SimpleNamespace(objective=sphere.evaluate(X), violation=np.maximum(0.0, X.sum(axis=1)))

    out: dict[str, float] = {}
    rng = np.random.default_rng(0)
    for kind, problem in (("plain", sphere), ("constrained", ConstrainedSphere())):
        for n in BATCHES:
            X = sphere.lower + rng.random((n, DIM)) * (sphere.upper - sphere.lower)
            calls = max(200, 2_000_000 // n)
            evaluate = problem.evaluate
            out[f"evaluate_{kind}_{n}"] = _per_call_us(lambda evaluate=evaluate, X=X: evaluate(X), calls)
            # The overhead alone: the same outputs, returned without computing them again.
            answer = evaluate(X)
            cached = SimpleNamespace(dim=DIM, lower=sphere.lower, upper=sphere.upper,
                                     evaluate=lambda X, answer=answer: answer)
            ev = metaopt.Evaluator(cached, metaopt.Budget(), metaopt.Ranking())
            out[f"overhead_{kind}_{n}"] = _per_call_us(lambda ev=ev, X=X: ev(X), calls)

    rank = metaopt.Ranking()
    f, v = rng.random(100), np.where(rng.random(100) < 0.5, 0.0, rng.random(100))
    fa, va, fb, vb = f[0], v[0], f[1], v[1]
    out["ranking_better_scalar"] = _per_call_us(lambda: rank.better(fa, va, fb, vb), 20_000)
    out["ranking_best_100"] = _per_call_us(lambda: rank.best(f, v), 20_000)

    plan = paper_t0(kernel="numpy")  # numba would compile again in every worker process
    plan.evaluate(np.zeros((1, plan.dim)))
    for name in metaopt.available():
        opt = metaopt.make(name)
        try:
            opt.check_problem(sphere)
        except metaopt.ConfigError:
            continue  # an optimizer for other problems (convex: UAV plans only, and slow)
        for label, problem in (("sphere", sphere), ("paper_t0", plan)):
            t0 = time.perf_counter()
            opt.minimize(problem, metaopt.Budget(max_evaluations=RUN_EVALUATIONS), 0)
            out[f"run_{name}_{label}_ms"] = (time.perf_counter() - t0) * 1e3
    return out


def _worker_command(src: Path) -> tuple[list[str], dict[str, str]]:
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    return [sys.executable, str(Path(__file__).resolve()), "--worker"], env


def _run_worker(src: Path) -> dict[str, float]:
    cmd, env = _worker_command(src)
    done = subprocess.run(cmd, env=env, cwd=src, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--against", metavar="REV", help="also measure git revision REV, alternating")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(measure()))
        return

    trees = {"this tree": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        if args.against:
            other = Path(tmp) / "other"
            other.mkdir()
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.against], capture_output=True,
                                     check=True).stdout
            subprocess.run(["tar", "-x", "-C", str(other)], input=archive, check=True)
            trees[args.against] = other
        runs: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
        for _ in range(args.repeats):
            for label, src in trees.items():
                runs[label].append(_run_worker(src))

    best = {label: {k: min(r[k] for r in rs) for k in rs[0]} for label, rs in runs.items()}
    keys = list(best["this tree"])
    labels = list(trees)
    print(f"minimum of {args.repeats} repeats; sphere dim {DIM}; times in microseconds unless stated")
    header = f"{'figure':32s}" + "".join(f"{lab:>16s}" for lab in labels)
    if args.against:
        header += f"{'ratio':>10s}"
    print(header)
    for k in keys:
        row = f"{k:32s}" + "".join(f"{best[lab].get(k, float('nan')):16.2f}" for lab in labels)
        if args.against and k in best[args.against]:
            row += f"{best['this tree'][k] / best[args.against][k]:10.2f}"
        print(row)


if __name__ == "__main__":
    main()
