"""Kinematics of the mission: straight flight with reflection at the border, flight along a planned
polyline, and the closest approach of two piecewise-linear motions in continuous time (SPEC 2 and 6).

A motion over one time step is a :class:`Track`: breakpoint times (starting at 0) and the positions at
those times; the aircraft moves linearly between breakpoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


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


def fly_polyline(
    path_m: NDArray[np.float64], flown_m: float, distance_m: float, speed_m_s: float
) -> tuple[Track, float, float]:
    """Advance ``distance_m`` along the polyline ``path_m`` ``(K, 2)`` from arc length ``flown_m``.

    Vertices reached on the way become breakpoints. Flight stops at the last vertex if the path ends
    first (the aircraft then hovers there for the rest of the step; a plan ends at the target, at least
    5000 m away while the mission runs, so this only happens with control periods over about 25 s).
    Returns the track, the new arc length and the track angle (degrees) of the segment the
    aircraft is on at the end (the last segment's if the path is exhausted).
    """
    seg = np.diff(path_m, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    end = min(flown_m + distance_m, float(cum[-1]))
    # Arc lengths at which the motion bends: the current one, each vertex passed, the end.
    inner = cum[(cum > flown_m) & (cum < end)]
    arcs = np.concatenate([[flown_m], inner, [end]])
    points = np.stack([np.interp(arcs, cum, path_m[:, c]) for c in range(2)], axis=-1)
    times = (arcs - flown_m) / speed_m_s
    duration = distance_m / speed_m_s
    if times[-1] < duration:  # the path ended early: hover at its end for the rest of the step
        times = np.append(times, duration)
        points = np.vstack([points, points[-1]])
    k = int(np.searchsorted(cum, end, side="right")) - 1
    k = min(max(k, 0), len(seg) - 1)
    heading = math.degrees(math.atan2(seg[k, 1], seg[k, 0]))
    return Track(times, points), end, heading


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
        ww = float(w @ w)
        tau = 0.0 if ww == 0.0 else min(max(-float(r0 @ w) / ww, 0.0), length)
        d = float(np.hypot(*(r0 + w * tau)))
        best = min(best, d, float(np.hypot(*rel[k + 1])))
        if contact is None:
            rr = float(r0 @ r0)
            if rr <= radius_m * radius_m:
                contact = float(times[k])
            elif d <= radius_m:
                # first root of |r0 + w t|^2 = R^2 on [0, tau]
                bq = float(r0 @ w)
                disc = max(bq * bq - ww * (rr - radius_m * radius_m), 0.0)
                contact = float(times[k] + (-bq - math.sqrt(disc)) / ww)
    return best, contact
