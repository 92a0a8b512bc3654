"""Kinematics of the mission: straight flight (with reflection at the border for the enemies), and the
closest approach of two piecewise-linear motions in continuous time (docs/problem.md, sections 2 and 6).

A motion over one time step is a :class:`Track`: breakpoint times (starting at 0) and the positions at
those times; the aircraft moves linearly between breakpoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import numerics


@dataclass(frozen=True)
class Track:
    """Piecewise-linear motion: ``times_s`` of shape ``(K,)`` ascending from 0, ``points_m`` ``(K, 2)``."""

    times_s: NDArray[np.float64]
    points_m: NDArray[np.float64]

    def at(self, times_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Positions at the given times, shape ``(len(times_s), 2)``."""
        return np.stack(
            [np.interp(times_s, self.times_s, self.points_m[:, c]) for c in range(2)], axis=-1
        )


def move_reflecting(
    position_m: NDArray[np.float64],
    velocity_m_s: NDArray[np.float64],
    duration_s: float,
    half_width_m: float,
) -> tuple[Track, NDArray[np.float64]]:
    """Fly straight for ``duration_s`` inside ``[-half_width_m, half_width_m]^2``, reflecting at walls.

    At a wall the velocity component pointing out of the square changes sign. Returns the track and
    the velocity at the end.
    """
    pos = np.array(position_m, dtype=float)
    vel = np.array(velocity_m_s, dtype=float)
    times = [0.0]
    points = [pos.copy()]
    elapsed = 0.0
    for _ in range(16):  # at most two walls per step in practice; the bound only guards the loop
        remaining = duration_s - elapsed
        hit = np.full(2, np.inf)
        with np.errstate(over="ignore"):  # a tiny velocity component: the wall is never reached (inf)
            for c in range(2):
                if vel[c] > 0.0:
                    hit[c] = (half_width_m - pos[c]) / vel[c]
                elif vel[c] < 0.0:
                    hit[c] = (-half_width_m - pos[c]) / vel[c]
        t_hit = max(float(hit.min()), 0.0)
        if t_hit >= remaining:
            pos = pos + vel * remaining
            break
        pos = pos + vel * t_hit
        elapsed += t_hit
        for c in range(2):
            if hit[c] <= t_hit:
                pos[c] = math.copysign(half_width_m, vel[c])
                vel[c] = -vel[c]
        times.append(elapsed)
        points.append(pos.copy())
    if times[-1] < duration_s:
        times.append(duration_s)
        points.append(pos.copy())
    return Track(np.array(times), np.array(points)), vel


def fly_straight(
    position_m: NDArray[np.float64], heading_deg: float, speed_m_s: float, duration_s: float
) -> Track:
    """Straight flight at constant heading and speed for ``duration_s`` (UAV0 within one time step)."""
    start = np.asarray(position_m, dtype=float)
    end = start + speed_m_s * duration_s * np.array(numerics.cos_sin_deg(heading_deg))
    return Track(np.array([0.0, duration_s]), np.stack([start, end]))


def closest_approach(a: Track, b: Track, radius_m: float) -> tuple[float, float | None]:
    """Minimum distance between two tracks over the step, and the first time it is ``<= radius_m``.

    Both motions are linear between the union of their breakpoints, so on each piece the relative
    position is ``r0 + w tau`` and both quantities have closed forms. Returns ``(min_distance_m,
    first_contact_s or None)``.
    """
    times = np.union1d(a.times_s, b.times_s)
    rel = a.at(times) - b.at(times)
    best = math.inf
    contact: float | None = None
    for k in range(len(times) - 1):
        length = times[k + 1] - times[k]
        r0 = rel[k]
        w = (rel[k + 1] - r0) / length if length > 0.0 else np.zeros(2)
        ww = numerics.dot2(w, w)
        tau = 0.0 if ww == 0.0 else min(max(-numerics.dot2(r0, w) / ww, 0.0), length)
        d = float(np.hypot(*(r0 + w * tau)))
        best = min(best, d, float(np.hypot(*rel[k + 1])))
        if contact is None:
            rr = numerics.dot2(r0, r0)
            if rr <= radius_m * radius_m:
                contact = float(times[k])
            elif d <= radius_m:
                # first root of |r0 + w t|^2 = R^2 on [0, tau]
                bq = numerics.dot2(r0, w)
                disc = max(bq * bq - ww * (rr - radius_m * radius_m), 0.0)
                contact = float(times[k] + (-bq - math.sqrt(disc)) / ww)
    return best, contact
