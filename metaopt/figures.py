"""Figures every run can have, drawn from its files (matplotlib, Agg backend): the best-so-far record of a
solve (:func:`convergence_figure`, ``convergence.png``), and the helpers the tasks' and the report's
figures share. Imported only when a figure is drawn (matplotlib costs about a second to import).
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

from metaopt.run_files import Convergence  # noqa: E402


def plain_log_labels(axis: Any) -> None:
    """Label a log axis ``100``, ``1000``, ``1e+05`` rather than in mathtext (``10^3``), whose layout
    costs a third of a second per figure; minor ticks unlabelled."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def log_x(ax: Any, lo: float, hi: float) -> None:
    """Log x axis over ``[lo, hi]``; explicit limits keep an axis with nothing drawn on it valid."""
    lo = max(float(lo), 1e-12)
    hi = max(float(hi), lo * 10 if hi <= lo else float(hi))
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    plain_log_labels(ax.xaxis)


def legend_below(fig: Any, ax: Any, ncol: int = 2, handles: Sequence[Any] | None = None) -> None:
    """One legend for the figure, under the axes, so that long labels never cover a curve."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    else:
        labels = [h.get_label() for h in handles]
    if not handles:
        fig.tight_layout()
        return
    rows = math.ceil(len(handles) / ncol)
    height = fig.get_size_inches()[1]
    bottom = min(0.5, (0.17 * rows + 0.12) / height)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 1))


def save(fig: Any, path: Path, dpi: int = 110) -> Path:
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def convergence_figure(curves: Mapping[str, Convergence], title: str = "",
                       colours_by_label: Mapping[str, Any] | None = None) -> Any:
    """Best feasible objective and best violation against evaluations (log scale), one line per run; the
    violation panel only where some record has a violation (an unconstrained problem has none).

    Returns the matplotlib figure."""
    constrained = any(bool(np.any(c.best_violation > 0)) for c in curves.values())
    fig, axes = plt.subplots(1, 2 if constrained else 1, figsize=(10 if constrained else 6, 3.8),
                             squeeze=False)
    ax1, ax2 = axes[0][0], (axes[0][1] if constrained else None)
    cols = colours_by_label or {}
    any_feasible = False
    for label, c in curves.items():
        feas = c.best_violation == 0
        any_feasible |= bool(feas.any())
        if feas.any():
            ax1.step(c.evaluations[feas], c.best_objective[feas], where="post", label=label,
                     color=cols.get(label))
        if ax2 is not None:
            ax2.step(c.evaluations, np.maximum(c.best_violation, 1e-12), where="post", label=label,
                     color=cols.get(label))
    ax1.set_ylabel("best objective (feasible)")
    if ax2 is not None:
        ax2.set_ylabel("best violation (1e-12 = feasible)")
        ax2.set_yscale("log")
        plain_log_labels(ax2.yaxis)
    if not any_feasible:
        ax1.text(0.5, 0.5, "no feasible point", transform=ax1.transAxes, ha="center")
    lo = min(float(c.evaluations[0]) for c in curves.values())
    hi = max(float(c.evaluations[-1]) for c in curves.values())
    for ax in [a for a in (ax1, ax2) if a is not None]:
        log_x(ax, lo, hi)
        ax.set_xlabel("evaluations")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    legend_below(fig, ax2 if ax2 is not None else ax1, ncol=min(3, len(curves)))  # ax2 has every run
    return fig
