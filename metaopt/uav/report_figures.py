"""The mission's figures in a report, for one group of mission arms: success rates with their Wilson
intervals, terminal times, every flown path, and one seed's missions and convergence at t = 0; called by
the report through the mission task's hook :meth:`metaopt.task.Task.report_figures`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from metaopt.figures import convergence_figure, legend_below  # noqa: E402
from metaopt.report.arms import Arm  # noqa: E402
from metaopt.report.figures import box_width, save, seed_jobs  # noqa: E402
from metaopt.report.labels import shown  # noqa: E402
from metaopt.uav import figures as run_figures  # noqa: E402
from metaopt.uav.figures import OUTCOME_COLOURS, OUTCOME_MARKERS  # noqa: E402


def mission_figures(arms: Sequence[Arm], ctx: Any) -> list[tuple[str, str | None]]:
    """The mission figures of one group (see the module docstring); ``ctx`` is the report's
    :class:`metaopt.report.figures.FigureContext`."""
    figs: list[tuple[str, str | None]] = []
    s, ss, pick = seed_jobs(arms, ctx.seed)
    for label, j in pick.items():
        fig = run_figures.mission_figure(j.run, title=run_figures.mission_title(j.run, shown(label)) + ctx.on)
        figs.append((f"Mission of {label}, seed {s}{ctx.on}",
                     save(fig, ctx.out, f"mission_seed{s}{ctx.suffix}_{ctx.names(label)}")))
    curves = {shown(a): j.run.convergence for a, j in pick.items() if j.run.convergence is not None}
    if curves:
        colours = {shown(a): c for a, c in ctx.colours.items()}
        fig = convergence_figure(curves, f"plan at t = 0, seed {s}, scenario_seed {ss}{ctx.on}", colours)
        figs.append((f"Convergence at t = 0, seed {s}{ctx.on}",
                     save(fig, ctx.out, f"convergence_seed{s}{ctx.suffix}")))
    figs.append((f"Success rate per arm{ctx.on}",
                 success_figure(ctx.summary, arms, ctx.colours, ctx.out, f"success_rate{ctx.suffix}",
                                ctx.on)))
    figs.append((f"Terminal time per arm{ctx.on}",
                 terminal_time_figure(arms, ctx.out, f"terminal_time{ctx.suffix}", ctx.on)))
    figs.append((f"UAV0's flown paths{ctx.on}", paths_figure(arms, ctx.out, f"paths{ctx.suffix}", ctx.on)))
    return figs


def success_figure(summary: pd.DataFrame, arms: Sequence[Arm], colours: Mapping[str, Any], out: Path,
                   name: str, on: str = "") -> str | None:
    """Success rate per arm, with its Wilson 95 % interval and ``k/n`` on each bar."""
    rows = summary.set_index("arm").loc[[a.label for a in arms]]  # the group's rows: one per label
    rows = rows[rows["success_n"] > 0]
    if rows.empty:
        return None
    fig, ax = plt.subplots(figsize=(box_width(list(rows.index), 1.1), 4.2))
    x = np.arange(len(rows))
    rate = rows["success_rate"].to_numpy(float)
    err = np.vstack([rate - rows["success_ci_low"].to_numpy(float),
                     rows["success_ci_high"].to_numpy(float) - rate])
    ax.bar(x, rate, color=[colours[a] for a in rows.index], alpha=0.85)
    ax.errorbar(x, rate, yerr=err, fmt="none", ecolor="k", capsize=4, lw=1)
    for i, (k, n, r) in enumerate(zip(rows["success_k"], rows["success_n"], rate, strict=True)):
        ax.text(i + 0.08, r + 0.02, f"{int(k)}/{int(n)}", ha="left", va="bottom", fontsize=8)
    ax.set_xticks(x, [shown(lab) for lab in rows.index])
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right", fontsize=7)
    ax.set_ylim(0, 1.12)  # room for the k/n above a full bar
    ax.set_ylabel("success rate")
    ax.set_title(f"missions that reached the target{on}\n(error bars: Wilson 95 % interval)", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save(fig, out, name)


def terminal_time_figure(arms: Sequence[Arm], out: Path, name: str, on: str = "") -> str | None:
    """Box plot of terminal time per arm; each mission a dot coloured by its outcome."""
    data = [(a.label, [(float(j.result["terminal_time_s"]), str(j.result.get("outcome"))) for j in a.jobs])
            for a in arms if a.jobs]
    if not data:
        return None
    fig, ax = plt.subplots(figsize=(box_width([lab for lab, _ in data], 1.3), 4.2))
    ax.boxplot([[p[0] for p in pts] for _, pts in data], showfliers=False)
    ax.set_xticks(range(1, len(data) + 1), [shown(lab) for lab, _ in data])
    rng = np.random.default_rng(0)  # fixed jitter: the figure is reproducible
    seen: set[str] = set()
    for i, (_, pts) in enumerate(data, start=1):
        for y, o in pts:
            ax.plot(i + rng.uniform(-0.12, 0.12), y, "o", ms=4, alpha=0.8,
                    color=OUTCOME_COLOURS.get(o, "k"), label=o if o not in seen else None)
            seen.add(o)
    ax.set_ylabel("terminal time (s)")
    ax.set_title(f"terminal time per arm{on}\n(box: quartiles, whiskers 1.5 IQR)", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, title="outcome", title_fontsize=7)
    plt.setp(ax.get_xticklabels(), rotation=20, ha="right", fontsize=7)
    fig.tight_layout()
    return save(fig, out, name)


def paths_figure(arms: Sequence[Arm], out: Path, name: str, on: str = "") -> str | None:
    """Per arm, UAV0's flown path of every job (up to its end) coloured by outcome, with the outcome's
    marker at the end, over the aircraft's starting positions and the threat disks at t = 0."""
    arms = [a for a in arms if any(j.run is not None for j in a.jobs)]
    if not arms:
        return None
    cols = min(3, len(arms))
    rows = math.ceil(len(arms) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 4.6 * rows + 0.6), squeeze=False)
    for ax in axes.ravel()[len(arms):]:
        ax.set_visible(False)
    for ax, a in zip(axes.ravel(), arms, strict=False):
        runs = [j.run for j in a.jobs if j.run is not None]
        first = runs[0]
        run_figures.draw_airspace(ax, first, 0.0)  # positions and disks at t = 0 (the same for every seed)
        counts: dict[str, int] = {}
        for run in runs:
            o = str(run.result.get("outcome"))
            counts[o] = counts.get(o, 0) + 1
            end = run_figures.terminal_time(run)
            pts = run_figures.track_until(run.tracks()[run.uav], end)
            ax.plot(pts[:, 0], pts[:, 1], "-", color=OUTCOME_COLOURS.get(o, "k"), lw=0.9, alpha=0.7)
            ax.plot(*pts[-1], OUTCOME_MARKERS.get(o, "s"), color=OUTCOME_COLOURS.get(o, "k"), ms=7, mec="k",
                    mew=0.5)
        ax.set_title(f"{shown(a.label)}: " + ", ".join(f"{n} {o}" for o, n in sorted(counts.items())),
                     fontsize=8)
    handles = [Line2D([], [], color=c, marker=OUTCOME_MARKERS[o], mec="k", label=o)
               for o, c in OUTCOME_COLOURS.items()]
    fig.suptitle(f"UAV0's flown paths{on}, every job (threat disks and aircraft at t = 0)", fontsize=10)
    legend_below(fig, axes[0][0], ncol=3, handles=handles)
    return save(fig, out, name)
