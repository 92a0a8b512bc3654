"""The two figures of a run, drawn from plain arrays so that a run (in memory) and the report (from the
job's CSV files) draw them with the same code: the mission in the style of the paper's figures 4/5, and
the convergence of the plan at t = 0 as in its figure 6.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

TRACK_COLOURS = {"uav0": "tab:blue", "target": "tab:red"}

# One replan: its time (s), its waypoints (K, 2) in metres, whether it was feasible.
Plan = tuple[float, NDArray[np.float64], bool]
# One best-so-far record: evaluations, best objective, best violation, each of shape (records,).
Curve = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def log_x(ax: Any, lo: float, hi: float) -> None:
    """Log x axis over ``[lo, hi]``; explicit limits keep an axis with nothing drawn on it valid."""
    lo = max(float(lo), 1e-12)
    hi = max(float(hi), lo * 10 if hi <= lo else float(hi))
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)


def legend_below(fig: Any, ax: Any, ncol: int = 2) -> None:
    """One legend for the figure, under the axes, so that long labels never cover a curve."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        fig.tight_layout()
        return
    rows = math.ceil(len(handles) / ncol)
    height = fig.get_size_inches()[1]
    bottom = min(0.5, (0.17 * rows + 0.12) / height)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 1))


def mission_panels(
    tracks: Mapping[str, NDArray[np.float64]],
    plans: Sequence[Plan],
    radii_m: Mapping[str, float],
    half_width_m: float | None,
    title: str,
    panels: int = 3,
) -> Any:
    """Panels at evenly spaced replans (the first and the last included).

    ``tracks`` maps each aircraft to its rows ``(t_s, x_m, y_m)``, sorted by time; ``radii_m`` gives the
    threat disks to draw (an aircraft without a radius is drawn as a track only). Each panel shows the
    flight up to its replan (the last panel: the whole flight), the disks where the threats then were,
    and the plan made then. Returns the matplotlib figure.
    """
    if half_width_m is None:
        allxy = np.concatenate([v[:, 1:] for v in tracks.values()])
        half_width_m = float(np.max(np.abs(allxy))) * 1.05 or 1.0
    picks = sorted(set(np.linspace(0, len(plans) - 1, max(1, panels)).round().astype(int).tolist()))
    t_end = max(float(v[-1, 0]) for v in tracks.values())
    fig, axes = plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 4.4), squeeze=False)
    for n, (ax, k) in enumerate(zip(axes[0], picks, strict=True)):
        t, waypoints, feasible = plans[k]
        t_show = t_end if n == len(picks) - 1 else t
        for name, arr in tracks.items():
            seen = arr[arr[:, 0] <= t_show + 1e-9]
            if seen.size == 0:
                continue
            colour = TRACK_COLOURS.get(name, "tab:gray")
            ax.plot(seen[:, 1], seen[:, 2], "-", color=colour, lw=1.5 if name == "uav0" else 1.0)
            ax.plot(seen[-1, 1], seen[-1, 2], "o", color=colour, ms=4)
            if name in radii_m:
                ax.add_patch(plt.Circle((seen[-1, 1], seen[-1, 2]), radii_m[name], color=colour,
                                        alpha=0.15))
        ax.plot(waypoints[:, 0], waypoints[:, 1], "--", color="tab:green", lw=1, marker=".", ms=4,
                label=f"plan at t={t:g}")
        ax.set_xlim(-half_width_m, half_width_m)
        ax.set_ylim(-half_width_m, half_width_m)
        ax.set_aspect("equal")
        ok = "feasible" if feasible else "infeasible"
        head = f"t = {t:g} s ({ok} plan)" if t_show == t else f"end t = {t_show:g} s; last plan t = {t:g} s"
        ax.set_title(head, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.legend(loc="upper left", fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def convergence_panels(
    curves: Mapping[str, Curve], title: str = "", colours: Mapping[str, Any] | None = None
) -> Any:
    """Best feasible objective and best violation against evaluations (log scale), one line per run.

    Returns the matplotlib figure.
    """
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    colours = colours or {}
    any_feasible = False
    for label, (evals, best_objective, best_violation) in curves.items():
        feas = best_violation == 0
        any_feasible |= bool(feas.any())
        if feas.any():
            ax1.step(evals[feas], best_objective[feas], where="post", label=label, color=colours.get(label))
        ax2.step(evals, np.maximum(best_violation, 1e-12), where="post", label=label,
                 color=colours.get(label))
    ax1.set_ylabel("best objective (feasible)")
    ax2.set_ylabel("best violation (1e-12 = feasible)")
    ax2.set_yscale("log")
    if not any_feasible:
        ax1.text(0.5, 0.5, "no feasible point", transform=ax1.transAxes, ha="center")
    lo = min(float(c[0][0]) for c in curves.values())
    hi = max(float(c[0][-1]) for c in curves.values())
    for ax in (ax1, ax2):
        log_x(ax, lo, hi)
        ax.set_xlabel("evaluations")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    legend_below(fig, ax2, ncol=min(3, len(curves)))
    return fig
