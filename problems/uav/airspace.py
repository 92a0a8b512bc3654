"""The airspace kept in flight (docs/problem.md section 6): viable states and the time flown outside.

UAV0 flies one heading per time step and turns at most ``max_turn_deg`` between steps, so it cannot stop
at a wall: it must begin its turn early enough. A state (position, heading) is *viable* here when a turn
at the limit to one side, held forever, keeps the aircraft inside the square. Held at the limit, the
aircraft flies a regular polygon of legs of ``step_m`` metres turning ``max_turn_deg`` at each vertex;
the polygon lies inside its circumscribed circle, so the test is that this circle lies inside the
square. From a viable state a turn at the limit toward that side leads to a state on the same circle,
so a guidance that only ever flies into viable states never leaves the airspace (:mod:`.guidance`).

The test is a sufficient condition; against a single wall it is also necessary up to the difference
between the circle and the polygon (``step_m / (2 sin(turn / 2)) - step_m / (2 tan(turn / 2))``, 13 m
at 200 m and 30 degrees).

Every length is metres, every angle degrees.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import numerics

VIABLE_TOLERANCE_M = 1e-6  # rounding slack, so a state on a circle that touches a wall stays viable


def turn_circle(step_m: float, max_turn_deg: float) -> tuple[float, float]:
    """``(radius_m, offset_deg)`` of the circle of a turn held at the limit: its centre lies at
    ``radius_m`` from the aircraft, ``offset_deg`` to the left (or right) of its heading."""
    sin_half = numerics.cos_sin_deg(max_turn_deg / 2.0)[1]
    return step_m / (2.0 * sin_half), 90.0 + max_turn_deg / 2.0


def circle_excess_m(position_m: ArrayLike, heading_deg: ArrayLike, step_m: float, max_turn_deg: float,
                    half_width_m: float) -> NDArray[np.float64]:
    """How far the turn circle of each side pokes out of the square: shape ``(..., 2)`` (left, right),
    0 where that circle lies inside (the state is viable when either is 0)."""
    p = np.asarray(position_m, dtype=float)
    h = np.asarray(heading_deg, dtype=float)
    radius, offset = turn_circle(step_m, max_turn_deg)
    out = []
    for sign in (1.0, -1.0):
        cos, sin = numerics.cos_sin_deg(h + sign * offset)
        cx = p[..., 0] + radius * cos
        cy = p[..., 1] + radius * sin
        out.append(np.maximum(np.abs(cx) + radius - half_width_m, 0.0)
                   + np.maximum(np.abs(cy) + radius - half_width_m, 0.0))
    return np.stack(out, axis=-1)


def viable(position_m: ArrayLike, heading_deg: float, step_m: float, max_turn_deg: float,
           half_width_m: float) -> bool:
    """Whether a turn at the limit to one side keeps the aircraft inside forever (see the module)."""
    ex = circle_excess_m(position_m, heading_deg, step_m, max_turn_deg, half_width_m)
    return bool(ex.min() <= VIABLE_TOLERANCE_M)


def viable_sides(position_m: ArrayLike, heading_deg: float, step_m: float, max_turn_deg: float,
                 half_width_m: float) -> tuple[bool, bool]:
    """``(left, right)``: which turns at the limit keep the aircraft inside forever."""
    ex = circle_excess_m(position_m, heading_deg, step_m, max_turn_deg, half_width_m)
    return bool(ex[0] <= VIABLE_TOLERANCE_M), bool(ex[1] <= VIABLE_TOLERANCE_M)


def seconds_outside(start_m: ArrayLike, end_m: ArrayLike, duration_s: float, half_width_m: float) -> float:
    """Time spent outside the square by a straight flight from ``start_m`` to ``end_m`` over
    ``duration_s`` seconds (the inside part of a segment of a convex set is one interval)."""
    a = np.asarray(start_m, dtype=float)
    d = np.asarray(end_m, dtype=float) - a
    lo, hi = 0.0, 1.0
    for c in range(2):
        if d[c] == 0.0:
            if abs(a[c]) > half_width_m:
                return float(duration_s)
            continue
        t0, t1 = (-half_width_m - a[c]) / d[c], (half_width_m - a[c]) / d[c]
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    return float(duration_s) * (1.0 - max(hi - lo, 0.0))
