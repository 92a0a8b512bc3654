"""Figures of :mod:`metaopt.report`, drawn from the job files (matplotlib Agg; PNG and SVG of each).

- ``mission_seed{N}_{arm}``: the paper's figures 4/5 for one seed: the flown path, the enemy tracks,
  threat disks and the plan made at t = 0, mid-mission and at the last replan (from trajectory.csv and
  plans.csv);
- ``convergence_seed{N}``: the paper's figure 6: best feasible objective and best violation of the
  t = 0 plan against evaluations, one line per arm, same seed;
- ``convergence_median``: per arm, median and interquartile band over all runs on a common grid;
- ``ablation``: the step_phase x direction_phase 2x2 grid of median convergence curves with bands;
- ``ecdf``: runtime ECDFs (fraction of runs that reached a target gap within a budget), per target;
- ``terminal_time``: box plots of the terminal time per arm, missions marked by outcome.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from metaopt import stats  # noqa: E402
from metaopt.plots import convergence_panels, legend_below, log_x, mission_panels  # noqa: E402

if TYPE_CHECKING:
    from metaopt.report import Anytime, Arm, Job

_OUTCOME_COLOURS = {"success": "tab:green", "shot_down": "tab:red", "timeout": "tab:orange"}


def slug(label: str) -> str:
    """A file-name-safe form of an arm label."""
    return re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_") or "arm"


def _save(fig: Any, out: Path, name: str) -> str:
    """Write ``name``.png and ``name``.svg into ``out``; returns the PNG's file name."""
    fig.savefig(out / f"{name}.png", dpi=120)
    fig.savefig(out / f"{name}.svg")
    plt.close(fig)
    return f"{name}.png"


def _colours(arms: Sequence[Arm]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab10")
    return {a.label: cmap(i % 10) for i, a in enumerate(arms)}


def _legend(ax: Any, **kw: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


# --- mission panels (paper figures 4/5) ------------------------------------------------------------------


def _read_rows(path: Path) -> list[dict[str, str]]:
    import csv

    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def job_mission_figure(job: Job, out: Path, name: str, title: str) -> str | None:
    """The mission panels of one job from its CSV files (``None`` for a static problem). The threat
    radii and the airspace come from result.json's ``scenario``; without it, tracks are drawn alone."""
    traj = _read_rows(job.path / "trajectory.csv")
    plan_rows = _read_rows(job.path / "plans.csv")
    if not traj or not plan_rows:
        return None
    tracks: dict[str, list[tuple[float, float, float]]] = {}
    for r in traj:
        tracks.setdefault(r["aircraft"], []).append((float(r["t"]), float(r["x"]), float(r["y"])))
    by_t: dict[float, list[tuple[int, float, float]]] = {}
    feasible: dict[float, bool] = {}
    for r in plan_rows:
        t = float(r["t"])
        by_t.setdefault(t, []).append((int(r["index"]), float(r["x"]), float(r["y"])))
        feasible[t] = r.get("feasible", "0") in ("1", "true", "True")
    plans = [(t, np.array([(x, y) for _, x, y in sorted(by_t[t])]), feasible[t]) for t in sorted(by_t)]
    r = job.result or {}
    scenario = r.get("scenario") or {}
    fig = mission_panels(
        {k: np.array(sorted(v)) for k, v in tracks.items()}, plans, scenario.get("threat_radius_m", {}),
        scenario.get("half_width_m"),
        f"{title}: {r.get('outcome', '?')} at t = {float(r.get('terminal_time_s', math.nan)):.1f} s "
        f"(seed {job.get('seed')}, scenario_seed {job.get('scenario_seed')})",
    )
    return _save(fig, out, name)


def seed_jobs(arms: Sequence[Arm], seed: int | None) -> tuple[int | None, int | None, dict[str, Job]]:
    """``(seed, scenario_seed, {arm: job})`` for the figures of one seed: ``seed`` (default the smallest
    seed present), and the smallest scenario seed among the jobs of that seed."""
    jobs = [j for a in arms for j in a.jobs if j.block is not None]
    if not jobs:
        return None, None, {}
    if seed is None:
        seed = min(j.block[1] for j in jobs)
    cand = [j for j in jobs if j.block[1] == seed]
    if not cand:
        return seed, None, {}
    ss = min(j.block[0] for j in cand)
    pick: dict[str, Job] = {}
    for a in arms:
        for j in a.jobs:
            if j.block == (ss, seed):
                pick.setdefault(a.label, j)
    return seed, ss, pick


def convergence_seed_figure(pick: dict[str, Job], colours: dict[str, Any], out: Path, name: str,
                            seed: int, scenario_seed: int) -> str | None:
    """Best feasible objective and best violation at t = 0 against evaluations, one line per arm."""
    curves = {a: (j.convergence.evaluations, j.convergence.best_objective, j.convergence.best_violation)
              for a, j in pick.items() if j.convergence is not None}
    if not curves:
        return None
    fig = convergence_panels(curves, f"plan at t = 0, seed {seed}, scenario_seed {scenario_seed}", colours)
    return _save(fig, out, name)


# --- aggregate figures -----------------------------------------------------------------------------------


def _band(ax: Any, grid: np.ndarray, c: dict[str, np.ndarray], colour: Any, label: str, top: float) -> None:
    """Median line where finite; band from q25 to q75 with an infinite q75 drawn up to ``top``."""
    med = np.where(np.isfinite(c["median"]), c["median"], np.nan)
    lo = np.where(np.isfinite(c["q25"]), c["q25"], np.nan)
    hi = np.where(np.isinf(c["q75"]), top, c["q75"])
    ax.step(grid, med, where="post", color=colour, label=label)
    ax.fill_between(grid, lo, hi, step="post", color=colour, alpha=0.2, where=np.isfinite(lo))


def _top(curves: Sequence[dict[str, np.ndarray]]) -> float:
    vals = np.concatenate([np.concatenate([c["median"], c["q25"], c["q75"]]) for c in curves]) \
        if curves else np.array([])
    fin = vals[np.isfinite(vals)]
    if fin.size == 0:
        return math.nan
    span = float(fin.max() - fin.min()) or abs(float(fin.max())) or 1.0
    return float(fin.max()) + 0.05 * span


def convergence_median_figure(arms: Sequence[Arm], at: Anytime, colours: dict[str, Any],
                              out: Path) -> str | None:
    """Median and interquartile band of the best feasible objective per arm against evaluations."""
    curves = {a.label: at.curves[a.label] for a in arms if a.label in at.curves}
    if not curves or at.grid.size == 0:
        return None
    top = _top(list(curves.values()))
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for label, c in curves.items():
        _band(ax, at.grid, c, colours[label], f"{label} (n={int(c['runs'][0])})", top)
    if math.isnan(top):
        ax.text(0.5, 0.5, "no feasible point in any run", transform=ax.transAxes, ha="center")
    log_x(ax, at.grid[0], at.grid[-1])
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best feasible objective")
    ax.set_title("plan at t = 0: median and interquartile band over runs\n"
                 "(a run without a feasible point counts as worst)", fontsize=9)
    ax.grid(alpha=0.3)
    legend_below(fig, ax, ncol=2)
    return _save(fig, out, "convergence_median")


def ablation_cells(arms: Sequence[Arm]) -> dict[tuple[bool, bool], Arm]:
    """The arm of each (step_phase, direction_phase) cell: an ``iwpa`` arm where there is one, else any
    arm with those flags (``wpa`` is the cell with both off). Empty unless a mixed cell (one phase factor
    on, the other off) has runs: a plain WPA-vs-IWPA comparison is not an ablation."""
    cells: dict[tuple[bool, bool], Arm] = {}
    for pref in (True, False):
        for a in arms:
            sp, dp = a.flags
            if not isinstance(sp, bool) or not isinstance(dp, bool):
                continue
            if (a.optimizer == "iwpa") == pref:
                cells.setdefault((sp, dp), a)
    return cells if (True, False) in cells or (False, True) in cells else {}


def ablation_figure(arms: Sequence[Arm], at: Anytime, colours: dict[str, Any], out: Path) -> str | None:
    """2x2 grid, rows step_phase (on, off) x columns direction_phase (on, off): per cell the median
    convergence at t = 0 with its interquartile band, and the cell's success rate and median terminal
    time in the corner."""
    cells = ablation_cells(arms)
    if not cells or at.grid.size == 0:
        return None
    top = _top([at.curves[a.label] for a in cells.values() if a.label in at.curves])
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), sharex=True, sharey=True)
    for r, sp in enumerate((True, False)):
        for c, dp in enumerate((True, False)):
            ax = axes[r][c]
            head = f"step_phase={str(sp).lower()}, direction_phase={str(dp).lower()}"
            a = cells.get((sp, dp))
            if a is None or a.label not in at.curves:
                ax.set_title(head + "\n(no runs)", fontsize=9)
                ax.text(0.5, 0.5, "no runs", transform=ax.transAxes, ha="center")
                continue
            cv = at.curves[a.label]
            _band(ax, at.grid, cv, colours[a.label], "median, IQR band", top)
            ax.set_title(f"{head}\n{a.label}, n={int(cv['runs'][0])}", fontsize=9)
            outcomes = [j.result.get("outcome") for j in a.jobs if j.result and j.result.get("outcome")]
            tt = a.values("terminal_time_s")
            if outcomes:
                k = sum(o == "success" for o in outcomes)
                ax.text(0.98, 0.95, f"success {k}/{len(outcomes)}\nmedian terminal time "
                        f"{stats.quantile(tt, 0.5):.1f} s", transform=ax.transAxes, ha="right", va="top",
                        fontsize=8, bbox={"facecolor": "white", "alpha": 0.7, "lw": 0})
            if math.isnan(top):
                ax.text(0.5, 0.5, "no feasible point", transform=ax.transAxes, ha="center")
            ax.grid(alpha=0.3)
            _legend(ax, loc="lower left", fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("evaluations")
        log_x(ax, at.grid[0], at.grid[-1])
    for ax in axes[:, 0]:
        ax.set_ylabel("best objective at t = 0 (feasible)")
    fig.suptitle("phase-factor ablation: convergence of the plan at t = 0", fontsize=11)
    fig.tight_layout()
    return _save(fig, out, "ablation")


def ecdf_figure(arms: Sequence[Arm], at: Anytime, colours: dict[str, Any], out: Path) -> str | None:
    """One panel per target gap: fraction of runs that reached it against evaluations, one line per arm."""
    labels = [a.label for a in arms if a.label in at.ecdf]
    if not labels or at.grid.size == 0:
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
    fig.suptitle("runtime ECDF of the plan at t = 0", fontsize=10)
    legend_below(fig, axes[0][0], ncol=min(3, len(labels)))
    return _save(fig, out, "ecdf")


def terminal_time_figure(arms: Sequence[Arm], colours: dict[str, Any], out: Path) -> str | None:
    """Box plot of terminal time per arm; each mission a dot coloured by its outcome."""
    data = []
    for a in arms:
        pts = [(float(j.result["terminal_time_s"]), str(j.result.get("outcome")))
               for j in a.jobs if j.result and j.result.get("terminal_time_s") is not None]
        if pts:
            data.append((a.label, pts))
    if not data:
        return None
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(data) + 2), 4.2))
    ax.boxplot([[p[0] for p in pts] for _, pts in data], showfliers=False)
    ax.set_xticks(range(1, len(data) + 1), [lab for lab, _ in data])
    rng = np.random.default_rng(0)  # fixed jitter: the figure is reproducible
    seen: set[str] = set()
    for i, (_, pts) in enumerate(data, start=1):
        for y, o in pts:
            lab = o if o not in seen else None
            seen.add(o)
            ax.plot(i + rng.uniform(-0.12, 0.12), y, "o", ms=4, alpha=0.8,
                    color=_OUTCOME_COLOURS.get(o, "tab:gray"), label=lab)
    ax.set_ylabel("terminal time (s)")
    ax.set_title("terminal time per arm (box: quartiles, whiskers 1.5 IQR)", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, title="outcome", title_fontsize=7)
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right", fontsize=7)
    fig.tight_layout()
    return _save(fig, out, "terminal_time")


def all_figures(arms: Sequence[Arm], at: Anytime, out: Path, seed: int | None,
                target_gap: float) -> list[tuple[str, str]]:
    """Every figure the data allow; returns ``[(title, png file name)]`` for report.md."""
    colours = _colours(arms)
    figs: list[tuple[str, str]] = []
    s, ss, pick = seed_jobs(arms, seed)
    if pick:
        for label, j in pick.items():
            f = job_mission_figure(j, out, f"mission_seed{s}_{slug(label)}", label)
            if f:
                figs.append((f"Mission of {label}, seed {s} (paper figs. 4/5)", f))
        f = convergence_seed_figure(pick, colours, out, f"convergence_seed{s}", s, ss)
        if f:
            figs.append((f"Convergence at t = 0, seed {s} (paper fig. 6)", f))
    for title, f in (("Convergence at t = 0, median and IQR over runs",
                      convergence_median_figure(arms, at, colours, out)),
                     ("Phase-factor ablation (2x2)", ablation_figure(arms, at, colours, out)),
                     (f"Runtime ECDF (main target gap {target_gap:g})", ecdf_figure(arms, at, colours, out)),
                     ("Terminal time per arm", terminal_time_figure(arms, colours, out))):
        if f:
            figs.append((title, f))
    return figs
