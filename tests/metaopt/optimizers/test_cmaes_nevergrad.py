"""CMA-ES through pycma (``cmaes``) and any nevergrad optimizer (``nevergrad``): exact budgets, the box,
seeds, numpy's global generator, batches, the shared constraint rules, convergence, equality with pycma
used directly, configs and errors, and ``python -m metaopt`` end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from metaopt.problems.functions import BenchmarkFunction
from repo_paths import ROOT
from toy_problems import Downhill, Trap
from toy_problems import RecordingProxy as Proxy  # the shared probes and recording proxy

import metaopt
from metaopt import Budget, ConfigError, Ranking
from metaopt.core import Evaluator
from metaopt.optimizers.cmaes import generation_ranks
from metaopt.optimizers.nevergrad_opt import DEATH_LOSS, _LossEncoding

# Small settings that keep each run under a few seconds. NGOpt at D = 3, a budget of 300 and 4 workers picks
# nevergrad's MetaModel, whose randomness all comes from the parametrization's random state, and which
# crashes under numpy >= 2.4 without the backported fix in metaopt/optimizers/nevergrad_opt.py.
RUNS = {
    "cmaes": {"population_size": 7},
    "nevergrad-DE": {"method": "DE", "num_workers": 6},
    "nevergrad-CMA": {"method": "CMA", "num_workers": 5},
    "nevergrad-OnePlusOne": {"method": "OnePlusOne", "num_workers": 1},
    "nevergrad-NGOpt": {"method": "NGOpt", "num_workers": 4},
}
BATCH = {"cmaes": 7, "nevergrad-DE": 6, "nevergrad-CMA": 5, "nevergrad-OnePlusOne": 1, "nevergrad-NGOpt": 4}


@pytest.fixture(autouse=True)
def _quiet_nevergrad():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # nevergrad's advice on settings (e.g. "suboptimal when sequential")
        yield


def _make(key, **params):
    name = key.split("-")[0]
    return metaopt.make(name, **{**RUNS[key], **params})


# --- budgets, batches, iterations ----------------------------------------------------------------------


@pytest.mark.parametrize("key", RUNS)
@pytest.mark.parametrize("budget", [1, 30, 101])
def test_max_evaluations_exact_and_batches(key, budget, trap, record):
    """101 and 30 are not multiples of the batch: the last batch is truncated to what is left."""
    proxy = record(trap)
    res = _make(key).minimize(proxy, Budget(max_evaluations=budget), 0)
    assert proxy.rows == res.evaluations == budget
    assert res.stop_reason == "max_evaluations"
    n = BATCH[key]
    assert [len(b) for b in proxy.batches] == [n] * (budget // n) + ([budget % n] if budget % n else [])
    bx, bf, bv = proxy.best
    assert np.array_equal(res.x, bx) and res.objective == bf and res.violation == bv
    assert res.history.evaluations[-1] == budget


def test_nevergrad_is_told_the_budget_and_its_default(trap, record):
    opt = metaopt.make("nevergrad", method="DE", num_workers=4, default_evaluations=22)
    ev = Evaluator(trap, Budget(max_evaluations=57), Ranking())
    assert opt.nevergrad_budget(ev) == 57
    assert opt.build(ev, np.random.default_rng(0)).budget == 57
    proxy = record(trap)
    res = opt.minimize(proxy, Budget(max_seconds=60), 0)  # no max_evaluations: default_evaluations
    assert res.evaluations == proxy.rows == 22 and res.stop_reason == "completed"
    assert [len(b) for b in proxy.batches] == [4] * 5 + [2] and res.extra["nevergrad_budget"] == 22


@pytest.mark.parametrize("key", ["cmaes", "nevergrad-DE"])
def test_one_iteration_per_batch_and_callbacks(key, trap, record):
    seen = []
    proxy = record(trap)
    res = _make(key).minimize(proxy, Budget(max_iterations=4), 0, callback=lambda p: seen.append(p))
    assert res.stop_reason == "max_iterations" and res.iterations == 4 == len(proxy.batches)
    assert [p.evaluations for p in seen] == [BATCH[key] * k for k in range(1, 5)]
    res = _make(key).minimize(record(trap), None, 0, callback=lambda p: p.iteration == 2)
    assert res.stop_reason == "callback" and res.iterations == 2


def test_cmaes_own_end_is_pycmas_without_restarts(trap, record):
    opt = metaopt.make("cmaes", population_size=6, max_iterations=5, restarts=0)
    res = opt.minimize(record(trap), None, 0)
    assert res.stop_reason == "completed" and res.iterations == 5 and res.evaluations == 30
    assert "maxiter" in opt.last_stop and res.extra["restarts"] == 0
    # on the sphere pycma's own criterion (the step size below tolx) ends the run before the budget
    opt = metaopt.make("cmaes", restarts=0)
    res = opt.minimize(BenchmarkFunction("sphere", 4), Budget(max_evaluations=50_000), 0)
    assert res.stop_reason == "completed" and res.evaluations < 50_000 and "tolx" in opt.last_stop
    assert res.extra["sigma"] < 1e-8 and res.extra["pycma_iterations"] == res.iterations


class Flat:
    """The same value everywhere (NaN, or a constant): every generation is flat."""

    dim = 3
    lower = np.full(3, -2.0)
    upper = np.full(3, 2.0)

    def __init__(self, value):
        self.value = value

    def evaluate(self, X):
        return np.full(len(X), self.value)


BUDGET_PROBLEMS = {
    "nan": lambda: Flat(np.nan), "constant": lambda: Flat(3.0),
    "sphere": lambda: BenchmarkFunction("sphere", 4, shifted=True, instance_seed=3),
    "rastrigin": lambda: BenchmarkFunction("rastrigin", 2, shifted=True, instance_seed=1),
}


@pytest.mark.parametrize("problem", BUDGET_PROBLEMS)
@pytest.mark.parametrize("budget", [1, 999, 3001])
@pytest.mark.parametrize("key", ["cmaes", "nevergrad-DE", "nevergrad-OnePlusOne", "nevergrad-NGOpt"])
def test_every_budget_is_spent_exactly(key, budget, problem):
    """pycma's criteria end a run on the sphere within about 1 000 evaluations and on a flat or NaN
    objective after two generations: the IPOP restarts go on until the budget is spent."""
    if key == "nevergrad-NGOpt" and (budget == 3001 or problem in ("constant", "rastrigin")):
        pytest.skip("NGOpt costs 10-50 ms per evaluation; 1 and 999 on nan and sphere cover its path")
    proxy = Proxy(BUDGET_PROBLEMS[problem]())
    opt = _make(key)
    res = opt.minimize(proxy, Budget(max_evaluations=budget), 0)
    assert proxy.rows == res.evaluations == budget and res.stop_reason == "max_evaluations"
    if key == "cmaes" and budget == 3001:
        assert res.extra["restarts"] >= 1 and len(opt.restart_stops) == res.extra["restarts"]


def test_nevergrad_restarts_a_method_that_stops_early(monkeypatch):
    """A method that stops asking (NevergradEarlyStopping) after 40 candidates is built again, told the
    evaluations left, until the budget is spent; one that asks nothing at all ends the run."""
    from nevergrad.common.errors import NevergradEarlyStopping

    from metaopt.optimizers.nevergrad_opt import Nevergrad

    told = []
    real_build = Nevergrad.build

    class StopsAt:
        def __init__(self, inner, n):
            self.inner, self.left = inner, n
            told.append(inner.budget)

        def ask(self):
            if self.left == 0:
                raise NevergradEarlyStopping("done")
            self.left -= 1
            return self.inner.ask()

        def tell(self, cand, loss):
            self.inner.tell(cand, loss)

    monkeypatch.setattr(Nevergrad, "build", lambda self, ev, rng: StopsAt(real_build(self, ev, rng), 40))
    proxy = Proxy(BenchmarkFunction("sphere", 3))
    res = metaopt.make("nevergrad", method="DE", num_workers=6).minimize(proxy, Budget(max_evaluations=101), 0)
    assert res.evaluations == proxy.rows == 101 and res.stop_reason == "max_evaluations"
    assert res.extra["restarts"] == 2 and told == [101, 61, 21]
    monkeypatch.setattr(Nevergrad, "build", lambda self, ev, rng: StopsAt(real_build(self, ev, rng), 0))
    res = metaopt.make("nevergrad", method="DE").minimize(BenchmarkFunction("sphere", 3), Budget(max_evaluations=50), 0)
    assert res.evaluations == 0 and res.stop_reason == "completed"


def test_cmaes_restarts_double_the_population_and_are_reproducible():
    fn = BenchmarkFunction("sphere", 3, shifted=True, instance_seed=2)
    proxies = [Proxy(fn) for _ in range(2)]
    runs = [metaopt.make("cmaes").minimize(p, Budget(max_evaluations=6000), 11) for p in proxies]
    sizes = [len(b) for b in proxies[0].batches]
    lam = 4 + int(3 * np.log(3))
    assert sizes[0] == lam and {lam, 2 * lam, 4 * lam} <= set(sizes)  # at least two restarts
    assert runs[0].extra["restarts"] >= 2 and runs[0].extra["popsize"] == lam * 2 ** runs[0].extra["restarts"]
    assert all(np.array_equal(a, b) for a, b in zip(proxies[0].batches, proxies[1].batches, strict=True))
    # each restart starts from a new uniform point: the first points of two runs differ
    starts = np.cumsum([0] + sizes)[:-1]
    firsts = [i for i, n in enumerate(sizes) if i == 0 or n != sizes[i - 1]]
    means = [proxies[0].batches[i].mean(axis=0) for i in firsts[:3]]
    assert len(starts) and not np.allclose(means[0], means[1])


def test_cmaes_restarts_cap_and_iterations_across_restarts(trap, record):
    opt = metaopt.make("cmaes", population_size=6, max_iterations=3, restarts=2)
    proxy = record(trap)
    res = opt.minimize(proxy, None, 0)
    assert res.stop_reason == "completed" and res.extra["restarts"] == 2
    assert [len(b) for b in proxy.batches] == [6] * 3 + [12] * 3 + [24] * 3
    assert res.iterations == 9 == len(opt.restart_stops) * 3  # an iteration: a generation of any run
    res = metaopt.make("cmaes", population_size=6, max_iterations=3).minimize(record(trap), Budget(max_iterations=7), 0)
    assert res.stop_reason == "max_iterations" and res.evaluations == 6 * 3 + 12 * 3 + 24


def test_cmaes_without_any_budget_limit_is_one_run():
    """restarts=null restarts until the budget is spent; with no limit at all that would never end, so
    it is one run of pycma, which ends on its own criteria (a callback alone is no limit)."""
    opt = metaopt.make("cmaes")
    res = opt.minimize(BenchmarkFunction("sphere", 2), None, 0)
    assert res.stop_reason == "completed" and res.extra["restarts"] == 0 and len(opt.restart_stops) == 1
    res = opt.minimize(BenchmarkFunction("sphere", 2), None, 0, callback=lambda p: p.iteration == 10**6)
    assert res.stop_reason == "completed" and res.extra["restarts"] == 0


class Ellipsoid7:
    """A 7-D ellipsoid (condition 1e6) shifted so that three coordinates of its optimum lie outside the
    box [-5, 5]: the search presses against the bounds."""

    dim = 7
    lower = np.full(7, -5.0)
    upper = np.full(7, 5.0)
    shift = np.array([-7.0, 0.5, 6.0, 1.0, -5.0, 5.0, 2.0])

    def evaluate(self, X):
        return np.sum(10.0 ** (np.arange(7)) * (X - self.shift) ** 2, axis=1)


@pytest.mark.parametrize("params", [{}, {"population_size": 4}, {"x0": "center"}])
def test_cmaes_no_pycma_warning_on_a_shifted_ellipsoid_in_a_box(params):
    import cma

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # this test's own filter: any warning fails, the InjectionWarning too
        res = metaopt.make("cmaes", **params).minimize(Ellipsoid7(), Budget(max_evaluations=6000), 1)
    assert res.evaluations == 6000 and res.extra["restarts"] >= 1
    assert issubclass(cma.evolution_strategy.InjectionWarning, UserWarning)


# --- the box -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("key,params", [
    ("cmaes", {}), ("cmaes", {"x0": "center", "sigma0": 1.0}),
    ("nevergrad-DE", {}), ("nevergrad-CMA", {"bounds_method": "clipping"}),
    ("nevergrad-OnePlusOne", {"bounds_method": "arctan"}), ("nevergrad-CMA", {"bounds_method": "tanh"}),
])
def test_bounds_never_left(key, params, downhill, record):
    """Downhill's optimum is the lower corner of an asymmetric box: every search presses against it
    (Proxy asserts that every point is inside)."""
    proxy = record(downhill)
    res = _make(key, **params).minimize(proxy, Budget(max_evaluations=600), 3)
    assert proxy.rows == 600
    assert res.objective < Downhill().evaluate(((Downhill.lower + Downhill.upper) / 2)[None])[0]


class PartlyFixed:
    """A 4-D shifted sphere whose coordinates 1 and 3 are fixed by the box (lower == upper)."""

    dim = 4
    lower = np.array([-3.0, 0.25, -2.0, -1.0])
    upper = np.array([3.0, 0.25, 2.0, -1.0])
    centre = np.array([1.0, 0.0, -0.5, 0.0])

    def evaluate(self, X):
        return np.sum((X - self.centre) ** 2, axis=1)


@pytest.mark.parametrize("key", ["cmaes", "nevergrad-DE", "nevergrad-CMA"])
def test_fixed_coordinates_stay_fixed(key):
    proxy = Proxy(PartlyFixed())
    opt = _make(key, population_size=None) if key == "cmaes" else _make(key)
    opt.check_problem(PartlyFixed())  # no longer refused
    res = opt.minimize(proxy, Budget(max_evaluations=999), 0)
    X = np.vstack(proxy.batches)
    assert res.evaluations == proxy.rows == 999
    assert np.all(X[:, 1] == 0.25) and np.all(X[:, 3] == -1.0)
    assert np.ptp(X[:, 0]) > 0 and np.ptp(X[:, 2]) > 0
    assert res.objective == pytest.approx(0.25 ** 2 + 1.0, abs=1e-4)
    if key == "cmaes":  # pycma's default population of the two free coordinates, 4 + floor(3 ln 2)
        assert len(proxy.batches[0]) == 6


@pytest.mark.parametrize("name", ["cmaes", "nevergrad"])
def test_a_box_of_one_point_is_evaluated_once(name):
    point = SimpleNamespace(dim=2, lower=np.array([1.0, 2.0]), upper=np.array([1.0, 2.0]),
                            evaluate=lambda X: X.sum(axis=1))
    res = metaopt.make(name).minimize(point, Budget(max_evaluations=50), 0)
    assert res.evaluations == 1 and res.objective == 3.0 and res.stop_reason == "completed"


# --- seeds and numpy's global generator ----------------------------------------------------------------


@pytest.mark.parametrize("key", RUNS)
def test_seed_reproducibility(key):
    fn = BenchmarkFunction("rastrigin", 3, shifted=True, rotated=True, instance_seed=2)
    proxies = [Proxy(fn) for _ in range(3)]
    a, b, c = (_make(key).minimize(p, Budget(max_evaluations=300), s) for p, s in zip(proxies, (7, 7, 8)))
    assert np.array_equal(a.x, b.x) and a.objective == b.objective
    assert all(np.array_equal(x, y) for x, y in zip(proxies[0].batches, proxies[1].batches, strict=True))
    for field in a.history._fields:
        assert np.array_equal(getattr(a.history, field), getattr(b.history, field))
    assert not np.array_equal(proxies[0].batches[-1], proxies[2].batches[-1])
    d = _make(key).minimize(fn, Budget(max_evaluations=300), np.random.default_rng(7))
    assert np.array_equal(a.x, d.x)


def _same_state(s, t):
    return s[0] == t[0] and np.array_equal(s[1], t[1]) and s[2:] == t[2:]


@pytest.mark.parametrize("key", RUNS)
def test_global_numpy_state_untouched(key):
    """After the run; for cmaes also while the problem is evaluated. A nevergrad run swaps in a private
    global state for its whole length (nevergrad draws from the global generator, also from background
    threads), so there the problem sees that private state, the same for the same seed."""
    np.random.seed(123)  # noqa: NPY002
    state = np.random.get_state()  # noqa: NPY002
    seen = []

    class Watch(Trap):
        def evaluate(self, X):
            if key == "cmaes":
                seen.append(_same_state(state, np.random.get_state()))  # noqa: NPY002
            else:
                seen.append(np.random.random())  # noqa: NPY002
            return super().evaluate(X)

    _make(key).minimize(Watch(), Budget(max_evaluations=200), 0)
    assert seen and _same_state(state, np.random.get_state())  # noqa: NPY002
    if key == "cmaes":
        assert all(seen)
    else:
        first = list(seen)
        seen.clear()
        _make(key).minimize(Watch(), Budget(max_evaluations=200), 0)
        assert seen == first and _same_state(state, np.random.get_state())  # noqa: NPY002


def test_first_nevergrad_import_leaves_the_global_state_alone():
    """Importing nevergrad 1.0.12 draws from numpy's global generator; building the optimizer imports it
    (in a fresh process, so that it really is the first import)."""
    code = ("import numpy as np, warnings; warnings.simplefilter('ignore'); np.random.seed(5); "
            "s = np.random.get_state(); import metaopt; from metaopt.problems.functions import BenchmarkFunction; "
            "metaopt.make('nevergrad', method='OnePlusOne').minimize(BenchmarkFunction('sphere', 2), "
            "metaopt.Budget(max_evaluations=20), 0); t = np.random.get_state(); "
            "print(s[0] == t[0] and (s[1] == t[1]).all() and s[2:] == t[2:])")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"


def test_cmaes_is_pycma_bit_for_bit_on_an_unconstrained_problem():
    """Ranks within a generation order the points as their objective does, and pycma uses only that
    order: with the same options and random stream, pycma's own loop on raw values asks the same points."""
    import cma

    fn = BenchmarkFunction("rosenbrock", 6, shifted=True, rotated=True, instance_seed=2)
    proxy = Proxy(fn)
    opt = metaopt.make("cmaes")
    opt.minimize(proxy, Budget(max_evaluations=3000), np.random.default_rng(5))
    ours = np.vstack(proxy.batches)

    rng = np.random.default_rng(5)
    ev = Evaluator(fn, Budget(), Ranking())
    x0 = opt.initial_mean(ev, rng)
    es = cma.CMAEvolutionStrategy(x0, opt.sigma0, opt.pycma_options(ev, rng))
    theirs = []
    while sum(map(len, theirs)) < 3000:
        X = es.ask()
        es.tell(X, fn.evaluate(np.array(X)).tolist())
        theirs.append(np.array(X))
    assert np.array_equal(ours, np.vstack(theirs)[:3000])


# --- the shared constraint rules -----------------------------------------------------------------------


def test_generation_ranks_follow_the_ranking_with_ties():
    f = np.array([5.0, 1.0, 3.0, 1.0, 9.0, 2.0])
    v = np.array([0.0, 0.5, 0.0, 0.5, 0.0, 0.1])
    # feasibility: feasible by f (5 -> 1, 3 -> 0, 9 -> 2), then infeasible by v (0.1 -> 3; two at 0.5 -> 4)
    assert generation_ranks(Ranking("feasibility"), f, v).tolist() == [1, 4, 0, 4, 2, 3]
    # death: feasible by f, every infeasible point tied last
    assert generation_ranks(Ranking("death"), f, v).tolist() == [1, 3, 0, 3, 2, 3]
    g = np.array([2.0, 7.0, 1.0])
    assert generation_ranks(Ranking(), g, np.zeros(3)).tolist() == [1, 2, 0]


def test_nevergrad_loss_encoding():
    enc = _LossEncoding("feasibility", None)
    f, v = np.array([4.0, 1.0, 2.0]), np.zeros(3)
    assert enc(f, v).tolist() == [4.0, 1.0, 2.0] and enc.offset is None  # no constraint seen: the objective
    loss = enc(np.array([0.0, -3.0, 5.0]), np.array([0.0, 2.0, 0.5]))
    # objectives so far span [-3, 5]: s = max(5 - -3, |5|) = 8, T = 5 + 8, infeasible block from T + s
    assert enc.scale == 8.0 and enc.offset == 13.0
    assert loss.tolist() == [0.0, 21.0 + 2.0, 21.0 + 0.5]
    later = enc(np.array([20.0, 12.0, 100.0, 1e6, 1e7]), np.array([0.0, 0.0, 0.0, 0.0, 1e-9]))
    assert later[1] == 12.0 and 13.0 < later[0] < later[2] < later[3] <= 21.0 < later[4]  # still in order
    assert later[0] == pytest.approx(13.0 + 8.0 * (1 - np.exp(-7.0 / 8.0))) and enc.above == 3
    fixed = _LossEncoding("feasibility", 100.0)
    assert fixed(np.array([1.0, 1.0, 150.0]), np.array([0.0, 3.0, 0.0])).tolist() == [1.0, 103.0, 150.0]
    assert fixed.above == 1  # 150 > B: ranked below the infeasible point, and counted
    death = _LossEncoding("death", None)
    assert death(np.array([1.0, -50.0]), np.array([0.0, 3.0])).tolist() == [1.0, DEATH_LOSS]


class HalfSpace:
    """min |x|^2 subject to x_0 >= 1: the unconstrained optimum 0 is infeasible, the constrained one is
    (1, 0, 0), f* = 1; violation 1 - x_0 where positive. About 40 % of the box is feasible."""

    dim = 3
    lower = np.full(3, -5.0)
    upper = np.full(3, 5.0)

    def evaluate(self, X):
        return SimpleNamespace(objective=np.sum(X * X, axis=1), violation=np.maximum(0.0, 1.0 - X[:, 0]))


CONSTRAINED = [("cmaes", "feasibility", Trap, -1.0), ("cmaes", "feasibility", HalfSpace, 1.0),
               ("cmaes", "death", HalfSpace, 1.0)] + [
    (key, rule, HalfSpace, 1.0) for key in ("nevergrad-DE", "nevergrad-CMA") for rule in ("feasibility", "death")
] + [("nevergrad-NGOpt", "feasibility", HalfSpace, 1.0), ("nevergrad-CMA", "feasibility", Trap, -1.0)]


@pytest.mark.parametrize("key,rule,problem,optimum", CONSTRAINED,
                         ids=[f"{k}-{r}-{p.__name__}" for k, r, p, _ in CONSTRAINED])
def test_constrained_optimum_is_found_feasible(key, rule, problem, optimum):
    """Both problems' unconstrained optimum is infeasible (Trap's objective rewards leaving its small
    feasible ball): only the rule keeps the result feasible. Left out: Trap under death (a whole generation
    of infeasible points is a flat fitness, which ends each of pycma's runs), and NGOpt under death
    (here NGOpt is MetaModel, which starts at the centre, and the flat 1e20 of every infeasible point
    gives it nothing to model: no feasible point within 400 evaluations)."""
    proxy = Proxy(problem(), rule)
    budget = 400 if key == "nevergrad-NGOpt" else 1500
    res = _make(key, constraint_rule=rule).minimize(proxy, Budget(max_evaluations=budget), 0)
    evaluated = np.concatenate([v for _, v in proxy.values])
    assert np.any(evaluated > 0) and res.feasible  # infeasible points were seen and not chosen
    assert res.objective == pytest.approx(optimum, abs=0.05)
    if key == "cmaes":
        assert res.objective == pytest.approx(optimum, abs=1e-6)


def test_death_never_feasible_returns_an_evaluated_point():
    class NeverFeasible(Trap):
        def evaluate(self, X):
            return SimpleNamespace(objective=X.sum(axis=1), violation=1.0 + X[:, 0] ** 2)

    for key in ("cmaes", "nevergrad-DE"):
        proxy = Proxy(NeverFeasible(), "death")
        res = _make(key, constraint_rule="death").minimize(proxy, Budget(max_evaluations=100), 0)
        assert not res.feasible and np.any(np.all(np.vstack(proxy.batches) == res.x, axis=1))


# --- convergence and methods by name -------------------------------------------------------------------


def test_cmaes_converges_on_the_shifted_rotated_sphere():
    fn = BenchmarkFunction("sphere", 10, shifted=True, rotated=True, instance_seed=1)
    res = metaopt.make("cmaes").minimize(fn, Budget(max_evaluations=20_000), 0)
    assert res.objective - fn.optimum_value < 1e-15
    assert np.max(np.abs(res.x - fn.optimum_x)) < 1e-7


@pytest.mark.parametrize("method,workers", [("NGOpt", 10), ("CMA", 1), ("OnePlusOne", 1)])
def test_nevergrad_converges_on_the_shifted_rotated_sphere(method, workers):
    fn = BenchmarkFunction("sphere", 5, shifted=True, rotated=True, instance_seed=1)
    res = metaopt.make("nevergrad", method=method, num_workers=workers).minimize(
        fn, Budget(max_evaluations=1000), 0)
    assert res.objective - fn.optimum_value < 1e-6, res


# --- configuration and errors --------------------------------------------------------------------------


def test_registered():
    assert {"cmaes", "nevergrad"} <= set(metaopt.available())


@pytest.mark.parametrize("name,params,needle", [
    ("cmaes", {"population_size": 1}, "population_size=1"),
    ("cmaes", {"population_size": 6.5}, "population_size=6.5"),
    ("cmaes", {"sigma0": 0.0}, "sigma0=0.0"),
    ("cmaes", {"sigma0": 2}, "sigma0=2"),
    ("cmaes", {"x0": "corner"}, "x0='corner'"),
    ("cmaes", {"max_iterations": 0}, "max_iterations=0"),
    ("cmaes", {"active": "yes"}, "active='yes'"),
    ("nevergrad", {"num_workers": 0}, "num_workers=0"),
    ("nevergrad", {"default_evaluations": -5}, "default_evaluations=-5"),
    ("nevergrad", {"bounds_method": "constraint"}, "bounds_method='constraint'"),
    ("nevergrad", {"infeasible_offset": float("inf")}, "infeasible_offset=inf"),
    ("nevergrad", {"infeasible_offset": -5}, "infeasible_offset=-5"),
    ("nevergrad", {"infeasible_offset": 2e19}, "infeasible_offset=2e+19"),
    ("cmaes", {"restarts": -1}, "restarts=-1"),
    ("cmaes", {"incpopsize": 0}, "incpopsize=0"),
    ("nevergrad", {"method": "Cobyla", "num_workers": 3}, "num_workers=3"),
])
def test_bad_values(name, params, needle):
    with pytest.raises(ConfigError) as e:
        metaopt.make(name, **params)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_metamodel_fix_only_where_needed():
    import nevergrad
    from nevergrad.optimization import metamodel

    from metaopt.optimizers.nevergrad_opt import _float_of_one_element, nevergrad_registry

    nevergrad_registry()
    assert _float_of_one_element(np.array([2.5])) == 2.5 and _float_of_one_element(3) == 3.0
    with pytest.raises(ValueError):
        _float_of_one_element(np.array([1.0, 2.0]))  # still no silent pick from a longer array
    patched = getattr(metamodel, "float", float) is _float_of_one_element
    old = nevergrad.__version__ == "1.0.12" and tuple(map(int, np.__version__.split(".")[:2])) >= (2, 4)
    assert patched == old


def test_bad_method_name_says_how_to_list_the_valid_ones():
    with pytest.raises(ConfigError) as e:
        metaopt.make("nevergrad", method="NGOptt")
    msg = str(e.value)
    assert "\n" not in msg and "method='NGOptt'" in msg and "NGOpt" in msg
    assert "sorted(ng.optimizers.registry)" in msg


# --- end to end ----------------------------------------------------------------------------------------


def _cli(args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run([sys.executable, "-m", "metaopt", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_cli_cmaes_and_nevergrad(tmp_path):
    out = _cli(["+optimizer=cmaes", "problem=sphere", "budget.max_evaluations=2000",
                f"hydra.run.dir={tmp_path / 'cmaes'}"], ROOT)
    assert out.returncode == 0, out.stderr
    res = json.loads((tmp_path / "cmaes" / "result.json").read_text())
    assert res["optimizer"] == "cmaes" and res["evaluations"] == 2000 and res["objective"] < 1e-3
    out = _cli(["+optimizer=nevergrad", "optimizer.method=TwoPointsDE", "optimizer.num_workers=8",
                "problem=paper_t0", "budget.max_evaluations=400", "output.plots=false",
                f"hydra.run.dir={tmp_path / 'ng'}"], ROOT)
    assert out.returncode == 0, out.stderr
    res = json.loads((tmp_path / "ng" / "result.json").read_text())
    assert res["optimizer_params"]["method"] == "TwoPointsDE" and res["evaluations"] == 400
    bad = _cli(["+optimizer=nevergrad", "optimizer.method=NGOptt", "problem=sphere",
                f"hydra.run.dir={tmp_path / 'bad'}"], ROOT)
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1 and "NGOptt" in bad.stderr
    assert not (tmp_path / "bad").exists()
