"""Statistics for comparing optimizers over seeds: pure functions on numbers, no file or figure code.

Where scipy has the method it is called (Wilcoxon signed-rank, Friedman, the exact binomial test behind
McNemar's test, the Wilson interval); what scipy lacks is written here: Holm's step-down correction, the
matched-pairs rank-biserial correlation, average ranks, quantiles that tolerate ``+inf`` (an infeasible
or failed run ranked worst: numpy's interpolation gives ``nan`` there, see the tests), best-so-far step
interpolation, runtime ECDFs in the style of COCO, and the power of the exact McNemar test by
simulation (how many paired missions a comparison of success rates needs).

Conventions: smaller is better for every metric passed to the tests; ``+inf`` stands for "worst"
(infeasible plan, mission not achieved) and is handled by rank-based methods exactly; ``nan`` means
"missing" and is dropped.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats as _st

__all__ = [
    "FriedmanResult",
    "McNemarTest",
    "PairedTest",
    "average_ranks",
    "friedman",
    "holm",
    "mcnemar_detectable_difference",
    "mcnemar_exact",
    "mcnemar_pairs_for_power",
    "mcnemar_power",
    "median_iqr",
    "paired_differences",
    "quantile",
    "rank_biserial",
    "runtime_ecdf",
    "signed_rank_safe",
    "step_interp",
    "wilcoxon_paired",
    "wilson_interval",
]


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval ``(low, high)`` for a binomial proportion ``k / n``: scipy's
    ``binomtest(k, n).proportion_ci(method="wilson")``, and ``(nan, nan)`` for ``n = 0`` (no trial)
    where scipy refuses. Unlike the Wald interval it stays inside ``[0, 1]`` and is not degenerate at
    ``k = 0`` or ``k = n``."""
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson_interval: need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return (math.nan, math.nan)
    ci = _st.binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


@dataclass(frozen=True)
class McNemarTest:
    """Result of :func:`mcnemar_exact` on paired successes: ``b`` pairs where only A succeeded, ``c``
    where only B did; ``pvalue`` ``nan`` (with ``note``) when no pair is discordant."""

    n_pairs: int
    b: int
    c: int
    pvalue: float
    rate_a: float  # success proportion of A over the pairs
    rate_b: float
    note: str = ""

    @property
    def difference(self) -> float:
        """Paired difference of success proportions, ``(b - c) / n_pairs`` = ``rate_a - rate_b``."""
        return (self.b - self.c) / self.n_pairs if self.n_pairs else math.nan

    @property
    def odds_ratio(self) -> float:
        """Conditional (matched-pairs) odds ratio ``b / c`` (``inf`` when ``c = 0 < b``)."""
        if self.b + self.c == 0:
            return math.nan
        return math.inf if self.c == 0 else self.b / self.c


def mcnemar_exact(x: ArrayLike, y: ArrayLike) -> McNemarTest:
    """McNemar's exact test of paired binary outcomes ``x``, ``y`` (1-D, same length, values 0/1, pairs
    with a ``nan`` dropped): the two-sided exact binomial test (scipy.stats.binomtest) of ``b`` successes
    in ``b + c`` discordant pairs with p = 1/2."""
    a = np.asarray(x, dtype=float).ravel()
    b_ = np.asarray(y, dtype=float).ravel()
    if a.shape != b_.shape:
        raise ValueError(f"paired samples differ in length: {a.size} and {b_.size}")
    keep = ~(np.isnan(a) | np.isnan(b_))
    a, b_ = a[keep] != 0, b_[keep] != 0
    n = int(a.size)
    b = int(np.sum(a & ~b_))
    c = int(np.sum(~a & b_))
    ra = float(a.mean()) if n else math.nan
    rb = float(b_.mean()) if n else math.nan
    if b + c == 0:
        return McNemarTest(n, b, c, math.nan, ra, rb, "n < 1" if n == 0 else "no discordant pair")
    return McNemarTest(n, b, c, float(_st.binomtest(b, b + c, 0.5).pvalue), ra, rb)


def mcnemar_power(n: int, p10: float, p01: float, alpha: float = 0.05, trials: int = 4000,
                  seed: int | np.random.Generator = 0) -> float:
    """Power of :func:`mcnemar_exact` at level ``alpha`` on ``n`` pairs whose discordant cells have
    probabilities ``p10`` (only A succeeds) and ``p01`` (only B succeeds): the share of ``trials``
    simulated tables (multinomial draws from a Generator made from ``seed``) that the test rejects."""
    if n < 0 or min(p10, p01) < 0 or p10 + p01 > 1 + 1e-12:
        raise ValueError(f"mcnemar_power: need n >= 0 and cell probabilities summing to <= 1, got n={n}, "
                         f"p10={p10}, p01={p01}")
    rng = np.random.default_rng(seed)
    cells = rng.multinomial(n, [p10, p01, 1.0 - p10 - p01], size=trials)
    # many draws share their discordant cells: test each distinct (b, c) once
    tables, counts = np.unique(cells[:, :2], axis=0, return_counts=True)
    hits = sum(int(k) for (b, c), k in zip(tables.tolist(), counts, strict=True)
               if _mcnemar_rejects(b, c, alpha))
    return hits / trials


@functools.lru_cache(maxsize=1 << 16)
def _mcnemar_rejects(b: int, c: int, alpha: float) -> bool:
    # kept across calls: a search over n (mcnemar_pairs_for_power) meets the same tables again and again
    return b + c > 0 and _st.binomtest(b, b + c, 0.5).pvalue < alpha


def mcnemar_pairs_for_power(p_a: float, p_b: float, power: float = 0.8) -> int:
    """Pairs that :func:`mcnemar_exact` needs to tell success rates ``p_a`` from ``p_b`` with this power
    (alpha 0.05), the failures of the two arms taken as independent, so that the discordant cells are
    ``p_a (1 - p_b)`` and ``p_b (1 - p_a)`` (correlated failures need fewer pairs). Found by growing
    ``n`` by 15 % until the simulated power is reached (at most 5000), then bisecting to within 5 pairs;
    the answer is a pair count whose simulated power reaches ``power`` (or 5000)."""
    p10, p01 = p_a * (1 - p_b), p_b * (1 - p_a)
    n = 50
    while mcnemar_power(n, p10, p01) < power and n < 5000:
        n = int(n * 1.15) + 1
    lo, hi = max(n // 1.15 - 1, 10), n
    while hi - lo > 5:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if mcnemar_power(int(mid), p10, p01) < power else (lo, mid)
    return int(hi)


def mcnemar_detectable_difference(n: int, base: float, power: float = 0.8) -> float:
    """Smallest drop of the success rate below ``base``, in steps of 0.01, that :func:`mcnemar_exact` on
    ``n`` pairs detects with this power (alpha 0.05; independent failures, as in
    :func:`mcnemar_pairs_for_power`); ``nan`` when no drop down to a rate of 0 is detected."""
    for drop in np.arange(0.01, base, 0.01):
        other = base - drop
        if mcnemar_power(n, base * (1 - other), other * (1 - base)) >= power:
            return float(drop)
    return math.nan


def holm(pvalues: ArrayLike) -> NDArray[np.float64]:
    """Holm's step-down adjusted p-values, same shape as ``pvalues`` (1-D).

    Sorted ascending ``p_(1) <= ... <= p_(m)``: ``adj_(i) = max_{j <= i} min(1, (m - j + 1) p_(j))``.
    ``nan`` entries (tests that could not be done) are not part of the family and stay ``nan``.
    """
    p = np.asarray(pvalues, dtype=float).ravel()
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    running = 0.0
    for i, idx in enumerate(order):
        running = max(running, min(1.0, (m - i) * p[idx]))
        out[idx] = running
    return out


def signed_rank_safe(d: ArrayLike) -> NDArray[np.float64]:
    """Differences with ``+-inf`` replaced by finite values of the same sign that keep every rank of
    ``|d|`` (shape as ``d``, ``nan`` dropped).

    Signed-rank statistics depend only on the signs and the ranks of ``|d|``, so replacing ``+-inf`` by
    ``+-(2 max|finite d| + 1)`` (all infinities tie with each other, above every finite value) changes
    nothing in the test and keeps scipy's arithmetic finite.
    """
    a = np.asarray(d, dtype=float).ravel()
    a = a[~np.isnan(a)]
    fin = np.isfinite(a)
    big = 2.0 * (float(np.max(np.abs(a[fin]))) if fin.any() else 0.0) + 1.0
    return np.where(fin, a, np.sign(a) * big)


def paired_differences(x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """``x - y`` for paired samples (1-D, same length), with ``inf - inf`` taken as 0 (both runs were
    worst: a tie) and pairs with a ``nan`` dropped."""
    a = np.asarray(x, dtype=float).ravel()
    b = np.asarray(y, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} and {b.size}")
    keep = ~(np.isnan(a) | np.isnan(b))
    a, b = a[keep], b[keep]
    both_inf = np.isinf(a) & np.isinf(b) & (np.sign(a) == np.sign(b))
    with np.errstate(invalid="ignore"):
        d = np.where(both_inf, 0.0, a - b)
    return d


def rank_biserial(x: ArrayLike, y: ArrayLike) -> float:
    """Matched-pairs rank-biserial correlation of ``d = x - y`` (Kerby 2014), in ``[-1, 1]``.

    Zero differences are dropped (as in the Wilcoxon 'wilcox' zero method), the rest ranked by ``|d|``
    with ties averaged; ``r = (R+ - R-) / (R+ + R-)``, ``R+`` the rank sum of positive differences.
    ``r > 0``: ``x`` tends to be larger than ``y``. ``nan`` when no nonzero difference is left.
    """
    d = signed_rank_safe(paired_differences(x, y))
    d = d[d != 0]
    if d.size == 0:
        return math.nan
    r = _st.rankdata(np.abs(d))
    rp, rm = float(r[d > 0].sum()), float(r[d < 0].sum())
    return (rp - rm) / (rp + rm)


@dataclass(frozen=True)
class PairedTest:
    """Result of :func:`wilcoxon_paired`. ``statistic``/``pvalue``/``effect`` are ``nan`` when the test is
    not defined, and ``note`` says why ("n < 2", "all differences zero")."""

    n_pairs: int          # pairs with both values present
    n_nonzero: int        # pairs with a nonzero difference (those the test uses)
    statistic: float      # scipy's statistic: min(R+, R-) for the two-sided test
    pvalue: float         # two-sided
    effect: float         # matched-pairs rank-biserial r of x - y
    median_diff: float    # median of x - y over all pairs (inf when more than half of them are +inf)
    note: str = ""

    @property
    def defined(self) -> bool:
        return not math.isnan(self.pvalue)


def wilcoxon_paired(x: ArrayLike, y: ArrayLike) -> PairedTest:
    """Two-sided Wilcoxon signed-rank test of paired samples ``x``, ``y`` (1-D, same length).

    scipy.stats.wilcoxon with ``zero_method='wilcox'`` (zero differences dropped) and ``method='auto'``
    (exact null distribution for small samples without ties, normal approximation otherwise). Infinite
    values (worst outcomes) are handled through :func:`signed_rank_safe`, exact for a rank test. Fewer than
    two pairs, or no nonzero difference, give an undefined result instead of an exception.
    """
    d_all = paired_differences(x, y)
    n = int(d_all.size)
    d = signed_rank_safe(d_all)
    nz = int(np.count_nonzero(d))
    med = quantile(d_all, 0.5) if n else math.nan
    if n < 2:
        return PairedTest(n, nz, math.nan, math.nan, math.nan, med, "n < 2")
    if nz == 0:
        return PairedTest(n, 0, math.nan, math.nan, math.nan, med, "all differences zero")
    with warnings.catch_warnings():
        # scipy warns on ties/zeros when it falls back to the normal approximation; that is expected.
        warnings.simplefilter("ignore")
        res = _st.wilcoxon(d, zero_method="wilcox", method="auto")
    return PairedTest(n, nz, float(res.statistic), float(res.pvalue), rank_biserial(x, y), med)


def average_ranks(values: ArrayLike) -> NDArray[np.float64]:
    """Mean rank of every column of a ``(blocks, arms)`` matrix, ranking within each row (block).

    Rank 1 is the smallest (best) value; ties get the average of the ranks they span; ``+inf`` ranks last.
    Shape ``(arms,)``. Rows containing ``nan`` must be removed by the caller.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"average_ranks: need a (blocks, arms) matrix, got shape {v.shape}")
    if v.shape[0] == 0:
        return np.full(v.shape[1], np.nan)
    if np.isnan(v).any():
        raise ValueError("average_ranks: the matrix contains nan; keep only complete blocks")
    return _st.rankdata(v, axis=1).mean(axis=0)


@dataclass(frozen=True)
class FriedmanResult:
    """Result of :func:`friedman`: ``statistic``/``pvalue`` ``nan`` (with ``note``) when undefined."""

    n_blocks: int
    n_arms: int
    statistic: float
    pvalue: float
    mean_ranks: NDArray[np.float64]
    note: str = ""


def friedman(values: ArrayLike) -> FriedmanResult:
    """Friedman test on a complete ``(blocks, arms)`` matrix (smaller is better for the ranks).

    scipy.stats.friedmanchisquare (chi-square approximation, tie-corrected) on the columns, plus
    :func:`average_ranks`. Undefined (``nan`` with a note) for fewer than 3 arms (scipy's requirement;
    with two arms use the Wilcoxon test), fewer than 2 blocks, or when every block is one big tie.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"friedman: need a (blocks, arms) matrix, got shape {v.shape}")
    n, k = v.shape
    ranks = average_ranks(v) if n else np.full(k, np.nan)
    if k < 3:
        return FriedmanResult(n, k, math.nan, math.nan, ranks, "needs >= 3 arms")
    if n < 2:
        return FriedmanResult(n, k, math.nan, math.nan, ranks, "needs >= 2 complete blocks")
    # Ranks are what the test uses; ranking first turns +inf into a finite rank.
    r = _st.rankdata(v, axis=1)
    if np.all(r == r[:, :1]):
        return FriedmanResult(n, k, math.nan, math.nan, ranks, "every block is a tie")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = _st.friedmanchisquare(*r.T)
    return FriedmanResult(n, k, float(res.statistic), float(res.pvalue), ranks)


def quantile(values: ArrayLike, q: float) -> float:
    """The ``q`` quantile of ``values`` (``nan`` dropped) by linear interpolation between order statistics
    (numpy's default, Hyndman-Fan type 7), allowing ``+inf``: where the interpolation touches an
    infinite order statistic the result is ``inf``. Empty input gives ``nan``."""
    v = np.sort(np.asarray(values, dtype=float).ravel())
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    h = (v.size - 1) * q
    lo = int(math.floor(h))
    hi = min(lo + 1, v.size - 1)
    frac = h - lo
    if frac == 0 or v[lo] == v[hi]:
        return float(v[lo])
    if np.isinf(v[lo]) or np.isinf(v[hi]):
        return float(v[hi]) if np.isinf(v[hi]) else float(v[lo])
    return float(v[lo] + frac * (v[hi] - v[lo]))


def median_iqr(values: ArrayLike) -> tuple[float, float, float]:
    """``(median, q25, q75)`` of ``values`` with :func:`quantile` (``nan`` dropped, ``+inf`` allowed)."""
    return (quantile(values, 0.5), quantile(values, 0.25), quantile(values, 0.75))


def step_interp(x: ArrayLike, y: ArrayLike, grid: ArrayLike) -> NDArray[np.float64]:
    """Best-so-far value at each ``grid`` point: ``y[i]`` of the last record with ``x[i] <= grid``.

    ``x`` (evaluations, nondecreasing) and ``y`` have shape ``(m,)``; the output has the shape of
    ``grid``, ``nan`` before the first record. The value of a record holds until the next one, as a
    best-so-far curve does; beyond the last record the final value holds.
    """
    xs = np.asarray(x, dtype=float).ravel()
    ys = np.asarray(y, dtype=float).ravel()
    g = np.asarray(grid, dtype=float)
    if xs.size != ys.size:
        raise ValueError(f"step_interp: x and y differ in length ({xs.size}, {ys.size})")
    if xs.size and np.any(np.diff(xs) < 0):
        raise ValueError("step_interp: x must be nondecreasing")
    idx = np.searchsorted(xs, g, side="right") - 1
    out = np.where(idx >= 0, ys[np.clip(idx, 0, None)] if ys.size else np.nan, np.nan)
    return out.astype(float)


def runtime_ecdf(runtimes: Sequence[float] | ArrayLike, budgets: ArrayLike) -> NDArray[np.float64]:
    """Fraction of runs that reached a target within each budget (COCO's runtime ECDF).

    ``runtimes`` has shape ``(runs,)``: evaluations at which each run first reached the target, ``inf``
    for a run that never did (it stays in the denominator). Output has the shape of ``budgets``:
    ``#{runs with runtime <= b} / runs``; ``nan`` when there are no runs.
    """
    r = np.sort(np.asarray(runtimes, dtype=float).ravel())
    b = np.asarray(budgets, dtype=float)
    if r.size == 0:
        return np.full(b.shape, np.nan)
    return np.searchsorted(r, b, side="right") / r.size


# --- calibration of predicted probabilities -----------------------------------------------------------


def brier_score(predicted: ArrayLike, outcome: ArrayLike) -> float:
    """Mean squared difference between predicted probabilities and 0/1 outcomes (0 is perfect; always
    predicting the base rate b scores b (1 - b)); ``nan`` with no pair."""
    p = np.asarray(predicted, dtype=float)
    y = np.asarray(outcome, dtype=float)
    return float(np.mean((p - y) ** 2)) if p.size else math.nan


def reliability_table(predicted: ArrayLike, outcome: ArrayLike,
                      edges: Sequence[float] = (0.0, 0.01, 0.05, 0.1, 0.2, 0.5, 1.0),
                      confidence: float = 0.95) -> list[dict[str, float]]:
    """Predicted probability against observed frequency, bin by bin: for each bin ``[lo, hi)`` of the
    predictions (the last bin includes 1) the count, the mean prediction, the observed rate of the
    outcome and its Wilson interval. A calibrated predictor's observed rates fall within the intervals
    around its mean predictions. Bins without a prediction are left out."""
    p = np.asarray(predicted, dtype=float)
    y = np.asarray(outcome, dtype=float)
    rows = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = i == len(edges) - 2
        inside = (p >= lo) & ((p <= hi) if last else (p < hi))
        n = int(inside.sum())
        if not n:
            continue
        k = int(y[inside].sum())
        low, high = wilson_interval(k, n, confidence)
        rows.append({"bin_low": float(lo), "bin_high": float(hi), "n": n,
                     "mean_predicted": float(p[inside].mean()), "observed": k / n,
                     "observed_ci_low": low, "observed_ci_high": high})
    return rows
