"""The lattice reference (metaopt/optimizers/lattice.py): exact on a lattice optimum, the lattice's size
from the budget, every lattice point once, the cap, its own end, and on the t = 0 plan of problem=paper at
least as good as the full-turn lattice {-30, 0, 30}^9 found by brute force here."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pytest
from toy_problems import RecordingProxy, Sphere

import metaopt
from metaopt import Budget, ConfigError, Ranking


class SeparableOnLattice:
    """sum_i w_i |x_i - c_i| + a constraint x_0 + x_1 <= 1, on [-2, 2]^4; the optimum c = (-1, 0, 1, 2)
    is feasible and a point of the 5-level lattice (spacing 1), and no other lattice point ties."""

    dim = 4
    lower = np.full(4, -2.0)
    upper = np.full(4, 2.0)
    c = np.array([-1.0, 0.0, 1.0, 2.0])
    w = np.array([1.0, 2.0, 3.0, 4.0])

    def evaluate(self, X):
        X = np.asarray(X, dtype=float)
        return SimpleNamespace(objective=np.abs(X - self.c) @ self.w,
                               violation=np.maximum(0.0, X[:, 0] + X[:, 1] - 1.0))


def test_finds_the_exact_optimum_on_the_lattice():
    res = metaopt.make("lattice", levels=5, refine="none").minimize(SeparableOnLattice(), None, 0)
    assert res.stop_reason == "completed" and res.evaluations == 5**4
    assert np.array_equal(res.x, SeparableOnLattice.c) and res.objective == 0.0 and res.feasible
    # with the refinement after it, the optimum is kept (nothing beats 0)
    res = metaopt.make("lattice", levels=5).minimize(SeparableOnLattice(), Budget(max_evaluations=700), 0)
    assert res.evaluations == 700 and np.array_equal(res.x, SeparableOnLattice.c)


@pytest.mark.parametrize(("dim", "budget", "levels"), [(9, 20_000, 3), (3, 13, 2), (3, 1237, 10), (4, 625, 5),
                                                       (5, 31, 1)])
def test_levels_none_takes_the_largest_lattice_that_fits_and_spends_the_budget(dim, budget, levels):
    proxy = RecordingProxy(Sphere(dim))
    res = metaopt.make("lattice").minimize(proxy, Budget(max_evaluations=budget), 0)
    assert res.extra["lattice_levels"] == levels and res.extra["lattice_points"] == levels**dim
    assert res.evaluations == proxy.rows == budget and res.stop_reason == "max_evaluations"
    if levels == 1:  # 2^5 = 32 > 31: the lattice is the centre of the box
        assert np.array_equal(proxy.batches[0], np.zeros((1, dim)))


@pytest.mark.parametrize("batch_size", [7, 64, 5000])
def test_the_enumeration_covers_every_lattice_point_exactly_once(batch_size):
    p = Sphere(3, lower=[-1.0, 0.0, 2.0], upper=[1.0, 3.0, 2.0])  # the last coordinate is fixed
    proxy = RecordingProxy(p)
    res = metaopt.make("lattice", levels=4, refine="none", batch_size=batch_size).minimize(proxy, None, 0)
    seen = np.vstack(proxy.batches)
    expected = {(a, b, 2.0) for a, b in itertools.product(np.linspace(-1, 1, 4), np.linspace(0, 3, 4))}
    assert len(seen) == res.evaluations == 16 and {tuple(r) for r in seen} == expected
    assert proxy.sizes == [min(batch_size, 16 - k) for k in range(0, 16, batch_size)]
    assert res.iterations == len(proxy.sizes)


def test_an_explicit_lattice_over_the_cap_is_refused_in_one_line():
    opt = metaopt.make("lattice", levels=6)  # 6^9 = 10 077 696 > 10^7
    with pytest.raises(ConfigError) as info:
        opt.minimize(Sphere(9), Budget(max_evaluations=10), 0)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("levels=6:") and "2 to 5" in msg
    metaopt.make("lattice", levels=5).check_problem(Sphere(9))  # 5^9 = 1 953 125 fits
    for bad in ({"levels": 1}, {"levels": 2.5}, {"batch_size": 0}, {"refine": "finer"},
                {"refine_evaluations": -1}):
        with pytest.raises(ConfigError, match=f"^{next(iter(bad))}="):
            metaopt.make("lattice", **bad)


def test_own_end_is_the_default_lattice_and_its_refinement():
    res = metaopt.make("lattice", refine_evaluations=200).minimize(Sphere(3), None, 0)
    assert res.stop_reason == "completed" and res.evaluations == 27 + 200 and res.extra["lattice_levels"] == 3
    lattice_only = metaopt.make("lattice", refine="none").minimize(Sphere(3), None, 0)
    assert lattice_only.evaluations == 27
    # the refinement improves on the lattice when the optimum is off it (Sphere's centre is)
    assert res.objective < lattice_only.objective and res.objective < 1e-6


def test_the_seed_is_unused():
    p = SeparableOnLattice()
    a, b = (metaopt.make("lattice").minimize(p, Budget(max_evaluations=500), s) for s in (0, 99))
    assert np.array_equal(a.x, b.x) and a.objective == b.objective
    assert np.array_equal(a.history.best_objective, b.history.best_objective)


def test_on_the_t0_plan_of_problem_paper_at_least_as_good_as_the_full_turn_lattice():
    from metaopt.problems.uav import Scenario, UavOnlinePathProblem

    mission = UavOnlinePathProblem(Scenario.paper())
    plan = mission.instance(*mission.initial_state())
    assert plan.dim == 9 and plan.encoding == "controls" and np.all(plan.upper == 30.0)
    res = metaopt.make("lattice").minimize(plan, Budget(max_evaluations=20_000), 0)
    assert res.evaluations == 20_000 and res.extra["lattice_levels"] == 3 and res.feasible
    grid = np.array(list(itertools.product((-30.0, 0.0, 30.0), repeat=9)))
    out = plan.evaluate(grid)
    f, v = np.asarray(out.objective, float), np.asarray(out.violation, float)
    best = Ranking().best(f, v)
    assert v[best] == 0.0 and res.objective <= f[best]
