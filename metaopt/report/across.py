"""Results across problems, aggregated explicitly: jobs of different problem identities are never pooled,
paired or tested together; what the report says across problems is one of these two aggregates, labelled
as such.

- **Ranks over problems** (per task kind with two or more groups): the arms are the labels that ran on
  every group of that kind (the others are listed as left out); each arm's *median* of the task's main
  metric (:attr:`metaopt.task.Task.main_metric`) over its jobs in a group is one cell, the groups are
  the blocks; ranks within a block (1 = lowest = best, ties averaged, ``inf`` worst) and their average
  over the blocks; the Friedman test on that (blocks, arms) matrix (:func:`metaopt.stats.friedman`:
  three or more arms, two or more complete blocks).
- **ECDFs over problems** (per kind of precision, see :mod:`metaopt.report.anytime`): the same arms and
  groups; for a budget ``b``, the fraction of (run, target) pairs a run reached within ``b x dimension``
  evaluations (``b`` evaluations when some group has no dimension), averaged over the groups with equal
  weight (COCO's aggregation over functions). Targets are each group's own: ``f - f_opt`` against
  10^2 ... 10^-8 where the problem declares its optimum, else the relative gap to its reference.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from metaopt import stats
from metaopt.registry import task_class
from metaopt.report.anytime import ABSOLUTE, Anytime, runtime_to_target
from metaopt.report.arms import Arm
from metaopt.report.identity import dimension
from metaopt.report.metrics import Metric, derive
from metaopt.report.tables import arm_kind, fmt, fmt_p, markdown


def main_metric(kind: str) -> Metric | None:
    """The metric task ``kind`` is aggregated by: its ``main_metric``, else its first tested continuous
    metric."""
    task = task_class(kind)
    ms = {m.name: m for m in task.metrics}
    if task.main_metric in ms:
        return ms[task.main_metric]
    return next((m for m in task.metrics if m.test and m.kind == "continuous"), None)


def _common(groups: Mapping[str, Sequence[Arm]], names: Sequence[str]) -> tuple[list[str], list[str]]:
    """``(labels on every group, labels on some only)``, in arm order."""
    order: list[str] = []
    for g in names:
        order.extend(a.label for a in groups[g] if a.label not in order)
    every = [lab for lab in order if all(any(a.label == lab for a in groups[g]) for g in names)]
    return every, [lab for lab in order if lab not in every]


def _arm(groups: Mapping[str, Sequence[Arm]], group: str, label: str) -> Arm:
    return next(a for a in groups[group] if a.label == label)


@dataclass
class AcrossRanks:
    """The ranks of one task kind's arms over its problems (see the module docstring)."""

    kind: str
    metric: Metric
    groups: list[str]  # the blocks, those with every arm's value
    arms: list[str]
    left_out: list[str]  # labels that did not run on every group
    incomplete: list[str]  # groups left out: some arm has no value there
    medians: NDArray[np.float64]  # (groups, arms)
    result: stats.FriedmanResult | None


def across_ranks(groups: Mapping[str, Sequence[Arm]]) -> list[AcrossRanks]:
    """One :class:`AcrossRanks` per task kind that has two or more groups."""
    by_kind: dict[str, list[str]] = {}
    for g, arms in groups.items():
        by_kind.setdefault(arm_kind(arms[0]), []).append(g)
    out = []
    for kind, names in by_kind.items():
        metric = main_metric(kind)
        if len(names) < 2 or metric is None:
            continue
        labels, left = _common(groups, names)
        rows, used, incomplete = [], [], []
        for g in names:
            row = []
            for lab in labels:
                v = np.array([derive(j.result).get(metric.name, math.nan) for j in _arm(groups, g, lab).jobs])
                row.append(stats.quantile(v, 0.5))
            if row and not any(math.isnan(x) for x in row):
                rows.append(row)
                used.append(g)
            else:
                incomplete.append(g)
        mat = np.array(rows, dtype=float).reshape(len(rows), len(labels))
        res = stats.friedman(mat) if labels else None
        out.append(AcrossRanks(kind, metric, used, labels, left, incomplete, mat, res))
    return out


def ranks_table(ars: Sequence[AcrossRanks]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(across_problems.csv, across_ranks.csv)``: one row per task kind (the Friedman test over
    problems), and one per kind, group and arm (its median and rank there) plus, with group
    ``average``, each arm's average rank."""
    tests, ranks = [], []
    for a in ars:
        r = a.result
        tests.append({"kind": a.kind, "metric": a.metric.name, "statistic_per_problem": "median",
                      "problems": len(a.groups), "arms": len(a.arms),
                      "chi2": r.statistic if r else math.nan, "p": r.pvalue if r else math.nan,
                      "note": r.note if r else "no arm ran on every problem",
                      "arms_left_out": ", ".join(a.left_out), "problems_left_out": ", ".join(a.incomplete)})
        if not a.arms or not a.groups:
            continue
        within = np.array([stats.average_ranks(row[None, :]) for row in a.medians])
        for gi, g in enumerate(a.groups):
            ranks.extend({"kind": a.kind, "metric": a.metric.name, "group": g, "arm": lab,
                          "median": a.medians[gi, ai], "rank": within[gi, ai]}
                         for ai, lab in enumerate(a.arms))
        ranks.extend({"kind": a.kind, "metric": a.metric.name, "group": "average", "arm": lab,
                      "median": math.nan, "rank": float(r.mean_ranks[ai])} for ai, lab in enumerate(a.arms))
    return pd.DataFrame(tests), pd.DataFrame(ranks)


@dataclass
class AcrossEcdf:
    """The runtime ECDF of arms over problems of one kind of precision (see the module docstring)."""

    precision: str
    groups: list[str]
    arms: list[str]
    left_out: list[str]
    per_dimension: bool  # the budget axis is evaluations / dimension
    targets: int  # targets per problem (the largest count)
    grid: NDArray[np.float64]
    fraction: dict[str, NDArray[np.float64]]


def across_ecdfs(groups: Mapping[str, Sequence[Arm]], ats: Sequence[Anytime]) -> list[AcrossEcdf]:
    """One :class:`AcrossEcdf` per kind of precision that two or more groups with a reference share."""
    by_prec: dict[str, list[Anytime]] = {}
    for at in ats:
        if at.ecdf and math.isfinite(at.ref.value):
            by_prec.setdefault(at.precision, []).append(at)
    out = []
    for prec, group_ats in by_prec.items():
        if len(group_ats) < 2:
            continue
        names = [at.group for at in group_ats]
        labels, left = _common(groups, names)
        if not labels:
            continue
        dims = {at.group: dimension(groups[at.group][0].jobs[0]) for at in group_ats}
        per_dim = all(d is not None for d in dims.values())
        scale = {g: float(dims[g]) if per_dim else 1.0 for g in names}  # type: ignore[arg-type]
        runtimes: dict[tuple[str, str], list[NDArray[np.float64]]] = {}
        lo, hi = math.inf, 0.0
        for at in group_ats:
            for lab in labels:
                convs = [j.run.convergence for j in _arm(groups, at.group, lab).jobs
                         if j.run is not None and j.run.convergence is not None]
                for c in convs:
                    lo = min(lo, float(c.evaluations[0]) / scale[at.group])
                    hi = max(hi, float(c.evaluations[-1]) / scale[at.group])
                runtimes[(at.group, lab)] = [
                    np.array([runtime_to_target(c, at.ref, t) for c in convs]) / scale[at.group]
                    for t in at.all_targets]
        grid = np.unique(np.geomspace(max(lo, 1e-12), max(hi, lo * 1.0001), 120)) if hi > 0 else np.array([])
        frac = {lab: np.mean([np.mean([stats.runtime_ecdf(rt, grid) for rt in runtimes[(g, lab)]], axis=0)
                              for g in names], axis=0) for lab in labels}
        n_targets = max(len(at.all_targets) for at in group_ats)
        out.append(AcrossEcdf(prec, names, labels, left, per_dim, n_targets, grid, frac))
    return out


def ecdf_table(aes: Sequence[AcrossEcdf]) -> pd.DataFrame:
    """``ecdf_across.csv``: one row per kind of precision, arm and budget."""
    rows = []
    for ae in aes:
        col = "evaluations_per_dimension" if ae.per_dimension else "evaluations"
        for lab, f in ae.fraction.items():
            rows.extend({"precision": ae.precision, "arm": lab, "problems": len(ae.groups), "budget": col,
                         "value": float(b), "fraction": float(f[i])} for i, b in enumerate(ae.grid))
    return pd.DataFrame(rows)


def across_markdown(ars: Sequence[AcrossRanks], aes: Sequence[AcrossEcdf]) -> str:
    """The aggregates across problems, said to be aggregates."""
    if not ars and not aes:
        return ("One problem only (or no arm shared by two problems): nothing is aggregated across "
                "problems.\n")
    out = ["Jobs of different problems are never paired, tested or pooled together; what follows "
           "aggregates per-problem results explicitly (problems = groups above).", ""]
    for a in ars:
        out.append(f"**{a.kind}: ranks over {len(a.groups)} problems** of each arm's median "
                   f"`{a.metric.name}` ({a.metric.description}) per problem, 1 = best, ties averaged.")
        if a.left_out:
            out.append(f"Left out (did not run on every problem): {', '.join(f'`{x}`' for x in a.left_out)}.")
        if a.incomplete:
            out.append(f"Problems left out (an arm has no value): {', '.join(a.incomplete)}.")
        r = a.result
        if r is not None and a.groups:
            line = (f"Friedman test over problems (blocks = problems): {len(a.arms)} arms, {len(a.groups)} "
                    f"problems, chi2 = {fmt(r.statistic)}, p = {fmt_p(r.pvalue)}")
            out += ["", line + (f" (n/a: {r.note})" if r.note else "") + ".", ""]
            within = np.array([stats.average_ranks(row[None, :]) for row in a.medians])
            cells = {"arm": [f"`{lab}`" for lab in a.arms],
                     "average rank": [fmt(float(v), 3) for v in r.mean_ranks]}
            for gi, g in enumerate(a.groups):
                cells[g] = [f"{fmt(a.medians[gi, ai])} ({fmt(within[gi, ai], 2)})"
                            for ai in range(len(a.arms))]
            out += [markdown(pd.DataFrame(cells)),
                    "Cells per problem: median (rank within the problem).", ""]
    for ae in aes:
        axis = ("evaluations / dimension" if ae.per_dimension
                else "evaluations (some problem has no dimension)")
        what = ("f - f_opt against 10^2 ... 10^-8 (COCO's 51 targets)" if ae.precision == ABSOLUTE
                else "the relative gap to each problem's reference")
        left = f" Left out (did not run on every problem): {', '.join(ae.left_out)}." if ae.left_out else ""
        out += [f"**Runtime ECDF over {len(ae.groups)} problems** ({what}; budget axis: {axis}; each problem "
                f"weighs the same): figure below and `ecdf_across.csv`.{left}", ""]
    return "\n".join(out) + "\n"
