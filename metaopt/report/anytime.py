"""Anytime performance from ``convergence.csv`` (the plan at t = 0 of a mission, or the static solve):
best-so-far curves on a common evaluation grid, and COCO-style runtimes to target gaps with their ECDFs
and average runtimes (aRT).

The gap of a record is ``(best feasible objective - reference) / |reference|`` (the absolute difference
when the reference is 0). The reference of a group is, in this order: ``--lower-bound``; the problem's
known optimum (result.json's ``optimum_value``, benchmark functions); the largest lower bound a run
recorded for the plan at t = 0 (the convex reference); the best feasible objective any job reached (not
a bound: that job's gap is 0 by definition, and the report says so).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from metaopt import stats
from metaopt.report.arms import Arm
from metaopt.report.jobs import JobRecord
from metaopt.report.metrics import gap, num
from metaopt.report.tables import fmt, markdown, t0_lower_bound
from metaopt.run_files import Convergence

DEFAULT_TARGETS = (0.1, 0.01, 0.001)


@dataclass(frozen=True)
class Reference:
    """What gaps are measured against in a group, and where it came from. ``is_bound``: a lower bound
    or the known optimum (a feasible point's gap is then >= 0)."""

    value: float
    source: str
    is_bound: bool


def reference(jobs: Sequence[JobRecord], lower_bound: float | None) -> Reference:
    """The gap reference of a group's jobs (see the module docstring)."""
    if lower_bound is not None:
        return Reference(float(lower_bound), "--lower-bound", True)
    optima = {num(j.result.get("optimum_value")) for j in jobs}
    if len(optima) == 1 and math.isfinite(next(iter(optima))):
        return Reference(next(iter(optima)), "known optimum of the problem", True)
    lbs = [lb for lb in (t0_lower_bound(j) for j in jobs) if math.isfinite(lb)]
    if lbs:
        return Reference(max(lbs), f"convex lower bound (largest of {len(lbs)} run(s))", True)
    best = math.inf
    for j in jobs:
        c = j.run.convergence if j.run is not None else None
        if c is not None and c.evaluations.size:
            best = min(best, float(np.min(c.feasible_objective())))
    if math.isfinite(best):
        return Reference(best, "best feasible objective observed (no lower bound or known optimum)", False)
    return Reference(math.nan, "no feasible point in any job and no lower bound: gaps are undefined and no "
                     "run reaches any target", False)


def gaps(conv: Convergence, ref: float) -> NDArray[np.float64]:
    """The gap of every record (``inf`` where the best point is infeasible), shape ``(records,)``."""
    with np.errstate(invalid="ignore"):
        return gap(conv.feasible_objective(), ref)


def runtime_to_target(conv: Convergence, ref: float, target: float) -> float:
    """Evaluations at the first record whose best point is feasible with gap <= ``target``; ``inf``
    when the run never got there."""
    if not math.isfinite(ref):
        return math.inf
    hit = np.flatnonzero(gaps(conv, ref) <= target)
    return float(conv.evaluations[hit[0]]) if hit.size else math.inf


def evaluation_grid(convs: Sequence[Convergence], points: int = 120) -> NDArray[np.float64]:
    """Common log-spaced evaluation grid, shape ``(points,)`` at most, from the earliest first record to
    the largest final record."""
    if not convs:
        return np.array([])
    lo = max(1.0, min(float(c.evaluations[0]) for c in convs))
    hi = max(1.0, max(float(c.evaluations[-1]) for c in convs))
    if hi <= lo:
        return np.array([lo])
    return np.unique(np.geomspace(lo, hi, points))


def _convergences(arm: Arm) -> list[Convergence]:
    return [j.run.convergence for j in arm.jobs if j.run is not None and j.run.convergence is not None]


def arm_curves(arm: Arm, grid: NDArray[np.float64],
               ref: float | None = None) -> dict[str, NDArray[np.float64]]:
    """Median and interquartile band across the arm's runs on ``grid`` of the best feasible objective
    (or, with ``ref``, of its gap to ``ref``).

    Each run is step-interpolated (its best so far holds until its next record, and after its last);
    before its first feasible point a run counts as ``+inf`` (worse than any feasible value), so the
    median is ``inf`` while more than half of the runs have no feasible point. Arrays of shape
    ``(grid,)``: ``median``, ``q25``, ``q75``, ``feasible`` (fraction of runs feasible), ``runs``.
    """
    ys = []
    for c in _convergences(arm):
        y = stats.step_interp(c.evaluations, c.feasible_objective() if ref is None else gaps(c, ref), grid)
        ys.append(np.where(np.isnan(y), np.inf, y))
    if not ys:
        nan = np.full(grid.shape, np.nan)
        return {"median": nan, "q25": nan, "q75": nan, "feasible": nan, "runs": np.zeros(grid.shape)}
    Y = np.array(ys)

    def q(p: float) -> NDArray[np.float64]:
        return np.array([stats.quantile(Y[:, i], p) for i in range(Y.shape[1])])

    return {"median": q(0.5), "q25": q(0.25), "q75": q(0.75), "feasible": np.isfinite(Y).mean(axis=0),
            "runs": np.full(grid.shape, float(len(ys)))}


@dataclass
class Anytime:
    """Everything computed about one group's convergence records."""

    group: str
    grid: NDArray[np.float64]
    targets: tuple[float, ...]
    ref: Reference
    curves: dict[str, dict[str, NDArray[np.float64]]]      # arm -> median/q25/q75/feasible, (grid,)
    gap_curves: dict[str, dict[str, NDArray[np.float64]]]  # the same of the gap (reference a bound)
    ecdf: dict[str, dict[float, NDArray[np.float64]]]      # arm -> target -> fraction, (grid,)
    runtimes: dict[str, dict[float, NDArray[np.float64]]]  # arm -> target -> (runs,) evaluations
    spent: dict[str, NDArray[np.float64]]                  # arm -> (runs,) final evaluations


def anytime(group: str, arms: Sequence[Arm], targets: Sequence[float], lower_bound: float | None) -> Anytime:
    """Convergence curves and runtime ECDFs of one group's arms."""
    grid = evaluation_grid([c for a in arms for c in _convergences(a)])
    ref = reference([j for a in arms for j in a.jobs], lower_bound)
    at = Anytime(group, grid, tuple(targets), ref, {}, {}, {}, {}, {})
    for a in arms:
        convs = _convergences(a)
        if not convs:
            continue
        at.curves[a.label] = arm_curves(a, grid)
        if ref.is_bound:
            at.gap_curves[a.label] = arm_curves(a, grid, ref.value)
        at.runtimes[a.label] = {t: np.array([runtime_to_target(c, ref.value, t) for c in convs])
                                for t in targets}
        at.ecdf[a.label] = {t: stats.runtime_ecdf(rt, grid) for t, rt in at.runtimes[a.label].items()}
        at.spent[a.label] = np.array([float(c.evaluations[-1]) for c in convs])
    return at


def anytime_table(ats: Sequence[Anytime]) -> pd.DataFrame:
    """``anytime.csv``: per group, arm and target: runs, how many reached it, the median evaluations to
    it (of those that did), and COCO's aRT = evaluations spent by all runs (to the target, or in full
    when missed) divided by the number of runs that reached it."""
    rows = []
    for at in ats:
        for arm, per_t in at.runtimes.items():
            for t, rt in per_t.items():
                reached = np.isfinite(rt)
                k = int(reached.sum())
                spent = np.where(reached, rt, at.spent[arm])
                median = stats.quantile(rt[reached], 0.5) if k else math.nan
                rows.append({"group": at.group, "arm": arm, "target_gap": t, "runs": int(rt.size),
                             "reached": k, "fraction": k / rt.size if rt.size else math.nan,
                             "median_evaluations_reached": median,
                             "aRT": float(spent.sum()) / k if k else math.inf})
    return pd.DataFrame(rows)


def curve_tables(ats: Sequence[Anytime]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``convergence_grid.csv`` and ``ecdf.csv``: long-format rows, one per group, arm (and target) and
    grid point."""
    conv, ecdf = [], []
    for at in ats:
        for arm, c in at.curves.items():
            g = at.gap_curves.get(arm)
            for i, e in enumerate(at.grid):
                row = {"group": at.group, "arm": arm, "evaluations": float(e), "median": c["median"][i],
                       "q25": c["q25"][i], "q75": c["q75"][i], "feasible_fraction": c["feasible"][i],
                       "runs": int(c["runs"][i])}
                if g is not None:
                    row.update({"gap_median": g["median"][i], "gap_q25": g["q25"][i], "gap_q75": g["q75"][i]})
                conv.append(row)
        for arm, per_t in at.ecdf.items():
            for t, f in per_t.items():
                ecdf.extend({"group": at.group, "arm": arm, "target_gap": t, "evaluations": float(e),
                             "fraction": f[i]} for i, e in enumerate(at.grid))
    return pd.DataFrame(conv), pd.DataFrame(ecdf)


def reference_statement(ats: Sequence[Anytime]) -> str:
    """One line per group saying what the gap is measured against."""
    lines = []
    for at in ats:
        r = at.ref
        if math.isnan(r.value):
            lines.append(f"- `{at.group}`: {r.source}.")
            continue
        note = "" if r.is_bound else (" NOTE: this is not a lower bound; gaps are relative to the best "
                                      "solution found by any job, which has gap 0 by definition.")
        if r.value == 0:
            note += " The reference is 0: the gap is the absolute difference."
        lines.append(f"- `{at.group}`: reference {fmt(r.value, 10)} from the {r.source}.{note}")
    return ("Gap = (best feasible objective - reference) / |reference|, of the plan at t = 0 (missions) or "
            "of the solve (static problems).\n\n" + "\n".join(lines) + "\n")


def anytime_markdown(ats: Sequence[Anytime], table: pd.DataFrame) -> str:
    """Runtime-to-target table and how the reference was chosen."""
    out = reference_statement(ats) + "\n"
    if not table.empty:
        cells = pd.DataFrame({
            "arm": "`" + table["arm"] + "`", "target gap": table["target_gap"].map(lambda v: fmt(v, 3)),
            "reached": table["reached"].astype(str) + "/" + table["runs"].astype(str),
            "median evaluations (reached)": table["median_evaluations_reached"].map(fmt),
            "aRT": table["aRT"].map(fmt)})
        if table["group"].nunique() > 1:
            cells.insert(0, "group", table["group"])
        out += markdown(cells)
    return out + ("\naRT (COCO's average runtime): evaluations spent by all runs, up to the target or in "
                  "full when they missed it, divided by the number of runs that reached it; inf when none "
                  "did.\n")


def anytimes(groups: Mapping[str, Sequence[Arm]], targets: Sequence[float],
             lower_bound: float | None) -> list[Anytime]:
    return [anytime(g, arms, targets, lower_bound) for g, arms in groups.items()]
