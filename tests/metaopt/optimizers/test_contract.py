"""The contract every registered optimizer keeps, tested over ``metaopt.available()`` (a new optimizer is
covered by registering it): exact evaluation and iteration budgets, a best-so-far history that ends
where the run ended, the best point ever evaluated as the result, the 'death' rule, bounds, seeds, and
a YAML config that lists every parameter with its dataclass default; then fault injection over every
registered optimizer (non-finite objectives, bad violations and shapes, bad boxes, NaN budgets) and into
their parameters (generic nonsense, impossible values per optimizer, docs/inputs.md's tables).

Each optimizer is run on the first problem it accepts (``check_problem``) of each entry of
:data:`PROBLEMS`: a constrained toy problem, and the UAV plan at t = 0 in the controls encoding under the
risk threat model; else the UAV plan at t = 0 of the paper (the convex reference solves only those)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import time
from types import SimpleNamespace

import numpy as np
import pytest
from fault_injection import (
    BAD_BOXES,
    BAD_NUMBERS,
    PROPERTY,
    SHAPES,
    SphereLike,
    base_problem,
    faulty,
    one_line,
    reference_best,
    same,
)
from hypothesis import given
from hypothesis import strategies as st
from repo_paths import ROOT
from toy_problems import Downhill, RecordingProxy, Trap, split

import metaopt
from metaopt import Budget, ConfigError, ProblemError, Ranking
from metaopt.constraints import RULES

NAMES = metaopt.available()


def _paper_t0():
    from metaopt.problems.uav import paper_t0

    return paper_t0()


@functools.cache
def controls_risk():
    """The paper's plan at t = 0 in the controls encoding under the risk threat model."""
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem

    m = UavOnlinePathProblem(Scenario.paper(), threat_model="risk", encoding="controls")
    return m.instance(*m.initial_state())


PROBLEMS = [Trap, controls_risk]  # what the contract runs on (see the module docstring)


def problem_for(name: str, preferred=Trap):
    """``preferred()`` if the optimizer accepts it, else the UAV plan at t = 0."""
    opt = metaopt.make(name)
    p = preferred()
    try:
        opt.check_problem(p)
        return p
    except ConfigError:
        return _paper_t0()


def recorded(name: str, preferred=Trap, **kw):
    """``(problem to pass, proxy)``: the proxy itself, or for an optimizer that accepts only its own kind
    of problem, the problem with its evaluations recorded by the proxy."""
    return RecordingProxy(problem_for(name, preferred), **kw).for_optimizer(name)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("budget", [1, 13, 99, 100, 101, 1237])  # 100: the largest default population
@pytest.mark.parametrize("preferred", PROBLEMS)
def test_max_evaluations_never_exceeded_and_exact_when_it_stops_the_run(name, budget, preferred):
    subject, proxy = recorded(name, preferred)
    res = metaopt.make(name).minimize(subject, Budget(max_evaluations=budget), 0)
    assert proxy.rows == res.evaluations <= budget
    if res.stop_reason != "completed":  # an algorithm may end on its own before the budget
        assert res.stop_reason == "max_evaluations" and res.evaluations == budget
    # the result is the best point ever evaluated, under the run's ranking
    bx, bf, bv = proxy.best
    assert np.array_equal(res.x, bx) and res.objective == bf and res.violation == bv
    assert res.feasible == (bv == 0.0)
    assert res.history.evaluations[-1] == res.evaluations
    assert (res.history.best_objective[-1], res.history.best_violation[-1]) == (res.objective, res.violation)


@pytest.mark.parametrize("name", NAMES)
def test_max_iterations_exact(name):
    subject, proxy = recorded(name)
    seen = []
    res = metaopt.make(name).minimize(subject, Budget(max_iterations=3), 0,
                                      callback=lambda p: seen.append(p.iteration))
    assert res.iterations <= 3
    if res.stop_reason != "completed":
        assert res.stop_reason == "max_iterations" and res.iterations == 3
    assert seen == list(range(1, res.iterations + 1))
    # one entry per iteration, after an entry 0 for the initialisation where the optimizer has one
    it = res.history.iteration.tolist()
    assert it == list(range(it[0], res.iterations + 1)) and it[0] in (0, 1)
    assert res.evaluations == proxy.rows == res.history.evaluations[-1]


@pytest.mark.parametrize("name", NAMES)
def test_algorithm_end_is_completed(name):
    """Without a budget, an optimizer with its own iteration limit ends there, as ``completed``."""
    if "max_iterations" not in metaopt.make(name).params():
        pytest.skip(f"{name} has no max_iterations parameter")
    subject, proxy = recorded(name)
    res = metaopt.make(name, max_iterations=4).minimize(subject, None, 0)
    assert res.stop_reason == "completed" and res.iterations <= 4
    assert res.evaluations == proxy.rows and np.array_equal(res.x, proxy.best[0])


@pytest.mark.parametrize("name", NAMES)
def test_max_seconds_returns_the_best_so_far(name):
    subject, proxy = recorded(name, delay_s=0.002)
    t0 = time.perf_counter()
    res = metaopt.make(name).minimize(subject, Budget(max_seconds=0.25), 0)
    assert time.perf_counter() - t0 < 5.0
    if res.stop_reason != "completed":
        assert res.stop_reason == "max_seconds" and res.wall_time_s >= 0.25
    assert res.evaluations == proxy.rows
    bx, bf, bv = proxy.best
    assert np.array_equal(res.x, bx) and res.objective == bf and res.violation == bv


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("preferred", PROBLEMS)
def test_history_is_monotone_under_the_ranking(name, preferred):
    res = metaopt.make(name).minimize(problem_for(name, preferred), Budget(max_evaluations=600), 1)
    h, rank = res.history, Ranking()
    assert np.all(np.diff(h.evaluations) > 0)
    for k in range(1, len(h.evaluations)):
        assert not rank.better(h.best_objective[k - 1], h.best_violation[k - 1],
                               h.best_objective[k], h.best_violation[k])


class NeverFeasible:
    """Every point violates a constraint: under 'death' every candidate is worth +inf."""

    dim = 2
    lower = np.array([0.0, 0.0])
    upper = np.array([1.0, 2.0])

    def evaluate(self, X):
        return SimpleNamespace(objective=X.sum(axis=1), violation=1.0 + X[:, 0])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("problem", [Trap, NeverFeasible])
def test_death_rule_returns_the_best_evaluated_point(name, problem):
    """Under 'death' every infeasible point is worth +inf; the result is still a point the optimizer
    evaluated (with its real objective and violation, not the never-evaluated centre of the box), and
    the best feasible one when it evaluated any."""
    subject, proxy = recorded(name, problem, rule="death")
    res = metaopt.make(name, constraint_rule="death").minimize(subject, Budget(max_evaluations=500), 0)
    evaluated = np.vstack(proxy.batches)
    hit = np.flatnonzero(np.all(evaluated == res.x, axis=1))
    assert hit.size, "the result was never evaluated"
    f_all = np.concatenate([f for f, _ in proxy.values])
    v_all = np.concatenate([v for _, v in proxy.values])
    assert (res.objective, res.violation) == (f_all[hit[0]], v_all[hit[0]])
    feasible = [f[v == 0] for f, v in proxy.values]
    best_feasible = min((float(f.min()) for f in feasible if f.size), default=None)
    if best_feasible is not None:
        assert res.feasible and res.objective == best_feasible


@pytest.mark.parametrize("name", NAMES)
def test_bounds_never_left(name):
    """Downhill's optimum is the lower corner, so every search presses against the bounds (the proxy
    fails on a point outside the box)."""
    subject, proxy = recorded(name, Downhill)
    res = metaopt.make(name).minimize(subject, Budget(max_evaluations=800), 3)
    assert proxy.rows == res.evaluations and proxy.out_of_box == 0


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("preferred", PROBLEMS)
def test_same_seed_same_result_and_no_global_randomness(name, preferred):
    np.random.seed(123)  # noqa: NPY002
    state = np.random.get_state()  # noqa: NPY002
    p = problem_for(name, preferred)
    runs = [metaopt.make(name).minimize(p, Budget(max_evaluations=400), s)
            for s in (7, 7, np.random.default_rng(7))]
    a = runs[0]
    for b in runs[1:]:
        assert np.array_equal(a.x, b.x) and a.objective == b.objective and a.evaluations == b.evaluations
        for field in a.history._fields:
            assert np.array_equal(getattr(a.history, field), getattr(b.history, field))
    after = np.random.get_state()  # noqa: NPY002
    assert state[0] == after[0] and np.array_equal(state[1], after[1]) and state[2:] == after[2:]


@pytest.mark.parametrize("name", NAMES)
def test_the_config_of_every_optimizer_is_its_dataclass_defaults(name):
    """``+optimizer=NAME`` composes to every parameter with its dataclass default (one home for each
    default: the dataclass; no YAML file repeats them) and builds the optimizer it describes."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    from metaopt.app.schema import register_configs

    register_configs()
    with initialize_config_module(config_module="metaopt.conf", version_base="1.3"):
        cfg = OmegaConf.to_container(compose(config_name="config", overrides=[f"+optimizer={name}"]).optimizer)
    cls = metaopt.optimizer_class(name)
    fields = {f.name: f.default for f in dataclasses.fields(cls) if f.init and f.name != "constraint_rule"}
    assert cfg.pop("name") == name
    assert cfg == fields
    assert metaopt.make(name, **cfg).params() == metaopt.make(name).params()


# --- faults: bad outputs, boxes and budgets, for every registered optimizer ---------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_a_problem_reusing_its_output_buffers_gives_the_same_run(name):
    """The evaluator hands optimizers copies: in-place updates of their populations cannot reach the
    problem's buffers, nor the problem's next call overwrite what an optimizer holds."""

    class Reusing(type(base_problem(name))):
        def evaluate(self, X):
            f, v = split(super().evaluate(X), len(X))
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
    if any(np.isfinite(split(out, len(X))[0]).any() for X, out in p.log):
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


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("max_evaluations", [1, 7, 123])
def test_budget_exact_when_every_objective_is_nan(name, max_evaluations):
    p = faulty(base_problem(name), lambda call, f, v: SimpleNamespace(objective=f * np.nan, violation=v))
    res = metaopt.make(name).minimize(p, Budget(max_evaluations=max_evaluations), 0)
    rows = sum(len(X) for X, _ in p.log)
    assert res.evaluations == rows
    assert rows == max_evaluations or res.stop_reason == "completed"
    assert any(np.array_equal(res.x, x) for X, _ in p.log for x in X)


# --- faults: optimizer parameters (generic over every registered optimizer, then per optimizer) -------------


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
    text = (ROOT / "docs" / "inputs.md").read_text(encoding="utf-8")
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
