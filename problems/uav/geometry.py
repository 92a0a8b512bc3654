"""Plane geometry of the 2D equal-step encoding (docs/problem.md section 3).

The plan frame has its origin at the start S and its x' axis along ST. A world point p maps to the frame
by ``R(theta).T @ (p - S)`` and back by ``S + R(theta) @ p'``. All lengths are metres, all angles are
stated in their name (``_deg`` or ``_rad``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import numerics


def wrap_deg(angle_deg: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to [-180, 180) degrees."""
    return (np.asarray(angle_deg, dtype=float) + 180.0) % 360.0 - 180.0


def frame_angle_rad(start: ArrayLike, target: ArrayLike) -> float:
    """Angle of ST against the world x axis, in radians (atan2, so every quadrant is right)."""
    s = np.asarray(start, dtype=float)
    t = np.asarray(target, dtype=float)
    return numerics.atan2(float(t[1] - s[1]), float(t[0] - s[0]))


def to_frame(points: ArrayLike, start: ArrayLike, theta_rad: float) -> NDArray[np.float64]:
    """World points ``(..., 2)`` to plan-frame points ``(..., 2)``."""
    p = np.asarray(points, dtype=float) - np.asarray(start, dtype=float)
    c, s = numerics.cos_sin(theta_rad)
    return np.stack([c * p[..., 0] + s * p[..., 1], -s * p[..., 0] + c * p[..., 1]], axis=-1)


def to_world(points: ArrayLike, start: ArrayLike, theta_rad: float) -> NDArray[np.float64]:
    """Plan-frame points ``(..., 2)`` to world points ``(..., 2)``; the inverse of :func:`to_frame`."""
    p = np.asarray(points, dtype=float)
    c, s = numerics.cos_sin(theta_rad)
    x = c * p[..., 0] - s * p[..., 1]
    y = s * p[..., 0] + c * p[..., 1]
    return np.stack([x, y], axis=-1) + np.asarray(start, dtype=float)


def station_box(
    start: ArrayLike, theta_rad: float, stations_m: ArrayLike, half_width_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact interval of y' per station that keeps the station point inside the square airspace.

    Station k lies at ``S + x'_k e + y' n`` with ``e = (cos, sin)`` and ``n = (-sin, cos)``; each world
    coordinate is affine in y', so the feasible y' per coordinate is an interval, and the box is their
    intersection. Returns ``(lower, upper)``, each of shape ``(m,)``.
    """
    s = np.asarray(start, dtype=float)
    xk = np.asarray(stations_m, dtype=float)
    cos, sin = numerics.cos_sin(theta_rad)
    e = np.array([cos, sin])
    n = np.array([-sin, cos])
    lower = np.full(xk.shape, -np.inf)
    upper = np.full(xk.shape, np.inf)
    for c in range(2):
        base = s[c] + xk * e[c]
        # |n_c| tiny means the line L_k runs parallel to that axis: the coordinate does not limit y'.
        if abs(n[c]) < 1e-12:
            continue
        a = (-half_width_m - base) / n[c]
        b = (half_width_m - base) / n[c]
        lower = np.maximum(lower, np.minimum(a, b))
        upper = np.minimum(upper, np.maximum(a, b))
    return lower, upper


def point_segment_distance(
    points: ArrayLike, seg_start: ArrayLike, seg_end: ArrayLike
) -> NDArray[np.float64]:
    """Distance from points to segments (the paper's eq. 4), broadcasting over leading axes.

    Each argument has shape ``(..., 2)``. A segment of zero length gives the distance to its point.
    """
    p = np.asarray(points, dtype=float)
    a = np.asarray(seg_start, dtype=float)
    b = np.asarray(seg_end, dtype=float)
    ab = b - a
    ap = p - a
    denom = np.sum(ab * ab, axis=-1)
    safe = np.where(denom > 0.0, denom, 1.0)
    t = np.clip(np.where(denom > 0.0, np.sum(ap * ab, axis=-1) / safe, 0.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.hypot(p[..., 0] - closest[..., 0], p[..., 1] - closest[..., 1])


def segment_headings_deg(waypoints: ArrayLike) -> NDArray[np.float64]:
    """Track angle of each segment of polylines ``(..., K, 2)``, counter-clockwise from +x, degrees."""
    w = np.asarray(waypoints, dtype=float)
    d = np.diff(w, axis=-2)
    return np.degrees(numerics.atan2(d[..., 1], d[..., 0]))


def turn_angles_deg(waypoints: ArrayLike) -> NDArray[np.float64]:
    """Absolute heading change at each interior vertex of polylines ``(..., K, 2)``, degrees."""
    return np.abs(wrap_deg(np.diff(segment_headings_deg(waypoints), axis=-1)))
