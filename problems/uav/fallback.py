"""What UAV0 flies when its plan is not safe: the fallbacks (docs/problem.md sections 6 and 10).

- ``evasive`` (:func:`safest`): after every replan the mission checks the plan over the next
  ``fallback_horizon_s`` seconds of flight; if it enters a threat disk or leaves the airspace there, UAV0
  flies the least violating of the plan and a set of evasive manoeuvres (:func:`evasive_manoeuvres`)
  over that window instead.
- ``escape`` (:func:`escape`), the inevitable-collision-state idea: the plan is flown only if, from the
  state it leaves UAV0 in after the control period, at least one escape manoeuvre (the rest of the plan
  itself, or an evasive manoeuvre) stays clear for ``fallback_horizon_s`` seconds; otherwise UAV0 flies,
  from where it is, the path least likely to be hit over the control period and that window.

"Clear" is judged under the planning model (:func:`path_violation`): no disk entered under ``static``,
``predicted`` or ``robust``; under ``risk``, an estimated hit probability within the bound. A path must
also keep the airspace: inside at every point checked, and viable at the window's end (a turn at the
limit keeps it inside from there, see :mod:`.airspace`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import airspace, kernel_numpy, models, numerics, risk
from .guidance import point_at


def evasive_manoeuvres(position_m: NDArray[np.float64], heading_deg: float, speed_m_s: float,
                       max_turn_deg: float, horizon_s: float) -> dict[str, NDArray[np.float64]]:
    """Flyable escape paths from the current state, one waypoint per second for ``horizon_s`` seconds:
    straight on, and turns at the limit to either side held for 1 to 6 seconds (up to 180 degrees at
    30 degrees per second), then straight. Returns ``{name: (K, 2) world points}``."""
    steps = int(math.ceil(horizon_s))
    k = np.arange(1, steps + 1)
    out: dict[str, NDArray[np.float64]] = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for held in range(0, 7):
            if held == 0 and side == "right":
                continue
            name = "straight" if held == 0 else f"{side}_{held * max_turn_deg:g}"
            cos, sin = numerics.cos_sin_deg(heading_deg + sign * max_turn_deg * np.minimum(k, held))
            legs = speed_m_s * np.stack([cos, sin], axis=-1)
            out[name] = np.vstack([position_m, position_m + np.cumsum(legs, axis=0)])
    return out


def _window(path: NDArray[np.float64], speed_m_s: float, horizon_s: float) -> NDArray[np.float64]:
    """Arc lengths checked on a path over its first ``horizon_s`` seconds: its own vertices in the
    window, one point a second, and the window's end."""
    seg = np.diff(path, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    reach = speed_m_s * horizon_s
    return np.union1d(cum[cum < reach], np.linspace(0.0, reach, int(math.ceil(horizon_s)) + 1))


def airspace_violation(paths_m: list[NDArray[np.float64]], speed_m_s: float, horizon_s: float,
                       half_width_m: float, max_turn_deg: float, step_s: float = 1.0) -> NDArray[np.float64]:
    """How far each path (continued straight past its end) leaves the airspace over its first
    ``horizon_s`` seconds, plus how far the turn circles at the window's end poke out of it (0 when the
    state there is viable), both over the half width: shape ``(len(paths),)``, 0 exactly when it keeps
    the airspace."""
    out = np.zeros(len(paths_m))
    leg = speed_m_s * step_s
    for k, path in enumerate(paths_m):
        arcs = _window(path, speed_m_s, horizon_s)
        pts = np.stack([point_at(path, float(a)) for a in arcs])
        end = pts[-1] - point_at(path, float(arcs[-1]) - 1.0)
        heading = math.degrees(numerics.atan2(float(end[1]), float(end[0])))
        excess = airspace.circle_excess_m(pts[-1], heading, leg, max_turn_deg, half_width_m).min()
        excess = 0.0 if excess <= airspace.VIABLE_TOLERANCE_M else float(excess)
        out[k] = (models.outside_distance_m(pts, half_width_m).sum() + excess) / half_width_m
    return out


def threat_violation(problem: Any, paths_m: list[NDArray[np.float64]],
                     horizon_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(hit probability, violation)`` of world paths over their first ``horizon_s`` seconds under
    ``problem``'s threat model (each path continued straight past its end), each ``(len(paths),)``.

    Under ``risk``: the risk check of :mod:`.risk` (probability and its violation). Otherwise the
    probability is NaN and the violation is the plan's own normalised excess, ``(r - d) / r`` per
    segment and threat inside a disk.
    """
    speed = problem.speed_m_s
    if problem.threat_model == "risk":
        samples, setting = problem.risk
        cells = max(int(math.ceil(horizon_s / samples.step_s - 1e-9)), 1)
        grid = [risk.polyline_grid(p[None, :, 0], p[None, :, 1], speed, cells, samples.step_s)
                for p in paths_m]
        ux = np.vstack([g[0] for g in grid])
        uy = np.vstack([g[1] for g in grid])
        packed = risk.pack(samples, setting, problem.half_width_m)
        return risk.check(ux, uy, packed, cells, risk.compiled(problem.kernel))
    vel = problem.threat_velocities_m_s
    if problem.threat_model == "static":
        vel = 0.0 * vel
    tiny = np.finfo(float).tiny
    out = np.zeros(len(paths_m))
    mode = problem.threat_mode if problem.threat_mode >= 0 else kernel_numpy.MOVING
    for k, path in enumerate(paths_m):
        arcs = _window(path, speed, horizon_s)
        pts = np.stack([point_at(path, float(a)) for a in arcs])
        d = kernel_numpy.segment_threat_distances(
            pts[None, :, 0], pts[None, :, 1], arcs[None] / speed, problem.threats, vel,
            problem.deviation, mode)[:, 0]
        r = problem.threats[:, 2:3]
        out[k] = np.where(d <= r, np.maximum((r - d) / r, tiny), 0.0).sum()
    return np.full(len(paths_m), np.nan), out


def path_violation(problem: Any, paths_m: list[NDArray[np.float64]], horizon_s: float,
                   step_s: float = 1.0) -> NDArray[np.float64]:
    """Threat and airspace violation of world paths over their first ``horizon_s`` seconds of flight
    under ``problem``'s threat model (each path continued straight past its end), shape
    ``(len(paths),)``: 0 exactly when the path is clear (:func:`threat_violation`) and keeps the airspace
    (:func:`airspace_violation`)."""
    _, threat = threat_violation(problem, paths_m, horizon_s)
    return threat + airspace_violation(paths_m, problem.speed_m_s, horizon_s, problem.half_width_m,
                                       problem.options["max_turn_deg"], step_s)


def _least_risky(problem: Any, candidates: dict[str, NDArray[np.float64]], horizon_s: float,
                 step_s: float) -> str:
    """The name of the candidate to fly: inside the airspace first, then the lowest hit probability
    (under ``risk``), then the lowest violation; the first of equals (the plan, listed first)."""
    names = list(candidates)
    paths = [candidates[k] for k in names]
    prob, threat = threat_violation(problem, paths, horizon_s)
    space = airspace_violation(paths, problem.speed_m_s, horizon_s, problem.half_width_m,
                               problem.options["max_turn_deg"], step_s)
    prob = np.nan_to_num(prob, nan=0.0)
    order = np.lexsort((np.arange(len(names)), threat, prob, space))
    return names[int(order[0])]


def safest(problem: Any, plan_m: NDArray[np.float64], position_m: NDArray[np.float64],
           heading_deg: float, speed_m_s: float, max_turn_deg: float, horizon_s: float,
           step_s: float = 1.0) -> tuple[str, NDArray[np.float64]]:
    """``(name, path)``: the plan (``"plan"``) if it is clear over ``horizon_s`` under ``problem``'s threat
    model, else the least violating of it and the evasive manoeuvres from UAV0's state over that window
    (the plan wins ties)."""
    if path_violation(problem, [plan_m], horizon_s, step_s)[0] == 0.0:
        return "plan", plan_m
    candidates = {"plan": plan_m, **evasive_manoeuvres(position_m, heading_deg, speed_m_s, max_turn_deg,
                                                       horizon_s)}
    names = list(candidates)
    viol = path_violation(problem, [candidates[k] for k in names], horizon_s, step_s)
    best = names[int(np.argmin(viol))]  # argmin keeps the first of equals: the plan
    return best, candidates[best]


def escape(problem: Any, plan_m: NDArray[np.float64], position_m: NDArray[np.float64], heading_deg: float,
           speed_m_s: float, max_turn_deg: float, horizon_s: float, period_s: float,
           step_s: float = 1.0) -> tuple[str, NDArray[np.float64], bool]:
    """``(name, path, passed)``: the plan when some escape from where it leaves UAV0 after ``period_s``
    stays clear for ``horizon_s`` (``passed``), else the least risky of the plan and the evasive
    manoeuvres from UAV0's state over ``period_s + horizon_s`` (see the module docstring)."""
    window = period_s + horizon_s
    arc = speed_m_s * period_s
    seg = np.diff(plan_m, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    there = point_at(plan_m, arc)
    before = point_at(plan_m, max(arc - 1.0, 0.0))
    direction = there - before
    heading = (math.degrees(numerics.atan2(float(direction[1]), float(direction[0]))) if np.any(direction)
               else heading_deg)
    head = np.vstack([plan_m[cum < arc], there])
    turns = evasive_manoeuvres(there, heading, speed_m_s, max_turn_deg, horizon_s)
    escapes = [plan_m] + [np.vstack([head, m[1:]]) for m in turns.values()]
    if np.any(path_violation(problem, escapes, window, step_s) == 0.0):
        return "plan", plan_m, True
    candidates = {"plan": plan_m, **evasive_manoeuvres(position_m, heading_deg, speed_m_s, max_turn_deg,
                                                       window)}
    best = _least_risky(problem, candidates, window, step_s)
    return best, candidates[best], False
