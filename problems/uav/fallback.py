"""What UAV0 flies when its plan is not safe: the evasive fallback (docs/problem.md section 10).

After every replan the mission checks the plan over the next ``fallback_horizon_s`` seconds of flight; if
it enters a threat disk or leaves the airspace there, UAV0 flies the least violating of the plan and a set
of evasive manoeuvres (:func:`evasive_manoeuvres`) over that window instead (:func:`safest`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from . import kernel_numpy, models
from .guidance import point_at
from .planning import PlanProblem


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
            headings = np.radians(heading_deg + sign * max_turn_deg * np.minimum(k, held))
            legs = speed_m_s * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
            out[name] = np.vstack([position_m, position_m + np.cumsum(legs, axis=0)])
    return out



def path_violation(problem: PlanProblem, paths_m: list[NDArray[np.float64]],
                   horizon_s: float) -> NDArray[np.float64]:
    """Threat and airspace violation of world paths over their first ``horizon_s`` seconds of flight
    under ``problem``'s threat model (each path continued straight past its end), shape ``(len(paths),)``.

    The same normalised excesses as the plan's violation: ``(r - d) / r`` per segment and threat inside a
    disk, distance outside the airspace over its half width per waypoint.
    """
    speed = problem.speed_m_s
    reach = speed * horizon_s
    vel = problem.threat_velocities_m_s
    if problem.threat_model == "static":
        vel = 0.0 * vel
    tiny = np.finfo(float).tiny
    out = np.zeros(len(paths_m))
    for k, path in enumerate(paths_m):
        seg = np.diff(path, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        # the path's own vertices inside the horizon, one point a second, and the horizon's end
        arcs = np.union1d(cum[cum < reach], np.linspace(0.0, reach, int(math.ceil(horizon_s)) + 1))
        pts = np.stack([point_at(path, float(a)) for a in arcs])
        d = kernel_numpy.segment_threat_distances(
            pts[None, :, 0], pts[None, :, 1], arcs[None] / speed, problem.threats, vel,
            problem.cost_params.deviation, problem.cost_params.threat_mode)[:, 0]
        r = problem.threats[:, 2:3]
        out[k] = np.where(d <= r, np.maximum((r - d) / r, tiny), 0.0).sum()
        out[k] += (models.outside_distance_m(pts, problem.half_width_m) / problem.half_width_m).sum()
    return out


def safest(problem: PlanProblem, plan_m: NDArray[np.float64], position_m: NDArray[np.float64],
           heading_deg: float, speed_m_s: float, max_turn_deg: float,
           horizon_s: float) -> tuple[str, NDArray[np.float64]]:
    """``(name, path)``: the plan (``"plan"``) if it is clear over ``horizon_s`` under ``problem``'s threat
    model, else the least violating of it and the evasive manoeuvres from UAV0's state over that window
    (the plan wins ties)."""
    if path_violation(problem, [plan_m], horizon_s)[0] == 0.0:
        return "plan", plan_m
    candidates = {"plan": plan_m, **evasive_manoeuvres(position_m, heading_deg, speed_m_s, max_turn_deg,
                                                       horizon_s)}
    names = list(candidates)
    viol = path_violation(problem, [candidates[k] for k in names], horizon_s)
    best = names[int(np.argmin(viol))]  # argmin keeps the first of equals: the plan
    return best, candidates[best]
