"""Planning models beyond the paper (docs/problem.md section 10): how a plan sees the threats and the target.

- :data:`THREAT_MODELS`: ``static`` (the paper: threats held where they are), ``predicted`` (each threat
  flies on at its current velocity; a segment's distance to it is the closest approach of the two
  motions over the time UAV0 spends on the segment), ``robust`` (``predicted``, less the largest
  distance by which an enemy obeying docs/problem.md section 2 can have left its prediction by the end of that
  segment, see :func:`deviation_bound_m`).
- :data:`TARGET_MODELS`: ``current`` (the paper: aim at the target's position) or ``predicted`` (aim
  where the target will be when UAV0 can first have it in missile range, see :func:`aim_point`).
- :func:`plan_end` truncates the aim point to a planning horizon.

Every length is metres, every time seconds, every speed metres per second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import numerics

THREAT_MODELS = ("static", "predicted", "robust", "risk")
TARGET_MODELS = ("current", "predicted")
ENCODINGS = ("equal_step", "heading", "controls")
FALLBACKS = ("none", "evasive", "escape")


@dataclass(frozen=True)
class EnemyTurnRule:
    """When and how far an enemy may turn (docs/problem.md section 2), as seen from one replanning instant.

    ``time_to_turn_s`` is the plan time of the next turn: the enemies turn at mission times 10, 20, ...
    s, after the plan of that instant is made, so a plan made at t = 10 s sees a turn at plan time 0.
    """

    time_to_turn_s: float
    turn_interval_s: float = 10.0
    max_yaw_change_deg: float = 30.0
    half_width_m: float = 10_000.0

    @classmethod
    def at(cls, t_s: float, turn_interval_s: float, max_yaw_change_deg: float,
           half_width_m: float) -> EnemyTurnRule:
        """The rule seen by a plan made at mission time ``t_s`` (no turn happens at t = 0)."""
        k = math.ceil(t_s / turn_interval_s - 1e-9)
        next_turn = max(k, 1) * turn_interval_s
        return cls(max(next_turn - t_s, 0.0), turn_interval_s, max_yaw_change_deg, half_width_m)


def turn_deviation_table(speed_m_s: float, rule: EnemyTurnRule, duration_s: float,
                         step_s: float = 1.0) -> NDArray[np.float64]:
    """Upper bound on how far turns can take an enemy from its straight-line prediction, sampled at
    plan times ``0, step_s, 2 step_s, ...`` up to at least ``duration_s``.

    Between turns the enemy flies straight, so its deviation grows linearly: after ``k`` turns its
    heading differs from the predicted one by at most ``min(k * max_yaw, 180)`` degrees, and a leg of
    length ``L`` at heading difference ``a`` moves it ``2 L sin(a / 2)`` from where the predicted leg
    ends. The bound sums those legs (triangle inequality): exact until the second turn, an upper bound
    after it. The table is piecewise linear with its corners on the samples when the turn times fall
    on them (they do in a mission: turn and step times are whole seconds), so linear interpolation
    between samples is exact.
    """
    # Long enough that the last slope is the largest one (a reversed enemy), so extrapolating it is safe.
    to_reversed = (rule.time_to_turn_s + rule.turn_interval_s * math.ceil(180.0 / rule.max_yaw_change_deg)
                   if rule.max_yaw_change_deg > 0 else 0.0)
    n = int(math.ceil(max(duration_s, to_reversed) / step_s)) + 2
    times = np.arange(n) * step_s
    dev = np.zeros(n)
    t_turn = rule.time_to_turn_s
    k = 1
    while t_turn < times[-1]:
        angle = math.radians(min(k * rule.max_yaw_change_deg, 180.0))
        slope = 2.0 * speed_m_s * numerics.cos_sin(angle / 2.0)[1]
        dev += slope * np.clip(times - t_turn, 0.0, rule.turn_interval_s)
        t_turn += rule.turn_interval_s
        k += 1
    return dev


def deviation_tables(threats_m: NDArray[np.float64], velocities_m_s: NDArray[np.float64], rule: EnemyTurnRule,
                     duration_s: float, half_width_m: float,
                     horizon_s: float | None = None) -> NDArray[np.float64]:
    """The robust bound of each threat (rows ``(x, y, radius)`` and their velocities) at plan times
    0, 1, 2, ... s covering ``duration_s``: :func:`turn_deviation_table` plus the wall term of
    :func:`deviation_bound_m`, frozen from ``horizon_s`` on when given. Shape ``(J, K)``."""
    rows = []
    for (x, y, _), v in zip(threats_m, velocities_m_s, strict=True):
        turn = turn_deviation_table(float(np.hypot(*v)), rule, duration_s)
        times = np.arange(len(turn), dtype=float)
        wall = 2.0 * outside_distance_m(np.array([x, y]) + v * times[:, None], half_width_m)
        # The wall term is convex in time, so interpolating its samples linearly over-estimates it:
        # the table stays an upper bound between samples.
        dev = turn + wall
        if horizon_s is not None:
            # frozen from the cap on; the sample before it is the last that may grow, so the cap
            # never cuts the bound short of its own time
            dev = np.minimum(dev, np.interp(horizon_s, times, dev))
        rows.append(dev)
    return np.array(rows) if rows else np.zeros((0, 2))


def outside_distance_m(points_m: ArrayLike, half_width_m: float) -> NDArray[np.float64]:
    """Distance of points ``(..., 2)`` from the square airspace (0 inside)."""
    p = np.asarray(points_m, dtype=float)
    ex = np.maximum(np.abs(p[..., 0]) - half_width_m, 0.0)
    ey = np.maximum(np.abs(p[..., 1]) - half_width_m, 0.0)
    return np.hypot(ex, ey)


def deviation_bound_m(
    tau_s: ArrayLike, table: NDArray[np.float64], position_m: ArrayLike, velocity_m_s: ArrayLike,
    half_width_m: float, step_s: float = 1.0,
) -> NDArray[np.float64]:
    """Largest distance between an enemy's true position at plan time ``tau_s`` and its straight-line
    prediction ``position_m + velocity_m_s * tau_s``: the turn bound of :func:`turn_deviation_table`
    plus twice the prediction's distance outside the airspace.

    Why the wall term suffices: an enemy reflecting at the border is the folding of an enemy flying
    in the unbounded plane (a turn after a reflection is a mirrored turn, and the turn range is
    symmetric), folding never increases distances, and a point folded into the square moves by at most
    twice its distance from it. Both terms grow with ``tau_s`` (the prediction, a straight line from
    inside the square, never comes back once it has left), so the bound at the end of a segment holds
    over the whole segment.
    """
    tau = np.asarray(tau_s, dtype=float)
    turn = np.interp(tau / step_s, np.arange(len(table)), table)
    # beyond the table, the bound grows at its last slope (2 * speed: a reversed enemy)
    last = len(table) - 1
    slope = table[last] - table[last - 1]
    turn = np.where(tau / step_s > last, table[last] + slope * (tau / step_s - last), turn)
    pred = np.asarray(position_m, dtype=float) + np.asarray(velocity_m_s, dtype=float) * tau[..., None]
    return turn + 2.0 * outside_distance_m(pred, half_width_m)


def aim_point(
    uav_m: ArrayLike, uav_speed_m_s: float, target_m: ArrayLike, target_velocity_m_s: ArrayLike,
    reach_m: float, half_width_m: float,
) -> tuple[NDArray[np.float64], float | None]:
    """Where to aim to have the target in missile range soonest, flying straight at constant speed.

    Solves ``|T + u tau - S| = v tau + reach`` for the smallest ``tau >= 0`` (T, u: the target's position
    and velocity; S, v: UAV0's position and speed) and returns ``(T + u tau, tau)``: heading for that
    point puts the target in range at ``tau``. When the target flies away faster than UAV0 can close
    (it is twice as fast), there may be no such ``tau``: then the current position is returned with
    ``None``, the paper's aim. A point outside the airspace is clipped into it (the target would have
    reflected at the border before getting there).
    """
    s = np.asarray(uav_m, dtype=float)
    t = np.asarray(target_m, dtype=float)
    u = np.asarray(target_velocity_m_s, dtype=float)
    d = t - s
    if float(np.hypot(*d)) <= reach_m:
        return t.copy(), 0.0
    # |d + u tau|^2 = (v tau + R)^2  ->  a tau^2 + b tau + c = 0
    a = numerics.dot2(u, u) - uav_speed_m_s**2
    b = 2.0 * numerics.dot2(d, u) - 2.0 * uav_speed_m_s * reach_m
    c = numerics.dot2(d, d) - reach_m**2
    roots: list[float] = []
    if abs(a) < 1e-12:
        if b < 0.0:
            roots = [-c / b]
    else:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            roots = [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)]
    valid = sorted(r for r in roots if r >= 0.0)
    if not valid:
        return t.copy(), None
    tau = valid[0]
    return np.clip(t + u * tau, -half_width_m, half_width_m), tau


def plan_end(start_m: ArrayLike, aim_m: ArrayLike, horizon_m: float | None) -> NDArray[np.float64]:
    """The end point of a plan: the aim point, or the point ``horizon_m`` along the way to it."""
    s = np.asarray(start_m, dtype=float)
    a = np.asarray(aim_m, dtype=float)
    dist = float(np.hypot(*(a - s)))
    if horizon_m is None or dist <= horizon_m:
        return a.copy()
    return s + (a - s) * (horizon_m / dist)
