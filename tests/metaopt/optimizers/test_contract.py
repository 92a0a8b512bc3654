"""The contract every registered optimizer keeps, tested over ``metaopt.available()`` (a new optimizer is
covered by registering it): exact evaluation and iteration budgets, a best-so-far history that ends
where the run ended, the best point ever evaluated as the result, the 'death' rule, bounds, seeds, and
a YAML config that lists every parameter with its dataclass default.

Each optimizer is run on the first problem it accepts (``check_problem``) of each entry of
:data:`PROBLEMS`: a constrained toy problem, and the UAV plan at t = 0 in the controls encoding under the
risk threat model; else the UAV plan at t = 0 of the paper (the convex reference solves only those)."""

from __future__ import annotations

import dataclasses
import functools
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import Downhill, RecordingProxy, Trap

import metaopt
from metaopt import Budget, ConfigError, Ranking

ROOT = Path(__file__).resolve().parents[1]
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
    proxy = RecordingProxy(problem_for(name, preferred), **kw)
    try:
        metaopt.make(name).check_problem(proxy)
        return proxy, proxy
    except ConfigError:
        return proxy.instrument(), proxy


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
