"""One NaN policy for every registered optimizer (issue 18 item 8, beside test_contract.py): an
evaluation whose objective is NaN, or whose violation is NaN or +inf, is a failed evaluation, counted in
the budget and ranked after every candidate with finite values, under both constraint rules; the run goes
on (metaopt.core.Problem). Each optimizer runs on the first problem it accepts, as in the contract."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from toy_problems import RecordingProxy, Trap, split

import metaopt
from metaopt import Budget, ConfigError, Ranking

NAMES = metaopt.available()


class FailingRows:
    """Wraps a problem's ``evaluate``: a point fails by a hash of its coordinates (so the same point
    always fails alike), in turn with a NaN objective, a NaN violation and a +inf violation; with
    ``every=True`` every point fails with a NaN violation."""

    def __init__(self, evaluate, every: bool = False):
        self.inner, self.every = evaluate, every

    def __call__(self, X):
        f, v = (a.copy() for a in split(self.inner(X), len(X)))
        if self.every:
            v[:] = np.nan
            return SimpleNamespace(objective=f, violation=v)
        kind = (np.floor(np.abs(X).sum(axis=1) * 1e3) % 4).astype(int)
        f[kind == 1] = np.nan
        v[kind == 2] = np.nan
        v[kind == 3] = np.inf
        return SimpleNamespace(objective=f, violation=v)


def failing(name: str, every: bool = False):
    """``(problem to pass, proxy)``: Trap, or the UAV plan at t = 0 for an optimizer that refuses it, its
    evaluations failing as :class:`FailingRows` says; the proxy records what the problem returned (NaN
    included), wrapping the problem itself where the optimizer accepts only its own kind."""
    p = Trap()
    try:
        metaopt.make(name).check_problem(p)
    except ConfigError:
        from metaopt.problems.uav import paper_t0

        p = paper_t0()
    p.evaluate = FailingRows(p.evaluate, every)
    return RecordingProxy(p).for_optimizer(name)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("rule", ["feasibility", "death"])
def test_failed_evaluations_rank_worst_and_the_run_goes_on(name, rule):
    subject, proxy = failing(name)
    res = metaopt.make(name, constraint_rule=rule).minimize(subject, Budget(max_evaluations=300), 0)
    assert res.evaluations == proxy.rows  # failed points are counted, and nothing stopped the run
    if res.stop_reason != "completed":
        assert res.stop_reason == "max_evaluations" and res.evaluations == 300
    f = np.concatenate([f for f, _ in proxy.values])
    v = np.concatenate([v for _, v in proxy.values])
    X = np.vstack(proxy.batches)
    healthy = np.isfinite(f) & np.isfinite(v)
    assert healthy.any() and (~healthy).any()  # the wrapper made both kinds
    best = Ranking(rule).best(f[healthy], v[healthy])
    assert (res.objective, res.violation) == (f[healthy][best], v[healthy][best])
    hit = np.flatnonzero(np.all(X == res.x, axis=1))
    assert hit.size and healthy[hit].all()  # the result is a point that was evaluated without failing
    assert np.isfinite(res.history.best_objective[-1]) and np.isfinite(res.history.best_violation[-1])


@pytest.mark.parametrize("name", NAMES)
def test_a_run_whose_every_evaluation_fails_spends_its_budget(name):
    subject, proxy = failing(name, every=True)
    res = metaopt.make(name).minimize(subject, Budget(max_evaluations=150), 0)
    assert res.evaluations == proxy.rows
    assert res.evaluations == 150 or res.stop_reason == "completed"
    assert np.isnan(res.objective) and res.violation == np.inf and not res.feasible
    assert any(np.array_equal(res.x, x) for x in np.vstack(proxy.batches))
