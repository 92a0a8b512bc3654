"""The PSO, GA and DE baselines: exact budgets, reproducibility, bounds, the shared constraint ranking,
whole-population batches, their operators, convergence, configs, and ``python -m metaopt`` end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from metaopt.problems.functions import BenchmarkFunction
from toy_problems import Downhill, RecordingProxy, Trap

import metaopt
from metaopt import Budget, ConfigError, Ranking
from metaopt.optimizers.de import DE
from metaopt.optimizers.ga import GA
from metaopt.optimizers.pso import PSO

NAMES = ["pso", "ga", "de"]
SMALL = {"pso": {"swarm_size": 12}, "ga": {"population_size": 12}, "de": {"population_size": 12}}
POP = {"pso": "swarm_size", "ga": "population_size", "de": "population_size"}

# Every boundary rule and strategy, so that "bounds never left" covers each code path.
VARIANTS = [
    ("pso", {"boundary": "absorb"}), ("pso", {"boundary": "clip"}), ("pso", {"boundary": "reflect"}),
    ("pso", {"boundary": "random"}), ("pso", {"velocity_clamp": None, "boundary": "reflect"}),
    ("pso", {"inertia_schedule": "linear", "inertia": 0.9}),
    ("ga", {}), ("ga", {"survival": "generational", "elites": 2}), ("ga", {"tournament_size": 3}),
    ("de", {"boundary": "random"}), ("de", {"boundary": "clip"}), ("de", {"boundary": "midpoint"}),
    ("de", {"strategy": "best1bin", "dither": "generation"}),
    ("de", {"strategy": "currenttobest1bin", "dither": "individual"}),
    ("de", {"vectorized": False}),
]
VARIANT_IDS = [f"{n}-{'-'.join(f'{k}={v}' for k, v in p.items()) or 'default'}" for n, p in VARIANTS]


def _make(name, **params):
    return metaopt.make(name, **{**SMALL[name], **params})


# --- budgets, history, reproducibility -----------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_max_iterations_and_own_end(name, trap, record):
    proxy = record(trap)
    res = _make(name).minimize(proxy, Budget(max_iterations=5), 0)
    assert res.iterations == 5 and res.stop_reason == "max_iterations"
    assert res.history.iteration.tolist() == list(range(6))  # entry 0: the initial population
    assert res.evaluations == proxy.rows == 12 * 6
    res = _make(name, max_iterations=3).minimize(record(trap), None, 0)
    assert res.stop_reason == "completed" and res.iterations == 3 and res.evaluations == 12 * 4


@pytest.mark.parametrize("name,params", VARIANTS, ids=VARIANT_IDS)
def test_history_is_monotone_under_the_ranking(name, params, trap):
    res = _make(name, **params).minimize(trap, Budget(max_evaluations=600), 1)
    h, rank = res.history, Ranking()
    assert np.all(np.diff(h.evaluations) > 0)
    for k in range(1, len(h.evaluations)):
        assert not rank.better(h.best_objective[k - 1], h.best_violation[k - 1],
                               h.best_objective[k], h.best_violation[k])


@pytest.mark.parametrize("name,params", VARIANTS, ids=VARIANT_IDS)
def test_seed_reproducibility(name, params):
    fn = BenchmarkFunction("rastrigin", 4, shifted=True, rotated=True, instance_seed=2)
    runs = [_make(name, **params).minimize(RecordingProxy(fn), Budget(max_evaluations=500), s) for s in (7, 7, 8)]
    a, b, c = runs
    assert np.array_equal(a.x, b.x) and a.objective == b.objective
    for field in a.history._fields:
        assert np.array_equal(getattr(a.history, field), getattr(b.history, field))
    assert not np.array_equal(a.x, c.x)
    # a Generator or a seed: the same stream
    d = _make(name, **params).minimize(fn, Budget(max_evaluations=500), np.random.default_rng(7))
    assert np.array_equal(a.x, d.x)


# --- bounds and batches --------------------------------------------------------------------------------


@pytest.mark.parametrize("name,params", VARIANTS, ids=VARIANT_IDS)
def test_bounds_never_left(name, params, downhill, record):
    """The optimum is the lower corner, so every search presses against the bounds (Proxy asserts)."""
    proxy = record(downhill)
    res = _make(name, **params).minimize(proxy, Budget(max_evaluations=1500), 3)
    assert proxy.rows == 1500
    assert np.all(res.x >= Downhill.lower) and np.all(res.x <= Downhill.upper)


@pytest.mark.parametrize("name", NAMES)
def test_whole_population_is_one_batch_per_generation(name, trap, record):
    proxy = record(trap)
    _make(name).minimize(proxy, Budget(max_evaluations=12 * 10 + 5), 0)
    sizes = [len(b) for b in proxy.batches]
    assert sizes == [12] * 10 + [5]  # the initial population, 9 generations, then a truncated one


def test_de_immediate_updating_evaluates_trial_by_trial(trap, record):
    proxy = record(trap)
    metaopt.make("de", population_size=6, vectorized=False).minimize(proxy, Budget(max_iterations=2), 0)
    assert [len(b) for b in proxy.batches] == [6] + [1] * 12


def test_pso_reflect_folds_far_excursions_back():
    """A velocity several box widths long still lands inside, mirrored, with its component reversed."""
    opt = PSO(boundary="reflect")
    ev = SimpleNamespace(lower=np.array([0.0, -1.0]), upper=np.array([1.0, 1.0]),
                         clip=lambda X: np.clip(X, [0.0, -1.0], [1.0, 1.0], out=X))
    X = np.array([[1.25, 0.0], [-0.25, 5.5], [3.5, -1.0]])  # 5.5: mirrored at 1, then -1, then 1
    V = np.ones_like(X)
    opt._into_box(ev, np.random.default_rng(0), X, V)
    np.testing.assert_allclose(X, [[0.75, 0.0], [0.25, 0.5], [0.5, -1.0]])
    np.testing.assert_array_equal(V, [[-1, 1], [-1, -1], [-1, 1]])


# --- the shared constraint ranking ---------------------------------------------------------------------


@pytest.mark.parametrize("name,params", VARIANTS, ids=VARIANT_IDS)
def test_feasibility_rules_keep_the_search_feasible(name, params, trap, record):
    """Trap rewards leaving the feasible ball. Under the feasibility rules a feasible best (personal,
    global, member, elite) is never replaced by an infeasible point, so after the first feasible point the
    best stays feasible and the search gathers on the ball's surface, where the constrained optimum is; a
    search ranking by objective alone would flee to the corners of the box (distance about 7 from c)."""
    proxy = record(trap)
    res = _make(name, **{**SMALL[name], POP[name]: 20}, **params).minimize(
        proxy, Budget(max_evaluations=4000), 5)
    assert res.feasible and res.objective == pytest.approx(-Trap.r, abs=0.05)
    last = np.vstack(proxy.batches)[-20:]  # the last 20 points evaluated
    assert np.median(np.linalg.norm(last - Trap.c, axis=1)) < 1.5 * Trap.r
    first_feasible = next(k for k, v in enumerate(res.history.best_violation) if v == 0.0)
    assert np.all(res.history.best_violation[first_feasible:] == 0.0)


# --- operators -----------------------------------------------------------------------------------------


def _ev(lower, upper):
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    return SimpleNamespace(lower=lower, upper=upper, dim=lower.size,
                           clip=lambda X: np.clip(X, lower, upper, out=X))


@pytest.mark.parametrize("strategy", ["rand1bin", "best1bin", "currenttobest1bin"])
def test_de_binomial_crossover_takes_at_least_one_mutant_gene(strategy):
    """With CR = 0 exactly one gene (j_rand, uniformly placed) comes from the mutant."""
    rng = np.random.default_rng(0)
    ev = _ev(np.full(6, -100.0), np.full(6, 100.0))
    X = rng.uniform(-1, 1, (30, 6))
    de = DE(population_size=30, strategy=strategy, recombination=0.0)
    changed = np.zeros(6)
    for _ in range(40):
        trials = de._trials(ev, rng, X, np.arange(30), 0, np.full(30, 0.5))
        diff = trials != X
        assert np.all(diff.sum(axis=1) == 1)
        changed += diff.sum(axis=0)
    assert np.all(changed > 100)  # every position is j_rand about 1/6 of the time (200 of 1200)
    trials = DE(population_size=30, recombination=1.0)._trials(ev, rng, X, np.arange(30), 0, np.full(30, 0.5))
    assert np.all(trials != X)


def test_de_mutation_partners_are_distinct_and_not_the_target():
    """rand1bin with F = 1 on a population of unit vectors e_k: trial = e_r1 + e_r2 - e_r3."""
    n = 8
    X = np.eye(n)
    de = DE(population_size=n, recombination=1.0)
    ev = _ev(np.full(n, -10.0), np.full(n, 10.0))
    rng = np.random.default_rng(1)
    for _ in range(50):
        t = de._trials(ev, rng, X, np.arange(n), 0, np.ones(n))
        for i in range(n):
            plus, minus = np.flatnonzero(t[i] == 1), np.flatnonzero(t[i] == -1)
            assert len(plus) == 2 and len(minus) == 1  # r1, r2, r3 distinct
            assert i not in plus and i not in minus


def test_de_boundary_rules():
    ev = _ev([0.0, -1.0], [1.0, 1.0])
    base = np.array([[0.2, 0.0], [0.6, 0.5], [0.9, -0.5]])
    trial = np.array([[-0.5, 0.3], [0.7, 4.0], [1.5, -7.0]])
    out = np.array([[True, False], [False, True], [True, True]])
    mid = DE(boundary="midpoint")._into_box(ev, None, trial.copy(), base)
    np.testing.assert_allclose(mid, [[0.1, 0.3], [0.7, 0.75], [0.95, -0.75]])
    clip = DE(boundary="clip")._into_box(ev, None, trial.copy(), base)
    np.testing.assert_allclose(clip, [[0.0, 0.3], [0.7, 1.0], [1.0, -1.0]])
    redrawn = [DE(boundary="random")._into_box(ev, np.random.default_rng(s), trial.copy(), base)
               for s in range(200)]
    for r in redrawn:
        assert np.all(r[~out] == trial[~out]) and np.all((r >= ev.lower) & (r <= ev.upper))
    spread = np.std([r[out] for r in redrawn], axis=0)
    np.testing.assert_allclose(spread, [1 / 12**0.5, 2 / 12**0.5, 1 / 12**0.5, 2 / 12**0.5], rtol=0.2)


def test_de_dither_draws():
    rng = np.random.default_rng(0)
    assert np.all(DE(mutation=0.7)._scale_factors(rng, 5) == 0.7)
    g = DE(mutation=0.5, mutation_max=1.0, dither="generation")._scale_factors(rng, 5)
    assert np.all(g == g[0]) and 0.5 <= g[0] <= 1.0
    i = DE(mutation=0.5, mutation_max=1.0, dither="individual")._scale_factors(rng, 1000)
    assert len(set(i.tolist())) == 1000 and i.min() >= 0.5 and i.max() <= 1.0


def test_pso_inertia_schedule():
    assert PSO().inertia_at(1, 100) == PSO().inertia_at(100, 100) == 0.729
    lin = PSO(inertia=0.9, inertia_end=0.4, inertia_schedule="linear")
    assert lin.inertia_at(1, 101) == 0.9
    assert lin.inertia_at(51, 101) == pytest.approx(0.65)
    assert lin.inertia_at(101, 101) == pytest.approx(0.4)
    assert lin.inertia_at(500, 101) == pytest.approx(0.4)


def test_pso_linear_inertia_follows_the_evaluation_budget(monkeypatch, trap):
    """With a budget of 12 + 12 k evaluations, the run lasts k iterations: w reaches inertia_end."""
    seen = []
    real = PSO.inertia_at
    monkeypatch.setattr(PSO, "inertia_at", lambda self, k, planned: seen.append((k, planned))
                        or real(self, k, planned))
    PSO(swarm_size=12, inertia_schedule="linear").minimize(trap, Budget(max_evaluations=12 + 12 * 20), 0)
    assert (20, 20) in seen and {planned for _, planned in seen} == {20}
    assert PSO(inertia_schedule="linear").inertia_at(20, 20) == pytest.approx(0.4)


def test_ga_tournament_prefers_by_ranking():
    """Binary tournaments: the best member wins each of its tournaments, the worst never wins."""
    ga = GA(population_size=10)
    f = np.arange(10.0)
    v = np.zeros(10)
    v[0] = 1.0  # lowest objective but infeasible: the worst under the feasibility rules
    winners = np.concatenate([ga._tournaments(Ranking(), np.random.default_rng(s), f, v) for s in range(50)])
    assert 0 not in winners
    counts = np.bincount(winners, minlength=10)
    assert counts[1] == 50 * 2  # the best feasible enters 2 tournaments per selection and wins both
    assert counts.sum() == 50 * 10


def test_ga_operators_stay_in_bounds_and_never_copy():
    ev = _ev([-1.0, 0.0, 5.0], [1.0, 0.001, 6.0])
    rng = np.random.default_rng(0)
    parents = ev.lower + rng.random((40, 3)) * (ev.upper - ev.lower)
    parents[1] = parents[0]  # identical pair: SBX cannot act
    for eta in (0.0, 2.0, 15.0, 100.0):
        ga = GA(population_size=40, crossover_eta=eta, mutation_eta=eta)
        children = ga._mutate(ev, rng, ga._sbx(ev, rng, parents), 1 / 3, parents)
        assert np.all(children >= ev.lower) and np.all(children <= ev.upper)
    # no crossover, no mutation: each offspring still differs from both parents in one gene
    ga = GA(population_size=40, crossover_prob=0.0, mutation_gene_prob=0.0)
    children = ga._mutate(ev, rng, ga._sbx(ev, rng, parents), 0.0, parents)
    assert np.all((children != parents).sum(axis=1) == 1)


def test_ga_sbx_children_are_spread_around_the_parents():
    """SBX preserves the parents' mean gene by gene (the children's midpoint is the parents')."""
    ev = _ev(np.full(2, -100.0), np.full(2, 100.0))
    parents = np.tile([[0.0, 1.0], [1.0, 3.0]], (500, 1))
    ga = GA(population_size=1000, crossover_prob=1.0, crossover_gene_prob=1.0, crossover_eta=5.0)
    children = ga._sbx(ev, np.random.default_rng(0), parents)
    np.testing.assert_allclose((children[0::2] + children[1::2]) / 2, [[0.5, 2.0]] * 500, atol=1e-9)
    assert np.all(children[0::2, 0] != children[1::2, 0])


def test_ga_survival_is_elitist():
    ga = GA(population_size=4)
    rank = Ranking()
    X, f, v = np.zeros((4, 1)), np.array([1.0, 5.0, 6.0, 7.0]), np.zeros(4)
    Xc, fc, vc = np.ones((4, 1)), np.array([2.0, 3.0, 0.5, 9.0]), np.array([0, 0, 1.0, 0])
    _, fn, vn = ga._survive(rank, X, f, v, Xc, fc, vc)
    assert fn.tolist() == [1.0, 2.0, 3.0, 5.0] and np.all(vn == 0)
    ga = GA(population_size=4, survival="generational", elites=1)
    _, fn, vn = ga._survive(rank, X, f, v, Xc, fc, vc)
    # the elite replaced the worst offspring, which is the infeasible one (0.5), not the highest f
    assert sorted(fn.tolist()) == [1.0, 2.0, 3.0, 9.0] and np.all(vn == 0)


# --- convergence ---------------------------------------------------------------------------------------

# (optimizer, function, dim, budget, precision in f, precision in x), defaults, shifted (and rastrigin
# rotated): every one of 4 seeds (instances) must reach both. The GA fine-tunes slowly (SBX and PM keep
# perturbing the best by a fraction of the box), as pymoo's GA does (docs/baselines.md).
CONVERGENCE = [
    ("pso", "sphere", 5, 10_000, 1e-10, 1e-4),
    ("ga", "sphere", 5, 10_000, 1e-2, 0.2),
    ("de", "sphere", 5, 10_000, 1e-10, 1e-4),
    ("pso", "rastrigin", 2, 4_000, 1e-6, 1e-3),
    ("ga", "rastrigin", 2, 4_000, 1e-2, 1e-2),
    ("de", "rastrigin", 2, 4_000, 1e-6, 1e-3),
]


@pytest.mark.parametrize("name,fn,dim,budget,precision,precision_x", CONVERGENCE,
                         ids=[f"{c[0]}-{c[1]}" for c in CONVERGENCE])
def test_convergence(name, fn, dim, budget, precision, precision_x):
    for seed in range(4):
        f = BenchmarkFunction(fn, dim, shifted=True, rotated=fn != "sphere", instance_seed=seed)
        res = metaopt.make(name).minimize(f, Budget(max_evaluations=budget), seed)
        assert res.objective - f.optimum_value < precision, (seed, res.objective)
        assert np.max(np.abs(res.x - f.optimum_x)) < precision_x, (seed, res.x - f.optimum_x)


@pytest.mark.parametrize("name", NAMES)
def test_paper_t0_feasible_plan(name):
    """The static UAV plan at t = 0: a feasible plan close to the bound of docs/problem.md section 11 (about 7850)."""
    from metaopt import make_problem as make_static

    p = make_static("paper_t0")
    res = metaopt.make(name).minimize(p, Budget(max_evaluations=15_000), 0)
    assert res.feasible and 7800 < res.objective < 8100


# --- parameters and configs ----------------------------------------------------------------------------


@pytest.mark.parametrize("name,params,needle", [
    ("pso", {"swarm_size": 1}, "swarm_size=1"),
    ("pso", {"inertia": -0.1}, "inertia=-0.1"),
    ("pso", {"inertia_schedule": "cosine"}, "inertia_schedule='cosine'"),
    ("pso", {"velocity_clamp": 0}, "velocity_clamp=0"),
    ("pso", {"boundary": "wrap"}, "boundary='wrap'"),
    ("ga", {"population_size": 1}, "population_size=1"),
    ("ga", {"tournament_size": 0}, "tournament_size=0"),
    ("ga", {"crossover_prob": 1.5}, "crossover_prob=1.5"),
    ("ga", {"mutation_gene_prob": -1}, "mutation_gene_prob=-1"),
    ("ga", {"survival": "comma"}, "survival='comma'"),
    ("ga", {"elites": 200}, "elites=200"),
    ("de", {"population_size": 3}, "population_size=3"),
    ("de", {"strategy": "rand2exp"}, "strategy='rand2exp'"),
    ("de", {"mutation": 0}, "mutation=0"),
    ("de", {"mutation": 0.8, "mutation_max": 0.5}, "mutation_max=0.5"),
    ("de", {"recombination": 2}, "recombination=2"),
    ("de", {"dither": "yes"}, "dither='yes'"),
    ("de", {"boundary": "bounce"}, "boundary='bounce'"),
    ("de", {"vectorized": "no"}, "vectorized='no'"),
])
def test_bad_parameters_are_one_line_errors(name, params, needle):
    with pytest.raises(ConfigError) as e:
        metaopt.make(name, **params)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_registered():
    assert {"pso", "ga", "de"} <= set(metaopt.available())


# --- end to end ----------------------------------------------------------------------------------------


def _start(args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.Popen([sys.executable, "-m", "metaopt", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
def test_cli_end_to_end(tmp_path):
    """``+optimizer=pso problem=paper`` flies the mission; ``+optimizer=de problem=rastrigin
    problem.dim=10`` and ``+optimizer=ga problem=paper_t0`` solve static problems (run concurrently)."""
    jobs = {
        "pso": ["+optimizer=pso", "problem=paper", "problem.max_time_s=3", "budget.max_evaluations=400",
                "output.plots=false"],
        "de": ["+optimizer=de", "problem=rastrigin", "problem.dim=10", "budget.max_evaluations=3000",
               "output.plots=false"],
        "ga": ["+optimizer=ga", "problem=paper_t0", "budget.max_evaluations=1000", "output.plots=false"],
    }
    procs = {k: _start([*a, f"hydra.run.dir={tmp_path / k}"], tmp_path) for k, a in jobs.items()}
    for k, p in procs.items():
        out, err = p.communicate(timeout=180)
        assert p.returncode == 0, f"{k}: exit {p.returncode}\n{out}\n{err}"
    mission = json.loads((tmp_path / "pso" / "result.json").read_text())
    assert mission["optimizer"] == "pso" and mission["problem"] == "paper"
    assert mission["optimizer_params"]["swarm_size"] == 40
    de = json.loads((tmp_path / "de" / "result.json").read_text())
    assert de["optimizer"] == "de" and de["evaluations"] == 3000 and len(de["x"]) == 10
    assert de["optimizer_params"]["strategy"] == "rand1bin"
    ga = json.loads((tmp_path / "ga" / "result.json").read_text())
    assert ga["evaluations"] == 1000 and "paper_cost" in ga
