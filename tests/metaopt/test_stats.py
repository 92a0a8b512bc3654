"""metaopt.stats against values computed by hand (and against scipy where scipy has the test)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sst

from metaopt import stats

Z95 = 1.959963984540054


# --- Wilson interval -------------------------------------------------------------------------------------


def test_wilson_two_of_three_by_hand():
    # p = 2/3, n = 3, z^2 = 3.841459: centre = (2/3 + z^2/6) / (1 + z^2/3) = 1.306910 / 2.280486,
    # half-width = z sqrt(2/27 + z^2/36) / (1 + z^2/3) = 0.833345 / 2.280486.
    lo, hi = stats.wilson_interval(2, 3)
    assert lo == pytest.approx((1.3069098 - 0.8333452) / 2.2804863, abs=1e-6)
    assert hi == pytest.approx((1.3069098 + 0.8333452) / 2.2804863, abs=1e-6)
    assert (lo, hi) == pytest.approx((0.2076596, 0.9385081), abs=1e-7)


def test_wilson_textbook_and_boundaries():
    assert stats.wilson_interval(7, 10) == pytest.approx((0.3967781, 0.8922087), abs=1e-7)
    # k = 0: the lower end is exactly 0, the upper end z^2 / (n + z^2).
    lo, hi = stats.wilson_interval(0, 3)
    assert lo == 0.0 and hi == pytest.approx(Z95**2 / (3 + Z95**2), rel=1e-12)
    lo, hi = stats.wilson_interval(3, 3)
    assert hi == 1.0 and lo == pytest.approx(3 / (3 + Z95**2), rel=1e-12)
    assert all(math.isnan(v) for v in stats.wilson_interval(0, 0))
    with pytest.raises(ValueError):
        stats.wilson_interval(4, 3)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 200), st.integers(1, 200))
def test_wilson_contains_the_estimate(k, n):
    k = min(k, n)
    lo, hi = stats.wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


# --- Holm ------------------------------------------------------------------------------------------------


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> running max 0.06.
    adj = stats.holm([0.01, 0.04, 0.03, 0.005])
    assert adj == pytest.approx([0.03, 0.06, 0.06, 0.02])


def test_holm_nan_is_not_in_the_family_and_caps_at_one():
    adj = stats.holm([0.02, math.nan, 0.04])
    assert adj[0] == pytest.approx(0.04) and adj[2] == pytest.approx(0.04) and math.isnan(adj[1])
    assert stats.holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])
    assert stats.holm([]).size == 0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=12))
def test_holm_dominates_raw_and_keeps_order(p):
    adj = stats.holm(p)
    p = np.asarray(p)
    assert np.all(adj >= p - 1e-15) and np.all(adj <= 1.0)
    order = np.argsort(p, kind="stable")
    assert np.all(np.diff(adj[order]) >= -1e-15)


# --- rank-biserial and Wilcoxon --------------------------------------------------------------------------


def test_rank_biserial_by_hand():
    # d = 3, -1, 2, 5, 0: the zero is dropped; ranks of |d| 3, 1, 2, 4 -> R+ = 9, R- = 1, r = 8/10.
    x = np.array([4.0, 1.0, 5.0, 6.0, 2.0])
    y = np.array([1.0, 2.0, 3.0, 1.0, 2.0])
    assert stats.rank_biserial(x, y) == pytest.approx(0.8)
    # Ties: d = 1, -1, 2 -> ranks 1.5, 1.5, 3 -> R+ = 4.5, R- = 1.5, r = 3/6.
    assert stats.rank_biserial([1, -1, 2], [0, 0, 0]) == pytest.approx(0.5)
    assert stats.rank_biserial([2, 3], [1, 1]) == 1.0 and stats.rank_biserial([1, 1], [2, 3]) == -1.0
    assert math.isnan(stats.rank_biserial([1, 2], [1, 2]))


def test_wilcoxon_matches_scipy():
    rng = np.random.default_rng(3)
    x = rng.normal(size=12)
    y = x + rng.normal(0.5, 1.0, size=12)
    t = stats.wilcoxon_paired(x, y)
    ref = sst.wilcoxon(x, y)
    assert t.pvalue == pytest.approx(ref.pvalue, rel=1e-12)
    assert t.statistic == pytest.approx(ref.statistic)
    assert t.n_pairs == 12 and t.n_nonzero == 12
    assert t.effect == pytest.approx(stats.rank_biserial(x, y))


def test_wilcoxon_exact_small_sample_by_hand():
    # d = -5, 29.5, inf: ranks 1, 2, 3 -> R+ = 5, R- = 1, W = min = 1. Exact null: R+ >= 5 for the
    # subsets {2,3} and {1,2,3} of 8 -> one-sided 2/8, two-sided 0.5. r = (5 - 1) / 6.
    t = stats.wilcoxon_paired([110.0, 130.0, math.inf], [115.0, 100.5, 120.0])
    assert t.statistic == 1.0
    assert t.pvalue == pytest.approx(0.5)
    assert t.effect == pytest.approx(2 / 3)
    assert t.pvalue == pytest.approx(sst.wilcoxon([-5.0, 29.5, 59.0]).pvalue)


def test_wilcoxon_undefined_cases_do_not_raise():
    t = stats.wilcoxon_paired([1.0], [2.0])
    assert not t.defined and t.note == "n < 2" and t.n_pairs == 1
    t = stats.wilcoxon_paired([1.0, 2.0, math.inf], [1.0, 2.0, math.inf])  # inf - inf is a tie
    assert not t.defined and t.note == "all differences zero" and t.n_pairs == 3 and t.n_nonzero == 0
    t = stats.wilcoxon_paired([], [])
    assert not t.defined and t.n_pairs == 0
    t = stats.wilcoxon_paired([1.0, math.nan, 3.0], [0.0, 1.0, 1.0])  # the nan pair is dropped
    assert t.n_pairs == 2
    with pytest.raises(ValueError):
        stats.wilcoxon_paired([1.0, 2.0], [1.0])


def test_signed_rank_safe_keeps_ranks():
    d = stats.signed_rank_safe([1.0, -math.inf, 3.0, math.inf])
    assert d.tolist() == [1.0, -7.0, 3.0, 7.0]
    assert stats.signed_rank_safe([math.inf]).tolist() == [1.0]


# --- Friedman and average ranks --------------------------------------------------------------------------


def test_average_ranks_by_hand():
    # Rows ranked: (1, 2, 3), (2, 1, 3), (2.5, 2.5, 1) -> means 5.5/3, 5.5/3, 7/3.
    m = [[1.0, 2.0, 3.0], [2.0, 1.0, 3.0], [3.0, 3.0, 1.0]]
    assert stats.average_ranks(m) == pytest.approx([5.5 / 3, 5.5 / 3, 7 / 3])
    assert stats.average_ranks([[math.inf, 1.0, 2.0]]).tolist() == [3.0, 1.0, 2.0]
    with pytest.raises(ValueError):
        stats.average_ranks([[1.0, math.nan]])


def test_friedman_matches_scipy_and_ranks():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(8, 4)) + np.array([0.0, 0.3, 0.6, 0.9])
    r = stats.friedman(m)
    ref = sst.friedmanchisquare(*m.T)
    assert r.statistic == pytest.approx(ref.statistic) and r.pvalue == pytest.approx(ref.pvalue)
    assert r.n_blocks == 8 and r.n_arms == 4
    assert r.mean_ranks == pytest.approx(sst.rankdata(m, axis=1).mean(axis=0))


def test_friedman_undefined_cases():
    assert stats.friedman([[1.0, 2.0], [2.0, 1.0]]).note == "needs >= 3 arms"
    assert stats.friedman([[1.0, 2.0, 3.0]]).note == "needs >= 2 complete blocks"
    r = stats.friedman([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]])
    assert r.note == "every block is a tie" and math.isnan(r.pvalue)
    assert r.mean_ranks.tolist() == [2.0, 2.0, 2.0]
    r = stats.friedman(np.zeros((0, 3)))
    assert math.isnan(r.pvalue) and np.isnan(r.mean_ranks).all()


# --- quantiles, step interpolation, ECDF -----------------------------------------------------------------


def test_quantile_type7_and_infinity():
    assert stats.quantile([4.0, 1.0, 3.0, 2.0], 0.25) == pytest.approx(1.75)
    assert stats.median_iqr([1.0, 2.0, 3.0, 4.0]) == pytest.approx((2.5, 1.75, 3.25))
    assert stats.median_iqr([1.0, 2.0, math.inf]) == (2.0, 1.5, math.inf)
    assert stats.quantile([math.inf, math.inf], 0.5) == math.inf
    assert math.isnan(stats.quantile([], 0.5)) and stats.quantile([math.nan, 5.0], 0.5) == 5.0
    v = np.random.default_rng(1).normal(size=17)
    for q in (0.1, 0.25, 0.5, 0.9):
        assert stats.quantile(v, q) == pytest.approx(np.quantile(v, q))


def test_quantile_is_hand_written_because_numpy_gives_nan_next_to_infinity():
    """numpy interpolates inf - inf = nan where an infinite order statistic is involved; a run ranked
    worst (+inf) must give an infinite quantile instead, or a median band would vanish."""
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert math.isnan(np.quantile([1.0, 2.0, math.inf], 0.75))
        assert math.isnan(np.quantile([math.inf, math.inf], 0.5))
    assert stats.quantile([1.0, 2.0, math.inf], 0.75) == math.inf
    assert stats.quantile([math.inf, math.inf], 0.5) == math.inf


# --- McNemar -------------------------------------------------------------------------------------------


def test_mcnemar_exact_by_hand():
    # pairs (A, B): (1,0) x3, (0,1) x1, (1,1) x2, (0,0) x1 -> b = 3, c = 1; two-sided exact binomial
    # p of 3 successes in 4 at 1/2: 2 * P(X >= 3) = 2 * 5/16 = 0.625.
    a = [1, 1, 1, 0, 1, 1, 0]
    b = [0, 0, 0, 1, 1, 1, 0]
    t = stats.mcnemar_exact(a, b)
    assert (t.n_pairs, t.b, t.c) == (7, 3, 1) and t.pvalue == pytest.approx(0.625)
    assert t.odds_ratio == 3.0 and t.difference == pytest.approx(2 / 7)
    assert (t.rate_a, t.rate_b) == pytest.approx((5 / 7, 3 / 7))


def test_mcnemar_exact_edges():
    t = stats.mcnemar_exact([1, 0, 1], [1, 0, 1])
    assert t.b == t.c == 0 and math.isnan(t.pvalue) and t.note == "no discordant pair"
    assert math.isnan(t.odds_ratio)
    t = stats.mcnemar_exact([1, 1, 1, 1, 1, 1], [0, 0, 0, 0, 0, 0])
    assert t.odds_ratio == math.inf and t.pvalue == pytest.approx(2 / 64)
    t = stats.mcnemar_exact([1, math.nan], [0, 1])  # the pair with a missing value is dropped
    assert (t.n_pairs, t.b, t.c) == (1, 1, 0)
    assert stats.mcnemar_exact([], []).note == "n < 1"
    with pytest.raises(ValueError):
        stats.mcnemar_exact([1, 0], [1])


def _mcnemar_power_exact(n, p10, p01, alpha=0.05):
    """The power summed over every (b, c, rest) table of n pairs, weighted by its multinomial probability."""
    total = 0.0
    for b in range(n + 1):
        for c in range(n + 1 - b):
            if b + c and sst.binomtest(b, b + c, 0.5).pvalue < alpha:
                total += sst.multinomial.pmf([b, c, n - b - c], n, [p10, p01, 1 - p10 - p01])
    return total


@pytest.mark.parametrize("n, p10, p01", [(30, 0.3, 0.05), (20, 0.2, 0.2), (40, 0.12, 0.03)])
def test_mcnemar_power_agrees_with_the_exact_sum(n, p10, p01):
    exact = _mcnemar_power_exact(n, p10, p01)
    sim = stats.mcnemar_power(n, p10, p01)
    se = math.sqrt(max(exact * (1 - exact), 1e-4) / 4000)
    assert abs(sim - exact) < 4 * se, (sim, exact)
    assert stats.mcnemar_power(n, p10, p01, seed=1) != sim or exact in (0.0, 1.0)  # a new stream draws anew
    assert stats.mcnemar_power(n, p10, p01) == sim  # the same seed, the same figure


def test_mcnemar_power_edges():
    assert stats.mcnemar_power(40, 0.0, 0.0) == 0.0  # no discordant pair: never rejected
    assert stats.mcnemar_power(100, 0.5, 0.0) == 1.0
    assert stats.mcnemar_power(50, 0.1, 0.1) <= 0.05 + 4 * math.sqrt(0.05 * 0.95 / 4000)  # the exact test is
    with pytest.raises(ValueError, match="p10=0.8"):  # conservative at no difference
        stats.mcnemar_power(10, 0.8, 0.3)


def test_mcnemar_pairs_and_detectable_difference():
    n = stats.mcnemar_pairs_for_power(0.95, 0.80)
    assert stats.mcnemar_power(n, 0.95 * 0.20, 0.80 * 0.05) >= 0.8
    assert stats.mcnemar_power(max(n - 30, 1), 0.95 * 0.20, 0.80 * 0.05) < 0.8  # and not far above the need
    assert stats.mcnemar_pairs_for_power(0.90, 0.80) > n  # a smaller difference needs more pairs
    d50 = stats.mcnemar_detectable_difference(50, 0.9)
    d200 = stats.mcnemar_detectable_difference(200, 0.9)
    assert 0 < d200 < d50 < 0.9
    other = 0.9 - d200
    assert stats.mcnemar_power(200, 0.9 * (1 - other), other * (1 - 0.9)) >= 0.8
    assert math.isnan(stats.mcnemar_detectable_difference(3, 0.5))  # three pairs never reach p < 0.05


def test_step_interp_best_so_far():
    out = stats.step_interp([10, 20, 40], [5.0, 3.0, 1.0], [5, 10, 15, 20, 39, 40, 100])
    assert np.isnan(out[0])
    assert out[1:].tolist() == [5.0, 5.0, 3.0, 3.0, 1.0, 1.0]
    with pytest.raises(ValueError):
        stats.step_interp([2, 1], [1.0, 2.0], [1])


def test_runtime_ecdf_by_hand():
    f = stats.runtime_ecdf([40.0, math.inf, 10.0, 20.0], [5, 10, 20, 39, 40, 1000])
    assert f.tolist() == [0.0, 0.25, 0.5, 0.5, 0.75, 0.75]
    assert np.isnan(stats.runtime_ecdf([], [1, 2])).all()
