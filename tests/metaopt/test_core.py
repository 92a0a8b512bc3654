"""The optimizer core: Ranking, Budget, Evaluator, the Problem protocol, WPA's batches, and the registry
(docs/problem.md sections 5, 7, 8); then fault injection (issue 13) at the same boundaries: non-finite
values in the Ranking, bad outputs, dimensions and boxes seen by the Evaluator, bad budgets and arguments
of ``minimize``, ``check_number``'s messages. What every registered optimizer must honour is in
tests/metaopt/optimizers/test_contract.py."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
from fault_injection import (
    BAD_BOXES,
    BAD_NUMBERS,
    NEEDLES,
    PROPERTY,
    SHAPES,
    SphereLike,
    faulty,
    one_line,
    reference_key,
    same,
)
from hypothesis import given
from hypothesis import strategies as st
from toy_problems import ConstrainedSphere, RecordingProxy, Sphere

import metaopt
from metaopt import Budget, ConfigError, Evaluator, ProblemError, Ranking
from metaopt.constraints import RULES
from metaopt.core import BudgetExhausted, check_number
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


# --- faults: the Ranking given non-finite values ------------------------------------------------------------


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=repr)
@pytest.mark.parametrize("bad_violation", [0.0, 0.5])
@pytest.mark.parametrize("good_violation", [0.0, 3.0])
def test_non_finite_objective_loses_to_any_finite_one(rule, bad, bad_violation, good_violation):
    """Whatever the violations: a finite objective beats a non-finite one, never the reverse (as scalars
    and as arrays: the two code paths)."""
    r = Ranking(rule)
    assert r.better(7.0, good_violation, bad, bad_violation)
    assert not r.better(bad, bad_violation, 7.0, good_violation)
    a = r.better(np.array([7.0]), np.array([good_violation]), np.array([bad]), np.array([bad_violation]))
    b = r.better(np.array([bad]), np.array([bad_violation]), np.array([7.0]), np.array([good_violation]))
    assert a.tolist() == [True] and b.tolist() == [False]


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=repr)
def test_best_order_and_best_per_row_put_non_finite_last(rule, bad):
    f = np.array([bad, 5.0, bad, 2.0])
    v = np.array([0.0, 1.0, 0.0, 1.0])  # the finite ones are infeasible, the non-finite ones feasible
    r = Ranking(rule)
    assert r.best(f, v) in (1, 3) and math.isfinite(f[r.best(f, v)])
    order = r.order(f, v).tolist()
    assert set(order[:2]) == {1, 3} and set(order[2:]) == {0, 2}
    assert r.best_per_row(f.reshape(2, 2), v.reshape(2, 2)).tolist() == [1, 1]


def test_among_non_finite_objectives_the_violation_decides_under_feasibility_rules():
    r = Ranking("feasibility")
    assert r.best([math.nan, math.inf, -math.inf], [0.4, 0.1, 0.2]) == 1
    assert r.order([math.nan, math.nan, math.nan], [0.3, 0.0, 0.2]).tolist() == [1, 2, 0]
    # under the death rule they are all equal: the first stays first
    assert Ranking("death").order([math.nan, math.inf, -math.inf], [0.4, 0.0, 0.2]).tolist() == [0, 1, 2]


def test_finite_values_keep_the_exact_rules():
    """The fast path for all-finite objectives is the rule as before (a regression guard)."""
    f, v = np.array([3.0, 1.0, 2.0, 0.0, 5.0]), np.array([0.0, 0.0, 0.0, 0.5, 0.2])
    assert Ranking("feasibility").order(f, v).tolist() == [1, 2, 0, 4, 3]
    assert Ranking("death").order(f, v).tolist() == [1, 2, 0, 3, 4]
    big = np.array([1e308, 1e308, -1.0])
    assert Ranking().order(big, np.zeros(3)).tolist() == [2, 0, 1]


objectives = st.one_of(st.floats(-1e6, 1e6), st.sampled_from(BAD_NUMBERS))
violations = st.one_of(st.just(0.0), st.floats(0.0, 1e6))


@PROPERTY
@given(rule=st.sampled_from(RULES), fa=objectives, va=violations, fb=objectives, vb=violations)
def test_scalar_and_array_comparisons_agree(rule, fa, va, fb, vb):
    r = Ranking(rule)
    scalar = r.better(fa, va, fb, vb)
    assert isinstance(scalar, bool)
    assert scalar == bool(r.better(np.array(fa), np.array(va), np.array(fb), np.array(vb)))
    assert scalar == (reference_key(fa, va, rule) < reference_key(fb, vb, rule))


@PROPERTY
@given(rule=st.sampled_from(RULES), data=st.lists(st.tuples(objectives, violations), min_size=1, max_size=30))
def test_order_is_a_total_order_matching_the_documented_rule(rule, data):
    f, v = (np.array(c, dtype=float) for c in zip(*data, strict=True))
    r = Ranking(rule)
    order = r.order(f, v)
    assert sorted(order.tolist()) == list(range(len(f)))
    keys = [reference_key(float(f[i]), float(v[i]), rule) for i in order]
    assert keys == sorted(keys)  # stable sort of the reference keys, ties in the original order
    assert r.best(f, v) == order[0]


# --- faults: what evaluate returns, seen by the Evaluator ---------------------------------------------------


def _evaluator(corrupt, constrained=True, budget=None):
    p = faulty(SphereLike(constrained=constrained), corrupt)
    return p, Evaluator(p, budget or Budget(), Ranking())


def _with_violation(row, value):
    def corrupt(call, f, v):
        v[row] = value
        return SimpleNamespace(objective=f, violation=v)

    return corrupt


@pytest.mark.parametrize("value", [-math.inf, -1.0, -1e-300], ids=repr)
@pytest.mark.parametrize("row", [0, 3])
def test_bad_violation_is_refused_naming_evaluate_value_and_row(value, row):
    p, ev = _evaluator(_with_violation(row, value))
    with pytest.raises(ProblemError) as info:
        ev(np.zeros((5, 3)))
    one_line(info, f"FaultySphereLike.evaluate returned violation={value!r} at row {row} of a batch of 5",
             "violations must be >= 0")
    assert ev.evaluations == 0 and ev.best_violation == math.inf  # nothing refused is counted or kept


def test_negative_zero_violation_is_feasible():
    p, ev = _evaluator(_with_violation(0, -0.0))
    f, v = ev(np.zeros((2, 3)))
    res = ev.result("completed")
    assert res.feasible and res.violation == 0.0


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("what", ["objective", "violation", "plain"])
def test_wrong_output_shape_is_refused_naming_the_expected_shape(what, shape):
    def corrupt(call, f, v):
        if what == "plain":
            return SHAPES[shape](f)
        out = {"objective": f, "violation": v}
        out[what] = SHAPES[shape](out[what])
        return SimpleNamespace(**out)

    p, ev = _evaluator(corrupt)
    with pytest.raises(ProblemError) as info:
        ev(np.zeros((4, 3)))
    one_line(info, "FaultySphereLike.evaluate returned", "objective" if what == "plain" else what,
             "expected shape (N,) = (4,)")


@pytest.mark.parametrize("out", ["abc", None, object(), ["a", "b"], {"x": 1}], ids=repr)
def test_non_numeric_output_is_refused(out):
    p = SimpleNamespace(dim=2, lower=0.0, upper=1.0, evaluate=lambda X: out)
    with pytest.raises(ProblemError) as info:
        Evaluator(p, Budget(), Ranking())(np.zeros((2, 2)))
    one_line(info, "SimpleNamespace.evaluate returned", "(N,) = (2,)")


@pytest.mark.parametrize("out", [
    lambda X: [1.0, 2.0],  # a list
    lambda X: np.array([1, 2]),  # integers
    lambda X: np.array([1.0, 2.0], dtype=np.float32),
    lambda X: SimpleNamespace(objective=[1.0, 2.0]),  # no violation: unconstrained
    lambda X: SimpleNamespace(objective=[1.0, 2.0], violation=None),
    lambda X: SimpleNamespace(objective=[1.0, 2.0], violation=[0, 0]),
], ids=["list", "int", "float32", "no_violation", "violation_none", "int_violation"])
def test_outputs_that_keep_the_protocol_are_accepted(out):
    p = SimpleNamespace(dim=2, lower=0.0, upper=1.0, evaluate=out)
    f, v = Evaluator(p, Budget(), Ranking())(np.zeros((2, 2)))
    assert f.tolist() == [1.0, 2.0] and v.tolist() == [0.0, 0.0] and f.dtype == v.dtype == np.float64


@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=repr)
def test_evaluator_keeps_a_finite_best_over_non_finite_objectives(bad):
    def corrupt(call, f, v):
        f[::2] = bad  # rows 0, 2, 4: the best points of each batch below
        return SimpleNamespace(objective=f, violation=v)

    p, ev = _evaluator(corrupt)
    X = np.array([[0.7] * 3, [2.0] * 3, [0.7] * 3, [-2.0] * 3, [0.0] * 3])
    ev(X)
    assert ev.best_objective == pytest.approx(((X[3] - 0.7) ** 2).sum()) and ev.best_x.tolist() == X[3].tolist()


@pytest.mark.parametrize("bad", BAD_NUMBERS, ids=repr)
def test_all_objectives_non_finite_gives_an_evaluated_point(bad):
    p, ev = _evaluator(lambda call, f, v: SimpleNamespace(objective=np.full_like(f, bad), violation=v))
    X = np.random.default_rng(0).uniform(-2, 2, (6, 3))
    ev(X)
    res = ev.result("completed")
    assert same(res.objective, bad) and any(np.array_equal(res.x, x) for x in X)
    assert res.violation == np.maximum(0.0, X.sum(axis=1) - 1.0).min()  # the least violating of them


# --- faults: the Evaluator given a bad dimension or box -----------------------------------------------------


@pytest.mark.parametrize("case", BAD_BOXES)
def test_bad_dimension_or_box_is_refused_by_the_evaluator(case):
    attrs = BAD_BOXES[case]
    p = SimpleNamespace(**{"dim": 3, "lower": -1.0, "upper": 1.0, "evaluate": lambda X: X[:, 0], **attrs})
    with pytest.raises(ProblemError) as info:
        Evaluator(p, Budget(), Ranking())
    one_line(info, "SimpleNamespace", NEEDLES[case.split("_")[0]])


@pytest.mark.parametrize("missing", ["dim", "lower", "upper", "evaluate"])
def test_object_missing_part_of_the_protocol(missing):
    attrs = {"dim": 3, "lower": -1.0, "upper": 1.0, "evaluate": lambda X: X[:, 0]}
    del attrs[missing]
    with pytest.raises(ProblemError) as info:
        Evaluator(SimpleNamespace(**attrs), Budget(), Ranking())
    one_line(info, f"no {missing!r}")


def test_equal_bounds_and_integral_float_dim_are_accepted():
    p = SimpleNamespace(dim=2.0, lower=[0.0, 1.0], upper=[0.0, 2.0], evaluate=lambda X: X.sum(axis=1))
    ev = Evaluator(p, Budget(), Ranking())
    assert ev.dim == 2 and ev.lower.tolist() == [0.0, 1.0]


# --- faults: budgets and the arguments of minimize ----------------------------------------------------------


@pytest.mark.parametrize("kwargs", [
    {"max_seconds": math.inf},
    {"max_seconds": -math.inf},
    {"max_seconds": "1"},
    {"max_seconds": True},
    {"max_seconds": [1.0]},
    {"max_evaluations": "10"},
    {"max_evaluations": -math.inf},
    {"max_evaluations": [10]},
    {"max_evaluations": 10.5},
    {"max_iterations": math.nan},
    {"max_iterations": False},
    {"max_iterations": "3"},
], ids=repr)
def test_bad_budget_is_one_line(kwargs):
    (name, value), = kwargs.items()
    with pytest.raises(ConfigError) as info:
        Budget(**kwargs)
    one_line(info, f"{name}={value!r}")


def test_good_budgets_are_normalised():
    b = Budget(max_evaluations=np.int64(5), max_iterations=4.0, max_seconds=np.float64(0.5))
    assert (b.max_evaluations, b.max_iterations, b.max_seconds) == (5, 4, 0.5)
    assert type(b.max_evaluations) is int and type(b.max_iterations) is int
    assert Budget(max_seconds=2).max_seconds == 2


@pytest.mark.parametrize("kwargs, needle", [
    ({"budget": 100}, "budget=100"),
    ({"budget": {"max_evaluations": 5}}, "budget="),
    ({"rng": -1}, "rng=-1"),
    ({"rng": "x"}, "rng='x'"),
    ({"rng": 1.5}, "rng=1.5"),
    ({"callback": 5}, "callback=5"),
], ids=["budget_int", "budget_dict", "rng_negative", "rng_string", "rng_float", "callback"])
def test_bad_minimize_arguments_are_one_line(kwargs, needle):
    p = faulty(SphereLike())
    args = {"budget": Budget(max_evaluations=10), "rng": 0, **kwargs}
    with pytest.raises(ConfigError) as info:
        metaopt.make("de").minimize(p, **args)
    one_line(info, needle)
    assert p.log == []


@pytest.mark.parametrize("rng", [np.random.SeedSequence(3), np.int64(3), None])
def test_seed_forms_are_accepted(rng):
    res = metaopt.make("de").minimize(SphereLike(), Budget(max_evaluations=10), rng)
    assert res.evaluations == 10


# --- faults: check_number's messages ------------------------------------------------------------------------


@pytest.mark.parametrize("value, kwargs, message", [
    (math.inf, {"low": 0}, "x=inf: must be a finite number >= 0"),
    (math.nan, {"low": 0, "high": 1}, "x=nan: must be a finite number in [0, 1]"),
    (0, {"low": 0, "low_open": True}, "x=0: must be a finite number > 0"),
    (2, {"high": 1, "high_open": True}, "x=2: must be a finite number < 1"),
    (1.5, {"low": 1, "integer": True}, "x=1.5: must be an integer >= 1"),
    (None, {"low": 0}, "x=None: must be a finite number >= 0"),
    ("1", {"optional": True}, "x='1': must be a finite number or null"),
    (3, {"low": 0, "high": 2, "interval": "[0, n]"}, "x=3: must be a finite number in [0, n]"),
])
def test_check_number_messages(value, kwargs, message):
    with pytest.raises(ConfigError) as info:
        check_number("x", value, **kwargs)
    assert str(info.value) == message


def test_check_number_accepts():
    check_number("x", None, 0, optional=True)
    check_number("x", 0, 0, 1)
    check_number("x", np.float32(0.5), 0, 1, low_open=True, high_open=True)
    check_number("x", np.int64(3), 3, integer=True)
