"""The optimizer core: Ranking, Budget, Evaluator, the Problem protocol, WPA's batches, and the registry
(docs/problem.md sections 5, 7, 8). What every registered optimizer must honour is in test_contract.py."""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ConstrainedSphere, RecordingProxy, Sphere

import metaopt
from metaopt import Budget, ConfigError, Evaluator, Ranking
from metaopt.core import BudgetExhausted
from metaopt.registry import _OPTIMIZERS as _REGISTRY

# --- Ranking -------------------------------------------------------------------------------------------


def test_feasibility_rules_pairwise():
    r = Ranking()
    assert r.rule == "feasibility"
    # feasible beats infeasible, whatever the objectives
    assert r.better(100.0, 0.0, 1.0, 0.01)
    assert not r.better(1.0, 0.01, 100.0, 0.0)
    # two feasible: by objective
    assert r.better(1.0, 0.0, 2.0, 0.0)
    assert not r.better(2.0, 0.0, 1.0, 0.0)
    # two infeasible: by violation, not by objective
    assert r.better(100.0, 0.1, 1.0, 0.2)
    assert not r.better(1.0, 0.2, 100.0, 0.1)
    # equal violations: the objective breaks the tie
    assert r.better(1.0, 0.5, 2.0, 0.5)
    # strict: a candidate is not better than itself
    assert not r.better(3.0, 0.0, 3.0, 0.0)
    assert not r.better(3.0, 0.7, 3.0, 0.7)


def test_death_rule_pairwise():
    r = Ranking("death")
    assert r.better(1e9, 0.0, 1.0, 1e-9)  # feasible beats infeasible
    assert r.better(1.0, 0.0, 2.0, 0.0)  # feasible by objective
    # infeasible = +inf: two infeasible are equal, neither is better, whatever the violation
    assert not r.better(1.0, 0.1, 100.0, 5.0)
    assert not r.better(100.0, 5.0, 1.0, 0.1)
    f, _ = r.keys([1.0, 2.0, 3.0], [0.0, 0.5, 1e-12])
    assert f[0] == 1.0 and np.all(np.isinf(f[1:]))


def test_elementwise_better():
    r = Ranking()
    out = r.better(np.array([1.0, 5.0, 2.0]), np.array([0.0, 0.0, 0.3]), np.array([2.0, 1.0, 1.0]),
                   np.array([0.0, 0.0, 0.4]))
    assert out.tolist() == [True, False, True]


F = np.array([3.0, 1.0, 2.0, 0.0, 5.0])
V = np.array([0.0, 0.0, 0.0, 0.5, 0.2])


def test_order_and_best_feasibility():
    r = Ranking("feasibility")
    assert r.order(F, V).tolist() == [1, 2, 0, 4, 3]
    assert r.best(F, V) == 1
    # no feasible candidate: the smallest violation wins, the objective breaks ties
    assert r.best([0.0, 9.0, 3.0], [0.3, 0.1, 0.1]) == 2
    # first among equals
    assert r.best([2.0, 1.0, 1.0], [0.0, 0.0, 0.0]) == 1


def test_order_and_best_death():
    r = Ranking("death")
    # feasible by objective, then the infeasible ones all equal, in their original order (stable)
    assert r.order(F, V).tolist() == [1, 2, 0, 3, 4]
    assert r.best(F, V) == 1
    assert r.best([0.0, 9.0, 3.0], [0.3, 0.1, 0.1]) == 0  # all infeasible: the first


def test_best_per_row():
    f = np.array([[3.0, 1.0, 2.0], [0.0, 5.0, 4.0], [7.0, 7.0, 7.0]])
    v = np.array([[0.0, 0.0, 0.1], [0.5, 0.2, 0.2], [0.0, 0.0, 0.0]])
    assert Ranking("feasibility").best_per_row(f, v).tolist() == [1, 2, 0]
    assert Ranking("death").best_per_row(f, v).tolist() == [1, 0, 0]


def test_unknown_rule():
    with pytest.raises(ValueError, match="'nope'"):
        Ranking("nope")
    with pytest.raises(ConfigError, match="'nope'"):
        metaopt.make("wpa", constraint_rule="nope")


# --- Budget --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_evaluations": 0},
        {"max_evaluations": -5},
        {"max_evaluations": 2.5},
        {"max_evaluations": True},
        {"max_evaluations": "10"},
        {"max_iterations": 0},
        {"max_iterations": -1},
        {"max_iterations": 1.5},
        {"max_seconds": 0},
        {"max_seconds": -1.0},
        {"max_seconds": float("nan")},
    ],
    ids=repr,
)
def test_bad_budget_raises_config_error(kwargs):
    (name, value), = kwargs.items()
    with pytest.raises(ConfigError) as info:
        Budget(**kwargs)
    msg = str(info.value)
    assert "\n" not in msg and name in msg


@pytest.mark.parametrize("value", [float("inf"), float("nan")], ids=repr)
@pytest.mark.parametrize("name", ["max_evaluations", "max_iterations"])
def test_non_finite_count_budget_raises_config_error(name, value):
    """``max_evaluations=math.inf`` (a natural way to say "no limit") must be a ConfigError naming the
    value, like every other bad budget, not a bare OverflowError/ValueError from ``int()``."""
    with pytest.raises(ConfigError, match=name):
        Budget(**{name: value})


def test_good_budget():
    b = Budget(max_evaluations=10, max_iterations=3.0, max_seconds=0.5)
    assert (b.max_evaluations, b.max_iterations, b.max_seconds) == (10, 3.0, 0.5)
    assert Budget() == Budget(None, None, None)


# --- Evaluator -----------------------------------------------------------------------------------------


def test_evaluator_truncates_the_batch_that_overruns():
    proxy = RecordingProxy(Sphere(2))
    ev = Evaluator(proxy, Budget(max_evaluations=5), Ranking())
    X = np.zeros((3, 2))
    f, v = ev(X)
    assert f.shape == v.shape == (3,) and np.all(v == 0)
    with pytest.raises(BudgetExhausted) as info:
        ev(np.ones((3, 2)))
    assert info.value.reason == "max_evaluations"
    assert proxy.sizes == [3, 2] and ev.evaluations == 5
    with pytest.raises(BudgetExhausted):
        ev(np.ones((1, 2)))
    assert proxy.rows == 5  # nothing more was evaluated


def test_evaluator_keeps_the_best_ever_and_records_history():
    ev = Evaluator(ConstrainedSphere(2), Budget(), Ranking())
    ev(np.array([[3.0, 2.0], [2.0, 2.0]]))  # both infeasible, violation 4 and 3
    assert ev.best_x.tolist() == [2.0, 2.0] and ev.best_violation == 3.0
    ev.end_iteration()
    ev(np.array([[0.0, 0.0], [1.0, 1.0]]))  # feasible (f=8) and infeasible with a smaller f
    assert ev.best_x.tolist() == [0.0, 0.0] and ev.best_violation == 0.0 and ev.best_objective == 8.0
    ev.end_iteration()
    ev(np.array([[-1.0, -1.0]]))  # feasible but worse: no change
    assert ev.best_x.tolist() == [0.0, 0.0]
    res = ev.result("completed", "x")
    assert res.evaluations == 5 and res.iterations == 2 and res.feasible
    assert res.history.iteration.tolist() == [1, 2, 2]
    assert res.history.evaluations.tolist() == [2, 4, 5]
    assert res.history.best_violation.tolist() == [3.0, 0.0, 0.0]


def test_evaluator_box_helpers():
    p = ConstrainedSphere(3)
    ev = Evaluator(p, Budget(), Ranking())
    U = ev.uniform(np.random.default_rng(0), 1000)
    assert U.shape == (1000, 3)
    assert np.all(U >= p.lower) and np.all(U <= p.upper)
    # spread over the whole box, not a corner of it
    assert np.all(U.min(axis=0) < p.lower + 0.05 * (p.upper - p.lower))
    assert np.all(U.max(axis=0) > p.upper - 0.05 * (p.upper - p.lower))
    X = np.array([[-10.0, 0.0, 10.0]])
    assert ev.clip(X).tolist() == [[-3.0, 0.0, 3.0]]


def test_evaluator_max_seconds_checked_before_a_batch():
    proxy = RecordingProxy(Sphere(2))
    ev = Evaluator(proxy, Budget(max_seconds=0.05), Ranking())
    ev(np.zeros((2, 2)))
    time.sleep(0.06)
    with pytest.raises(BudgetExhausted) as info:
        ev(np.zeros((2, 2)))
    assert info.value.reason == "max_seconds" and proxy.rows == 2


@pytest.mark.parametrize(
    "lower, upper", [([0.0, 1.0], [1.0, 0.0]), ([0.0, -np.inf], [1.0, 1.0]), ([0.0, 0.0], [np.nan, 1.0])]
)
def test_bad_bounds(lower, upper):
    p = SimpleNamespace(dim=2, lower=np.array(lower), upper=np.array(upper), evaluate=lambda X: X[:, 0])
    with pytest.raises(ConfigError):
        metaopt.make("wpa", pack_size=5).minimize(p, Budget(max_iterations=1), 0)


# --- the Problem protocol and batches ------------------------------------------------------------------


def test_structural_problem_protocol():
    """No subclassing: any object with dim/lower/upper/evaluate; scalar bounds broadcast."""
    assert isinstance(Sphere(2), metaopt.Problem)
    assert isinstance(ConstrainedSphere(2), metaopt.Problem)
    p = SimpleNamespace(dim=3, lower=-2.0, upper=2.0, evaluate=lambda X: np.abs(X - 1.0).sum(axis=1))
    res = metaopt.make("iwpa", pack_size=20).minimize(p, Budget(max_iterations=20), 0)
    assert res.x.shape == (3,) and res.feasible and res.violation == 0.0
    assert np.all(np.abs(res.x) <= 2.0)
    assert res.objective == pytest.approx(np.abs(res.x - 1.0).sum())
    assert res.objective < 0.5


@pytest.mark.parametrize("name", ["wpa", "iwpa"])
def test_optimizers_evaluate_whole_batches(name):
    """Every call is a batch: with 100 wolves (about 20-25 scouts, h >= 10) no call is a single row."""
    proxy = RecordingProxy(Sphere(4))
    metaopt.make(name).minimize(proxy, Budget(max_iterations=10), 0)
    assert proxy.sizes[0] == 100  # the initial pack, one batch
    assert min(proxy.sizes) > 1
    assert sum(proxy.sizes) == proxy.rows


def test_callback_can_stop():
    res = metaopt.make("wpa", pack_size=10).minimize(
        Sphere(2), None, 0, callback=lambda p: p.iteration >= 2
    )
    assert res.stop_reason == "callback" and res.iterations == 2


# --- registry ------------------------------------------------------------------------------------------


def test_available_lists_builtins():
    names = metaopt.available()
    assert "wpa" in names and "iwpa" in names and names == sorted(names)
    assert metaopt.optimizer_class("wpa").name == "wpa"
    assert isinstance(metaopt.make("iwpa"), metaopt.optimizer_class("wpa"))


def test_make_passes_parameters():
    o = metaopt.make("wpa", pack_size=17, direction_mode="random")
    assert o.pack_size == 17 and o.direction_mode == "random" and o.max_iterations == 200
    assert o.params()["pack_size"] == 17
    assert metaopt.make("wpa", **o.params()) == o


def _one_line_config_error(fn, *needles):
    with pytest.raises(ConfigError) as info:
        fn()
    msg = str(info.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, msg
    return msg


def test_make_unknown_name():
    msg = _one_line_config_error(lambda: metaopt.make("wpx"), "'wpx'")
    assert "wpa" in msg and "iwpa" in msg  # lists what is available


def test_make_unknown_parameter():
    _one_line_config_error(lambda: metaopt.make("wpa", pack_sise=10), "'pack_sise'")


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"pack_size": -3}, "pack_size=-3"),
        ({"pack_size": 2}, "pack_size=2"),
        ({"pack_size": 10.5}, "pack_size=10.5"),
        ({"direction_mode": "x"}, "direction_mode='x'"),
        ({"direction_phase_form": "both"}, "direction_phase_form='both'"),
        ({"wander_directions": 0}, "wander_directions=0"),
        ({"max_iterations": 0}, "max_iterations=0"),
        ({"step_factor": 0.0}, "step_factor=0.0"),
        ({"scout_factor": -1.0}, "scout_factor=-1.0"),
        ({"max_summons": -1}, "max_summons=-1"),
    ],
)
@pytest.mark.parametrize("name", ["wpa", "iwpa"])
def test_make_bad_values(name, params, needle):
    _one_line_config_error(lambda: metaopt.make(name, **params), needle)


@pytest.fixture
def random_search():
    """A user optimizer registered for one test, removed afterwards."""

    @metaopt.register("test_random_search")
    @dataclass(kw_only=True)
    class RandomSearch(metaopt.Optimizer):
        batch: int = 10

        def _search(self, ev, rng):
            while True:
                ev(ev.uniform(rng, self.batch))
                ev.end_iteration()

    try:
        yield RandomSearch
    finally:
        _REGISTRY.pop("test_random_search", None)


def test_user_optimizer_registers_and_honours_budgets(random_search):
    assert "test_random_search" in metaopt.available()
    o = metaopt.make("test_random_search", batch=7)
    assert isinstance(o, random_search) and o.batch == 7 and o.name == "test_random_search"

    proxy = RecordingProxy(ConstrainedSphere(2))
    res = o.minimize(proxy, Budget(max_evaluations=25), 1)
    assert res.evaluations == proxy.rows == 25 and proxy.sizes == [7, 7, 7, 4]
    assert res.stop_reason == "max_evaluations" and res.optimizer == "test_random_search"
    assert np.array_equal(res.x, proxy.best[0])

    res = o.minimize(Sphere(2), Budget(max_iterations=3), 1)
    assert res.iterations == 3 and res.evaluations == 21 and res.stop_reason == "max_iterations"

    res = o.minimize(Sphere(2), Budget(max_seconds=0.05), 1)
    assert res.stop_reason == "max_seconds"

    _one_line_config_error(lambda: metaopt.make("test_random_search", pack_size=3), "'pack_size'")


def test_register_rejects_non_optimizers():
    with pytest.raises(TypeError):

        @metaopt.register("test_not_an_optimizer")
        class Plain:
            pass

    assert "test_not_an_optimizer" not in metaopt.available()
    with pytest.raises(ValueError, match="'wpa'"):

        @metaopt.register("wpa")
        @dataclass(kw_only=True)
        class Impostor(metaopt.Optimizer):
            pass


@pytest.mark.parametrize("name", ["wpa", "iwpa", "pso", "ga", "de"])
def test_warm_start_points_join_the_initial_population(name):
    class FirstBatch:
        dim, lower, upper = 4, np.full(4, -5.0), np.full(4, 5.0)

        def __init__(self):
            self.first = None

        def evaluate(self, X):
            if self.first is None:
                self.first = np.array(X, copy=True)
            return (X**2).sum(1)

    cold, warm = FirstBatch(), FirstBatch()
    opt = metaopt.make(name)
    a = opt.minimize(cold, metaopt.Budget(max_evaluations=300), 7)
    start = np.array([[0.1, -0.2, 0.3, 9.0]])  # outside the box in its last coordinate: clipped
    b = opt.minimize(warm, metaopt.Budget(max_evaluations=300), 7, x0=start)
    assert np.array_equal(warm.first[0], [0.1, -0.2, 0.3, 5.0])
    assert np.array_equal(warm.first[1:], cold.first[1:])  # the other initial points are the same draws
    assert b.evaluations == a.evaluations == 300
    with pytest.raises(metaopt.ConfigError, match="x0"):
        opt.minimize(warm, metaopt.Budget(max_evaluations=10), 7, x0=np.zeros(3))
