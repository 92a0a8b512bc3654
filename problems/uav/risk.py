"""The ``risk`` threat model (docs/problem.md sections 2 and 10): a plan's estimated probability of being hit.

At each replan the mission draws ``n_samples`` futures of every threat from docs/problem.md section 2's
distribution (a uniform turn in [-30, 30] degrees at every turn instant of mission time, independently
per threat, reflection at the walls) from a random stream of the planner's own (:func:`sample_threats`).
Every candidate of that replan is checked against the same samples (common random numbers).

A sample of a threat hits a candidate when UAV0, flying it at its speed, comes within the threat's
radius (plus the planning margin) of it. Time runs on a grid of
:data:`RISK_STEP_S`: UAV0's and every sample's positions are taken at the grid instants and both move
linearly in between, and on each cell the closest approach of the two linear motions is exact. That
is exact for UAV0 flying the controls encoding (one heading per second) and for a threat between its
turns (whole seconds); it cuts the corner where a threat reflects inside a cell (by at most half a
cell of flight, 100 m at 200 m/s, usually far less) and where an equal-step or heading path turns at
a vertex inside a cell (26 m at a 30 degree turn). Counting runs over the first ``horizon`` cells, and
stops at the first grid instant at which the target's prediction (straight on, reflected at the walls)
is within UAV0's missile range (the mission would have ended there).

A joint sample is one future per threat; with ``n_j`` of threat j's ``S`` samples hitting, the fraction
of the ``S^J`` joint samples (every combination) in which some threat hits is ``p = 1 - prod_j (1 -
n_j / S)``: the estimate, the probability under independent threats with the samples' marginals, of
lower variance than pairing the samples of the threats one to one. The constraint is ``p <= bound``.
The violation is 0 exactly when it holds; otherwise ``(p - bound) + sum_j depth_j``, where ``depth_j`` is
how far the path reaches into threat j's *sample envelope*: at every cell the samples lie within
``spread`` of a centre moving linearly (the middle of their bounding box at the grid instants), and
``depth_j = max over cells of (r + spread - d_centre) / r`` (0 when the path never enters it). It
grows as the path goes deeper, also where every sample is hit, so an optimizer can climb out.

The envelope is also what makes the compiled kernel fast (:mod:`.kernel_risk`): a cell whose centre
stays farther than ``r + spread`` from UAV0 cannot hold a hit, and one that comes closer than ``r -
spread`` hits every sample, so only the cells in between look closer, group by group: each threat's
samples are ordered by their turns (first turn first) and cut into groups of :data:`GROUP` with
envelopes of their own, tested the same way, and only the groups in between loop over their samples.
This module is the numpy twin: every cell and every sample, by brute force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import geometry, numerics
from .kernel_numpy import GROUP, PRUNE_TOLERANCE_M
from .models import EnemyTurnRule

RISK_STEP_S = 1.0  # the time grid of the check, seconds
_CHUNK = 256  # candidates per block of the brute-force twin (bounds its memory)


def fold(x: NDArray[np.float64], half_width_m: float) -> NDArray[np.float64]:
    """Fold free-plane coordinates into ``[-half_width_m, half_width_m]`` (reflection at both walls)."""
    period = 4.0 * half_width_m
    y = np.mod(x + half_width_m, period)
    return np.where(y <= 2.0 * half_width_m, y - half_width_m, 3.0 * half_width_m - y)


@dataclass(frozen=True)
class ThreatSamples:
    """Sampled futures of J threats at the grid instants ``0, step_s, ..., cells * step_s`` of plan time.

    ``x_m``, ``y_m``: ``(J, cells + 1, S)`` sample positions, each threat's ordered by its turns;
    ``centre_x_m``, ``centre_y_m``: ``(J, cells + 1)`` the envelope's centre; ``spread_m``: ``(J,
    cells)`` the largest distance of a sample from the centre over each cell (both move linearly in it,
    so it is reached at a cell end); ``group_*``: the same per group of :data:`GROUP` consecutive
    samples, ``(J, cells + 1, groups)`` and ``(J, cells, groups)``; ``radius_m``: ``(J,)`` the radii
    the plan must keep out of (with the planning margin).
    """

    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    centre_x_m: NDArray[np.float64]
    centre_y_m: NDArray[np.float64]
    spread_m: NDArray[np.float64]
    group_centre_x_m: NDArray[np.float64]
    group_centre_y_m: NDArray[np.float64]
    group_spread_m: NDArray[np.float64]
    radius_m: NDArray[np.float64]
    step_s: float = RISK_STEP_S

    @property
    def cells(self) -> int:
        return self.x_m.shape[1] - 1

    @property
    def n_samples(self) -> int:
        return self.x_m.shape[2]

    def to_frame(self, start_m: ArrayLike, theta_rad: float) -> ThreatSamples:
        """The same samples in a plan frame (origin ``start_m``, x' axis at ``theta_rad``)."""
        def moved(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
            q = geometry.to_frame(np.stack([x, y], axis=-1), start_m, theta_rad)
            return np.ascontiguousarray(q[..., 0]), np.ascontiguousarray(q[..., 1])

        return ThreatSamples(*moved(self.x_m, self.y_m), *moved(self.centre_x_m, self.centre_y_m),
                             self.spread_m, *moved(self.group_centre_x_m, self.group_centre_y_m),
                             self.group_spread_m, self.radius_m, self.step_s)


def sample_threats(positions_m: ArrayLike, velocities_m_s: ArrayLike, radii_m: ArrayLike,
                   rule: EnemyTurnRule, n_samples: int, duration_s: float, rng: np.random.Generator,
                   step_s: float = RISK_STEP_S) -> ThreatSamples:
    """Draw ``n_samples`` futures of each threat (rows of ``positions_m`` ``(J, 2)`` and
    ``velocities_m_s`` ``(J, 2)``) over ``duration_s`` seconds of plan time.

    Each threat turns by a uniform draw in ``[-max_yaw, max_yaw]`` at the rule's instants and flies
    straight at constant speed in between, in the unbounded plane; folding that motion into the square
    is the reflecting motion, with turns whose distribution is the same (the turn range is symmetric;
    see :func:`.models.deviation_bound_m`). The draws are taken in one call, shape ``(J, S, turns)``;
    each threat's samples are then ordered by their draws (first turn first), which changes no
    estimate (each threat's samples are exchangeable, and :func:`evaluate_numpy` counts them per
    threat) and keeps the groups of consecutive samples close together.
    """
    pos = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    vel = np.asarray(velocities_m_s, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii_m, dtype=float).reshape(-1)
    cells = max(int(math.ceil(duration_s / step_s - 1e-9)), 1)
    times = np.arange(cells + 1) * step_s
    turn_times = np.arange(rule.time_to_turn_s, times[-1], rule.turn_interval_s)
    draws = rng.uniform(-rule.max_yaw_change_deg, rule.max_yaw_change_deg,
                        (len(pos), n_samples, len(turn_times)))
    starts = np.concatenate([[0.0], turn_times])  # leg l flies from starts[l] to starts[l + 1]
    ends = np.concatenate([turn_times, [np.inf]])
    flown = np.clip(times[:, None] - starts[None, :], 0.0, ends - starts)  # (cells + 1, legs)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    heading = numerics.atan2(vel[:, 1], vel[:, 0])
    legs = heading[:, None, None] + np.radians(np.concatenate(
        [np.zeros((len(pos), n_samples, 1)), np.cumsum(draws, axis=2)], axis=2))  # (J, S, legs)
    cos, sin = numerics.cos_sin(legs)
    x = pos[:, 0, None, None] + speed[:, None, None] * np.einsum("gl,jsl->jgs", flown, cos)
    y = pos[:, 1, None, None] + speed[:, None, None] * np.einsum("gl,jsl->jgs", flown, sin)
    x, y = fold(x, rule.half_width_m), fold(y, rule.half_width_m)
    if draws.shape[2]:
        for j in range(len(pos)):
            order = np.lexsort(draws[j, :, ::-1].T)  # the last key is the primary one: the first turn
            x[j], y[j] = x[j][:, order], y[j][:, order]
    cx, cy, spread = _envelope(x, y)
    groups = [_envelope(x[..., lo:lo + GROUP], y[..., lo:lo + GROUP]) for lo in range(0, n_samples, GROUP)]
    gx, gy, gs = (np.ascontiguousarray(np.stack([g[k] for g in groups], axis=-1)) for k in range(3))
    return ThreatSamples(np.ascontiguousarray(x), np.ascontiguousarray(y), cx, cy, spread, gx, gy, gs,
                         radii.copy(), float(step_s))


def _envelope(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Centre ``(J, cells + 1)`` (the middle of the samples' bounding box at each grid instant) and
    spread ``(J, cells)`` of samples ``(J, cells + 1, S)``."""
    cx = 0.5 * (x.max(axis=2) + x.min(axis=2))
    cy = 0.5 * (y.max(axis=2) + y.min(axis=2))
    dist = np.hypot(x - cx[..., None], y - cy[..., None]).max(axis=2)
    return np.ascontiguousarray(cx), np.ascontiguousarray(cy), np.ascontiguousarray(
        np.maximum(dist[:, :-1], dist[:, 1:]))


@dataclass(frozen=True)
class RiskSetting:
    """What a plan's risk check needs besides the samples: the bound, the horizon counted, and the
    target's straight-line prediction that stops the count (world frame)."""

    bound: float
    horizon_s: float
    target_m: tuple[float, float]
    target_velocity_m_s: tuple[float, float]
    range_m: float
    speed_m_s: float  # UAV0's speed: bounds its motion within a cell

    @property
    def cells(self) -> int:
        return max(int(math.ceil(self.horizon_s / RISK_STEP_S - 1e-9)), 1)


def target_track(setting: RiskSetting, cells: int, half_width_m: float,
                 step_s: float = RISK_STEP_S) -> NDArray[np.float64]:
    """The target's prediction at the grid instants, ``(cells + 1, 2)``: straight on at its velocity,
    reflected at the walls (folded into the square, as the enemies move)."""
    g = np.arange(cells + 1)[:, None] * step_s
    velocity = np.asarray(setting.target_velocity_m_s, dtype=float)
    free = np.asarray(setting.target_m, dtype=float) + velocity * g
    return fold(free, half_width_m)


def pack(samples: ThreatSamples, setting: RiskSetting, half_width_m: float, start_m: ArrayLike | None = None,
         theta_rad: float = 0.0) -> tuple[NDArray[np.float64], ...]:
    """The arrays both kernels read, in the frame of a plan (world when ``start_m`` is None):
    ``(qx, qy, cx, cy, spread, radius, far2, gcx, gcy, gspread, target, params)`` (``g*``: the group
    envelopes of :class:`ThreatSamples`). ``far2`` ``(J, cells)``: a cell whose
    centre lies farther than its square root from UAV0 at both ends holds no hit (UAV0 and the centre
    move at most one leg each within it); ``target`` ``(cells + 1, 2)`` the target's prediction at the
    grid instants (:func:`target_track`); ``params = (range, bound, step_s)``."""
    target = target_track(setting, samples.cells, half_width_m, samples.step_s)
    if start_m is not None:
        samples = samples.to_frame(start_m, theta_rad)
        target = geometry.to_frame(target, start_m, theta_rad)
    params = np.array([setting.range_m, setting.bound, samples.step_s])
    moved = np.hypot(np.diff(samples.centre_x_m, axis=1), np.diff(samples.centre_y_m, axis=1))
    reach = (samples.radius_m[:, None] + samples.spread_m + 0.5 * (setting.speed_m_s * samples.step_s + moved)
             + PRUNE_TOLERANCE_M)
    return (samples.x_m, samples.y_m, samples.centre_x_m, samples.centre_y_m, samples.spread_m,
            samples.radius_m, np.ascontiguousarray(reach * reach), samples.group_centre_x_m,
            samples.group_centre_y_m, samples.group_spread_m, np.ascontiguousarray(target), params)


def count_window(ux: NDArray[np.float64], uy: NDArray[np.float64], target: NDArray[np.float64],
                 reach_m: float, cells: int) -> NDArray[np.intp]:
    """Cells counted per candidate: ``cells``, or fewer when the target's prediction ``target``
    ``(>= cells + 1, 2)`` comes within ``reach_m`` at an earlier grid instant (that instant's index)."""
    near = (ux[:, :cells + 1] - target[None, :cells + 1, 0]) ** 2 \
        + (uy[:, :cells + 1] - target[None, :cells + 1, 1]) ** 2 <= reach_m * reach_m
    return np.where(near.any(axis=1), np.argmax(near, axis=1), cells)


def evaluate_numpy(ux: NDArray[np.float64], uy: NDArray[np.float64], packed: tuple[NDArray[np.float64], ...],
                   cells: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hit probability and risk violation of UAV0's positions ``ux``, ``uy`` ``(N, >= cells + 1)`` at the
    grid instants, each ``(N,)``; brute force over every cell and sample."""
    qx, qy, cx, cy, spread, radius, _, _, _, _, target, params = packed
    n = len(ux)
    window = count_window(ux, uy, target, params[0], cells)
    prob, viol = np.empty(n), np.empty(n)
    tiny = np.finfo(float).tiny
    k = np.arange(cells)
    for lo in range(0, n, _CHUNK):
        sl = slice(lo, min(lo + _CHUNK, n))
        u0x, u0y = ux[sl, :cells, None], uy[sl, :cells, None]  # (B, K, 1)
        u1x, u1y = ux[sl, 1:cells + 1, None], uy[sl, 1:cells + 1, None]
        counted = (k[None, :] < window[sl, None])  # (B, K)
        counts = np.zeros((u0x.shape[0], len(radius)))
        depth = np.zeros(u0x.shape[0])
        for j in range(len(radius)):
            r = radius[j]
            bx, by = u0x - qx[j, None, :cells], u0y - qy[j, None, :cells]  # (B, K, S)
            vx, vy = u1x - qx[j, None, 1:cells + 1] - bx, u1y - qy[j, None, 1:cells + 1] - by
            counts[:, j] = (within(bx, by, vx, vy, r * r) & counted[..., None]).any(axis=1).sum(axis=1)
            dc = np.sqrt(_closest_sq(u0x[..., 0], u0y[..., 0], u1x[..., 0], u1y[..., 0], cx[j, None, :cells],
                                     cy[j, None, :cells], cx[j, None, 1:cells + 1], cy[j, None, 1:cells + 1],
                                     tiny))  # (B, K)
            e = np.where(counted, r + spread[j, None, :cells] - dc, 0.0)
            depth += np.maximum(e.max(axis=1, initial=0.0), 0.0) / r
        prob[sl], viol[sl] = combine(counts, depth, qx.shape[2], params[1])
    return prob, viol


def combine(counts: NDArray, depth: NDArray, n_samples: int,
            bound: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Probability and violation from each threat's samples hit ``(N, J)`` and the envelope depth
    ``(N,)``, in numpy for both kernels (so that they round alike; the controls encoding's compiled path
    does the same in :func:`.kernel_risk.finish`, to the same bits)."""
    miss = 1.0 - np.asarray(counts, dtype=float) / n_samples
    p = 1.0 - np.prod(miss, axis=1)
    return p, np.where(p > bound, (p - bound) + depth, 0.0)


def within(bx: NDArray, by: NDArray, vx: NDArray, vy: NDArray, r2: float) -> NDArray[np.bool_]:
    """Whether ``|b + tau v| <= R`` for some ``tau`` in [0, 1]: at an end, or at the interior closest
    point (whose squared distance times ``|v|^2`` is ``|b|^2 |v|^2 - (b.v)^2``); no division."""
    bb = bx * bx + by * by
    vv = vx * vx + vy * vy
    bv = bx * vx + by * vy
    inner = (bv < 0.0) & (-bv < vv) & (bb * vv - bv * bv <= r2 * vv)
    return (bb <= r2) | ((bx + vx) ** 2 + (by + vy) ** 2 <= r2) | inner


def _closest_sq(ax0: NDArray, ay0: NDArray, ax1: NDArray, ay1: NDArray, bx0: NDArray, by0: NDArray,
                bx1: NDArray, by1: NDArray, tiny: float) -> NDArray[np.float64]:
    """Squared closest approach of two linear motions over a cell, from their positions at its ends."""
    rx, ry = ax0 - bx0, ay0 - by0
    wx, wy = ax1 - bx1 - rx, ay1 - by1 - ry
    t = np.clip(-(rx * wx + ry * wy) / np.maximum(wx * wx + wy * wy, tiny), 0.0, 1.0)
    ex, ey = rx + t * wx, ry + t * wy
    return ex * ex + ey * ey


def polyline_grid(px: NDArray[np.float64], py: NDArray[np.float64], speed_m_s: float,
                  cells: int, step_s: float = RISK_STEP_S) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions ``(N, cells + 1)`` at the grid instants of UAV0 flying polylines ``px``, ``py`` ``(N, K)``
    from their first point at ``speed_m_s``, continued straight along the last segment past the end."""
    dx, dy = np.diff(px, axis=1), np.diff(py, axis=1)
    seg = np.hypot(dx, dy)
    cum = np.concatenate([np.zeros((len(px), 1)), np.cumsum(seg, axis=1)], axis=1)
    arc = speed_m_s * step_s * np.arange(cells + 1)
    # segment index of each arc (the last one beyond the end), and the distance along it
    idx = np.minimum((cum[:, None, 1:] <= arc[None, :, None]).sum(axis=2), px.shape[1] - 2)  # (N, G)
    rows = np.arange(len(px))[:, None]
    s = seg[rows, idx]
    f = (arc[None, :] - cum[rows, idx]) / np.where(s > 0.0, s, 1.0)
    return px[rows, idx] + f * dx[rows, idx], py[rows, idx] + f * dy[rows, idx]


def compiled(kernel: str) -> ModuleType | None:
    """The compiled risk kernel (:mod:`.kernel_risk`) for ``kernel`` ``auto`` or ``numba``, or None for
    ``numpy`` (and for ``auto`` without numba)."""
    if kernel == "numpy":
        return None
    try:
        from . import kernel_risk
    except ImportError:
        if kernel == "numba":
            raise
        return None
    return kernel_risk


def check(ux: NDArray[np.float64], uy: NDArray[np.float64], packed: tuple[NDArray[np.float64], ...],
          cells: int, kernel: ModuleType | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hit probability and risk violation of positions on the grid ``(N, >= cells + 1)``, with the
    compiled kernel when given, else :func:`evaluate_numpy`."""
    if kernel is None:
        return evaluate_numpy(ux, uy, packed, cells)
    return combine(*counts_and_depth(ux, uy, packed, cells, kernel), packed[0].shape[2], packed[-1][1])


def counts_and_depth(ux: NDArray[np.float64], uy: NDArray[np.float64],
                     packed: tuple[NDArray[np.float64], ...], cells: int,
                     kernel: ModuleType) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The compiled risk pass: samples hit per threat ``(N, J)`` and the envelope depth ``(N,)``."""
    n = len(ux)
    counts, depth = np.empty((n, len(packed[5]))), np.empty(n)
    kernel.risk_pass(np.ascontiguousarray(ux), np.ascontiguousarray(uy), *packed, cells, counts, depth)
    return counts, depth
