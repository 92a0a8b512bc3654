"""Fault injection at the core's boundaries (issue 13): bad numbers in, one-line errors or a documented
result out, for every registered optimizer.

Grouped by boundary:

1. the ranking and the evaluator: non-finite objectives and NaN or +inf violations rank worst (one NaN
   policy: a failed evaluation); negative violations, wrong output shapes and types, bad dimensions and boxes are refused with a ``ProblemError`` naming
   the problem; properties (hypothesis) over every optimizer of ``metaopt.available()``;
2. budgets and the arguments of ``minimize``;
3. optimizer parameters (generic over every registered optimizer, then per optimizer);
4. the benchmark functions and the problem registry.

Self-contained: the problems used here are defined here.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from metaopt.problems.functions import FUNCTIONS, BenchmarkFunction
from metaopt.problems.uav import paper_t0

import metaopt
from metaopt import Budget, ConfigError, Evaluator, ProblemError, Ranking, make_problem, registry
from metaopt.constraints import RULES
from metaopt.core import check_number

NAMES = metaopt.available()  # collected once: optimizers added on other branches are covered too
PROPERTY = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
BAD_NUMBERS = [math.nan, math.inf, -math.inf]


# --- problems --------------------------------------------------------------------------------------------


class SphereLike:
    """|x - c|^2 on [-2, 2]^dim, optionally with the constraint sum(x) <= 1 (violation returned)."""

    def __init__(self, dim: int = 3, constrained: bool = True) -> None:
        self.dim = dim
        self.lower = np.full(dim, -2.0)
        self.upper = np.full(dim, 2.0)
        self.constrained = constrained

    def evaluate(self, X):
        X = np.asarray(X, dtype=float)
        f = ((X - 0.7) ** 2).sum(axis=1)
        if not self.constrained:
            return f
        return SimpleNamespace(objective=f, violation=np.maximum(0.0, X.sum(axis=1) - 1.0))


def _split(out, n):
    if hasattr(out, "objective"):
        v = getattr(out, "violation", None)
        return np.array(out.objective, dtype=float), (np.zeros(n) if v is None else np.array(v, dtype=float))
    return np.array(out, dtype=float), np.zeros(n)


def faulty(base, corrupt=None, **overrides):
    """A copy of ``base`` whose class is a subclass of ``base``'s (so ``check_problem`` accepts it):
    ``evaluate`` returns ``corrupt(call, f, v)`` of the base's outputs (call counted from 0), and every
    batch with what was returned is logged in ``.log``; ``overrides`` replace ``dim``, ``lower`` or
    ``upper`` (as properties, which win over the instance's own attributes)."""
    cls = type(base)

    def evaluate(self, X):
        f, v = _split(cls.evaluate(self, X), len(X))
        out = SimpleNamespace(objective=f, violation=v) if corrupt is None else corrupt(len(self.log), f, v)
        self.log.append((np.array(X, dtype=float), copy.deepcopy(out)))
        return out

    attrs = {"evaluate": evaluate, **{k: property(lambda self, v=v: v) for k, v in overrides.items()}}
    sub = type(f"Faulty{cls.__name__}", (cls,), attrs)
    p = copy.copy(base)
    p.__class__ = sub
    p.log = []
    return p


@functools.lru_cache(maxsize=1)
def _uav_plan():
    return paper_t0()


def base_problem(name: str):
    """A problem optimizer ``name`` accepts: the box problem above, or else the UAV plan at t = 0 (for
    optimizers that solve only those, as ``convex``)."""
    opt = metaopt.make(name)
    for candidate in (SphereLike(), _uav_plan()):
        try:
            opt.check_problem(candidate)
            return candidate
        except ConfigError:
            continue
    pytest.skip(f"{name} accepts neither a box problem nor a UAV plan")


def reference_key(f: float, v: float, rule: str) -> tuple:
    """The documented ranking, written out again independently of metaopt.Ranking: smaller is better;
    a non-finite objective comes after every finite one, whatever the violations."""
    if rule == "feasibility":
        return (0, v, f) if math.isfinite(f) else (1, v, 0.0)
    if not math.isfinite(f):
        return (2, 0.0)
    return (0, f) if v == 0.0 else (1, 0.0)


def reference_best(log, rule: str):
    """``(x, f, v)`` of the best row ever evaluated (the first among equals), from a ``faulty`` log."""
    best, best_key = None, None
    for X, out in log:
        f, v = _split(out, len(X))
        for i in range(len(X)):
            key = reference_key(float(f[i]), float(v[i]), rule)
            if best is None or key < best_key:
                best, best_key = (X[i], float(f[i]), float(v[i])), key
    return best


def same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def one_line(exc_info, *needles: str) -> str:
    msg = str(exc_info.value)
    assert "\n" not in msg, msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    return msg


# === 1. the ranking and the evaluator ======================================================================

# --- the Ranking on its own ---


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


# --- the evaluator: outputs of evaluate ---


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


SHAPES = {
    "column": lambda a: a[:, None],
    "short": lambda a: a[:-1],
    "long": lambda a: np.append(a, 1.0),
    "scalar": lambda a: a[0],
    "pair": lambda a: np.vstack([a, a]),
    "empty": lambda a: a[:0],
}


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


@pytest.mark.parametrize("name", NAMES)
def test_a_problem_reusing_its_output_buffers_gives_the_same_run(name):
    """The evaluator hands optimizers copies: in-place updates of their populations cannot reach the
    problem's buffers, nor the problem's next call overwrite what an optimizer holds."""

    class Reusing(type(base_problem(name))):
        def evaluate(self, X):
            f, v = _split(super().evaluate(X), len(X))
            n = len(X)
            if not hasattr(self, "buf") or len(self.buf[0]) < n:
                self.buf = (np.empty(n), np.empty(n))
            bf, bv = self.buf[0][:n], self.buf[1][:n]
            bf[:], bv[:] = f, v
            return SimpleNamespace(objective=bf, violation=bv)

    base = base_problem(name)
    reusing = copy.copy(base)
    reusing.__class__ = Reusing
    a = metaopt.make(name).minimize(base, Budget(max_evaluations=500), 0)
    b = metaopt.make(name).minimize(reusing, Budget(max_evaluations=500), 0)
    assert np.array_equal(a.x, b.x) and a.objective == b.objective and a.evaluations == b.evaluations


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


# --- the evaluator: dimension and box ---


BAD_BOXES = {
    "dim_0": dict(dim=0),
    "dim_negative": dict(dim=-2),
    "dim_fraction": dict(dim=2.5),
    "dim_nan": dict(dim=math.nan),
    "dim_inf": dict(dim=math.inf),
    "dim_string": dict(dim="3"),
    "dim_none": dict(dim=None),
    "dim_bool": dict(dim=True),
    "lower_above_upper": dict(lower=np.array([0.0, 1.0, 0.0]), upper=np.array([1.0, 0.0, 1.0])),
    "lower_nan": dict(lower=np.array([0.0, np.nan, 0.0])),
    "upper_inf": dict(upper=np.inf),
    "lower_minus_inf": dict(lower=-np.inf),
    "lower_wrong_length": dict(lower=np.zeros(2)),
    "upper_2d": dict(upper=np.ones((3, 3))),
    "lower_strings": dict(lower=["a", "b", "c"]),
    "upper_none": dict(upper=None),
}
NEEDLES = {"dim": ".dim=", "lower": "lower", "upper": "upper"}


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


@pytest.mark.parametrize("case", ["dim_0", "dim_fraction", "dim_nan", "lower_above_upper", "upper_inf"])
@pytest.mark.parametrize("name", NAMES)
def test_every_optimizer_refuses_a_bad_dimension_or_box_before_evaluating(name, case):
    """The same one-line error for every optimizer, from the problem class it accepts, nothing evaluated."""
    base = base_problem(name)
    attrs = dict(BAD_BOXES[case])
    p = faulty(base, **attrs)
    with pytest.raises(ProblemError) as info:
        metaopt.make(name).minimize(p, Budget(max_evaluations=50), 0)
    one_line(info, f"Faulty{type(base).__name__}")
    assert p.log == []
    with pytest.raises(ProblemError):
        metaopt.make(name).check_problem(p)  # what the app calls before a run


# --- properties over every registered optimizer ---


@pytest.mark.parametrize("name", NAMES)
@PROPERTY
@given(rule=st.sampled_from(RULES), bad=st.sampled_from([*BAD_NUMBERS, "mixed"]), fraction=st.floats(0, 1),
       pattern=st.integers(0, 2**32 - 1), max_evaluations=st.integers(1, 400))
def test_non_finite_objectives_never_win_and_budgets_stay_exact(name, rule, bad, fraction, pattern,
                                                                max_evaluations):
    def corrupt(call, f, v):
        rng = np.random.default_rng([pattern, call])
        hit = rng.random(len(f)) < fraction
        f[hit] = rng.choice(BAD_NUMBERS, hit.sum()) if bad == "mixed" else bad
        return SimpleNamespace(objective=f, violation=v)

    p = faulty(base_problem(name), corrupt)
    res = metaopt.make(name, constraint_rule=rule).minimize(p, Budget(max_evaluations=max_evaluations), 0)
    rows = sum(len(X) for X, _ in p.log)
    assert res.evaluations == rows <= max_evaluations
    assert rows == max_evaluations or res.stop_reason == "completed"
    bx, bf, bv = reference_best(p.log, rule)
    assert np.array_equal(res.x, bx) and same(res.objective, bf) and res.violation == bv
    if any(np.isfinite(_split(out, len(X))[0]).any() for X, out in p.log):
        assert math.isfinite(res.objective)
    assert same(float(res.history.best_objective[-1]), res.objective)


@pytest.mark.parametrize("name", NAMES)
@PROPERTY
@given(value=st.one_of(st.just(-math.inf), st.floats(-1e9, -1e-12)),
       at_call=st.integers(0, 3), row=st.integers(0, 10_000))
def test_bad_violations_are_refused_by_every_optimizer(name, value, at_call, row):
    def corrupt(call, f, v):
        if call >= at_call:
            v[row % len(v)] = value
        return SimpleNamespace(objective=f, violation=v)

    p = faulty(base_problem(name), corrupt)
    try:
        metaopt.make(name).minimize(p, Budget(max_evaluations=300), 0)
    except ProblemError as e:
        n = len(p.log[-1][0])
        assert len(p.log) == at_call + 1  # refused at the first bad batch, nothing evaluated after it
        msg = str(e)
        assert "\n" not in msg and msg.startswith(f"Faulty{type(p).__mro__[1].__name__}.evaluate returned ")
        assert f"violation={value!r} at row {row % n} of a batch of {n}" in msg
    else:
        assert len(p.log) <= at_call  # the run ended before the fault


@pytest.mark.parametrize("name", NAMES)
@PROPERTY
@given(what=st.sampled_from(["objective", "violation"]), shape=st.sampled_from(sorted(SHAPES)),
       at_call=st.integers(0, 3))
def test_wrong_shapes_are_refused_by_every_optimizer(name, what, shape, at_call):
    def corrupt(call, f, v):
        out = {"objective": f, "violation": v}
        if call >= at_call:
            out[what] = SHAPES[shape](out[what])
        return SimpleNamespace(**out)

    p = faulty(base_problem(name), corrupt)
    try:
        metaopt.make(name).minimize(p, Budget(max_evaluations=300), 0)
    except ProblemError as e:
        n = len(p.log[-1][0])
        assert len(p.log) == at_call + 1
        assert f"returned {what} of shape" in str(e) and f"expected shape (N,) = ({n},)" in str(e)
    else:
        assert len(p.log) <= at_call


# === 2. budgets and the arguments of minimize ===============================================================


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


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("max_evaluations", [1, 7, 123])
def test_budget_exact_when_every_objective_is_nan(name, max_evaluations):
    p = faulty(base_problem(name), lambda call, f, v: SimpleNamespace(objective=f * np.nan, violation=v))
    res = metaopt.make(name).minimize(p, Budget(max_evaluations=max_evaluations), 0)
    rows = sum(len(X) for X, _ in p.log)
    assert res.evaluations == rows
    assert rows == max_evaluations or res.stop_reason == "completed"
    assert any(np.array_equal(res.x, x) for X, _ in p.log for x in X)


# === 3. optimizer parameters ================================================================================


def _fields(name):
    return [f for f in dataclasses.fields(metaopt.optimizer_class(name)) if f.init]


def _generic_bad_values():
    """(optimizer, parameter, bad value) for every parameter of every registered optimizer: NaN, a
    string and a bool for a number, a string and a number for a bool, a number for a string."""
    cases = []
    for name in NAMES:
        for f in _fields(name):
            kind = str(f.type)
            if "bool" in kind:
                values = ["yes", 2]
            elif "int" in kind or "float" in kind:
                values = [math.nan, "abc", True]
            elif "str" in kind:
                values = [3]
            else:
                continue
            cases += [pytest.param(name, f.name, value, id=f"{name}-{f.name}-{value!r}") for value in values]
    return cases


@pytest.mark.parametrize("name, param, value", _generic_bad_values())
def test_every_parameter_of_every_optimizer_refuses_nonsense(name, param, value):
    with pytest.raises(ConfigError) as info:
        metaopt.make(name, **{param: value})
    one_line(info, f"{param}={value!r}")


@pytest.mark.parametrize("name, params, needle", [
    ("pso", {"inertia": math.inf}, "inertia=inf: must be a finite number >= 0"),
    ("pso", {"inertia_end": math.inf}, "inertia_end=inf"),
    ("pso", {"cognitive": math.inf}, "cognitive=inf"),
    ("pso", {"social": -math.inf}, "social=-inf"),
    ("pso", {"velocity_clamp": math.inf}, "velocity_clamp=inf: must be a finite number > 0 or null"),
    ("pso", {"swarm_size": 2.0}, "swarm_size=2.0: must be an integer >= 2"),
    ("ga", {"crossover_eta": math.inf}, "crossover_eta=inf"),
    ("ga", {"mutation_eta": math.inf}, "mutation_eta=inf"),
    ("ga", {"mutation_gene_prob": math.inf}, "mutation_gene_prob=inf: must be a finite number in [0, 1] or null"),
    ("ga", {"tournament_size": 101}, "tournament_size=101: must be an integer in [1, population_size]"),
    ("ga", {"elites": -1}, "elites=-1"),
    ("de", {"mutation": math.inf}, "mutation=inf: must be a finite number in (0, 2]"),
    ("de", {"mutation_max": math.nan}, "mutation_max=nan: must be a finite number in [mutation, 2]"),
    ("de", {"recombination": -math.inf}, "recombination=-inf"),
    ("wpa", {"scout_factor": math.inf}, "scout_factor=inf: must be a finite number > 0"),
    ("wpa", {"distance_factor": math.inf}, "distance_factor=inf"),
    ("wpa", {"step_factor": math.inf}, "step_factor=inf"),
    ("iwpa", {"renewal_factor": math.inf}, "renewal_factor=inf"),
    ("iwpa", {"step_phase": "yes"}, "step_phase='yes': must be true or false"),
    ("wpa", {"direction_phase": 1}, "direction_phase=1"),
    ("wpa", {"max_wander": -1}, "max_wander=-1: must be an integer >= 0"),
    ("convex", {"clearance_margin_m": math.inf}, "clearance_margin_m=inf: must be a finite number > 0"),
    ("convex", {"clearance_margin_m": "1"}, "clearance_margin_m='1'"),
    ("convex", {"bound_safety": 1.0}, "bound_safety=1.0: must be a finite number in [0, 1)"),
    ("convex", {"check_points": 4.0}, "check_points=4.0: must be an integer"),
    ("wpa", {"constraint_rule": "Death"}, "constraint_rule='Death'"),
])
def test_impossible_parameter_values(name, params, needle):
    if name not in NAMES:
        pytest.skip(f"{name} is not registered")
    with pytest.raises(ConfigError) as info:
        metaopt.make(name, **params)
    one_line(info, needle)


@pytest.mark.parametrize("name, params", [
    ("pso", {"inertia": 1, "velocity_clamp": None, "cognitive": np.float64(1.0)}),
    ("ga", {"mutation_gene_prob": None, "crossover_eta": 0}),
    ("de", {"mutation": 2, "mutation_max": 2.0, "vectorized": np.bool_(False)}),
    ("wpa", {"pack_size": np.int64(3), "step_phase": np.bool_(True)}),
])
def test_boundary_parameter_values_are_accepted(name, params):
    opt = metaopt.make(name, **params)
    res = opt.minimize(SphereLike(), Budget(max_evaluations=30), 0)
    assert res.evaluations == 30


def _documented_parameters():
    """``{optimizer: {parameter, ...}}`` from the tables of docs/inputs.md's optimizer sections."""
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "inputs.md").read_text(encoding="utf-8")
    body = text.split("## Optimizer parameters", 1)[1].split("\n## ", 1)[0]
    documented = {}
    for section in body.split("\n### ")[1:]:
        heading, *lines = section.splitlines()
        names = [part.strip("` ") for part in heading.replace(" and ", ",").split(",")]
        params = {ln.split("|")[1].strip(" `") for ln in lines if ln.startswith("| `")}
        documented.update({n: params for n in names})
    return documented


@pytest.mark.parametrize("name", NAMES)
def test_inputs_page_documents_every_parameter(name):
    """docs/inputs.md has one table row per parameter of every built-in optimizer (an optimizer added
    elsewhere without a section there is reported as skipped, so the gap is visible)."""
    documented = _documented_parameters()
    if name not in documented:
        pytest.skip(f"docs/inputs.md has no section for {name!r} yet")
    assert documented[name] == {f.name for f in _fields(name)} - {"constraint_rule"}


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


# === 4. benchmark functions and the catalog =================================================================


@pytest.mark.parametrize("kwargs, needle", [
    ({"dim": math.nan}, "dim=nan"),
    ({"dim": math.inf}, "dim=inf"),
    ({"dim": "3"}, "dim='3'"),
    ({"dim": None}, "dim=None"),
    ({"dim": True}, "dim=True"),
    ({"dim": -1}, "dim=-1"),
    ({"dim": [3]}, "dim=[3]"),
    ({"instance_seed": math.nan}, "instance_seed=nan"),
    ({"instance_seed": 1.5}, "instance_seed=1.5"),
    ({"instance_seed": "0"}, "instance_seed='0'"),
    ({"instance_seed": True}, "instance_seed=True"),
    ({"shifted": "no"}, "shifted='no'"),
    ({"shifted": 1}, "shifted=1"),
    ({"shifted": None}, "shifted=None"),
    ({"rotated": "yes"}, "rotated='yes'"),
], ids=repr)
@pytest.mark.parametrize("name", ["sphere", "schwefel"])
def test_bad_benchmark_function_arguments(name, kwargs, needle):
    with pytest.raises(ValueError) as info:
        BenchmarkFunction(name, **{"dim": 3, **kwargs})
    one_line(info, needle)


@pytest.mark.parametrize("name", [3, None, ["sphere"], "Sphere", ""], ids=repr)
def test_bad_benchmark_function_name(name):
    with pytest.raises(ValueError) as info:
        BenchmarkFunction(name)
    one_line(info, f"name={name!r}", "sphere")


def test_benchmark_function_accepts_numpy_and_integral_values():
    f = BenchmarkFunction("rosenbrock", np.int64(4), shifted=np.bool_(True), instance_seed=2.0)
    assert f.dim == 4 and type(f.dim) is int and f.shifted is True and f.instance_seed == 2
    assert BenchmarkFunction("sphere", 3.0).dim == 3


@pytest.mark.parametrize("X", [np.zeros((2, 4)), np.zeros((2, 2)), np.zeros((2, 3, 1)), np.zeros(4)],
                         ids=["wide", "narrow", "3d", "flat_wrong_length"])
def test_benchmark_function_refuses_wrong_batches(X):
    with pytest.raises(ValueError) as info:
        BenchmarkFunction("ackley", 3).evaluate(X)
    one_line(info, "shape (N, 3)")


def test_benchmark_function_nan_point_gives_nan_in_its_row_only():
    f = BenchmarkFunction("griewank", 3, rotated=True)
    out = f.evaluate(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.0, 2.0, 3.0]]))
    assert math.isfinite(out[0]) and math.isnan(out[1]) and math.isfinite(out[2])


@pytest.mark.parametrize("name, params, needle", [
    ("sphere", {"dimm": 3}, "dimm: not a parameter of problem 'sphere'; allowed: dim, shifted, rotated"),
    ("paper_t0", {"n_point": 9}, "n_point: not a parameter of problem 'paper_t0'; allowed: n_points"),
    ("paper_t0", {"threats": []}, "threats: not a parameter"),
    ("nope", {}, "problem='nope': allowed:"),
    (["sphere"], {}, "problem=['sphere']"),
])
def test_catalog_refuses_unknown_problems_and_parameters(name, params, needle):
    with pytest.raises(ValueError) as info:
        make_problem(name, **params)
    one_line(info, needle)


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_catalog_functions_refuse_dim_zero(name):
    with pytest.raises(ValueError) as info:
        make_problem(name, dim=0)
    one_line(info, "dim=0")


def test_catalog_parameters_match_what_the_problems_take():
    assert registry.problem_parameters("sphere") == ("dim", "shifted", "rotated", "instance_seed")
    p = make_problem("paper_t0", **{"n_points": 5})
    assert p.dim == 5 and "kernel" in registry.problem_parameters("paper_t0")
