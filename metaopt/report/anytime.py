"""Anytime performance from ``convergence.csv`` (the plan at t = 0 of a mission, or the static solve):
best-so-far curves on a common evaluation grid, and COCO-style runtimes to targets with their ECDFs and
average runtimes (aRT), per group (one problem identity).

The reference of a group is, in this order: ``--lower-bound``; the problem's declared optimum
(result.json's ``optimum_value``: the problem's ``optimum_value`` attribute); the largest lower bound a
run recorded for the plan at t = 0 (the convex reference); the best feasible objective any job reached
(not a bound: that job reaches every target by definition, and the report says so).

How far a record is from the reference, and the targets, depend on what the reference is:

- a declared optimum (exact): the precision ``f - f_opt`` against COCO's targets, ``10^2 ... 10^-8``
  (:data:`COCO_TARGETS`, 51 log-spaced; tables show the decades, :data:`DECADE_TARGETS`). Absolute
  targets are COCO's choice, and they stay meaningful when the optimum is 0 (where a relative gap is
  not);
- otherwise (a bound or the best value seen, not exact, on a problem of its own scale, such as a plan's
  cost in metres): the relative gap ``(f - ref) / |ref|`` (the absolute difference when ``ref`` is 0)
  against :data:`DEFAULT_TARGETS` and ``--target-gap``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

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
COCO_TARGETS = tuple(float(t) for t in 10.0 ** np.linspace(2, -8, 51))
DECADE_TARGETS = tuple(float(10.0 ** e) for e in range(2, -9, -1))
ABSOLUTE, RELATIVE = "f - f_opt", "relative gap"


@dataclass(frozen=True)
class Reference:
    """What a group is measured against, and where it came from. ``is_bound``: a lower bound or the
    declared optimum (a feasible point's gap is then >= 0); ``precision``: :data:`ABSOLUTE` for a
    declared optimum, :data:`RELATIVE` otherwise."""

    value: float
    source: str
    is_bound: bool
    precision: str = RELATIVE


def reference(jobs: Sequence[JobRecord], lower_bound: float | None) -> Reference:
    """The reference of a group's jobs (see the module docstring)."""
    if lower_bound is not None:
        return Reference(float(lower_bound), "--lower-bound", True)
    optima = {num(j.result.get("optimum_value")) for j in jobs}
    if len(optima) == 1 and math.isfinite(next(iter(optima))):
        return Reference(next(iter(optima)), "declared optimum of the problem", True, ABSOLUTE)
    differ = (f" (its jobs declare {len(optima)} different optima: none is used)"
              if len({o for o in optima if math.isfinite(o)}) > 1 else "")
    lbs = [lb for lb in (t0_lower_bound(j) for j in jobs) if math.isfinite(lb)]
    if lbs:
        return Reference(max(lbs), f"convex lower bound (largest of {len(lbs)} run(s)){differ}", True)
    best = math.inf
    for j in jobs:
        c = j.run.convergence if j.run is not None else None
        if c is not None and c.evaluations.size:
            best = min(best, float(np.min(c.feasible_objective())))
    if math.isfinite(best):
        return Reference(best, f"best feasible objective observed (no declared optimum or lower bound)"
                         f"{differ}", False)
    return Reference(math.nan, "no feasible point in any job and no lower bound: gaps are undefined and no "
                     "run reaches any target", False)


def precision(values: NDArray[np.float64] | float, ref: Reference | float,
              kind: str = RELATIVE) -> NDArray[np.float64]:
    """``f - ref`` (:data:`ABSOLUTE`) or the relative gap (:data:`RELATIVE`) of ``values``; the kind is
    the reference's when a :class:`Reference` is given."""
    if isinstance(ref, Reference):
        kind, ref = ref.precision, ref.value
    with np.errstate(invalid="ignore"):
        return np.asarray(values, float) - ref if kind == ABSOLUTE else gap(np.asarray(values, float), ref)


def gaps(conv: Convergence, ref: Reference | float) -> NDArray[np.float64]:
    """The precision of every record (``inf`` where the best point is infeasible), shape ``(records,)``."""
    return precision(conv.feasible_objective(), ref)


def runtime_to_target(conv: Convergence, ref: Reference | float, target: float) -> float:
    """Evaluations at the first record whose best point is feasible with precision <= ``target``;
    ``inf`` when the run never got there."""
    if not math.isfinite(ref.value if isinstance(ref, Reference) else ref):
        return math.inf
    hit = np.flatnonzero(gaps(conv, ref) <= target)
    return float(conv.evaluations[hit[0]]) if hit.size else math.inf


def targets_for(ref: Reference, target_gap: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(table targets, all targets)`` of a group: the decades and COCO's 51 for a declared optimum,
    :data:`DEFAULT_TARGETS` with ``target_gap`` (both) otherwise."""
    if ref.precision == ABSOLUTE:
        return DECADE_TARGETS, COCO_TARGETS
    t = tuple(sorted({*DEFAULT_TARGETS, float(target_gap)}, reverse=True))
    return t, t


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
               ref: Reference | float | None = None) -> dict[str, NDArray[np.float64]]:
    """Median and interquartile band across the arm's runs on ``grid`` of the best feasible objective
    (or, with ``ref``, of its precision: a float is a relative gap).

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
    targets: tuple[float, ...]  # those of the tables and the per-target panels
    ref: Reference
    curves: dict[str, dict[str, NDArray[np.float64]]]      # arm -> median/q25/q75/feasible, (grid,)
    gap_curves: dict[str, dict[str, NDArray[np.float64]]]  # the same of the precision (reference a bound)
    ecdf: dict[str, dict[float, NDArray[np.float64]]]      # arm -> target -> fraction, (grid,)
    runtimes: dict[str, dict[float, NDArray[np.float64]]]  # arm -> target -> (runs,) evaluations
    spent: dict[str, NDArray[np.float64]]                  # arm -> (runs,) final evaluations
    all_targets: tuple[float, ...] = ()                     # every target (COCO's 51 for an optimum)
    ecdf_all: dict[str, NDArray[np.float64]] = field(default_factory=dict)  # arm -> over all targets
    constrained: bool = True  # some record of the group has a violation

    @property
    def precision(self) -> str:
        return self.ref.precision


def anytime(group: str, arms: Sequence[Arm], target_gap: float, lower_bound: float | None) -> Anytime:
    """Convergence curves and runtime ECDFs of one group's arms."""
    convs_all = [c for a in arms for c in _convergences(a)]
    grid = evaluation_grid(convs_all)
    ref = reference([j for a in arms for j in a.jobs], lower_bound)
    shown, every = targets_for(ref, target_gap)
    constrained = any(bool(np.any(c.best_violation > 0)) for c in convs_all)
    at = Anytime(group, grid, shown, ref, {}, {}, {}, {}, {}, every, {}, constrained)
    for a in arms:
        convs = _convergences(a)
        if not convs:
            continue
        at.curves[a.label] = arm_curves(a, grid)
        if ref.is_bound:
            at.gap_curves[a.label] = arm_curves(a, grid, ref)
        rt = {t: np.array([runtime_to_target(c, ref, t) for c in convs]) for t in sorted({*shown, *every})}
        at.runtimes[a.label] = {t: rt[t] for t in shown}
        at.ecdf[a.label] = {t: stats.runtime_ecdf(rt[t], grid) for t in shown}
        at.ecdf_all[a.label] = np.mean([stats.runtime_ecdf(rt[t], grid) for t in every], axis=0)
        at.spent[a.label] = np.array([float(c.evaluations[-1]) for c in convs])
    return at


def anytime_table(ats: Sequence[Anytime]) -> pd.DataFrame:
    """``anytime.csv``: per group, arm and target: the kind of precision, runs, how many reached it, the
    median evaluations to it (of those that did), and COCO's aRT = evaluations spent by all runs (to the
    target, or in full when missed) divided by the number of runs that reached it."""
    rows = []
    for at in ats:
        for arm, per_t in at.runtimes.items():
            for t, rt in per_t.items():
                reached = np.isfinite(rt)
                k = int(reached.sum())
                spent = np.where(reached, rt, at.spent[arm])
                median = stats.quantile(rt[reached], 0.5) if k else math.nan
                rows.append({"group": at.group, "arm": arm, "precision": at.precision, "target": t,
                             "runs": int(rt.size), "reached": k,
                             "fraction": k / rt.size if rt.size else math.nan,
                             "median_evaluations_reached": median,
                             "aRT": float(spent.sum()) / k if k else math.inf})
    return pd.DataFrame(rows)


def curve_tables(ats: Sequence[Anytime]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``convergence_grid.csv`` and ``ecdf.csv``: long-format rows, one per group, arm (and target) and
    grid point; ``ecdf.csv``'s rows with ``target`` ``all`` are the ECDF over every target of the group
    (COCO's 51 for a declared optimum)."""
    conv, ecdf = [], []
    for at in ats:
        for arm, c in at.curves.items():
            g = at.gap_curves.get(arm)
            for i, e in enumerate(at.grid):
                row = {"group": at.group, "arm": arm, "evaluations": float(e), "median": c["median"][i],
                       "q25": c["q25"][i], "q75": c["q75"][i], "feasible_fraction": c["feasible"][i],
                       "runs": int(c["runs"][i])}
                if g is not None:
                    row.update({"precision": at.precision, "gap_median": g["median"][i],
                                "gap_q25": g["q25"][i], "gap_q75": g["q75"][i]})
                conv.append(row)
        for arm, per_t in at.ecdf.items():
            for t, f in [*per_t.items(), ("all", at.ecdf_all[arm])]:
                ecdf.extend({"group": at.group, "arm": arm, "precision": at.precision, "target": t,
                             "evaluations": float(e), "fraction": f[i]} for i, e in enumerate(at.grid))
    return pd.DataFrame(conv), pd.DataFrame(ecdf)


def reference_statement(ats: Sequence[Anytime]) -> str:
    """One line per group saying what it is measured against and how."""
    lines = []
    for at in ats:
        r = at.ref
        if math.isnan(r.value):
            lines.append(f"- `{at.group}`: {r.source}.")
            continue
        if r.precision == ABSOLUTE:
            how = "precision f - f_opt, targets 1e2 ... 1e-8 (COCO's)"
        else:
            how = "relative gap (f - ref) / |ref|" + (" (the absolute difference: ref is 0)" if r.value == 0
                                                     else "")
        note = "" if r.is_bound else (" NOTE: this is not a lower bound but the best solution any job found, "
                                      "which reaches every target by definition.")
        lines.append(f"- `{at.group}`: reference {fmt(r.value, 10)}, the {r.source}; {how}.{note}")
    return ("Each group is measured against its own reference, for the plan at t = 0 (missions) or the solve "
            "(static problems):\n\n" + "\n".join(lines) + "\n")


def anytime_markdown(ats: Sequence[Anytime], table: pd.DataFrame) -> str:
    """How each group's reference was chosen, then per kind of precision a table: one row per arm of a
    group, one column per target, cells ``reached/runs (aRT)``."""
    out = reference_statement(ats) + "\n"
    for kind in dict.fromkeys(table["precision"]) if not table.empty else []:
        rows = table[table["precision"] == kind]
        cells = []
        for (g, arm), r in rows.groupby(["group", "arm"], sort=False):
            c = {"group": g, "arm": f"`{arm}`"}
            c.update({f"{t:g}": f"{k}/{n} ({fmt(a)})" for t, k, n, a in
                      zip(r["target"], r["reached"], r["runs"], r["aRT"], strict=True)})
            cells.append(c)
        df = pd.DataFrame(cells).fillna("")
        if df["group"].nunique() == 1:
            df = df.drop(columns="group")
        out += f"Targets of {kind}:\n\n" + markdown(df) + "\n"
    return out + ("Cells: runs that reached the target / runs (aRT, COCO's average runtime: evaluations "
                  "spent by all runs, up to the target or in full when they missed it, divided by the "
                  "number of runs that reached it; inf when none did).\n")


def anytimes(groups: Mapping[str, Sequence[Arm]], target_gap: float,
             lower_bound: float | None) -> list[Anytime]:
    return [anytime(g, arms, target_gap, lower_bound) for g, arms in groups.items()]
