"""The figures of one mission run, drawn from its files (:class:`metaopt.uav.run_files.MissionRun`), so
that the run itself and the report draw them from the same data with the same code (matplotlib, Agg).

- :func:`mission_figure` (``mission.png``): the airspace at a few replans and at the end, in metres,
  with every aircraft's track, the threat disks where the threats were at that instant, the plan made
  then, and where UAV0 was hit or reached the target; below, UAV0's clearance to the nearest threat disk
  and its heading change per second against time, with the limits drawn;
- ``convergence.png``: the plan at t = 0's best objective and violation against evaluations (after the
  paper's figure 6), :func:`metaopt.figures.convergence_figure`;
- :func:`mission_animation` (``mission.gif`` with ``output.animation=true``): the mission second by second,
  with the mission figure's legend.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from metaopt.figures import convergence_figure, legend_below, save  # noqa: E402
from metaopt.uav.run_files import MissionRun as Run  # noqa: E402

UAV_COLOUR, TARGET_COLOUR, PLAN_COLOUR = "tab:blue", "tab:red", "tab:green"
THREAT_COLOURS = ("tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")
OUTCOME_COLOURS = {"success": "tab:green", "shot_down": "tab:red", "timeout": "tab:gray"}
OUTCOME_MARKERS = {"success": "*", "shot_down": "X", "timeout": "s"}
OUTCOME_WORDS = {"success": "target in range", "shot_down": "hit", "timeout": "timeout"}


# --- what a mission figure needs from the files ---------------------------------------------------------


def colours(run: Run) -> dict[str, str]:
    """A colour per aircraft: UAV0 blue, the target red, the threats in turn."""
    out = {run.uav: UAV_COLOUR, run.target: TARGET_COLOUR}
    threats = [a for a in run.aircraft if a not in out]
    out.update({a: THREAT_COLOURS[i % len(THREAT_COLOURS)] for i, a in enumerate(threats)})
    return out


def position_at(track: NDArray[np.float64], t_s: float) -> NDArray[np.float64]:
    """``(x_m, y_m)`` of a track (rows ``t, x, y, ...``) at time ``t_s``, linear between samples (the
    aircraft fly straight within a time step, except where UAV0 passes a waypoint)."""
    return np.array([np.interp(t_s, track[:, 0], track[:, 1]), np.interp(t_s, track[:, 0], track[:, 2])])


def track_until(track: NDArray[np.float64], t_s: float) -> NDArray[np.float64]:
    """The track's ``(x_m, y_m)`` points up to ``t_s``, ending exactly at ``t_s``: shape ``(k, 2)``."""
    seen = track[track[:, 0] < t_s - 1e-9, 1:3]
    return np.vstack([seen, position_at(track, t_s)])


def terminal_time(run: Run) -> float:
    """When the mission ended (result.json's ``terminal_time_s``: the moment of the hit, not the end
    of the time step it happened in); the last trajectory time for a run that lacks it."""
    t = run.result.get("terminal_time_s")
    return float(t) if t is not None else float(run.trajectory["t"].max())


def clearance_series(run: Run) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(t_s, clearance_m)``: UAV0's distance to the nearest threat disk (centre distance minus radius,
    negative inside) at every recorded instant up to the end, and at the end itself."""
    tracks = run.tracks()
    radii = run.scenario.get("threat_radius_m") or {}
    end = terminal_time(run)
    uav = tracks[run.uav]
    times = np.append(uav[uav[:, 0] < end - 1e-9, 0], end)
    best = np.full(times.shape, np.inf)
    for name, r in radii.items():
        if name not in tracks:
            continue
        d = [np.hypot(*(position_at(uav, t) - position_at(tracks[name], t))) - r for t in times]
        best = np.minimum(best, d)
    return times, best


def turn_series(run: Run) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(t_s, turn_deg)``: UAV0's heading change at the start of every recorded time step it flew
    (the heading of a row is the track flown into it, so the change from row k to k + 1 happens at
    row k's time); steps that start after the end are left out."""
    uav = run.tracks()[run.uav]
    turns = np.abs((np.diff(uav[:, 3]) + 180.0) % 360.0 - 180.0)
    starts = uav[:-1, 0]
    keep = starts < terminal_time(run) - 1e-9
    return starts[keep], turns[keep]


# --- the mission figure --------------------------------------------------------------------------------


def _picks(n_plans: int, panels: int) -> list[int]:
    return sorted(set(np.linspace(0, n_plans - 1, max(1, panels)).round().astype(int).tolist()))


def draw_airspace(ax: Any, run: Run, t_s: float, plan: Any = None, tracks: Mapping[str, Any] | None = None,
                  end_marker: bool = False) -> None:
    """One map panel at time ``t_s``: tracks up to then, positions, threat disks, ``plan``, and (with
    ``end_marker``) the outcome where UAV0 was at the end."""
    tracks = tracks if tracks is not None else run.tracks()
    col = colours(run)
    radii = run.scenario.get("threat_radius_m") or {}
    half = float(run.scenario.get("half_width_m") or max(np.abs(run.trajectory[["x", "y"]].to_numpy()).max()
                                                         * 1.05, 1.0))
    ax.add_patch(plt.Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=0.8, color="0.6"))
    for name, tr in tracks.items():
        pts = track_until(tr, t_s)
        ax.plot(pts[:, 0], pts[:, 1], "-", color=col[name], lw=1.6 if name == run.uav else 1.0)
        ax.plot(pts[-1, 0], pts[-1, 1], "o", color=col[name], ms=4)
        if name in radii:
            ax.add_patch(plt.Circle(tuple(pts[-1]), radii[name], facecolor=col[name], alpha=0.15,
                                    edgecolor=col[name], lw=0.8))
    if plan is not None:
        ax.plot(plan.waypoints_m[:, 0], plan.waypoints_m[:, 1], "--", color=PLAN_COLOUR, lw=1, marker=".",
                ms=4)
    if end_marker:
        outcome = str(run.result.get("outcome", ""))
        p = position_at(tracks[run.uav], t_s)
        ax.plot(*p, OUTCOME_MARKERS.get(outcome, "s"), color=OUTCOME_COLOURS.get(outcome, "k"), ms=13,
                mec="k", mew=0.8, zorder=5)
        ax.annotate(f"{OUTCOME_WORDS.get(outcome, outcome)} at t = {t_s:.2f} s", p, xytext=(8, -14),
                    textcoords="offset points", fontsize=8, fontweight="bold")
    ax.set_xlim(-half * 1.02, half * 1.02)
    ax.set_ylim(-half * 1.02, half * 1.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.ticklabel_format(style="plain")


def _legend_handles(run: Run) -> list[Any]:
    col = colours(run)
    radii = run.scenario.get("threat_radius_m") or {}
    handles: list[Any] = []
    for name in run.aircraft:
        role = " (UAV0)" if name == run.uav else ""
        disk = f", disk r = {radii[name]:g} m" if name in radii else ""
        handles.append(Line2D([], [], color=col[name], marker="o", ms=4, label=f"{name}{role}{disk}"))
    handles.append(Line2D([], [], color=PLAN_COLOUR, ls="--", marker=".", label="plan made at that replan"))
    outcome = str(run.result.get("outcome", ""))
    if outcome:
        handles.append(Line2D([], [], ls="", marker=OUTCOME_MARKERS.get(outcome, "s"), ms=10, mec="k",
                              color=OUTCOME_COLOURS.get(outcome, "k"),
                              label=f"UAV0 at the end: {OUTCOME_WORDS.get(outcome, outcome)}"))
    handles.append(Patch(facecolor="none", edgecolor="0.6", label="airspace boundary"))
    return handles


def mission_title(run: Run, label: str | None = None) -> str:
    """``LABEL: OUTCOME at t = ... s (seeds)``; the label defaults to the optimizer's name."""
    r = run.result
    return (f"{label or r.get('optimizer', '?')}: {r.get('outcome', '?')} at t = {terminal_time(run):.2f} s "
            f"(seed {r.get('seed')}, scenario_seed {r.get('scenario_seed')})")


def mission_figure(run: Run, panels: int = 3, title: str | None = None) -> Any:
    """Map panels at evenly spaced replans (the first included; the last panel at the mission's end,
    with the last plan), over a row of two time series: UAV0's clearance to the nearest threat disk
    (with 0, the disk edge, and the continuous-time minimum from result.json) and its heading change
    per second (with the turn limit where result.json records it). Returns the matplotlib figure."""
    plans = run.plan_list()
    tracks = run.tracks()
    end = terminal_time(run)
    picks = _picks(len(plans), panels) if plans else [0]
    n = len(picks)
    fig = plt.figure(figsize=(max(4.4 * n, 9.0), 8.6))
    gs = fig.add_gridspec(2, 2 * n, height_ratios=(1.5, 1.0))
    for i, k in enumerate(picks):
        ax = fig.add_subplot(gs[0, 2 * i:2 * i + 2])
        last = i == n - 1
        plan = plans[k] if plans else None
        t_show = end if last else (plan.t_s if plan else 0.0)
        draw_airspace(ax, run, t_show, plan, tracks, end_marker=last)
        if last:
            head = f"end, t = {end:.2f} s" + (f" (last plan at t = {plan.t_s:g} s)" if plan else "")
        else:
            head = f"t = {plan.t_s:g} s, replan {k + 1} ({'feasible' if plan.feasible else 'infeasible'})"
        ax.set_title(head, fontsize=9)

    ax_c = fig.add_subplot(gs[1, :n])
    t, c = clearance_series(run)
    if np.isfinite(c).any():
        ax_c.plot(t, c, "-", color=UAV_COLOUR, lw=1.2, label="sampled every time step")
        ax_c.axhline(0.0, color="tab:red", lw=1, ls="--", label="disk edge (inside: hit)")
        cmin = run.result.get("min_threat_clearance_m")
        if cmin is not None:
            ax_c.axhline(cmin, color="k", lw=0.8, ls=":", label=f"continuous-time minimum {cmin:.1f} m")
    else:
        ax_c.text(0.5, 0.5, "no threat radii in result.json", transform=ax_c.transAxes, ha="center")
    ax_c.set_xlabel("t (s)")
    ax_c.set_ylabel("clearance to nearest threat disk (m)")
    ax_c.grid(alpha=0.3)
    ax_c.legend(fontsize=7, loc="upper right")

    ax_h = fig.add_subplot(gs[1, n:])
    t, turn = turn_series(run)
    ax_h.plot(t, turn, "-", color=UAV_COLOUR, lw=1.0, marker=".", ms=3, label="UAV0")
    limit = run.scenario.get("max_turn_deg")
    if limit is not None:
        ax_h.axhline(limit, color="tab:red", lw=1, ls="--", label=f"turn limit {limit:g} deg")
        over = turn > limit + 1e-9
        if over.any():
            ax_h.plot(t[over], turn[over], "o", color="tab:red", ms=4, label=f"over the limit ({over.sum()})")
    ax_h.set_xlabel("t (s)")
    ax_h.set_ylabel("heading change per second (deg)")
    ax_h.grid(alpha=0.3)
    ax_h.legend(fontsize=7, loc="upper right")
    for ax in (ax_c, ax_h):
        ax.axvline(end, color="0.3", lw=0.8)
        ax.set_xlim(0, max(end, 1.0) * 1.02)
    fig.suptitle(title or mission_title(run), fontsize=10)
    legend_below(fig, ax_c, ncol=4, handles=_legend_handles(run))
    return fig


# --- animation -----------------------------------------------------------------------------------------


def animation_figure(run: Run) -> tuple[Any, Any]:
    """``(figure, map axes)`` of the animation: the map at t = 0 above, the legend of every aircraft, the
    plan and the outcome below (laid out once, with the axes' labels, and kept while the map is redrawn
    frame by frame)."""
    handles = _legend_handles(run)
    rows = math.ceil(len(handles) / 2)
    fig, ax = plt.subplots(figsize=(5.6, 6.2 + 0.22 * rows))
    draw_airspace(ax, run, 0.0)
    ax.set_title(f"{mission_title(run)}\nt = 0.00 s", fontsize=8)
    legend_below(fig, ax, ncol=2, handles=handles)
    return fig, ax


def mission_animation(run: Run, path: Path, max_frames: int = 120, fps: int = 8) -> Path:
    """A GIF of the mission (matplotlib.animation with the Pillow writer): one frame per recorded time
    step (every k-th step when there are more than ``max_frames``), the last at the mission's end, with
    the mission figure's legend under the map."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    plans = run.plan_list()
    tracks = run.tracks()
    end = terminal_time(run)
    times = np.unique(run.trajectory["t"].to_numpy(float))
    times = times[times < end - 1e-9]
    step = max(1, math.ceil(len(times) / max(1, max_frames - 1)))
    frames = [*times[::step].tolist(), end]
    fig, ax = animation_figure(run)

    def draw(t: float) -> None:
        ax.clear()
        plan = next((p for p in reversed(plans) if p.t_s <= t + 1e-9), None)
        draw_airspace(ax, run, t, plan, tracks, end_marker=t >= end)
        ax.set_title(f"{mission_title(run)}\nt = {t:.2f} s", fontsize=8)

    anim = FuncAnimation(fig, draw, frames=frames, interval=1000 / fps, repeat=False)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=72)
    plt.close(fig)
    return path


# --- a run's figures -----------------------------------------------------------------------------------


def draw_mission(run: Run, panels: int = 3, animation: bool = False) -> list[Path]:
    """Write a mission run's figures into its directory (mission.png; convergence.png when the plan at
    t = 0 has a record; mission.gif with ``animation``); returns the files written."""
    written = []
    if len(run.trajectory):
        written.append(save(mission_figure(run, panels), run.path / "mission.png"))
        if animation:
            written.append(mission_animation(run, run.path / "mission.gif"))
    if run.convergence is not None:
        r = run.result
        fig = convergence_figure({str(r.get("optimizer", "")): run.convergence},
                                 f"plan at t = 0, seed {r.get('seed')}")
        written.append(save(fig, run.path / "convergence.png"))
    return written
