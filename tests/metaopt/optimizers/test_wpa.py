"""WPA and IWPA (docs/problem.md sections 7, 8, 9): each step of an iteration observed on small problems through an
instrumented subclass, the helper methods, determinism, and precision on a sphere and on paper_t0."""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
from toy_problems import ConstrainedSphere, RecordingProxy, Sphere

import metaopt
from metaopt import Budget, Ranking
from metaopt.optimizers.iwpa import IWPA
from metaopt.optimizers.wpa import WPA

# --- instrumentation -----------------------------------------------------------------------------------


class EvSpy:
    """Wraps the run's Evaluator inside one phase; records every batch with its results."""

    def __init__(self, ev, batches):
        self._ev, self._batches = ev, batches

    def __getattr__(self, name):
        return getattr(self._ev, name)

    def __call__(self, X):
        f, v = self._ev(X)
        self._batches.append((np.array(X[: len(f)], copy=True), f.copy(), v.copy()))
        return f, v


def _snap(pack):
    return SimpleNamespace(X=pack.X.copy(), f=pack.f.copy(), v=pack.v.copy(), lead=int(pack.lead))


def spy(base):
    """A subclass of ``base`` that records, for every phase of every iteration, the pack before and
    after, the batches evaluated and the phase's arguments, in ``self.log`` (a list of dicts)."""

    @dataclass(kw_only=True)
    class Spy(base):
        def __post_init__(self):
            super().__post_init__()
            self.log = []
            self.counts = []
            self.ks = []

        def step_sizes(self, span, k):
            self.ks.append(k)
            return super().step_sizes(span, k)

        def _draw_counts(self, rng):
            c = super()._draw_counts(rng)
            self.counts.append(c)
            return c

        def _phase(self, name, ev, pack, call, **args):
            before, batches = _snap(pack), []
            out = call(EvSpy(ev, batches))
            self.log.append(dict(phase=name, k=self.ks[-1], before=before, after=_snap(pack),
                                 batches=batches, out=out, **args))
            return out

        def _wander(self, ev, rng, pack, n_scouts, step_a, h):
            return self._phase("wander", ev, pack,
                               lambda e: super(Spy, self)._wander(e, rng, pack, n_scouts, step_a, h),
                               n_scouts=n_scouts, step=step_a.copy(), h=h)

        def _summon(self, ev, pack, scouts, step_b, d_near):
            return self._phase("summon", ev, pack,
                               lambda e: super(Spy, self)._summon(e, pack, scouts, step_b, d_near),
                               scouts=np.array(scouts), step=step_b.copy(), d_near=d_near)

        def _besiege(self, ev, rng, pack, step_c):
            return self._phase("besiege", ev, pack,
                               lambda e: super(Spy, self)._besiege(e, rng, pack, step_c),
                               step=step_c.copy())

        def _renew(self, ev, rng, pack, n_renew):
            return self._phase("renew", ev, pack,
                               lambda e: super(Spy, self)._renew(e, rng, pack, n_renew), n_renew=n_renew)

    return Spy


def run_spy(base=WPA, problem=None, iterations=15, seed=0, **params):
    params.setdefault("pack_size", 40)
    opt = spy(base)(**params)
    problem = problem if problem is not None else ConstrainedSphere(3)
    res = opt.minimize(problem, Budget(max_iterations=iterations), seed)
    assert res.iterations == iterations
    return opt, res


def events(opt, phase):
    return [e for e in opt.log if e["phase"] == phase]


RANK = Ranking()
opt_lower, opt_upper = Sphere(3).lower, Sphere(3).upper


def not_worse(f_new, v_new, f_old, v_old):
    return ~RANK.better(f_old, v_old, f_new, v_new)


# --- helper methods ------------------------------------------------------------------------------------


def test_step_sizes_eq16():
    span = np.array([10.0, 2.0, 300.0])
    for C in (100.0, 1000.0, 7.0):
        o = WPA(step_factor=C)
        for k in (1, 50, 200):
            a, b, c = o.step_sizes(span, k)
            np.testing.assert_allclose(a, span / C, rtol=1e-15)
            np.testing.assert_allclose(b, 2 * span / C, rtol=1e-15)
            np.testing.assert_allclose(c, span / C / 2, rtol=1e-15)


def test_step_sizes_eq17_step_phase():
    span = np.array([10.0, 2.0, 300.0])
    o = IWPA(step_factor=100.0, max_iterations=200)
    assert o.step_phase
    for k in (1, 37, 100, 200):
        a, b, c = o.step_sizes(span, k)
        base = span / 100.0 / math.exp(k / 200)
        np.testing.assert_allclose(a, base, rtol=1e-14)
        np.testing.assert_allclose(b, 2 * base, rtol=1e-14)
        np.testing.assert_allclose(c, base / 2, rtol=1e-14)
    a1, _, _ = o.step_sizes(span, 1)
    a200, _, _ = o.step_sizes(span, 200)
    np.testing.assert_allclose(a1 / a200, math.exp(199 / 200), rtol=1e-14)  # coarse early, fine late
    # the flag alone switches it
    np.testing.assert_allclose(IWPA(step_phase=False).step_sizes(span, 150)[0], span / 100.0)


def test_directions_eq18():
    h, kmax = 10, 200
    scaled = IWPA(wander_directions=h, max_iterations=kmax)
    alone = IWPA(wander_directions=h, max_iterations=kmax, direction_phase_form="alone")
    off = WPA(wander_directions=h, max_iterations=kmax)
    for k in range(1, kmax + 1):
        factor = math.ceil(math.log(kmax / k + 1))
        assert scaled.directions(k) == h * factor
        assert alone.directions(k) == factor
        assert off.directions(k) == h
    assert scaled.directions(1) == 6 * h and scaled.directions(kmax) == h  # from 6h down to h
    assert alone.directions(1) == 6 and alone.directions(kmax) == 1
    assert [scaled.directions(k) for k in range(1, kmax + 1)] == sorted(
        (scaled.directions(k) for k in range(1, kmax + 1)), reverse=True)


@pytest.mark.parametrize("n, alpha, beta", [(100, 4.0, 6.0), (37, 3.0, 2.0), (250, 4.5, 7.0)])
def test_draw_counts_ranges(n, alpha, beta):
    o = WPA(pack_size=n, scout_factor=alpha, renewal_factor=beta)
    rng = np.random.default_rng(0)
    draws = np.array([o._draw_counts(rng) for _ in range(3000)])
    s_lo, s_hi = math.ceil(n / (alpha + 1)), math.floor(n / alpha)
    r_lo, r_hi = math.ceil(n / (2 * beta)), math.floor(n / beta)
    # every integer of [n/(alpha+1), n/alpha] and only those, likewise for R
    assert set(draws[:, 0].tolist()) == set(range(s_lo, s_hi + 1))
    assert set(draws[:, 1].tolist()) == set(range(r_lo, r_hi + 1))
    if (n, alpha, beta) == (100, 4.0, 6.0):
        assert (s_lo, s_hi, r_lo, r_hi) == (20, 25, 9, 16)
    # roughly uniform
    counts = np.bincount(draws[:, 0])[s_lo:]
    assert counts.min() > 0.6 * counts.max()


# --- the steps of an iteration -------------------------------------------------------------------------


def test_counts_are_used_each_iteration():
    opt, _ = run_spy(pack_size=60, iterations=12)
    assert len(opt.counts) == 12 and opt.ks == list(range(1, 13))
    for (n_s, n_r), w, r in zip(opt.counts, events(opt, "wander"), events(opt, "renew"), strict=True):
        assert 12 <= n_s <= 15 and 5 <= n_r <= 10  # [60/5, 60/4] and [60/12, 60/6]
        assert w["n_scouts"] == n_s and r["n_renew"] == n_r


def test_scouts_are_the_best_wolves_other_than_the_head():
    opt, _ = run_spy(pack_size=40, iterations=15)
    for e in events(opt, "wander"):
        b = e["before"]
        order = [i for i in RANK.order(b.f, b.v) if i != b.lead]
        assert e["out"].tolist() == order[: e["n_scouts"]]
        assert b.lead not in e["out"]


@pytest.mark.parametrize("base", [WPA, IWPA])
def test_scouting_rounds_are_whole_batches(base):
    """Every round evaluates all active scouts' h moves as one batch: a multiple of h, starting with
    n_s * h, never a single row, at most W_T_max rounds."""
    opt, _ = run_spy(base, pack_size=40, iterations=15, max_wander=8)
    for e in events(opt, "wander"):
        sizes = [len(X) for X, _, _ in e["batches"]]
        h = e["h"]
        assert h == opt.directions(e["k"])
        assert sizes and sizes[0] == e["n_scouts"] * h
        assert all(s % h == 0 and s > 1 for s in sizes)
        assert sizes == sorted(sizes, reverse=True)
        assert len(sizes) <= 8


def _round_results(e):
    """Per round: active scouts (as positions), whether each improved, and its best move."""
    h = e["h"]
    out = []
    for X, f, v in e["batches"]:
        A = len(X) // h
        f2, v2, X3 = f.reshape(A, h), v.reshape(A, h), X.reshape(A, h, -1)
        pick = RANK.best_per_row(f2, v2)
        out.append((X3, f2[np.arange(A), pick], v2[np.arange(A), pick], X3[np.arange(A), pick]))
    return out


def test_paper_mode_moves_and_non_improving_scouts_stop():
    """Eq. 12 in paper mode: move p of a scout is x + sin(2 pi p / h) step_a, the same scalar for every
    coordinate (clipped); p = h leaves it in place. A scout whose round brings no improvement is not
    in the next round; one that improves is, from its new position."""
    opt, _ = run_spy(pack_size=40, iterations=20, problem=Sphere(3), max_wander=30)
    checked_rounds = stops = 0
    for e in events(opt, "wander"):
        h, step = e["h"], e["step"]
        coef = np.sin(2 * np.pi * np.arange(1, h + 1) / h)
        pos = e["before"].X[e["out"]]  # round 1: every scout, from where it stands
        fv = (e["before"].f[e["out"]], e["before"].v[e["out"]])
        rounds = _round_results(e)
        for r, (X3, cf, cv, cx) in enumerate(rounds):
            assert X3.shape[0] == len(pos)
            expect = np.clip(pos[:, None, :] + coef[None, :, None] * step, opt_lower, opt_upper)
            np.testing.assert_allclose(X3, expect, rtol=0, atol=1e-12)
            improved = RANK.better(cf, cv, fv[0], fv[1])
            if r + 1 < len(rounds):
                nxt = rounds[r + 1][0]
                # the next round's scouts are exactly those that improved, from their new positions
                np.testing.assert_allclose(nxt[:, -1, :], cx[improved], atol=1e-12)
                stops += int((~improved).sum())
                checked_rounds += 1
            pos, fv = cx[improved], (cf[improved], cv[improved])
    assert checked_rounds > 20 and stops > 0


def test_random_direction_mode_moves_are_unit_steps():
    opt, _ = run_spy(pack_size=30, iterations=5, problem=Sphere(3, lower=-50, upper=50), direction_mode="random")
    n = 0
    for e in events(opt, "wander"):
        X0 = e["batches"][0][0].reshape(e["n_scouts"], e["h"], -1)
        base = e["before"].X[e["out"]]
        d = (X0 - base[:, None, :]) / e["step"]
        inside = np.all((X0 > -50) & (X0 < 50), axis=2)
        norms = np.linalg.norm(d, axis=2)[inside]
        np.testing.assert_allclose(norms, 1.0, rtol=1e-9)
        # not all on one line (unlike the paper's eq. 12)
        assert np.linalg.matrix_rank(d[0]) == 3
        n += norms.size
    assert n > 100


def test_scout_that_beats_the_head_becomes_head_and_scouting_stops():
    opt, _ = run_spy(pack_size=40, iterations=30, problem=Sphere(3))
    changed = 0
    for e in events(opt, "wander"):
        b, a = e["before"], e["after"]
        rounds = _round_results(e)
        beat_in_round = []
        for _, cf, cv, _ in rounds:
            beat_in_round.append(bool(RANK.better(cf, cv, b.f[b.lead], b.v[b.lead]).any()))
        if a.lead != b.lead:
            changed += 1
            assert a.lead in e["out"]
            assert RANK.better(a.f[a.lead], a.v[a.lead], b.f[b.lead], b.v[b.lead])
            # the best of the scouts: no scout ends better than the new head
            assert not RANK.better(a.f[e["out"]], a.v[e["out"]], a.f[a.lead], a.v[a.lead]).any()
            assert beat_in_round[-1] and not any(beat_in_round[:-1])  # it stopped at that round
        else:
            assert not any(beat_in_round)
        # scouting does not move non-scouts
        others = np.setdiff1d(np.arange(len(b.f)), e["out"])
        assert np.array_equal(a.X[others], b.X[others])
    assert changed > 0


@pytest.mark.parametrize("form", ["scaled", "alone"])
def test_direction_phase_sets_h(form):
    opt, _ = run_spy(IWPA, pack_size=30, iterations=12, max_iterations=12, direction_phase_form=form,
                     wander_directions=4)
    for e in events(opt, "wander"):
        factor = math.ceil(math.log(12 / e["k"] + 1))
        h = 4 * factor if form == "scaled" else factor
        assert e["h"] == h
        assert all(len(X) % h == 0 for X, _, _ in e["batches"])
    assert {e["h"] for e in events(opt, "wander")} == ({12, 8, 4} if form == "scaled" else {3, 2, 1})


def _fierce(before, scouts):
    mask = np.ones(len(before.f), bool)
    mask[scouts] = False
    mask[before.lead] = False
    return np.flatnonzero(mask)


@pytest.mark.parametrize("base", [WPA, IWPA])
def test_summon_each_fierce_wolf_runs_one_step(base):
    """omega = 0.01: d_near exceeds every distance in the box, so every summon is one step of eq. 13 by
    every fierce wolf (one batch), plus one more per restart."""
    opt, _ = run_spy(base, pack_size=40, iterations=30, problem=Sphere(3), max_summons=10)
    assert opt.distance_factor == 0.01
    restarts = 0
    for e in events(opt, "summon"):
        b = e["before"]
        fierce = _fierce(b, e["scouts"])
        assert e["d_near"] > np.abs(Sphere(3).upper - Sphere(3).lower).sum()
        X, _, _ = e["batches"][0]
        g = b.X[b.lead]
        expect = np.clip(b.X[fierce] + e["step"] * np.sign(g - b.X[fierce]), -5.0, 5.0)
        np.testing.assert_array_equal(X, expect)
        # after a restart the head is a fierce wolf and all the other non-scouts run again
        non_scouts = len(b.f) - len(e["scouts"])
        assert all(len(Xb) == non_scouts - 1 for Xb, _, _ in e["batches"][1:])
        assert len(e["batches"]) <= 1 + 10
        restarts += len(e["batches"]) - 1
        # scouts do not run
        assert np.array_equal(e["after"].X[e["scouts"]], b.X[e["scouts"]])
    assert restarts > 0


@pytest.mark.parametrize("max_summons", [0, 1, 3])
def test_summon_restarts_capped(max_summons):
    opt, _ = run_spy(pack_size=40, iterations=40, problem=Sphere(3), max_summons=max_summons, seed=1)
    n_batches = [len(e["batches"]) for e in events(opt, "summon")]
    assert max(n_batches) <= max_summons + 1
    if max_summons:
        assert max(n_batches) > 1  # restarts do happen on this problem


def test_summon_fierce_wolf_that_beats_head_becomes_head():
    opt, _ = run_spy(pack_size=40, iterations=40, problem=Sphere(3), seed=1)
    changed = 0
    for e in events(opt, "summon"):
        b, a = e["before"], e["after"]
        f = np.concatenate([fb for _, fb, _ in e["batches"]])
        v = np.concatenate([vb for _, _, vb in e["batches"]])
        # the head afterwards is at least as good as every point the summon evaluated
        assert np.all(not_worse(a.f[a.lead], a.v[a.lead], f, v))
        if RANK.better(f, v, b.f[b.lead], b.v[b.lead]).any():
            changed += 1
            assert a.lead != b.lead and a.lead in _fierce(b, e["scouts"])
        else:
            assert a.lead == b.lead and np.array_equal(a.X[a.lead], b.X[b.lead])
    assert changed > 0


def test_summon_with_small_d_near_runs_several_steps():
    """omega = 500, C = 1000 (the original WPA publications): wolves keep running until within d_near of
    the head or max_run_steps."""
    opt, _ = run_spy(pack_size=30, iterations=10, problem=Sphere(3), distance_factor=500.0,
                     step_factor=1000.0, max_summons=0, max_run_steps=7)
    steps = [len(e["batches"]) for e in events(opt, "summon")]
    assert max(steps) == 7 and all(1 <= s <= 7 for s in steps)
    for e in events(opt, "summon"):
        sizes = [len(X) for X, _, _ in e["batches"]]
        assert sizes == sorted(sizes, reverse=True)  # wolves drop out, none rejoin


@pytest.mark.parametrize("base", [WPA, IWPA])
def test_besiege_is_greedy(base):
    opt, _ = run_spy(base, pack_size=30, iterations=20)
    for e in events(opt, "besiege"):
        b, a = e["before"], e["after"]
        (X, f, v), = e["batches"]
        others = np.flatnonzero(np.arange(len(b.f)) != b.lead)
        assert len(X) == len(others)
        # eq. 15: |move| <= step_c * |head - x| per dimension (before clipping, which only shrinks it)
        g = b.X[b.lead]
        assert np.all(np.abs(X - b.X[others]) <= e["step"] * np.abs(g - b.X[others]) + 1e-12)
        # nobody gets worse; a wolf moves only where the trial is better
        assert np.all(not_worse(a.f, a.v, b.f, b.v))
        better = RANK.better(f, v, b.f[others], b.v[others])
        np.testing.assert_array_equal(a.X[others[better]], X[better])
        np.testing.assert_array_equal(a.X[others[~better]], b.X[others[~better]])
        np.testing.assert_array_equal(a.X[b.lead], b.X[b.lead])
        assert a.lead == RANK.best(a.f, a.v)


@pytest.mark.parametrize("base", [WPA, IWPA])
def test_renewal_replaces_the_worst(base):
    opt, _ = run_spy(base, pack_size=40, iterations=15)
    box = ConstrainedSphere(3)
    for e in events(opt, "renew"):
        b, a = e["before"], e["after"]
        (X, _, _), = e["batches"]
        R = e["n_renew"]
        order = [i for i in RANK.order(b.f, b.v) if i != b.lead]
        worst = order[::-1][:R]
        assert len(X) == R
        np.testing.assert_array_equal(a.X[worst], X)
        assert np.all(X >= box.lower) and np.all(X <= box.upper)
        assert not np.any(np.all(X[:, None, :] == b.X[None, :, :], axis=2))  # fresh points
        keep = np.setdiff1d(np.arange(len(b.f)), worst)
        np.testing.assert_array_equal(a.X[keep], b.X[keep])
        assert b.lead in keep


def test_renewal_points_are_uniform_in_the_box():
    opt, _ = run_spy(pack_size=60, iterations=60, problem=Sphere(2, lower=[-1.0, 10.0], upper=[3.0, 11.0]))
    X = np.vstack([e["batches"][0][0] for e in events(opt, "renew")])
    assert len(X) > 300
    u = (X - np.array([-1.0, 10.0])) / np.array([4.0, 1.0])
    assert np.all((u >= 0) & (u <= 1))
    for d in range(2):
        hist = np.histogram(u[:, d], bins=4, range=(0, 1))[0]
        assert hist.min() > 0.6 * hist.max()


BOXES = {
    # a small box around an optimum outside it, coarse steps: moves hit the bounds all the time
    "small": (Sphere(3, lower=[-1.0, 0.5, 2.0], upper=[-0.5, 3.0, 2.25], centre=[5.0, -5.0, 0.0]), 3.0),
    # wide spans (metres, as in the UAV problem): eq. 15's step_c * |G - x| exceeds the box by far
    "wide": (Sphere(3, lower=[0.0, -2000.0, 100.0], upper=[1000.0, 0.0, 5000.0], centre=[1500.0, -1.0, 0.0]),
             100.0),
}


@pytest.mark.parametrize("name", ["wpa", "iwpa"])
@pytest.mark.parametrize("mode", ["paper", "random"])
@pytest.mark.parametrize("box", list(BOXES))
def test_every_point_evaluated_stays_in_the_box(name, mode, box):
    inner, C = BOXES[box]
    p = RecordingProxy(inner)
    metaopt.make(name, pack_size=30, direction_mode=mode, step_factor=C).minimize(p, Budget(max_iterations=20), 0)
    X = np.vstack(p.batches)
    assert np.all(X >= p.lower) and np.all(X <= p.upper)
    assert np.any(X == p.lower) and np.any(X == p.upper)  # clipping did happen


# --- determinism ---------------------------------------------------------------------------------------


def _same(a, b):
    assert np.array_equal(a.x, b.x)
    assert a.objective == b.objective and a.violation == b.violation and a.evaluations == b.evaluations
    for fa, fb in zip(a.history, b.history, strict=True):
        assert np.array_equal(fa, fb)


@pytest.mark.parametrize("name", ["wpa", "iwpa"])
def test_same_seed_bit_identical(name):
    o = metaopt.make(name, pack_size=30)
    b = Budget(max_iterations=15)
    _same(o.minimize(ConstrainedSphere(3), b, 7), o.minimize(ConstrainedSphere(3), b, 7))
    _same(o.minimize(ConstrainedSphere(3), b, 7), o.minimize(ConstrainedSphere(3), b, np.random.default_rng(7)))
    other = o.minimize(ConstrainedSphere(3), b, 8)
    assert not np.array_equal(other.x, o.minimize(ConstrainedSphere(3), b, 7).x)


def test_iwpa_without_phases_is_wpa():
    for problem in (ConstrainedSphere(3), Sphere(4)):
        for seed in (0, 3):
            w = metaopt.make("wpa", pack_size=30).minimize(problem, Budget(max_iterations=25), seed)
            i = metaopt.make("iwpa", pack_size=30, step_phase=False,
                             direction_phase=False).minimize(problem, Budget(max_iterations=25), seed)
            _same(w, i)
            assert w.optimizer == "wpa" and i.optimizer == "iwpa"
    # and with the phases on it is a different algorithm
    on = metaopt.make("iwpa", pack_size=30).minimize(Sphere(4), Budget(max_iterations=25), 0)
    off = metaopt.make("wpa", pack_size=30).minimize(Sphere(4), Budget(max_iterations=25), 0)
    assert not np.array_equal(on.x, off.x)


# --- precision -----------------------------------------------------------------------------------------

# Measured with the default parameters (n = 100, k_max = 200), seeds 0-4, optimum at
# linspace(1.3, -2.1, D) in [-5, 5]^D: worst objective (squared distance to the optimum)
#   D=2: wpa 5.3e-6, iwpa 8.1e-6;  D=3: wpa 5.8e-5, iwpa 9.6e-5;  D=5: wpa 7.3e-4, iwpa 1.7e-3.
PRECISION = {2: 1e-4, 3: 1e-3, 5: 1e-2}


@pytest.mark.parametrize("name", ["wpa", "iwpa"])
@pytest.mark.parametrize("dim", [2, 3, 5])
def test_sphere_precision(name, dim):
    p = Sphere(dim)
    for seed in (0, 1):
        res = metaopt.make(name).minimize(p, None, seed)
        assert res.stop_reason == "completed" and res.iterations == 200
        assert res.objective < PRECISION[dim], (seed, res.objective)
        assert np.abs(res.x - p.centre).max() < math.sqrt(PRECISION[dim])


def test_iwpa_on_paper_t0():
    """Seed 0, defaults: a feasible plan of paper cost 7871.4 (measured); any feasible plan costs at
    least about 7850 (docs/problem.md section 10)."""
    from metaopt.problems.uav import paper_t0

    p = paper_t0()
    res = metaopt.make("iwpa").minimize(p, None, 0)
    cost = float(p.paper_cost(res.x[None])[0])
    assert res.feasible and res.violation == 0.0
    assert 7800.0 < cost < 7900.0
    assert cost == pytest.approx(res.objective)
    assert np.all(res.x >= p.lower) and np.all(res.x <= p.upper)
