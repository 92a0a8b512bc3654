"""One layer of the ceiling's search, twice: compiled (:func:`_expand_numba`) and vectorised with numpy
(:func:`_expand_numpy`, the reference), with the same results.

A layer expands every state by every control, discards the children that meet a threat during the step,
leave the airspace, end at the edge of the missile range or cannot reach the target by the pass's
deadline, and merges the rest by cell. The enemies arrive as :class:`~.future.EnemyFuture`'s arrays.
The compiled helpers live in this module with the kernel that calls them: numba's on-disk cache
(``cache=True``) notices edits to this file only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(inline="always")
def _leg_clear(px, py, wx, wy, pieces, counts, s, r2):  # pragma: no cover - compiled
    # UAV0 at (px, py) + (wx, wy) tau; on each piece the relative motion is linear, so the closest approach
    # is at the clipped stationary point of |r0 + dv u|^2.
    for j in range(counts.shape[1]):
        for k in range(counts[s, j]):
            t0 = pieces[s, j, k, 0]
            length = pieces[s, j, k, 1] - t0
            rx = px + wx * t0 - pieces[s, j, k, 2]
            ry = py + wy * t0 - pieces[s, j, k, 3]
            dvx = wx - pieces[s, j, k, 4]
            dvy = wy - pieces[s, j, k, 5]
            dd = dvx * dvx + dvy * dvy
            u = 0.0
            if dd > 0.0:
                u = min(max(-(rx * dvx + ry * dvy) / dd, 0.0), length)
            ex = rx + dvx * u
            ey = ry + dvy * u
            if ex * ex + ey * ey <= r2[j]:
                return False
    return True


@njit(inline="always")
def _in_time(px, py, target, t, deadline, reach, step_m):  # pragma: no cover - compiled
    # Can UAV0 at (px, py) at step t still have the target in range at some step t' <= deadline, flying
    # straight at full speed and ignoring the threats? (An admissible bound: a state failing it cannot
    # lead to a success by the deadline.) The latest step, the largest disk, is tried first.
    for tp in range(deadline, t - 1, -1):
        r = reach + step_m * (tp - t)
        ex = px - target[tp, 0]
        ey = py - target[tp, 1]
        if ex * ex + ey * ey <= r * r:
            return True
    return False


@njit(inline="always")
def _earliest_after(px, py, target, t, deadline, before, reach, step_m):  # pragma: no cover - compiled
    # The first step in (deadline, before) at which the same bound lets UAV0 at (px, py) at step t have
    # the target in range, or `before` if there is none: the deadline of the next pass.
    for tp in range(deadline + 1, before):
        r = reach + step_m * (tp - t)
        ex = px - target[tp, 0]
        ey = py - target[tp, 1]
        if ex * ex + ey * ey <= r * r:
            return tp
    return before


@njit(inline="always")
def _wrap(heading_deg):  # pragma: no cover - compiled
    # into [-180, 180) for a heading at most one turn limit outside it
    if heading_deg >= 180.0:
        return heading_deg - 360.0
    if heading_deg < -180.0:
        return heading_deg + 360.0
    return heading_deg


@njit(inline="always")
def _slot(kxy, kh, mask):  # pragma: no cover - compiled
    h = kxy * np.int64(-7046029254386353131)
    h ^= h >> 31
    return (h + kh) & mask


@njit(cache=True)
def _expand_numba(x, y, h, s, deadline, cos_turn, sin_turn, turns, step_m, dt, pieces, counts, r2, half_w,
                  inside, target, reach, edge, cell_m, cell_offset, cells_per_axis, hcell, h0,
                  merge):  # pragma: no cover - compiled
    """One layer: every child of every state, checked, merged by cell. Returns the kept children (ordered
    by candidate index ``state * controls + control``) with their position, heading and priority
    (squared distance to the target), the counters (threat, airspace, edge, late, merged), the next
    pass's deadline and the best successful candidate (-1 if none)."""
    tx = target[s + 1, 0]
    ty = target[s + 1, 1]
    range2 = reach * reach
    edge2 = edge * edge
    n = x.shape[0]
    nc = turns.shape[0]
    cap = 1024
    while cap < 4 * n:
        cap *= 2
    # the table maps a cell (kxy, kh) to its winner; kh = -1 marks an empty slot
    table = np.full((cap, 3), -1, dtype=np.int64)
    room = max(16, 2 * n)
    w_key = np.empty((room, 2), dtype=np.int64)
    w_val = np.empty((room, 4))  # x, y, heading, priority
    w_cand = np.empty(room, dtype=np.int64)
    count = 0
    rej_threat = 0
    rej_air = 0
    rej_edge = 0
    rej_late = 0
    next_deadline = target.shape[0]  # one past the last step: no later deadline helps
    merged = 0
    succ = -1
    succ_d2 = np.inf
    nh = int(round(360.0 / hcell))
    deg = math.pi / 180.0
    for i in range(n):
        ch = math.cos(h[i] * deg)
        sh = math.sin(h[i] * deg)
        for c in range(nc):
            # the child's heading and leg, by the angle-sum formulas (one cos and sin per state)
            hh = _wrap(h[i] + turns[c])
            dx = step_m * (ch * cos_turn[c] - sh * sin_turn[c])
            dy = step_m * (sh * cos_turn[c] + ch * sin_turn[c])
            nx = x[i] + dx
            ny = y[i] + dy
            if inside and (abs(nx) > half_w or abs(ny) > half_w):
                rej_air += 1
                continue
            if not _leg_clear(x[i], y[i], dx / dt, dy / dt, pieces, counts, s, r2):
                rej_threat += 1
                continue
            d2 = (nx - tx) * (nx - tx) + (ny - ty) * (ny - ty)
            idx = i * nc + c
            if d2 <= range2:
                if d2 < succ_d2:
                    succ, succ_d2 = idx, d2
                continue
            if d2 <= edge2:  # the replay's rounding could decide either way whether this is a success
                rej_edge += 1
                continue
            if not _in_time(nx, ny, target, s + 1, deadline, reach, step_m):
                rej_late += 1
                next_deadline = _earliest_after(nx, ny, target, s + 1, deadline, next_deadline, reach, step_m)
                continue
            if merge:
                kxy = (np.int64(math.floor(nx / cell_m)) + cell_offset) * cells_per_axis \
                    + np.int64(math.floor(ny / cell_m)) + cell_offset
                kh = np.int64(round((hh - h0) / hcell)) % nh
            else:
                kxy, kh = np.int64(idx), np.int64(0)
            mask = cap - 1
            p = _slot(kxy, kh, mask)
            while table[p, 1] >= 0 and not (table[p, 0] == kxy and table[p, 1] == kh):
                p = (p + 1) & mask
            if table[p, 1] >= 0:
                merged += 1
                w = table[p, 2]
                if d2 < w_val[w, 3]:  # strictly: among equals the first candidate stays
                    w_val[w, 0], w_val[w, 1], w_val[w, 2], w_val[w, 3] = nx, ny, hh, d2
                    w_cand[w] = idx
                continue
            if count == room:
                room *= 2
                k2 = np.empty((room, 2), dtype=np.int64)
                v2 = np.empty((room, 4))
                c2 = np.empty(room, dtype=np.int64)
                k2[:count] = w_key[:count]
                v2[:count] = w_val[:count]
                c2[:count] = w_cand[:count]
                w_key, w_val, w_cand = k2, v2, c2
            table[p, 0], table[p, 1], table[p, 2] = kxy, kh, count
            w_key[count, 0], w_key[count, 1] = kxy, kh
            w_val[count, 0], w_val[count, 1], w_val[count, 2], w_val[count, 3] = nx, ny, hh, d2
            w_cand[count] = idx
            count += 1
            if 2 * count > cap:  # keep the load under one half: double and reinsert
                cap *= 2
                table = np.full((cap, 3), -1, dtype=np.int64)
                mask = cap - 1
                for w in range(count):
                    q = _slot(w_key[w, 0], w_key[w, 1], mask)
                    while table[q, 1] >= 0:
                        q = (q + 1) & mask
                    table[q, 0], table[q, 1], table[q, 2] = w_key[w, 0], w_key[w, 1], w
    order = np.argsort(w_cand[:count])
    counters = np.array([rej_threat, rej_air, rej_edge, rej_late, merged], dtype=np.int64)
    return w_cand[:count][order], w_val[:count][order], counters, next_deadline, succ


def _wrap_np(heading_deg: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(heading_deg >= 180.0, heading_deg - 360.0,
                    np.where(heading_deg < -180.0, heading_deg + 360.0, heading_deg))


def _expand_numpy(x, y, h, s, deadline, cos_turn, sin_turn, turns, step_m, dt, pieces, counts, r2, half_w,
                  inside, target, reach, edge, cell_m, cell_offset, cells_per_axis, hcell, h0, merge):
    """The same layer as :func:`_expand_numba`, vectorised over the children with numpy."""
    tx, ty = target[s + 1]
    range2 = reach * reach
    nc = len(turns)
    hh = _wrap_np(h[:, None] + turns[None, :]).ravel()
    ch = np.repeat([math.cos(v * (math.pi / 180.0)) for v in h], nc)  # libm, as the compiled kernel
    sh = np.repeat([math.sin(v * (math.pi / 180.0)) for v in h], nc)
    ct, stn = np.tile(cos_turn, len(h)), np.tile(sin_turn, len(h))
    dx, dy = step_m * (ch * ct - sh * stn), step_m * (sh * ct + ch * stn)
    px, py = np.repeat(x, nc), np.repeat(y, nc)
    nx, ny = px + dx, py + dy
    idx = np.arange(len(nx), dtype=np.int64)
    ok_air = ~(inside & ((np.abs(nx) > half_w) | (np.abs(ny) > half_w)))
    wx, wy = dx / dt, dy / dt
    hit = np.zeros(len(nx), dtype=bool)
    for j in range(counts.shape[1]):
        for k in range(counts[s, j]):
            t0, t1, qx, qy, vx, vy = pieces[s, j, k]
            rx, ry = px + wx * t0 - qx, py + wy * t0 - qy
            dvx, dvy = wx - vx, wy - vy
            dd = dvx * dvx + dvy * dvy
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.where(dd > 0.0, np.clip(-(rx * dvx + ry * dvy) / dd, 0.0, t1 - t0), 0.0)
            ex, ey = rx + dvx * u, ry + dvy * u
            hit |= ex * ex + ey * ey <= r2[j]
    ok = ok_air & ~hit
    rej_air = int((~ok_air).sum())
    rej_threat = int((ok_air & hit).sum())
    nx, ny, hh, idx = nx[ok], ny[ok], hh[ok], idx[ok]
    d2 = (nx - tx) * (nx - tx) + (ny - ty) * (ny - ty)
    succ = -1
    win = d2 <= range2
    if win.any():
        succ = int(idx[win][np.argmin(d2[win])])  # argmin keeps the first of equals
    near = ~win & (d2 <= edge * edge)
    rej_edge = int(near.sum())
    out = ~win & ~near
    nx, ny, hh, idx, d2 = nx[out], ny[out], hh[out], idx[out], d2[out]
    future = target[s + 1: deadline + 1]
    radius = reach + step_m * np.arange(len(future))
    on_time = np.zeros(len(nx), dtype=bool)
    for k in range(len(future)):
        ex, ey = nx - future[k, 0], ny - future[k, 1]
        on_time |= ex * ex + ey * ey <= radius[k] * radius[k]
    rej_late = int((~on_time).sum())
    next_deadline = len(target)
    late = ~on_time
    for tp in range(deadline + 1, len(target) if late.any() else 0):
        r = reach + step_m * (tp - s - 1)
        ex, ey = nx[late] - target[tp, 0], ny[late] - target[tp, 1]
        if np.any(ex * ex + ey * ey <= r * r):
            next_deadline = tp
            break
    nx, ny, hh, idx, d2 = nx[on_time], ny[on_time], hh[on_time], idx[on_time], d2[on_time]
    if merge:
        nh = int(round(360.0 / hcell))
        kxy = (np.floor(nx / cell_m).astype(np.int64) + cell_offset) * cells_per_axis \
            + np.floor(ny / cell_m).astype(np.int64) + cell_offset
        kh = np.round((hh - h0) / hcell).astype(np.int64) % nh
        order = np.lexsort((idx, d2, kh, kxy))
        keys = np.stack([kxy, kh], axis=1)[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = np.any(keys[1:] != keys[:-1], axis=1)
        keep = np.sort(order[first])
    else:
        keep = np.arange(len(idx))
    merged = len(idx) - len(keep)
    vals = np.stack([nx[keep], ny[keep], hh[keep], d2[keep]], axis=1)
    counters = np.array([rej_threat, rej_air, rej_edge, rej_late, merged], dtype=np.int64)
    return idx[keep], vals, counters, next_deadline, succ
