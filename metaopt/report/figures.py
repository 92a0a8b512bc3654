"""Figures of a report (matplotlib, Agg; each written as PNG and SVG), drawn from the jobs' files.

For every group of arms (one problem identity):

- ``convergence_median``: per arm, median and interquartile band over the runs of the best feasible
  objective against evaluations (of its precision on a log scale when the reference is a bound or the
  declared optimum), over the fraction of runs that have a feasible point (only where some record has a
  constraint violation);
- ``ecdf``: runtime ECDFs: the fraction of (run, target) pairs reached over all the group's targets,
  then one panel per target (a few of COCO's for a declared optimum);
- static problems: ``final_quality`` (box plots of f - f_opt on a log scale where the optimum is
  declared, else of the final objective);
- the figures the arms' task adds (:meth:`metaopt.task.Task.report_figures`; the UAV mission's: success
  rates, terminal times, flown paths, one seed's missions, in :mod:`metaopt.uav.report_figures`);
- ``factor_grid``: when the arms differ in exactly two factors, one panel of median convergence per
  combination, rows and columns the two factors' values.

Across problems: ``ecdf_across`` (per kind of precision, :mod:`metaopt.report.across`).

A group's figures carry its name in the file name when the report has more than one group; names made
from labels are safe and short (:class:`metaopt.report.labels.FileNames`), and report.md lists those
that had to be shortened.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker as mticker  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from metaopt import stats  # noqa: E402
from metaopt.figures import legend_below, log_x  # noqa: E402
from metaopt.registry import task_class  # noqa: E402
from metaopt.report.across import AcrossEcdf  # noqa: E402
from metaopt.report.anytime import ABSOLUTE, Anytime, runtime_to_target  # noqa: E402
from metaopt.report.arms import Arm, display_key, fmt_value  # noqa: E402
from metaopt.report.jobs import JobRecord  # noqa: E402
from metaopt.report.labels import FileNames, shown  # noqa: E402
from metaopt.report.metrics import num  # noqa: E402
from metaopt.report.tables import arm_kind  # noqa: E402

GAP_FLOOR = 1e-12  # a gap of exactly 0 is drawn here on a log axis
ABSOLUTE_PANELS = (1e1, 1e-2, 1e-5, 1e-8)  # the per-target ECDF panels of a declared optimum


def save(fig: Any, out: Path, name: str) -> str:
    """Write ``name``.png and ``name``.svg into ``out``; returns the PNG's file name."""
    fig.savefig(out / f"{name}.png", dpi=120)
    fig.savefig(out / f"{name}.svg")
    plt.close(fig)
    return f"{name}.png"


def arm_colours(arms: Sequence[Arm]) -> dict[str, Any]:
    """A colour per arm label (the same label has the same colour in every group)."""
    cmap = plt.get_cmap("tab10")
    labels = list(dict.fromkeys(a.label for a in arms))
    return {lab: cmap(i % 10) for i, lab in enumerate(labels)}


def log_evaluations(ax: Any, lo: float, hi: float) -> None:
    """Log x axis over ``[lo, hi]`` whose tick labels do not collide: within two decades, plain labels at
    1, 2 and 5 times a power of ten only (matplotlib would label minor ticks in its own way)."""
    log_x(ax, lo, hi)
    a, b = ax.get_xlim()
    if b / a <= 100:
        ax.xaxis.set_major_locator(mticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(mticker.NullFormatter())


def box_width(labels: Sequence[str], per_box: float) -> float:
    """The width (inches) of a figure with one box or bar per label: room for each, and for the longest
    label as a slanted tick label."""
    longest = max((len(shown(lab)) for lab in labels), default=0)
    return max(5.5, per_box * len(labels) + 2, 0.07 * longest + 3)


def _ylabel(at: Anytime) -> str:
    return ("f - f_opt" if at.precision == ABSOLUTE else "relative gap to the reference") + \
        f" (floor {GAP_FLOOR:g})"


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
    drawn = [a for a in arms if a.label in curves]
    top = _top([curves[a.label] for a in drawn], use_gap)
    for a in drawn:
        c = curves[a.label]
        n = int(c["runs"][0])
        ever = int(round(at.curves[a.label]["feasible"][-1] * n))
        note = ("" if np.isfinite(c["median"]).any()
                else f"median never feasible; feasible runs: {ever} of {n}")
        _band(ax, at.grid, c, colours[a.label], f"{shown(a.label)} (n={n}" + (f", {note})" if note else ")")
              if legend else None, top, GAP_FLOOR if use_gap else None)
        if note and not legend and ever:
            ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", fontsize=8)
    if not any(np.nanmax(at.curves[a.label]["feasible"]) > 0 for a in drawn):
        ax.text(0.5, 0.5, "no feasible point in any run", transform=ax.transAxes, ha="center")
    if use_gap:
        ax.set_yscale("log")
        ax.set_ylabel(_ylabel(at))
    else:
        ax.set_ylabel("best feasible objective")
    ax.grid(alpha=0.3)


def convergence_median_figure(at: Anytime, arms: Sequence[Arm], colours: Mapping[str, Any], out: Path,
                              name: str) -> str | None:
    """Median and interquartile band of the best feasible objective (or precision) per arm against
    evaluations, over the fraction of runs with a feasible point where some record was infeasible."""
    drawn = [a for a in arms if a.label in at.curves]
    if not drawn or at.grid.size == 0:
        return None
    if at.constrained:
        fig, (ax, ax_f) = plt.subplots(2, 1, figsize=(7.5, 6.2), sharex=True, height_ratios=(2.2, 1.0))
    else:
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        ax_f = None
    _curve_axes(ax, at, drawn, colours, legend=True)
    if ax_f is not None:
        for a in drawn:
            ax_f.step(at.grid, at.curves[a.label]["feasible"], where="post", color=colours[a.label])
        ax_f.set_ylim(-0.03, 1.03)
        ax_f.set_ylabel("runs with a\nfeasible point")
        ax_f.grid(alpha=0.3)
    bottom = ax_f if ax_f is not None else ax
    log_evaluations(bottom, at.grid[0], at.grid[-1])
    bottom.set_xlabel("evaluations")
    worst = "\n(a run without a feasible point counts as worst)" if at.constrained else ""
    ax.set_title(f"{shown(at.group)}: median and interquartile band over runs{worst}", fontsize=9)
    legend_below(fig, ax, ncol=2)
    return save(fig, out, name)


def panel_targets(at: Anytime) -> tuple[float, ...]:
    """The targets that get a panel of their own in a group's ECDF figure."""
    return ABSOLUTE_PANELS if at.precision == ABSOLUTE else at.targets


def ecdf_figure(at: Anytime, arms: Sequence[Arm], colours: Mapping[str, Any], out: Path,
                name: str) -> str | None:
    """The fraction of (run, target) pairs reached over all targets, then one panel per target: the
    fraction of runs that reached it, against evaluations, one line per arm."""
    labels = [a.label for a in arms if a.label in at.ecdf]
    if not labels or at.grid.size == 0 or math.isnan(at.ref.value):
        return None
    targets = panel_targets(at)
    n = 1 + len(targets)
    fig, axes = plt.subplots(1, n, figsize=(3.3 * n, 3.9), sharey=True, squeeze=False)
    what = "f - f_opt" if at.precision == ABSOLUTE else "gap"
    for k, ax in enumerate(axes[0]):
        reached = False
        for label in labels:
            if k == 0:
                y, lab = at.ecdf_all[label], shown(label)
            else:
                y, lab = _ecdf_at(at, arms, label, targets[k - 1]), None
            ax.step(at.grid, y, where="post", color=colours[label], label=lab)
            reached = reached or bool(np.nanmax(y) > 0)
        if not reached:
            ax.text(0.5, 0.5, "no run reached it", transform=ax.transAxes, ha="center", fontsize=8)
        log_evaluations(ax, at.grid[0], at.grid[-1])
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("evaluations")
        ax.set_title(f"all {len(at.all_targets)} targets" if k == 0 else f"{what} <= {targets[k - 1]:g}",
                     fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("fraction reached")
    fig.suptitle(f"{shown(at.group)}: runtime ECDF; reference {at.ref.value:.6g}, the {at.ref.source}",
                 fontsize=9)
    legend_below(fig, axes[0][0], ncol=min(4, len(labels)))
    return save(fig, out, name)


def _ecdf_at(at: Anytime, arms: Sequence[Arm], label: str, target: float) -> np.ndarray:
    """The ECDF of one target, from the table targets' runtimes or recomputed from the records."""
    if target in at.ecdf[label]:
        return at.ecdf[label][target]
    arm = next(a for a in arms if a.label == label)
    rt = [runtime_to_target(j.run.convergence, at.ref, target) for j in arm.jobs
          if j.run is not None and j.run.convergence is not None]
    return stats.runtime_ecdf(rt, at.grid)


def ecdf_across_figure(ae: AcrossEcdf, colours: Mapping[str, Any], out: Path, name: str) -> str | None:
    """The runtime ECDF of each arm over problems (:class:`metaopt.report.across.AcrossEcdf`)."""
    if ae.grid.size == 0:
        return None
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    for label, f in ae.fraction.items():
        ax.step(ae.grid, f, where="post", color=colours.get(label), label=shown(label))
    log_evaluations(ax, ae.grid[0], ae.grid[-1])
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("evaluations / dimension" if ae.per_dimension else "evaluations")
    ax.set_ylabel("fraction of (run, target) pairs reached")
    what = ("targets f - f_opt in 10^2 ... 10^-8" if ae.precision == ABSOLUTE
            else "targets: relative gaps to each problem's reference")
    ax.set_title(f"runtime ECDF over {len(ae.groups)} problems, each weighing the same\n({what})", fontsize=9)
    ax.grid(alpha=0.3)
    legend_below(fig, ax, ncol=min(4, len(ae.fraction)))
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


def final_quality_figure(arms: Sequence[Arm], at: Anytime | None, colours: Mapping[str, Any], out: Path,
                         name: str) -> str | None:
    """Box plot per arm of f - f_opt (log scale) where the problem declares its optimum, else of the final
    objective; infeasible solutions are counted in the tick labels, not drawn."""
    use_gap = at is not None and at.precision == ABSOLUTE

    def value(j: JobRecord) -> float:
        r = j.result
        obj = num(r.get("objective"))
        if r.get("feasible") is False or not math.isfinite(obj):
            return math.inf
        return obj - num(r.get("optimum_value")) if use_gap else obj

    data = []
    for a in arms:
        v = np.array([value(j) for j in a.jobs], dtype=float)
        fin = v[np.isfinite(v)]
        data.append((a, np.maximum(fin, GAP_FLOOR) if use_gap else fin, int(np.sum(np.isinf(v)))))
    if not any(d[1].size for d in data):
        return None
    fig, ax = plt.subplots(figsize=(box_width([a.label for a, _, _ in data], 1.3), 4.2))
    ax.boxplot([d[1] if d[1].size else [np.nan] for d in data], showfliers=False)
    rng = np.random.default_rng(0)
    for i, (a, v, _) in enumerate(data, start=1):
        ax.plot(i + rng.uniform(-0.12, 0.12, v.size), v, "o", ms=4, alpha=0.8, color=colours[a.label])
    ax.set_xticks(range(1, len(data) + 1),
                  [shown(a.label) + (f"\n({k} infeasible)" if k else "") for a, _, k in data])
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right", fontsize=7)
    if use_gap:
        ax.set_yscale("log")
        ax.set_ylabel(f"f - f_opt (floor {GAP_FLOOR:g})")
    else:
        ax.set_ylabel("final objective (feasible)")
    ax.set_title(f"{shown(arms[0].group)}:\nfinal solution per arm", fontsize=10)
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
            head = shown(f"{display_key(keys[0])}={rv}, {display_key(keys[1])}={cv}")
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
        log_evaluations(ax, at.grid[0], at.grid[-1])
    fig.suptitle(f"{shown(at.group)}: median convergence per combination of {display_key(keys[0])} and "
                 f"{display_key(keys[1])}", fontsize=11)
    fig.tight_layout()
    return save(fig, out, name)


# --- all of them ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FigureContext:
    """What a task's report figures need of the report (:meth:`metaopt.task.Task.report_figures`): the
    output directory, the summary table (the group's rows), the arms' colours, the seed of the per-seed
    figures, the file-name suffix and title text that name the group when the report has several, and
    :attr:`names`, which turns an arm label into a safe file-name part."""

    group: str
    out: Path
    summary: pd.DataFrame
    colours: Mapping[str, Any]
    seed: int | None
    suffix: str
    on: str
    names: FileNames = field(default_factory=FileNames)


def _group_figures(g: str, arms: Sequence[Arm], at: Anytime, summary: pd.DataFrame, out: Path,
                   seed: int | None, many: bool, colours: Mapping[str, Any],
                   names: FileNames) -> list[tuple[str, str | None]]:
    sfx = f"_{names(g)}" if many else ""
    on = f" ({shown(g)})" if many else ""
    task = task_class(arm_kind(arms[0]))
    figs: list[tuple[str, str | None]] = [
        (f"Convergence, median and IQR over runs{on}",
         convergence_median_figure(at, arms, colours, out, f"convergence_median{sfx}")),
        (f"Runtime ECDF{on}", ecdf_figure(at, arms, colours, out, f"ecdf{sfx}")),
        (f"Median convergence per combination of the two factors{on}",
         factor_grid_figure(at, arms, colours, out, f"factor_grid{sfx}")),
    ]
    if "final_objective_rank" in {m.name for m in task.metrics}:  # a single solve's quality
        figs.append((f"Final solution per arm{on}",
                     final_quality_figure(arms, at, colours, out, f"final_quality{sfx}")))
    rows = summary[summary["group"] == g] if "group" in summary else summary
    figs += task.report_figures(arms, FigureContext(g, out, rows, colours, seed, sfx, on, names))
    return figs


def all_figures(groups: Mapping[str, Sequence[Arm]], ats: Sequence[Anytime], summary: pd.DataFrame,
                out: Path, seed: int | None, across: Sequence[AcrossEcdf] = (),
                names: FileNames | None = None) -> list[tuple[str, str]]:
    """Every figure the data allow; returns ``[(title, png file name)]`` for report.md."""
    names = names if names is not None else FileNames()
    by_group = {at.group: at for at in ats}
    colours = arm_colours([a for arms in groups.values() for a in arms])
    figs = []
    for g, arms in groups.items():
        figs += [(t, f) for t, f in _group_figures(g, arms, by_group[g], summary, out, seed, len(groups) > 1,
                                                    colours, names) if f]
    for ae in across:
        name = "ecdf_across" + ("" if ae.precision == ABSOLUTE else "_relative")
        f = ecdf_across_figure(ae, colours, out, name)
        if f:
            figs.append((f"Runtime ECDF over {len(ae.groups)} problems ({ae.precision})", f))
    return figs
