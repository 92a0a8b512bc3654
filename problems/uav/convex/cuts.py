"""The rows each role writes into the shared program: clearance tangents, affine minorants of the
threat term, slope bounds, turn-limit tangents, and the threat term's gradient for the sequential steps.

Every function takes a :class:`~.plan._Plan` and numpy arrays and returns numpy arrays; shapes are in
the docstrings, ``s = m + 1`` segments, ``J`` threats, y' in metres unless it says y'/dx.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .family import _FREE
from .plan import _Plan

# The restriction keeps the start heading this far (degrees) inside its limits and its turns this
# fraction inside the turn limit: above the solver's tolerance, far below anything that costs.
_HEADING_EPS_DEG = 1e-5
_TURN_SHRINK = 1.0 - 1e-6


def _interp_rows(m: int, t: NDArray, coef: NDArray) -> NDArray[np.float64]:
    """Rows ``(s, ..., m)`` of ``coef * ((1 - t) Y_i + t Y_{i+1})`` for segment i, Y = (0, y, 0).

    ``t`` and ``coef`` have shape ``(s, ...)``.
    """
    s = m + 1
    out = np.zeros((*t.shape, m))
    i = np.arange(s)
    out[i[1:], ..., i[1:] - 1] = (coef * (1.0 - t))[1:]
    out[i[:-1], ..., i[:-1]] = (coef * t)[:-1]
    return out


def _clearance_rows(
    plan: _Plan, signs: NDArray, rows: int, role: str, margin: float, focus: NDArray | None = None
) -> tuple[NDArray, NDArray]:
    """``W @ y >= g`` for every (segment, threat) pair whose side is fixed (``signs`` +1 above, -1 below).

    ``restriction``: ``rows`` points angle-uniform over the part of the segment's x'-range inside the
    disk's; between two points the circle lies under its tangent at the mid angle, so the segment above
    that tangent at both points (plus ``margin``) is above the circle on the whole sub-interval.
    With ``focus`` (a path, metres), half the restriction's points crowd around the angle of that path's
    closest point to the centre, and each sub-interval takes the tangent at its end nearer that angle
    (sequential steps: nearly exact where the clearance is active).
    ``relaxation``: the segment above the circle itself at ``rows - 1`` such points and at x' = cx'
    (necessary for any path of the class).
    """
    m, s, dx = plan.m, plan.m + 1, plan.dx
    cx, cy, r = (plan.threats[:, k][None, :] for k in range(3))
    xl, xr = plan.xs[:-1, None], plan.xs[1:, None]
    ilo, ihi = np.maximum(xl, cx - r), np.minimum(xr, cx + r)
    active = (ilo <= ihi) & (signs[None, :] != 0)
    psi_a = np.arccos(np.clip((ihi - cx) / r, -1.0, 1.0))  # angle at the right end (smaller)
    psi_b = np.arccos(np.clip((ilo - cx) / r, -1.0, 1.0))
    R = r[..., None]
    if role == "restriction":
        if focus is None:
            psi = psi_a[..., None] + (psi_b - psi_a)[..., None] * np.linspace(0.0, 1.0, rows)
        else:
            half = rows // 2
            even = psi_a[..., None] + (psi_b - psi_a)[..., None] * np.linspace(0.0, 1.0, rows - half)
            fc = np.clip(_closest_angle(plan, focus), psi_a, psi_b)[..., None]
            near = np.clip(fc + _FOCUS_OFFSETS[half][None, None, :], psi_a[..., None], psi_b[..., None])
            psi = np.sort(np.concatenate([even, near], axis=-1), axis=-1)
        x = cx[..., None] + R * np.cos(psi)
        mid = (psi[..., :-1] + psi[..., 1:]) / 2.0
        if focus is not None:
            # The tangent at the end nearer the focus: a path tangent there (the active clearance)
            # satisfies every row, so the steps do not start from an infeasible point.
            lo_end, hi_end = psi[..., :-1], psi[..., 1:]
            near_end = np.where(np.abs(lo_end - fc) <= np.abs(hi_end - fc), lo_end, hi_end)
            mid = np.where(np.sin(near_end) > 1e-6, near_end, mid)
        sm, cm = np.sin(mid), np.cos(mid)
        ok = sm > 1e-12

        def tangent(xq: NDArray) -> NDArray:
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where(ok, (R - cm * (xq - cx[..., None])) / np.where(ok, sm, 1.0), 0.0)

        height = R * np.sin(psi)
        left, right = tangent(x[..., :-1]), tangent(x[..., 1:])
        need = height.copy()
        need[..., :-1] = np.maximum(need[..., :-1], left)
        need[..., 1:] = np.maximum(need[..., 1:], right)
        need = need + margin
    else:
        psi = psi_a[..., None] + (psi_b - psi_a)[..., None] * np.linspace(0.0, 1.0, rows - 1)
        has_c = (xl <= cx) & (cx <= xr)
        extra = np.where(has_c, np.pi / 2.0, psi_a)
        psi = np.concatenate([psi, extra[..., None]], axis=-1)
        x = cx[..., None] + R * np.cos(psi)
        need = R * np.sin(psi)
    t = np.clip((x - xl[..., None]) / dx, 0.0, 1.0)
    sig = np.broadcast_to(signs[None, :, None], t.shape).astype(float)
    W = _interp_rows(m, t, sig)
    g = (sig * cy[..., None] + need) / dx
    W[~active] = 0.0
    g[~active] = -_FREE
    return W.reshape(s * plan.J * rows, m), g.reshape(-1)


def _focus_offsets(k: int) -> NDArray[np.float64]:
    """``k`` angle offsets (radians) around 0, geometric: 0, +-0.02, +-0.08, +-0.32, ..."""
    steps = 0.02 * 4.0 ** np.arange(k)
    out = [0.0]
    for st in steps:
        out += [st, -st]
    return np.array(out[:k])


_FOCUS_OFFSETS = {k: _focus_offsets(k) for k in range(1, 64)}


def _closest_angle(plan: _Plan, y: NDArray) -> NDArray[np.float64]:
    """Per (segment, threat): angle in [0, pi] (x' = cx' + r cos) of the segment's closest point to the
    centre, measured on the side the segment lies."""
    Y = np.concatenate([[0.0], y, [0.0]])
    A = np.stack([plan.xs[:-1], Y[:-1]], 1)[:, None, :]
    B = np.stack([plan.xs[1:], Y[1:]], 1)[:, None, :]
    c = plan.threats[None, :, :2]
    ab = B - A
    t = np.clip(np.sum((c - A) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
    q = A + t[..., None] * ab - c
    return np.arctan2(np.abs(q[..., 1]), q[..., 0])


def _minorant_rows(
    plan: _Plan, signs: NDArray, lo: NDArray, hi: NDArray, slopes: int, grid: int
) -> tuple[NDArray, NDArray]:
    """``tau_ij >= cmin + S @ y``: affine minorants of ``r_j / d_ij`` valid for every path of the class
    with stations in ``[lo, hi]``.

    d_ij <= |Q - c_j| for any point Q of segment i; we take Q at t = 0, 1 and at x' = cx' (clipped to the
    segment). Along the vertical line x' = Q_x, g(z) = r / max(|(Q_x, z) - c|, floor) is unimodal in z, so
    on a cell of a grid over z's range it is at least the smaller of its two end values; each line below
    that step function (best intercept for a tangent slope of g) is below g on the whole range.
    z's range: the box interpolated, cut by the class's side where Q_x is over the disk.
    """
    m, s, dx, J = plan.m, plan.m + 1, plan.dx, plan.J
    cx, cy, r = (plan.threats[:, k][None, :, None] for k in range(3))
    xl = plan.xs[:-1, None, None]
    tc = np.clip((cx - xl) / dx, 0.0, 1.0)
    t = np.concatenate([np.zeros((s, J, 1)), np.ones((s, J, 1)), np.broadcast_to(tc, (s, J, 1))], axis=2)
    a = np.abs(xl + t * dx - cx)
    zl = (1.0 - t) * lo[:-1, None, None] + t * lo[1:, None, None]
    zh = (1.0 - t) * hi[:-1, None, None] + t * hi[1:, None, None]
    sg = signs[None, :, None]
    over = (a < r) & (sg != 0)
    hq = np.sqrt(np.maximum(r * r - a * a, 0.0))
    zl = np.where(over & (sg > 0), np.maximum(zl, cy + hq), zl)
    zh = np.where(over & (sg < 0), np.minimum(zh, cy - hq), zh)
    empty = zl > zh
    zh = np.where(empty, zl, zh)
    floor = plan.distance_floor_m

    def g(z: NDArray, aa: NDArray) -> NDArray:
        return r[..., None] / np.maximum(np.hypot(aa[..., None], z - cy[..., None]), floor)

    zg = zl[..., None] + (zh - zl)[..., None] * np.linspace(0.0, 1.0, grid + 1)
    gv = g(zg, a)
    cell = np.minimum(gv[..., :-1], gv[..., 1:])  # (s, J, 3, G)
    zeta = zl[..., None] + (zh - zl)[..., None] * np.linspace(0.0, 1.0, slopes)
    w = zeta - cy[..., None]
    dist = np.maximum(np.hypot(a[..., None], w), floor)
    slope = -r[..., None] * w / dist**3  # (s, J, 3, K)
    left = cell[..., None, :] - slope[..., None] * zg[..., None, :-1]
    right = cell[..., None, :] - slope[..., None] * zg[..., None, 1:]
    cmin = np.minimum(left, right).min(axis=-1)  # (s, J, 3, K)
    cmin -= 1e-12 * (1.0 + np.abs(cmin))  # rounding of the few operations above
    cmin = np.where(empty[..., None], -_FREE, cmin)
    slope = np.where(empty[..., None], 0.0, slope)
    tt = np.broadcast_to(t[..., None], slope.shape)
    S = _interp_rows(m, tt, slope * dx)
    return S.reshape(s * J * 3 * slopes, m), cmin.reshape(-1)


def _slope_bounds(plan: _Plan, lo: NDArray, hi: NDArray, role: str, cap: float = math.inf,
                  propagate: bool = True) -> tuple[NDArray, NDArray]:
    """Bounds of each slope u_i: the box, the start heading (propagated by the turn limit unless
    ``propagate`` is False: segment i is within i limits of the first segment's heading), and ``cap``."""
    dx = plan.dx
    ulo = (lo[1:] - hi[:-1]) / dx
    uhi = (hi[1:] - lo[:-1]) / dx
    if plan.heading_deg is not None:
        eps = _HEADING_EPS_DEG if role == "restriction" else 0.0
        k = plan.max_turn_deg * np.arange(plan.m + 1)
        if not propagate:
            k[1:] = 180.0
        a_lo = np.radians(np.maximum(plan.heading_deg[0] + eps - k, -90.0))
        a_hi = np.radians(np.minimum(plan.heading_deg[1] - eps + k, 90.0))
        with np.errstate(over="ignore"):
            ulo = np.where(a_lo > -np.pi / 2, np.maximum(ulo, np.tan(a_lo)), ulo)
            uhi = np.where(a_hi < np.pi / 2, np.minimum(uhi, np.tan(a_hi)), uhi)
    if math.isfinite(cap):
        ulo, uhi = np.maximum(ulo, -cap), np.minimum(uhi, cap)
    return ulo, uhi


def _turn_tangents(ubar: NDArray, limit: float) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Linear rows ``kd <= u_{i+1} - kc u_i`` and ``u_{i+1} - ka u_i <= kb`` that imply
    ``|atan u_{i+1} - atan u_i| <= limit`` (radians), tangent at ``u_i = ubar_i``.

    ``atan b <= atan a + limit`` is ``b <= phi(a) = tan(atan a + limit)`` where that is below 90 deg (and
    always true beyond); phi is convex there, so its tangent at any point lies below it: the half-plane
    under the tangent is inside the set. Likewise ``b >= psi(a) = tan(atan a - limit)`` with psi concave.
    The tangent points are kept 5 deg away from the vertical.
    """
    top = math.tan(math.radians(85.0) - limit)
    a = np.minimum(ubar, top)
    phi = np.tan(np.arctan(a) + limit)
    ka = (1.0 + phi * phi) / (1.0 + a * a)
    c = np.maximum(ubar, -top)
    psi = np.tan(np.arctan(c) - limit)
    kc = (1.0 + psi * psi) / (1.0 + c * c)
    return ka, phi - ka * a, kc, psi - kc * c


def _threat_gradient(plan: _Plan, y: NDArray) -> NDArray[np.float64]:
    """Gradient of sum_ij r_j / max(d_ij, floor) with respect to y' (metres), shape (m,)."""
    Y = np.concatenate([[0.0], y, [0.0]])
    A = np.stack([plan.xs[:-1], Y[:-1]], 1)[:, None, :]
    B = np.stack([plan.xs[1:], Y[1:]], 1)[:, None, :]
    c = plan.threats[None, :, :2]
    r = plan.threats[None, :, 2]
    ab = B - A
    t = np.clip(np.sum((c - A) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
    q = A + t[..., None] * ab
    d = np.hypot(q[..., 0] - c[..., 0], q[..., 1] - c[..., 1])
    live = d > plan.distance_floor_m
    dd = np.where(live, -r / np.where(live, d, 1.0) ** 3 * (q[..., 1] - c[..., 1]), 0.0)  # d(r/d)/d(q_y)
    gY = np.zeros(plan.m + 2)
    gY[:-1] += np.sum(dd * (1.0 - t), axis=1)
    gY[1:] += np.sum(dd * t, axis=1)
    return gY[1:-1]

