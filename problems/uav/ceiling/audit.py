"""The ceiling's audit: the path found is flown through the mission's simulator and must agree with the
search (:func:`ceiling` is search, replay and check in one call)."""

from __future__ import annotations

import math

import numpy as np

from ..mission import MissionResult, UavOnlinePathProblem
from .deepening import search
from .settings import CeilingReplayError, CeilingResult, CeilingSettings


def replay(mission: UavOnlinePathProblem, result: CeilingResult, scenario_seed: int = 0) -> MissionResult:
    """Fly the search's path through the mission's simulator (:meth:`UavOnlinePathProblem.fly_path`).

    A found path is flown in ``mission`` itself. When nothing was found, the partial path (the deepest
    layer's state nearest the target) is flown in a copy of the mission that ends when the path ends, so
    its replay is a ``timeout`` at that time (a start with no clear first step: one straight step).
    """
    sc = mission.scenario
    dt = float(sc.time_step_s)
    path = result.path_m
    if len(path) < 2:  # fly_path needs a leg: straight on (past a success it is never flown)
        rad = math.radians(sc.uav.heading_deg)
        leg = sc.uav.speed_m_s * dt * np.array([math.cos(rad), math.sin(rad)])
        path = np.vstack([path[0], path[0] + leg])
    flyer = mission
    if not result.found:
        flyer = UavOnlinePathProblem(sc, mission.control_period_s, (len(path) - 1) * dt, mission.n_points,
                                     planning=mission.planning, **mission.problem_options)
    return flyer.fly_path(path, scenario_seed)


def check_replay(result: CeilingResult, flown: MissionResult, dt_s: float = 1.0) -> None:
    """Raise :class:`CeilingReplayError` unless the replay confirms the search: a success at the claimed
    time, flown within the turn limit; for a partial path, no hit before its end."""
    if result.found:
        if flown.outcome != "success" or abs(flown.terminal_time_s - float(result.time_s or 0.0)) > 1e-9:
            raise CeilingReplayError(
                f"the search found a success at t = {result.time_s} s, the replay gave {flown.outcome} at "
                f"t = {flown.terminal_time_s} s")
    elif flown.outcome == "shot_down" and len(result.path_m) > 1:
        raise CeilingReplayError(f"the search kept a path clear for {(len(result.path_m) - 1) * dt_s} s, "
                                 f"the replay was shot down at t = {flown.terminal_time_s} s")
    if flown.turn_violations:
        raise CeilingReplayError(f"the replay broke the turn limit {flown.turn_violations} times")


def ceiling(mission: UavOnlinePathProblem, scenario_seed: int = 0,
            settings: CeilingSettings | None = None) -> tuple[CeilingResult, MissionResult]:
    """Search, replay and check: ``(search result, replayed mission)``; report the replayed one."""
    result = search(mission, scenario_seed, settings)
    flown = replay(mission, result, scenario_seed)
    check_replay(result, flown, mission.scenario.time_step_s)
    return result, flown
