"""Figures: the mission in the style of the paper's figures 4/5, and convergence as in its figure 6."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from metaopt.core import History  # noqa: E402
from problems.uav import MissionResult, Scenario  # noqa: E402

_COLOURS = {"uav0": "tab:blue", "target": "tab:red"}


def _tracks(result: MissionResult) -> dict[str, np.ndarray]:
    by_name: dict[str, list[tuple[float, float, float]]] = {}
    for t, name, x, y, _ in result.trajectory:
        by_name.setdefault(name, []).append((t, x, y))
    return {k: np.array(v) for k, v in by_name.items()}


def mission_figure(
    result: MissionResult, scenario: Scenario, path: Path, panels: int = 3, title: str = ""
) -> None:
    """Panels at evenly spaced replans (first and last included): the flown path so far, the enemy
    tracks, the threat disks at that time and the plan made then."""
    tracks = _tracks(result)
    plans = result.plans
    if not plans:
        return
    picks = sorted(set(np.linspace(0, len(plans) - 1, max(1, panels)).round().astype(int).tolist()))
    fig, axes = plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 4.4), squeeze=False)
    hw = scenario.half_width_m
    for ax, k in zip(axes[0], picks, strict=True):
        plan = plans[k]
        t = plan.t_s
        for a in scenario.aircraft:
            tr = tracks[a.name]
            seen = tr[tr[:, 0] <= t + 1e-9]
            colour = _COLOURS.get(a.name, "tab:gray")
            ax.plot(seen[:, 1], seen[:, 2], "-", color=colour, lw=1.5 if a.name == "uav0" else 1.0)
            ax.plot(seen[-1, 1], seen[-1, 2], "o", color=colour, ms=4)
            if a in scenario.threats:
                ax.add_patch(plt.Circle((seen[-1, 1], seen[-1, 2]), a.radius_m, color=colour,
                                        alpha=0.15))
        ax.plot(plan.waypoints_m[:, 0], plan.waypoints_m[:, 1], "--", color="tab:green", lw=1,
                marker=".", ms=4, label="plan")
        ax.set_xlim(-hw, hw)
        ax.set_ylim(-hw, hw)
        ax.set_aspect("equal")
        ok = "feasible" if plan.feasible else "infeasible"
        ax.set_title(f"t = {t:g} s ({ok} plan)", fontsize=9)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(loc="upper left", fontsize=7)
    fig.suptitle(f"{title}: {result.outcome} at t = {result.terminal_time_s:.1f} s", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def convergence_figure(histories: Mapping[str, History], path: Path) -> None:
    """Best objective (feasible part) and best violation against evaluations, one line per run."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    for label, h in histories.items():
        feas = h.best_violation == 0
        ax1.step(h.evaluations[feas], h.best_objective[feas], where="post", label=label)
        ax2.step(h.evaluations, np.maximum(h.best_violation, 1e-12), where="post", label=label)
    ax1.set_xlabel("evaluations")
    ax1.set_ylabel("best objective (feasible)")
    ax2.set_xlabel("evaluations")
    ax2.set_ylabel("best violation")
    ax2.set_yscale("log")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
