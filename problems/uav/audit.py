"""After a mission: what each plan would have met had it been flown as planned (for calibrating the
``risk`` model's estimates, docs/problem.md section 10).

:func:`check_horizon_s` is the stretch of plan time a plan's risk counts (the risk horizon, cut at the
first whole second at which the target's prediction is within UAV0's range along the plan);
:func:`realised_hits` replays every plan against the true enemies over that stretch. The true
enemy motion does not depend on UAV0 (:meth:`UavOnlinePathProblem.enemy_future`), so every plan gets
its answer, also those whose horizon runs past the mission's end.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import risk
from .simulation import Track, closest_approach


def check_horizon_s(mission: Any, path_m: NDArray[np.float64], target_m: NDArray[np.float64],
                    target_velocity_m_s: NDArray[np.float64]) -> float:
    """Seconds of plan time over which the plan's risk is counted (see the module docstring)."""
    pm, sc = mission.planning, mission.scenario
    setting = risk.RiskSetting(pm.risk_bound, pm.risk_horizon_s, tuple(target_m), tuple(target_velocity_m_s),
                               sc.uav.radius_m, sc.uav.speed_m_s)
    cells = setting.cells
    p = np.asarray(path_m, dtype=float)
    ux, uy = risk.polyline_grid(p[None, :, 0], p[None, :, 1], sc.uav.speed_m_s, cells, risk.RISK_STEP_S)
    target = risk.target_track(setting, cells, sc.half_width_m)
    return float(risk.count_window(ux, uy, target, sc.uav.radius_m, cells)[0]) * risk.RISK_STEP_S


def _uav_track(path_m: NDArray[np.float64], speed_m_s: float, t0_s: float, t1_s: float) -> Track:
    """UAV0 flying the polyline from its first point at ``speed_m_s``, over plan times [t0, t1], its
    vertices in that span as breakpoints (times from 0)."""
    seg = np.diff(path_m, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    times = np.union1d([t0_s, t1_s], cum[(cum > speed_m_s * t0_s) & (cum < speed_m_s * t1_s)] / speed_m_s)
    points = np.stack([_point(path_m, cum, speed_m_s * t) for t in times])
    return Track(times - t0_s, points)


def _point(path_m: NDArray[np.float64], cum: NDArray[np.float64], arc_m: float) -> NDArray[np.float64]:
    if arc_m <= cum[-1]:
        return np.array([np.interp(arc_m, cum, path_m[:, c]) for c in range(2)])
    last = path_m[-1] - path_m[-2]
    norm = float(np.hypot(*last))
    return path_m[-1] + (arc_m - cum[-1]) * (last / norm if norm > 0 else np.zeros(2))


def realised_hits(mission: Any, result: Any, scenario_seed: int) -> None:
    """Fill each plan's ``realised_hit``: 1 when a threat's true motion comes within its radius of UAV0
    flying the plan as planned over its ``check_horizon_s``, else 0 (continuous time, as the mission's
    contact check)."""
    plans = result.plans
    if not plans:
        return
    dt = mission.scenario.time_step_s
    speed = mission.scenario.uav.speed_m_s
    radii = [a.radius_m for a in mission.scenario.threats]
    last = max(p.t_s + p.check_horizon_s for p in plans)
    future = mission.enemy_future(scenario_seed, duration_s=math.ceil(last / dt + 1e-9) * dt + dt)
    for rec in plans:
        k0 = int(round(rec.t_s / dt))
        hit = 0.0
        for c in range(int(round(rec.check_horizon_s / dt))):
            uav = _uav_track(rec.waypoints_m, speed, c * dt, (c + 1) * dt)
            enemies = future[k0 + c]
            if any(closest_approach(uav, enemies[1 + j], r)[1] is not None for j, r in enumerate(radii)):
                hit = 1.0
                break
        rec.realised_hit = hit
