"""Figures of a report (matplotlib, Agg; each written as PNG and SVG), drawn from the jobs' files.

For every group of arms (one problem):

- ``convergence_median``: per arm, median and interquartile band over the runs of the best feasible
  objective against evaluations (of its gap to the reference on a log scale when the reference is a
  bound or the known optimum), over the fraction of runs that have a feasible point;
- ``ecdf``: runtime ECDFs (fraction of runs that reached a target gap within a budget), per target;
- static problems: ``final_quality`` (box plots of the gap to the known optimum on a log scale, or of
  the final objective);
- the figures the arms' task adds (:meth:`metaopt.task.Task.report_figures`; the UAV mission's: success
  rates, terminal times, flown paths, one seed's missions, in :mod:`metaopt.uav.report_figures`);
- ``factor_grid``: when the arms differ in exactly two factors, one panel of median convergence per
  combination, rows and columns the two factors' values.

A group's figures carry its name in the file name when the report has more than one group.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from metaopt.figures import legend_below, log_x  # noqa: E402
from metaopt.registry import task_class  # noqa: E402
from metaopt.report.anytime import Anytime  # noqa: E402
from metaopt.report.arms import Arm, display_key, fmt_value  # noqa: E402
from metaopt.report.jobs import JobRecord  # noqa: E402
from metaopt.report.tables import arm_kind, values  # noqa: E402

GAP_FLOOR = 1e-12  # a gap of exactly 0 is drawn here on a log axis


def slug(label: str) -> str:
    """A file-name-safe form of a label."""
    return re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_") or "arm"


def save(fig: Any, out: Path, name: str) -> str:
    """Write ``name``.png and ``name``.svg into ``out``; returns the PNG's file name."""
    fig.savefig(out / f"{name}.png", dpi=120)
    fig.savefig(out / f"{name}.svg")
    plt.close(fig)
    return f"{name}.png"


def arm_colours(arms: Sequence[Arm]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab10")
    return {a.label: cmap(i % 10) for i, a in enumerate(arms)}


# --- convergence and ECDF -------------------------------------------------------------------------------


def _band(ax: Any, grid: np.ndarray, c: Mapping[str, np.ndarray], colour: Any, label: str, top: float,
          floor: float | None = None) -> None:
    """Median line where finite; band from q25 to q75, an infinite q75 drawn up to ``top``."""
    lift = (lambda v: np.maximum(v, floor)) if floor is not None else (lambda v: v)
    med = np.where(np.isfinite(c["median"]), lift(c["median"]), np.nan)
    lo = np.where(np.isfinite(c["q25"]), lift(c["q25"]), np.nan)
    hi = np.where(np.isinf(c["q75"]), top, lift(c["q75"]))
    ax.step(grid, med, where="post", color=colour, label=label)
    ax.fill_between(grid, lo, hi, step="post", color=colour, alpha=0.2, where=np.isfinite(lo))


def _top(curves: Sequence[Mapping[str, np.ndarray]], log: bool) -> float:
    vals = np.concatenate([np.concatenate([c["median"], c["q25"], c["q75"]]) for c in curves]) \
        if curves else np.array([])
    fin = vals[np.isfinite(vals)]
    if fin.size == 0:
        return 1.0 if log else math.nan
    if log:
        return float(max(fin.max(), GAP_FLOOR)) * 3.0
    span = float(fin.max() - fin.min()) or abs(float(fin.max())) or 1.0
    return float(fin.max()) + 0.05 * span


def _curve_axes(ax: Any, at: Anytime, arms: Sequence[Arm], colours: Mapping[str, Any], legend: bool) -> None:
    """Median convergence of ``arms`` on ``ax`` (gap on a log scale when the reference is a bound)."""
    use_gap = at.ref.is_bound and bool(at.gap_curves)
    curves = at.gap_curves if use_gap else at.curves
    shown = [a for a in arms if a.label in curves]
    top = _top([curves[a.label] for a in shown], use_gap)
    for a in shown:
        c = curves[a.label]
        n = int(c["runs"][0])
        ever = int(round(at.curves[a.label]["feasible"][-1] * n))
        note = ("" if np.isfinite(c["median"]).any()
                else f"median never feasible; feasible runs: {ever} of {n}")
        _band(ax, at.grid, c, colours[a.label], f"{a.label} (n={n}" + (f", {note})" if note else ")")
              if legend else None, top, GAP_FLOOR if use_gap else None)
        if note and not legend and ever:
            ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", fontsize=8)
    if not any(np.nanmax(at.curves[a.label]["feasible"]) > 0 for a in shown):
        ax.text(0.5, 0.5, "no feasible point in any run", transform=ax.transAxes, ha="center")
    if use_gap:
        ax.set_yscale("log")
        ax.set_ylabel(f"gap to reference (floor {GAP_FLOOR:g})")
    else:
        ax.set_ylabel("best feasible objective")
    ax.grid(alpha=0.3)


def convergence_median_figure(at: Anytime, arms: Sequence[Arm], colours: Mapping[str, Any], out: Path,
                              name: str) -> str | None:
    """Median and interquartile band of the best feasible objective (or gap) per arm against
    evaluations, over the fraction of runs with a feasible point."""
    shown = [a for a in arms if a.label in at.curves]
    if not shown or at.grid.size == 0:
        return None
    fig, (ax, ax_f) = plt.subplots(2, 1, figsize=(7.5, 6.2), sharex=True, height_ratios=(2.2, 1.0))
    _curve_axes(ax, at, shown, colours, legend=True)
    for a in shown:
        ax_f.step(at.grid, at.curves[a.label]["feasible"], where="post", color=colours[a.label])
    ax_f.set_ylim(-0.03, 1.03)
    ax_f.set_ylabel("runs with a\nfeasible point")
    ax_f.grid(alpha=0.3)
    log_x(ax_f, at.grid[0], at.grid[-1])
    ax_f.set_xlabel("evaluations")
    ax.set_title(f"{at.group}: median and interquartile band over runs (a run without a feasible point "
                 "counts as worst)", fontsize=9)
    legend_below(fig, ax, ncol=2)
    return save(fig, out, name)


def ecdf_figure(at: Anytime, arms: Sequence[Arm], colours: Mapping[str, Any], out: Path,
                name: str) -> str | None:
    """One panel per target gap: fraction of runs that reached it against evaluations, one line per arm."""
    labels = [a.label for a in arms if a.label in at.ecdf]
    if not labels or at.grid.size == 0 or math.isnan(at.ref.value):
        return None
    n = len(at.targets)
    fig, axes = plt.subplots(1, n, figsize=(4.0 * n, 3.8), sharey=True, squeeze=False)
    for ax, t in zip(axes[0], at.targets, strict=True):
        for label in labels:
            ax.step(at.grid, at.ecdf[label][t], where="post", color=colours[label], label=label)
        log_x(ax, at.grid[0], at.grid[-1])
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("evaluations")
        ax.set_title(f"target gap {t:g}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("fraction of runs that reached the target")
    fig.suptitle(f"{at.group}: runtime ECDF (reference: {at.ref.source})", fontsize=10)
    legend_below(fig, axes[0][0], ncol=min(3, len(labels)))
    return save(fig, out, name)


# --- one seed -----------------------------------------------------------------------------------------


def seed_jobs(arms: Sequence[Arm], seed: int | None) -> tuple[int | None, int | None, dict[str, JobRecord]]:
    """``(seed, scenario_seed, {arm: job})`` for the figures of one seed: ``seed`` (default the
    smallest seed present) and the smallest scenario seed among the jobs of that seed."""
    jobs = [j for a in arms for j in a.jobs if j.block is not None]
    if not jobs:
        return None, None, {}
    if seed is None:
        seed = min(j.block[1] for j in jobs)
    cand = [j for j in jobs if j.block[1] == seed]
    if not cand:
        return seed, None, {}
    ss = min(j.block[0] for j in cand)
    pick: dict[str, JobRecord] = {}
    for a in arms:
        for j in a.jobs:
            if j.block == (ss, seed):
                pick.setdefault(a.label, j)
    return seed, ss, pick


# --- static problems ------------------------------------------------------------------------------------


def final_quality_figure(arms: Sequence[Arm], colours: Mapping[str, Any], out: Path, name: str) -> str | None:
    """Box plot per arm of the gap to the known optimum (log scale) where the problem has one, else of
    the final objective; infeasible solutions are counted in the tick labels, not drawn."""
    use_gap = any(np.isfinite(values(a, "gap_to_optimum")).any() for a in arms)
    metric = "gap_to_optimum" if use_gap else "final_objective_rank"
    data = []
    for a in arms:
        v = values(a, metric)
        fin = v[np.isfinite(v)]
        data.append((a, np.maximum(fin, GAP_FLOOR) if use_gap else fin, int(np.sum(np.isinf(v)))))
    if not any(d[1].size for d in data):
        return None
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(data) + 2), 4.2))
    ax.boxplot([d[1] if d[1].size else [np.nan] for d in data], showfliers=False)
    rng = np.random.default_rng(0)
    for i, (a, v, _) in enumerate(data, start=1):
        ax.plot(i + rng.uniform(-0.12, 0.12, v.size), v, "o", ms=4, alpha=0.8, color=colours[a.label])
    ax.set_xticks(range(1, len(data) + 1),
                  [a.label + (f"\n({k} infeasible)" if k else "") for a, _, k in data])
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right", fontsize=7)
    if use_gap:
        ax.set_yscale("log")
        ax.set_ylabel(f"gap to the known optimum (floor {GAP_FLOOR:g})")
    else:
        ax.set_ylabel("final objective (feasible)")
    ax.set_title(f"{arms[0].group}: final solution per arm", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save(fig, out, name)


# --- two factors ----------------------------------------------------------------------------------------


def grid_factors(arms: Sequence[Arm]) -> list[str]:
    """The two factors that the arms differ in, when there are exactly two; else ``[]``."""
    keys: list[str] = []
    for a in arms:
        keys.extend(k for k in a.factors if k not in keys)
    varying = [k for k in keys if len({fmt_value(a.factors.get(k)) for a in arms}) > 1]
    return varying if len(varying) == 2 else []


def factor_grid_figure(at: Anytime, arms: Sequence[Arm], colours: Mapping[str, Any], out: Path,
                       name: str) -> str | None:
    """One panel per combination of the two factors (rows: the first, columns: the second), each with
    the arm's median convergence and interquartile band, and its success rate for missions."""
    keys = grid_factors(arms)
    if not keys or at.grid.size == 0:
        return None
    rows_v = list(dict.fromkeys(fmt_value(a.factors.get(keys[0])) for a in arms))
    cols_v = list(dict.fromkeys(fmt_value(a.factors.get(keys[1])) for a in arms))
    cell = {(fmt_value(a.factors.get(keys[0])), fmt_value(a.factors.get(keys[1]))): a for a in arms}
    fig, axes = plt.subplots(len(rows_v), len(cols_v), figsize=(4.6 * len(cols_v), 3.6 * len(rows_v)),
                             sharex=True, sharey=True, squeeze=False)
    for r, rv in enumerate(rows_v):
        for c, cv in enumerate(cols_v):
            ax = axes[r][c]
            head = f"{display_key(keys[0])}={rv}, {display_key(keys[1])}={cv}"
            a = cell.get((rv, cv))
            if a is None or a.label not in at.curves:
                ax.set_title(head + " (no runs)", fontsize=9)
                continue
            _curve_axes(ax, at, [a], colours, legend=False)
            ax.set_title(f"{head}\nn={int(at.curves[a.label]['runs'][0])}", fontsize=9)
            note = task_class(arm_kind(a)).arm_note(a)
            if note:
                ax.text(0.98, 0.95, note, transform=ax.transAxes, ha="right", va="top", fontsize=8,
                        bbox={"facecolor": "white", "alpha": 0.7, "lw": 0})
            if r < len(rows_v) - 1 or c > 0:
                ax.set_ylabel("")
    for ax in axes[-1]:
        ax.set_xlabel("evaluations")
        log_x(ax, at.grid[0], at.grid[-1])
    fig.suptitle(f"{at.group}: median convergence per combination of {display_key(keys[0])} and "
                 f"{display_key(keys[1])}", fontsize=11)
    fig.tight_layout()
    return save(fig, out, name)


# --- all of them ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FigureContext:
    """What a task's report figures need of the report (:meth:`metaopt.task.Task.report_figures`): the
    output directory, the summary table, the arms' colours, the seed of the per-seed figures, and the
    file-name suffix and title text that name the group when the report has several."""

    group: str
    out: Path
    summary: pd.DataFrame
    colours: Mapping[str, Any]
    seed: int | None
    suffix: str
    on: str


def _group_figures(g: str, arms: Sequence[Arm], at: Anytime, summary: pd.DataFrame, out: Path,
                   seed: int | None, target_gap: float, many: bool) -> list[tuple[str, str | None]]:
    sfx = f"_{slug(g)}" if many else ""
    on = f" ({g})" if many else ""
    colours = arm_colours(arms)
    task = task_class(arm_kind(arms[0]))
    figs: list[tuple[str, str | None]] = [
        (f"Convergence, median and IQR over runs{on}",
         convergence_median_figure(at, arms, colours, out, f"convergence_median{sfx}")),
        (f"Runtime ECDF (main target gap {target_gap:g}){on}",
         ecdf_figure(at, arms, colours, out, f"ecdf{sfx}")),
        (f"Median convergence per combination of the two factors{on}",
         factor_grid_figure(at, arms, colours, out, f"factor_grid{sfx}")),
    ]
    if "final_objective_rank" in {m.name for m in task.metrics}:  # a single solve's quality
        figs.append((f"Final solution per arm{on}",
                     final_quality_figure(arms, colours, out, f"final_quality{sfx}")))
    figs += task.report_figures(arms, FigureContext(g, out, summary, colours, seed, sfx, on))
    return figs


def all_figures(groups: Mapping[str, Sequence[Arm]], ats: Sequence[Anytime], summary: pd.DataFrame,
                out: Path, seed: int | None, target_gap: float) -> list[tuple[str, str]]:
    """Every figure the data allow; returns ``[(title, png file name)]`` for report.md."""
    by_group = {at.group: at for at in ats}
    figs = []
    for g, arms in groups.items():
        figs += [(t, f) for t, f in _group_figures(g, arms, by_group[g], summary, out, seed, target_gap,
                                                    len(groups) > 1) if f]
    return figs
