"""Our DE, PSO and GA side by side with scipy, pyswarms and pymoo, and our cmaes and nevergrad wrappers
side by side with pycma and nevergrad used directly, at equal evaluation budgets.

    python benchmarks/bench_baselines.py                 # both tables in docs/baselines.md
    python benchmarks/bench_baselines.py --only wrappers # only cmaes / nevergrad against their libraries
    python benchmarks/bench_baselines.py --seeds 5 --no-write

Needs the benchmark-only extra: ``pip install -e ".[bench]"``.

Every run, ours or a peer's, sees the problem through one :class:`Counted` wrapper, which counts every
evaluated point and keeps the best of the first ``--evaluations`` points under the shared feasibility
ranking: that best is the run's result, whatever the optimizer reports, so a peer that overruns the
budget by part of a generation gains nothing (with the budgets below none does: the counts are checked).
Peers are configured to the same algorithm as ours (population size, operators and their parameters,
bounds handling); docs/baselines.md says how. Seed s runs instance s of each shifted and rotated function,
and every optimizer faces the same instances. Progress goes to stderr, the markdown tables to stdout and,
unless ``--no-write``, into the generated sections of docs/baselines.md: one per part of the comparison
(``--only peers`` or ``--only wrappers``), so that a run of one part leaves the other's section as its
own last run wrote it.
"""

from __future__ import annotations

import argparse
import datetime
import logging
import math
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from _pages import write_blocks
from metaopt.problems.functions import FUNCTIONS, BenchmarkFunction
from scipy import stats
from scipy.optimize import NonlinearConstraint, differential_evolution

import metaopt
from metaopt import Budget, Ranking
from metaopt import make_problem as make_static
from metaopt.machine import machine_line

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "baselines.md"
PARTS = ("peers", "wrappers")  # each writes its own block of docs/baselines.md: bench_baselines.PART
SOLVED = 1e-8  # errors below this count as 0 in the significance test (the CEC convention)
FEASIBLE_BOUND = 1e6  # every feasible paper_t0 objective is below this (turns + lengths + threat terms)

# Same population and strategy on both sides of each pair.
DE_POP, DE_F, DE_CR = 50, 0.5, 0.9
PSO_SWARM, PSO_W, PSO_C, PSO_CLAMP = 40, 0.729, 1.49445, 0.5
GA_POP, SBX_PROB, SBX_ETA, SBX_GENE, PM_ETA = 100, 0.9, 15.0, 0.5, 20.0
# CMA-ES: pycma's default population at D = 10 (4 + floor(3 ln 10)), written out for both sides.
CMA_POP, CMA_SIGMA0 = 10, 0.25
# pycma's termination criteria on objective values, off on both sides of the like-for-like row
# (ours cannot use them: it tells pycma ranks; metaopt/optimizers/cmaes.py)
CMA_STOPS_OFF = {"tolfun": 0.0, "tolfunhist": 0.0, "tolfunrel": 0.0, "tolstagnation": 0}
NG_RUNS = [("NGOpt", 10), ("OnePlusOne", 1)]  # nevergrad method and num_workers, the same on both sides


def _quiet_pyswarms() -> None:
    """pyswarms configures the root logger, with a report.log file in the working directory, when it is
    imported, unless LOG_CFG names a logging config: give it one that logs nothing."""
    cfg = Path(tempfile.gettempdir()) / "metaopt_bench_pyswarms_logging.yaml"
    cfg.write_text("version: 1\ndisable_existing_loggers: false\n"
                   "handlers: {null: {class: logging.NullHandler}}\n"
                   "root: {handlers: [null], level: WARNING}\n")
    os.environ.setdefault("LOG_CFG", str(cfg))


_quiet_pyswarms()
import cma  # noqa: E402
import nevergrad as ng  # noqa: E402
from pymoo.algorithms.soo.nonconvex.ga import GA as PymooGA  # noqa: E402
from pymoo.core.problem import Problem as PymooProblem  # noqa: E402
from pymoo.operators.crossover.sbx import SBX  # noqa: E402
from pymoo.operators.mutation.pm import PM  # noqa: E402
from pymoo.operators.sampling.rnd import FloatRandomSampling  # noqa: E402
from pymoo.optimize import minimize as pymoo_minimize  # noqa: E402
from pyswarms.single import GlobalBestPSO  # noqa: E402

logging.getLogger("pyswarms").setLevel(logging.WARNING)


class Counted:
    """The problem as every optimizer sees it: counts points, keeps the best of the first ``cap``."""

    def __init__(self, problem: Any, cap: int) -> None:
        self.problem, self.cap = problem, cap
        self.dim, self.lower, self.upper = problem.dim, problem.lower, problem.upper
        self.count = 0
        self.rank = Ranking("feasibility")
        self.best_f, self.best_v = math.inf, math.inf
        self.offset = float(getattr(problem, "optimum_value", 0.0))

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.asarray(X, dtype=float)
        out = self.problem.evaluate(X)
        f = np.asarray(getattr(out, "objective", out), dtype=float)
        v = np.asarray(getattr(out, "violation", np.zeros(len(X))), dtype=float)
        room = max(0, self.cap - self.count)
        if room:
            i = self.rank.best(f[:room], v[:room])
            if self.rank.better(f[i], v[i], self.best_f, self.best_v):
                self.best_f, self.best_v = float(f[i]), float(v[i])
        self.count += len(X)
        return f, v

    @property
    def error(self) -> float:
        """The result: objective minus the known optimum (functions) or the objective (paper_t0);
        +inf when the best point is infeasible."""
        return self.best_f - self.offset if self.best_v == 0.0 else math.inf


class _Objective:
    """``evaluate`` as a named object, so that ours runs through exactly the wrapper the peers see."""

    def __init__(self, counted: Counted) -> None:
        self.c = counted
        self.dim, self.lower, self.upper = counted.dim, counted.lower, counted.upper

    def evaluate(self, X: np.ndarray) -> Any:
        f, v = self.c.evaluate(X)
        return _Eval(f, v)


@dataclass
class _Eval:
    objective: np.ndarray
    violation: np.ndarray


# --- the runs -------------------------------------------------------------------------------------------


def ours(name: str, **params: Any) -> Callable[[Counted, int, int], None]:
    def run(c: Counted, budget: int, seed: int) -> None:
        opt = metaopt.make(name, max_iterations=budget, **params)
        res = opt.minimize(_Objective(c), Budget(max_evaluations=budget), np.random.default_rng(seed))
        assert res.evaluations == budget == c.count, (res.evaluations, c.count)
        assert res.objective == c.best_f and res.violation == c.best_v

    return run


def scipy_de(strategy: str, penalty: bool = False) -> Callable[[Counted, int, int], None]:
    """scipy's DE, vectorized (deferred updating), no polishing, tol = atol = 0, with a uniform initial
    population of our size (an ``init`` array: its default would be latin hypercube of 15 D members);
    bounds: scipy's only rule, a coordinate outside is redrawn uniformly (our ``boundary=random``).
    Constraints: scipy's own (Lampinen's feasibility rules, the same as ours), or with ``penalty`` the
    lexicographic cost of :func:`lexicographic`, which orders points exactly as the rules do."""

    def run(c: Counted, budget: int, seed: int) -> None:
        rng = np.random.default_rng([seed, 7])
        init = c.lower + rng.random((DE_POP, c.dim)) * (c.upper - c.lower)
        constrained = _constrained(c)
        cache: dict[bytes, float] = {}

        def violation(x: np.ndarray) -> np.ndarray:  # x: (D, S); called for every trial first
            if x.ndim == 1:  # scipy's set-up probe of one point, for the number of constraints only
                return np.zeros(1)
            X = np.ascontiguousarray(x.T)
            f, v = c.evaluate(X)
            cache.clear()
            cache.update({row.tobytes(): fi for row, fi in zip(X, f, strict=True)})
            return v[None, :]

        def objective(x: np.ndarray) -> np.ndarray:  # x: (D, S)
            X = np.ascontiguousarray(x.T)
            if not constrained:
                return c.evaluate(X)[0]
            if penalty:
                return lexicographic(*c.evaluate(X))
            return np.array([cache[row.tobytes()] for row in X])  # evaluated by violation() already

        native = constrained and not penalty
        extra = {"constraints": NonlinearConstraint(violation, -np.inf, 0.0)} if native else {}
        differential_evolution(
            objective, list(zip(c.lower, c.upper, strict=True)), strategy=strategy,
            maxiter=math.ceil(budget / DE_POP) - 1, init=init, mutation=DE_F, recombination=DE_CR,
            tol=0.0, atol=0.0, polish=False, updating="deferred", vectorized=True, rng=seed, **extra,
        )

    return run


def pyswarms_pso(c: Counted, budget: int, seed: int) -> None:
    """pyswarms' GlobalBestPSO with our w, c1, c2 and v_max (per dimension), positions clipped to the
    box (bh_strategy='nearest', velocity kept: our ``boundary=clip``); constraints by the lexicographic
    cost f (feasible) or FEASIBLE_BOUND + violation, which orders points as the feasibility rules do."""
    np.random.seed(seed)  # noqa: NPY002  (pyswarms draws from numpy's global generator only)
    v_max = PSO_CLAMP * (c.upper - c.lower)
    opt = GlobalBestPSO(
        n_particles=PSO_SWARM, dimensions=c.dim, options={"c1": PSO_C, "c2": PSO_C, "w": PSO_W},
        bounds=(c.lower, c.upper), bh_strategy="nearest", velocity_clamp=(-v_max, v_max),
        vh_strategy="unmodified",
    )

    constrained = _constrained(c)

    def cost(X: np.ndarray) -> np.ndarray:
        f, v = c.evaluate(X)
        return lexicographic(f, v) if constrained else f

    opt.optimize(cost, iters=math.ceil(budget / PSO_SWARM), verbose=False)


class _PymooProblem(PymooProblem):
    def __init__(self, c: Counted) -> None:
        self.c, self.constrained = c, _constrained(c)
        super().__init__(n_var=c.dim, n_obj=1, n_ieq_constr=1 if self.constrained else 0,
                         xl=c.lower, xu=c.upper)

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        f, v = self.c.evaluate(X)
        out["F"] = f
        if self.constrained:
            out["G"] = v  # pymoo: feasible where G <= 0, CV = max(G, 0) = v


def pymoo_ga(c: Counted, budget: int, seed: int) -> None:
    """pymoo's GA: binary tournament by (CV, F), SBX, PM, (mu + lambda) survival, duplicates
    eliminated (its default), every parameter set to ours; the mutation probability per individual
    raised from pymoo's 0.9 to 1 so that each gene mutates with probability 1/D, as ours."""
    algorithm = PymooGA(
        pop_size=GA_POP, sampling=FloatRandomSampling(),
        crossover=SBX(prob=SBX_PROB, eta=SBX_ETA, prob_var=SBX_GENE),
        mutation=PM(prob=1.0, eta=PM_ETA), eliminate_duplicates=True,
    )
    pymoo_minimize(_PymooProblem(c), algorithm, ("n_evals", budget), seed=seed, verbose=False)


def ours_cmaes(c: Counted, budget: int, seed: int) -> bool:
    opt = metaopt.make("cmaes", population_size=CMA_POP, sigma0=CMA_SIGMA0)
    res = opt.minimize(_Objective(c), Budget(max_evaluations=budget), np.random.default_rng(seed))
    assert res.evaluations == c.count <= budget and res.objective == c.best_f and res.violation == c.best_v
    return True  # pycma's own criteria (tolx, ...) may end it before the budget


def _pycma_start(c: Counted, seed: int) -> tuple[np.ndarray, dict[str, Any]]:
    """x0 uniform in the box and the options of ours, written out: popsize, sigma0 times the box width
    per coordinate, BoundTransform on the box; normal variates from a Generator of this run's own."""
    rng = np.random.default_rng([seed, 11])
    x0 = c.lower + rng.random(c.dim) * (c.upper - c.lower)
    opts = {"popsize": CMA_POP, "bounds": [list(c.lower), list(c.upper)], "BoundaryHandler": "BoundTransform",
            "CMA_stds": list(c.upper - c.lower), "randn": lambda *shape: rng.standard_normal(shape),
            "seed": math.nan, "verbose": -9, "verb_log": 0, "verb_disp": 0, "signals_filename": ""}
    return x0, opts


def pycma_ask_tell(c: Counted, budget: int, seed: int) -> bool:
    """pycma's ask-and-tell loop on the objective (paper_t0: the lexicographic cost), until the budget is
    spent or pycma stops; the same termination options as ours."""
    x0, opts = _pycma_start(c, seed)
    es = cma.CMAEvolutionStrategy(x0, CMA_SIGMA0, {**opts, **CMA_STOPS_OFF})
    constrained = _constrained(c)
    while c.count < budget and not es.stop():
        X = es.ask()
        f, v = c.evaluate(np.array(X))
        es.tell(X, (lexicographic(f, v) if constrained else f).tolist())
    return True


def pycma_fmin2(c: Counted, budget: int, seed: int) -> bool:
    """``cma.fmin2`` with ``maxfevals`` = the budget and pycma's default termination (on objective values
    too), no restarts; the population evaluated as one batch (``parallel_objective``)."""
    x0, opts = _pycma_start(c, seed)
    constrained = _constrained(c)

    def cost(X: list[np.ndarray]) -> list[float]:
        f, v = c.evaluate(np.array(X))
        return (lexicographic(f, v) if constrained else f).tolist()

    cma.fmin2(None, x0, CMA_SIGMA0, {**opts, "maxfevals": budget}, parallel_objective=cost)
    return True


def ours_nevergrad(method: str, workers: int) -> Callable[[Counted, int, int], bool]:
    def run(c: Counted, budget: int, seed: int) -> bool:
        opt = metaopt.make("nevergrad", method=method, num_workers=workers)
        res = opt.minimize(_Objective(c), Budget(max_evaluations=budget), np.random.default_rng(seed))
        assert res.evaluations == c.count == budget and res.objective == c.best_f
        return False

    run.__qualname__ = f"ours_nevergrad_{method}"
    return run


def nevergrad_minimize(method: str, workers: int,
                       native: bool = False) -> Callable[[Counted, int, int], bool]:
    """``optimizer.minimize`` of nevergrad's ``method`` on ``ng.p.Array(init=centre).set_bounds(box)``
    (bouncing, nevergrad's default and ours) with our budget and num_workers; one point per call, as
    nevergrad's minimize evaluates. nevergrad also draws from numpy's global generator: it is seeded per
    run, like its parametrization's random state. paper_t0: the lexicographic cost, or with ``native``
    nevergrad's own ``constraint_violation`` (its penalty, not the feasibility rules)."""

    def run(c: Counted, budget: int, seed: int) -> bool:
        np.random.seed([seed, 13])  # noqa: NPY002  (nevergrad's draws from numpy's global generator)
        param = ng.p.Array(init=(c.lower + c.upper) / 2.0).set_bounds(c.lower, c.upper)
        param.random_state = np.random.RandomState([seed, 17])
        opt = ng.optimizers.registry[method](parametrization=param, budget=budget, num_workers=workers)
        constrained = _constrained(c)
        violation: dict[bytes, float] = {}

        def loss(x: np.ndarray) -> float:
            f, v = c.evaluate(x[None, :])
            violation[np.asarray(x).tobytes()] = float(v[0])
            return float(lexicographic(f, v)[0] if constrained and not native else f[0])

        if constrained and native:
            opt.minimize(loss, constraint_violation=[lambda x: violation[np.asarray(x).tobytes()]])
        else:
            opt.minimize(loss)
        return False

    run.__qualname__ = f"nevergrad_minimize_{method}_{native}"
    return run


def lexicographic(f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """One number per point ordered as the feasibility rules order (f, v): f where feasible,
    FEASIBLE_BOUND + v elsewhere (for the constrained paper_t0 only)."""
    assert np.all(f[v == 0] < FEASIBLE_BOUND)
    return np.where(v == 0, f, FEASIBLE_BOUND + v)


def _constrained(c: Counted) -> bool:
    return not isinstance(c.problem, BenchmarkFunction)


@dataclass
class Pair:
    ours: str
    ours_run: Callable[[Counted, int, int], bool | None]  # True: it may end before the budget
    peer: str
    peer_run: Callable[[Counted, int, int], bool | None]
    constrained_only: bool = False  # a variant that differs from another row on paper_t0 only


_DE = dict(population_size=DE_POP, mutation=DE_F, recombination=DE_CR, boundary="random")
_PSO = dict(swarm_size=PSO_SWARM, inertia=PSO_W, cognitive=PSO_C, social=PSO_C, velocity_clamp=PSO_CLAMP)
_de_rand, _de_best = ours("de", strategy="rand1bin", **_DE), ours("de", strategy="best1bin", **_DE)
PAIRS: list[Pair] = [
    Pair("de rand1bin", _de_rand, "scipy DE rand1bin", scipy_de("rand1bin")),
    Pair("de rand1bin", _de_rand, "scipy DE rand1bin, lexicographic penalty",
         scipy_de("rand1bin", penalty=True), constrained_only=True),
    Pair("de best1bin", _de_best, "scipy DE best1bin", scipy_de("best1bin")),
    Pair("de best1bin", _de_best, "scipy DE best1bin, lexicographic penalty",
         scipy_de("best1bin", penalty=True), constrained_only=True),
    Pair("pso, boundary=clip", ours("pso", boundary="clip", **_PSO), "pyswarms GlobalBestPSO", pyswarms_pso),
    Pair("pso (default: absorb)", ours("pso", boundary="absorb", **_PSO), "pyswarms GlobalBestPSO",
         pyswarms_pso),
    Pair("ga", ours("ga", population_size=GA_POP, crossover_prob=SBX_PROB, crossover_eta=SBX_ETA,
                    crossover_gene_prob=SBX_GENE, mutation_eta=PM_ETA, survival="plus"),
         "pymoo GA", pymoo_ga),
]


WRAPPER_PAIRS: list[Pair] = [
    Pair("cmaes", ours_cmaes, "pycma ask/tell, same options", pycma_ask_tell),
    Pair("cmaes", ours_cmaes, "pycma fmin2, its default stops", pycma_fmin2),
]
for _method, _workers in NG_RUNS:
    _ours = ours_nevergrad(_method, _workers)
    _name = f"nevergrad {_method}, {_workers} worker{'s' if _workers > 1 else ''}"
    WRAPPER_PAIRS.append(Pair(_name, _ours, f"nevergrad {_method} minimize",
                              nevergrad_minimize(_method, _workers)))
    WRAPPER_PAIRS.append(Pair(_name, _ours,
                              f"nevergrad {_method} minimize, its constraint_violation",
                              nevergrad_minimize(_method, _workers, native=True), constrained_only=True))


def problems(dim: int, names: list[str]) -> dict[str, Callable[[int], Any]]:
    out: dict[str, Callable[[int], Any]] = {}
    for name in names:
        if name == "paper_t0":
            shared = make_static("paper_t0")
            out[name] = lambda seed, p=shared: p
        else:
            out[f"{name} (shifted, rotated)"] = lambda seed, n=name: BenchmarkFunction(
                n, dim, shifted=True, rotated=True, instance_seed=seed)
    return out


@dataclass
class Row:
    problem: str
    ours: str
    peer: str
    ours_err: np.ndarray
    peer_err: np.ndarray
    ours_wall: np.ndarray
    peer_wall: np.ndarray
    ours_count: np.ndarray
    peer_count: np.ndarray


def run_all(dim: int, names: list[str], seeds: int, budget: int, all_pairs: list[Pair]) -> list[Row]:
    t_start = time.perf_counter()
    rows: list[Row] = []
    for pname, make in problems(dim, names).items() if all_pairs else ():
        pairs = [p for p in all_pairs if pname == "paper_t0" or not p.constrained_only]
        unique = {id(p.ours_run): p.ours_run for p in pairs} | {id(p.peer_run): p.peer_run for p in pairs}
        results: dict[int, tuple[list[float], list[float], list[int]]] = {k: ([], [], []) for k in unique}
        for seed in range(seeds):
            problem = make(seed)
            problem.evaluate(np.zeros((1, problem.dim)) + problem.lower)  # kernels compiled/loaded
            for key, run in unique.items():  # interleaved, so that load drift hits everyone alike
                c = Counted(problem, budget)
                t0 = time.perf_counter()
                may_stop_early = run(c, budget, seed)
                wall = time.perf_counter() - t0
                if c.count < budget and not (may_stop_early or _converged_early(run, c)):
                    raise AssertionError(f"{pname}: a run used {c.count} of {budget} evaluations")
                results[key][0].append(c.error)
                results[key][1].append(wall)
                results[key][2].append(c.count)
            print(f"[{time.perf_counter() - t_start:6.1f} s] {pname}: seed {seed + 1}/{seeds} done",
                  file=sys.stderr, flush=True)
        for p in pairs:
            mine, peer = results[id(p.ours_run)], results[id(p.peer_run)]
            rows.append(Row(pname, p.ours, p.peer, np.array(mine[0]), np.array(peer[0]),
                            np.array(mine[1]), np.array(peer[1]), np.array(mine[2]), np.array(peer[2])))
    return rows


def _converged_early(run: Callable, c: Counted) -> bool:
    """scipy's DE stops before its maxiter when every member has the same energy (tol = atol = 0 test
    std <= 0); that ends its run with no budget left to use: accepted, and it can only cost scipy."""
    return getattr(run, "__qualname__", "").startswith("scipy_de")


# --- the table ------------------------------------------------------------------------------------------


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "inf"
    if x == 0.0:
        return "0"
    if 1e3 <= abs(x) < 1e6:
        return f"{x:.1f}"
    return f"{x:.3g}" if 1e-3 <= abs(x) < 1e3 else f"{x:.2e}"


def _cell(a: np.ndarray) -> str:
    with np.errstate(invalid="ignore"):  # inf - inf between two infeasible runs: the value is inf
        q1, med, q3 = np.nan_to_num(np.percentile(a, [25, 50, 75]), nan=np.inf, posinf=np.inf)
    text = f"{_fmt(med)} [{_fmt(q1)}, {_fmt(q3)}]"
    infeasible = int(np.sum(~np.isfinite(a)))
    return text + (f", {infeasible} infeasible" if infeasible else "")


def compare(a: np.ndarray, b: np.ndarray) -> tuple[float, str]:
    """Two-sided Mann-Whitney U p-value of ours (a) against the peer (b), and the verdict."""
    a, b = np.where(a < SOLVED, 0.0, a), np.where(b < SOLVED, 0.0, b)
    if np.array_equal(np.sort(a), np.sort(b)) or (np.all(a == a[0]) and np.all(b == a[0])):
        return 1.0, "same"
    a_fin, b_fin = np.where(np.isfinite(a), a, 1e300), np.where(np.isfinite(b), b, 1e300)
    less = stats.mannwhitneyu(a_fin, b_fin, alternative="less").pvalue
    greater = stats.mannwhitneyu(a_fin, b_fin, alternative="greater").pvalue
    p = min(1.0, 2.0 * min(less, greater))
    if less < 0.025:
        return p, "**ours better**"
    if greater < 0.025:
        return p, "**peer better**"
    return p, "same"


def table(rows: list[Row]) -> str:
    lines = [
        "| problem | ours | peer | ours: median [q1, q3] | peer: median [q1, q3] | p | verdict "
        "| wall ours/peer |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p, verdict = compare(r.ours_err, r.peer_err)
        ratio = np.median(r.ours_wall) / np.median(r.peer_wall)
        lines.append(f"| {r.problem} | {r.ours} | {r.peer} | {_cell(r.ours_err)} | {_cell(r.peer_err)} "
                     f"| {p:.2g} | {verdict} | {ratio:.2f} |")
    return "\n".join(lines)


def count_summary(rows: list[Row], budget: int) -> str:
    made: dict[str, list[int]] = {}
    for r in rows:
        made.setdefault(r.ours, []).extend(r.ours_count.tolist())
        made.setdefault(r.peer, []).extend(r.peer_count.tolist())
    lines = [f"| optimizer | evaluations made per run (min - max; only the first {budget} count) |",
             "|---|---|"]
    for k, counts in made.items():
        lines.append(f"| {k} | {min(counts)} - {max(counts)} |")
    return "\n".join(lines)


def wall_summary(rows: list[Row]) -> str:
    by_peer: dict[str, list[float]] = {}
    for r in rows:
        by_peer.setdefault(f"{r.ours} / {r.peer}", []).append(
            float(np.median(r.ours_wall) / np.median(r.peer_wall)))
    lines = ["| pair | geometric mean of the wall-time ratios (ours / peer) |", "|---|---|"]
    for k, ratios in by_peer.items():
        lines.append(f"| {k} | {math.exp(np.mean(np.log(ratios))):.2f} |")
    return "\n".join(lines)


def _legend() -> str:
    return ("Values are errors f(x_best) - f* for the functions and the objective (the paper's cost, all "
            "constraints met) for paper_t0; *infeasible* counts runs whose best point broke a constraint "
            f"(their value is inf). p: two-sided Mann-Whitney U on the runs, errors below {SOLVED:g} "
            "counted as 0; verdict at the 5 % level. Wall: ratio of the median run times.")


def _command(argv: list[str]) -> str:
    return "python benchmarks/bench_baselines.py" + ("" if not argv else " " + " ".join(argv))


def _section(argv: list[str], elapsed: float, libraries: list[str], budget: str, rows: list[Row],
             counts: list[str]) -> str:
    """A generated block of docs/baselines.md: how it was made, the budget, the legend, the comparison
    table, the wall-time ratios and the evaluation counts (``counts``, one table a part)."""
    return "\n".join([
        "",
        f"Command: `{_command(argv)}`  ",
        f"Date: {datetime.date.today().isoformat()}; total time {elapsed:.0f} s  ",
        f"{machine_line(libraries)}  ",
        budget,
        "",
        _legend(),
        "",
        table(rows),
        "",
        wall_summary(rows),
        "",
        *(line for count in counts for line in (count, "")),
    ]) + "\n"


def report(rows: list[Row], argv: list[str], args: argparse.Namespace, elapsed: float) -> str:
    budget = (f"Budget: {args.evaluations} evaluations per run; D = {args.dim} for the functions (paper_t0: "
              f"D = 9); {args.seeds} seeds per cell (seed s also draws instance s of each function).")
    return _section(argv, elapsed, ["scipy", "pyswarms", "pymoo"], budget, rows,
                    [count_summary(rows, args.evaluations)])


def ngopt_choice(dim: int, budget: int, workers: int) -> str:
    """What NGOpt runs for a box of this dimension, this budget and these workers (its choice depends on
    nothing else here), for the record."""
    param = ng.p.Array(init=np.zeros(dim)).set_bounds(-np.ones(dim), np.ones(dim))
    param.random_state = np.random.RandomState(0)
    opt = ng.optimizers.registry["NGOpt"](parametrization=param, budget=budget, num_workers=workers)
    opt.ask()
    return str(opt._info().get("sub-optim", "?"))


def report_wrappers(cma_rows: list[Row], ng_rows: list[Row], argv: list[str], args: argparse.Namespace,
                    elapsed: float) -> str:
    choices = "; ".join(f"D = {d}: {ngopt_choice(d, args.ng_evaluations, w)}"
                        for _, w in NG_RUNS[:1] for d in sorted({args.dim, 9})) if ng_rows else ""
    ngopt = (f" NGOpt with {NG_RUNS[0][1]} workers at {args.ng_evaluations} evaluations runs {choices}."
             if ng_rows else "")
    budget = (f"Budget: {args.evaluations} evaluations per run for cmaes, {args.ng_evaluations} for "
              f"nevergrad; D = {args.dim} for the functions (paper_t0: D = 9); {args.wrapper_seeds} seeds "
              f"per cell (seed s also draws instance s of each function).{ngopt}")
    counts = ([count_summary(cma_rows, args.evaluations)] if cma_rows else []) + \
        ([count_summary(ng_rows, args.ng_evaluations)] if ng_rows else [])
    return _section(argv, elapsed, ["scipy", "cma", "nevergrad"], budget, cma_rows + ng_rows, counts)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(PARTS),
                    help="comma-separated parts: peers (our PSO, GA, DE against pyswarms, pymoo, scipy) "
                         "and/or wrappers (cmaes, nevergrad against pycma and nevergrad used directly)")
    ap.add_argument("--seeds", type=int, default=25, help="seeds per cell of the peers part")
    ap.add_argument("--wrapper-seeds", type=int, default=8, help="seeds per cell of the wrappers part")
    ap.add_argument("--evaluations", type=int, default=20_000, help="per run (peers, and cmaes)")
    ap.add_argument("--ng-evaluations", type=int, default=2_000, help="per run of the nevergrad pairs")
    ap.add_argument("--dim", type=int, default=10)
    ap.add_argument("--problems", default=",".join([*FUNCTIONS, "paper_t0"]),
                    help="comma-separated: function names and/or paper_t0")
    ap.add_argument("--optimizers", default="de,pso,ga,cmaes,nevergrad",
                    help="comma-separated subset of de,pso,ga (peers) and cmaes,nevergrad (wrappers)")
    ap.add_argument("--no-write", action="store_true", help="print only, leave docs/baselines.md alone")
    args = ap.parse_args(argv)
    parts = args.only.split(",")
    if not set(parts) <= set(PARTS):
        ap.error(f"--only={args.only!r}: allowed parts are {', '.join(PARTS)}")
    chosen = set(args.optimizers.split(","))
    names = args.problems.split(",")
    sections: dict[str, str] = {}  # block of docs/baselines.md -> its text
    pairs = [p for p in PAIRS if p.ours.split()[0].strip(",") in chosen]
    if "peers" in parts and pairs:
        t0 = time.perf_counter()
        rows = run_all(args.dim, names, args.seeds, args.evaluations, pairs)
        sections["bench_baselines.peers"] = report(rows, argv, args, time.perf_counter() - t0)
    cma_pairs = [p for p in WRAPPER_PAIRS if p.ours == "cmaes" and "cmaes" in chosen]
    ng_pairs = [p for p in WRAPPER_PAIRS if p.ours.startswith("nevergrad") and "nevergrad" in chosen]
    if "wrappers" in parts and (cma_pairs or ng_pairs):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # nevergrad's advice on settings, alike on both sides
            cma_rows = run_all(args.dim, names, args.wrapper_seeds, args.evaluations, cma_pairs)
            ng_rows = run_all(args.dim, names, args.wrapper_seeds, args.ng_evaluations, ng_pairs)
        sections["bench_baselines.wrappers"] = report_wrappers(cma_rows, ng_rows, argv, args,
                                                               time.perf_counter() - t0)
    for section in sections.values():
        print(section)
    if not args.no_write and sections:
        write_blocks({DOC: sections})


if __name__ == "__main__":
    main()
