"""The clairvoyant ceiling: the earliest success a mission allows, found by a search that knows the future.

The enemies do not react to UAV0, so a scenario seed fixes their whole motion
(:meth:`UavOnlinePathProblem.enemy_future`). UAV0 flies at constant speed; each time step (1 s) it flies
straight at one heading, and its heading changes by at most the turn limit from one step to the next
(exactly how the simulator flies it, see :mod:`metaopt.problems.uav.guidance`). :func:`search` explores those
controls in a time-expanded graph, one layer per step:

- a state is UAV0's position and heading at a whole step; its children turn by each heading change of
  ``{-limit, ..., -turn_step, 0, +turn_step, ..., +limit}`` and fly one straight leg;
- a child is discarded when its leg comes within a threat's radius (plus ``margin_m``) of that threat's
  track during the step (closed form, piece by piece between the threat's reflections, as
  :func:`metaopt.problems.uav.simulation.closest_approach` does), or, with ``stay_inside``, when it ends
  outside the airspace (the square is convex, so the whole leg is then inside), or ends within ``margin_m`` of
  the missile range circle around the target (rounding would decide whether the replay succeeds there);
- children that fall in the same cell of ``cell_m`` x ``cell_m`` x ``heading_cell_deg`` are merged: the
  one nearest the target at that step is kept (ties: the first in a fixed order), so a layer holds at
  most one state per cell; ``cell_m=None`` merges nothing (an exhaustive search of the control set);
- a layer holding more than ``max_states`` states keeps the ``max_states`` nearest the target (a beam);
- the search stops at the first layer with a state within UAV0's missile range of the target (minus
  ``margin_m``) at that step, and reconstructs the headings back to the start;
- it runs in passes with a growing deadline (iterative deepening): a pass discards the children that
  could not have the target in range by its deadline even flying straight at it (an admissible bound,
  so nothing that could succeed by the deadline is lost), see :func:`search`.

One layer is one call of a compiled kernel (:func:`_expand_numba`); :func:`_expand_numpy` is its
vectorised twin, with the same results, kept as the reference. No file is read or written here.

Without merging and below the beam cap the search is exhaustive over the control set, so the layer it
stops at is the earliest success any sequence of those controls achieves. With merging it is a search, not
a proof: a seed it cannot win is *not found*, never *impossible*.

:func:`replay` flies the path found through :meth:`UavOnlinePathProblem.fly_path` (the simulator that
flies the planners) and :func:`ceiling` does both and refuses (:class:`CeilingReplayError`) a replay that
disagrees with the search: the replayed result is the one to report.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .mission import MissionResult, UavOnlinePathProblem

KERNELS = ("numba", "numpy")
STOP_REASONS = ("found", "max_time", "exhausted")


class CeilingReplayError(RuntimeError):
    """The simulator's replay of a path disagrees with the search that found it (a bug, never data)."""


def _real(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) \
        and math.isfinite(float(x))


@dataclass(frozen=True)
class CeilingSettings:
    """How thorough the search is.

    turn_step_deg : resolution of the controls: heading changes are the multiples of it within the turn
        limit (plus the limit itself when it is not a multiple), degrees per step.
    cell_m : side of the position cells in which states are merged, metres; ``None`` merges nothing.
    heading_cell_deg : width of the heading cells, degrees (``None``: ``turn_step_deg``, so that headings
        on the control lattice are never merged with one another).
    margin_m : safety margin, metres, so that rounding cannot make the audited replay differ from the
        search: threat radii are grown by it; a success needs the target within the missile range minus
        it, and a state whose distance to the target is within it of the range (either side) is
        discarded, since the replay could count it a success one step earlier than the search.
    stay_inside : UAV0 must stay inside the airspace (the square) at every step.
    max_states : most states kept per layer (the beam); more are cut, the ones nearest the target kept.
    kernel : ``numba`` (compiled) or ``numpy`` (the vectorised twin, same results).
    """

    turn_step_deg: float = 5.0
    cell_m: float | None = 50.0
    heading_cell_deg: float | None = None
    margin_m: float = 1.0
    stay_inside: bool = True
    max_states: int = 1_000_000
    kernel: str = "numba"

    def __post_init__(self) -> None:
        if not (_real(self.turn_step_deg) and 0 < self.turn_step_deg <= 180):
            raise ValueError(f"turn_step_deg={self.turn_step_deg!r}: must be a number of degrees in (0, 180]")
        if self.cell_m is not None and not (_real(self.cell_m) and self.cell_m > 0):
            raise ValueError(f"cell_m={self.cell_m!r}: must be a positive number of metres or None")
        if self.heading_cell_deg is not None and not (
                _real(self.heading_cell_deg) and 0 < self.heading_cell_deg <= 360):
            raise ValueError(f"heading_cell_deg={self.heading_cell_deg!r}: must be a number of degrees in "
                             "(0, 360] or None")
        if not (_real(self.margin_m) and self.margin_m >= 0):
            raise ValueError(f"margin_m={self.margin_m!r}: must be a finite number of metres >= 0")
        if not isinstance(self.stay_inside, (bool, np.bool_)):
            raise ValueError(f"stay_inside={self.stay_inside!r}: must be true or false")
        if isinstance(self.max_states, bool) or not isinstance(self.max_states, (int, np.integer)) \
                or not 1 <= self.max_states < 2 ** 31:
            raise ValueError(f"max_states={self.max_states!r}: must be an integer in [1, 2**31)")
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel={self.kernel!r}: allowed values are {', '.join(KERNELS)}")

    @property
    def heading_cell(self) -> float:
        """The heading cell width actually used, degrees."""
        return float(self.turn_step_deg if self.heading_cell_deg is None else self.heading_cell_deg)

    def turns_deg(self, max_turn_deg: float) -> NDArray[np.float64]:
        """The heading changes tried from every state, ascending, degrees."""
        k = int(math.floor(max_turn_deg / self.turn_step_deg + 1e-9))
        side = self.turn_step_deg * np.arange(1, k + 1, dtype=float)
        if max_turn_deg - (side[-1] if k else 0.0) > 1e-9:
            side = np.append(side, max_turn_deg)
        return np.concatenate([-side[::-1], [0.0], side])

    def as_dict(self) -> dict[str, Any]:
        """The settings as plain values (what a result records and a resumed run compares)."""
        d = asdict(self)
        d["heading_cell_deg"] = self.heading_cell
        d["max_states"] = int(self.max_states)
        return d


@dataclass
class CeilingResult:
    """What the search found, and how hard it looked.

    found : whether a success was found; ``time_s`` is then its time (the earliest the search reached),
        ``None`` otherwise.
    headings_deg : ``(T,)`` the heading flown in each step of the path, degrees.
    path_m : ``(T + 1, 2)`` UAV0's positions at each step from the start, metres. When nothing was found,
        the path of the deepest layer's state nearest the target (how far the search got).
    stop_reason : ``found``; ``max_time`` (the last pass reached the mission's ``max_time_s`` without a
        success); ``exhausted`` (every child of a layer was discarded).
    passes : one entry per pass (see :func:`search`): its deadline, how it ended, its layers, states
        and candidates.
    states_per_layer : ``(layers + 1,)`` states kept in each layer of the last pass, the start included.
    candidates_per_layer : ``(layers,)`` children generated from each layer of the last pass.
    rejected_threat, rejected_airspace, rejected_edge, rejected_late, merged, truncated : children
        discarded by a threat, by the airspace, for ending within ``margin_m`` of the missile range circle,
        by the deadline bound, merged into another state's cell, cut by the beam, over all passes;
        ``truncated_layers`` is how many layers the beam cut.
    search_seconds : wall time of the search (enemy motion included, replay excluded).
    lower_bound_s : the earliest step at which any flight at UAV0's speed could have the target in range,
        threats and turn limit ignored (``None``: not by ``max_time_s``); a success at this time is the
        earliest possible (``proven_earliest``).
    """

    found: bool
    time_s: float | None
    headings_deg: NDArray[np.float64]
    path_m: NDArray[np.float64]
    stop_reason: str
    states_per_layer: NDArray[np.int64]
    candidates_per_layer: NDArray[np.int64]
    passes: list[dict[str, Any]]
    rejected_threat: int
    rejected_airspace: int
    rejected_edge: int
    rejected_late: int
    merged: int
    truncated: int
    truncated_layers: int
    search_seconds: float
    settings: CeilingSettings
    lower_bound_s: float | None = None
    turns_deg: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def proven_earliest(self) -> bool:
        """Whether the success found is at the lower bound, so that no flight at all succeeds earlier."""
        return self.found and self.time_s == self.lower_bound_s

    @property
    def states_explored(self) -> int:
        """States kept over all layers of all passes."""
        return int(sum(p["states_explored"] for p in self.passes))

    @property
    def candidates(self) -> int:
        """Children generated (each checked against every threat) over all passes."""
        return int(sum(p["candidates"] for p in self.passes))

    @property
    def layers(self) -> int:
        """Layers the last pass expanded."""
        return len(self.candidates_per_layer)

    def thoroughness(self) -> dict[str, Any]:
        """The figures that say how hard the search looked, as plain values."""
        return {
            "settings": self.settings.as_dict(),
            "stop_reason": self.stop_reason,
            "lower_bound_s": self.lower_bound_s,
            "proven_earliest": self.proven_earliest,
            "controls": len(self.turns_deg),
            "passes": self.passes,
            "layers": self.layers,
            "states_explored": self.states_explored,
            "max_states_in_a_layer": int(self.states_per_layer.max()),
            "candidates": self.candidates,
            "rejected_threat": int(self.rejected_threat),
            "rejected_airspace": int(self.rejected_airspace),
            "rejected_edge": int(self.rejected_edge),
            "rejected_late": int(self.rejected_late),
            "merged": int(self.merged),
            "truncated": int(self.truncated),
            "truncated_layers": int(self.truncated_layers),
            "states_per_layer": [int(v) for v in self.states_per_layer],
            "search_seconds": float(self.search_seconds),
        }


# ------------------------------------------------------------------------------------------ kernels
# Enemy tracks as arrays: for step s, threat j and piece k, the piece spans [t0, t1] of the step and the
# threat is at (qx, qy) + (vx, vy) (tau - t0) on it.


def _threat_pieces(future: list[list[Any]], n_threats: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """``(steps, threats, most pieces, 6)`` pieces ``(t0, t1, qx, qy, vx, vy)`` and ``(steps, threats)``
    their counts, from :meth:`UavOnlinePathProblem.enemy_future` (target first, then the threats)."""
    steps = len(future)
    most = max((len(track.times_s) - 1 for tracks in future for track in tracks[1:]), default=1)
    pieces = np.zeros((steps, n_threats, max(most, 1), 6))
    counts = np.zeros((steps, n_threats), dtype=np.int64)
    for s, tracks in enumerate(future):
        for j, track in enumerate(tracks[1:]):
            k = 0
            for a in range(len(track.times_s) - 1):
                t0, t1 = float(track.times_s[a]), float(track.times_s[a + 1])
                if t1 <= t0:
                    continue  # a zero-length piece: its point is the next piece's start
                v = (track.points_m[a + 1] - track.points_m[a]) / (t1 - t0)
                pieces[s, j, k] = (t0, t1, track.points_m[a, 0], track.points_m[a, 1], v[0], v[1])
                k += 1
            counts[s, j] = k
    return pieces, counts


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


# ------------------------------------------------------------------------------------------- search


@dataclass
class _Pass:
    """One layered search up to a deadline (a step): what it kept and what it found."""

    deadline: int
    success: tuple[int, int] | None = None  # (layer, candidate index in the layer before)
    stop: str = "max_time"
    next_deadline: int = 2 ** 62  # the smallest deadline at which a child discarded as late is not
    parents: list[NDArray[np.int32]] = field(default_factory=list)
    controls: list[NDArray[np.integer]] = field(default_factory=list)
    states: list[int] = field(default_factory=lambda: [1])
    candidates: list[int] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=lambda: dict.fromkeys(
        ("rejected_threat", "rejected_airspace", "rejected_edge", "rejected_late", "merged", "truncated",
         "truncated_layers"), 0))
    last_prio: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))


def _run_pass(deadline: int, expand: Any, start: tuple[NDArray[np.float64], ...], args: dict[str, Any],
              st: CeilingSettings) -> _Pass:
    """Layer after layer from the start until a success, an empty layer or the deadline; ``args`` are the
    kernel's arguments after the deadline, in order."""
    p = _Pass(deadline)
    x, y, h = start
    nc = len(args["turns"])
    for s in range(deadline):
        p.candidates.append(len(x) * nc)
        idx, vals, counters, next_deadline, succ = expand(x, y, h, s, deadline, *args.values())
        for k, v in zip(("rejected_threat", "rejected_airspace", "rejected_edge", "rejected_late", "merged"),
                        counters, strict=True):
            p.counters[k] += int(v)
        p.next_deadline = min(p.next_deadline, int(next_deadline))
        if succ >= 0:
            p.success, p.stop = (s + 1, int(succ)), "found"
            return p
        if len(idx) == 0:
            p.stop = "exhausted"
            return p
        if len(idx) > st.max_states:
            keep = np.sort(np.argsort(vals[:, 3], kind="stable")[: st.max_states])
            p.counters["truncated"] += len(idx) - len(keep)
            p.counters["truncated_layers"] += 1
            idx, vals = idx[keep], vals[keep]
        # kept for every layer until the path is reconstructed: as small as they can be
        p.parents.append((idx // nc).astype(np.int32))
        p.controls.append((idx % nc).astype(np.int16 if nc < 2 ** 15 else np.int32))
        x, y, h, p.last_prio = (np.ascontiguousarray(vals[:, k]) for k in range(4))
        p.states.append(len(x))
    return p


def search(mission: UavOnlinePathProblem, scenario_seed: int = 0,
           settings: CeilingSettings | None = None) -> CeilingResult:
    """The earliest success the search finds for ``mission`` against the enemies of ``scenario_seed``,
    within the mission's ``max_time_s`` (see the module docstring for the search).

    The layered search runs in passes with a growing deadline (iterative deepening). A child that could
    not have the target in range by the deadline even flying straight at it, threats and turns ignored, is
    discarded (``rejected_late``): that bound is admissible, so a pass with deadline D finds what an
    unbounded search would find by D, while looking at far fewer states. The first deadline is the
    earliest step at which the start passes that bound (``lower_bound_s``: no flight at all succeeds
    earlier); each next one is the smallest at which a child the pass discarded as late passes it.
    """
    st = settings or CeilingSettings()
    t_start = time.perf_counter()
    sc = mission.scenario
    dt = float(sc.time_step_s)
    steps = int(round(mission.max_time_s / dt))
    future = mission.enemy_future(scenario_seed, steps * dt)
    pieces, counts = _threat_pieces(future, len(sc.threats))
    pos0, _ = mission.initial_state()
    target = np.vstack([pos0[1], [tracks[0].points_m[-1] for tracks in future]])  # (steps + 1, 2)
    reach = max(sc.uav.radius_m - st.margin_m, 0.0)
    turns = st.turns_deg(mission.max_turn_deg)
    step_m = sc.uav.speed_m_s * dt
    h0 = float(sc.uav.heading_deg)
    cell_m = float(st.cell_m or 1.0)
    # cells are numbered from the corner of a box holding every reachable position
    bound_m = sc.half_width_m if st.stay_inside else max(abs(sc.uav.x_m), abs(sc.uav.y_m)) + step_m * steps
    cell_offset = int(math.ceil(bound_m / cell_m)) + 2
    if (2 * cell_offset + 1) ** 2 >= 2 ** 62:
        raise ValueError(f"cell_m={st.cell_m!r}: too small for this airspace (cells would overflow)")
    start = (np.array([sc.uav.x_m]), np.array([sc.uav.y_m]), np.array([h0]))
    args = dict(  # the kernels' arguments after (x, y, h, step, deadline), in their order
        cos_turn=np.array([math.cos(math.radians(t)) for t in turns]),
        sin_turn=np.array([math.sin(math.radians(t)) for t in turns]), turns=turns,
        step_m=step_m, dt=dt, pieces=pieces, counts=counts,
        r2=(np.array([a.radius_m for a in sc.threats], dtype=float) + st.margin_m) ** 2,
        half_w=float(sc.half_width_m), inside=bool(st.stay_inside), target=target, reach=reach,
        edge=sc.uav.radius_m + st.margin_m, cell_m=cell_m, cell_offset=cell_offset,
        cells_per_axis=2 * cell_offset + 1, hcell=st.heading_cell, h0=h0, merge=st.cell_m is not None)
    expand = _expand_numba if st.kernel == "numba" else _expand_numpy

    gap = np.hypot(*(target - pos0[0]).T) - step_m * np.arange(steps + 1)
    reachable = np.flatnonzero(gap <= reach)  # with the margin: the search's own bound
    possible = np.flatnonzero(gap <= sc.uav.radius_m)  # without: what any flight could do
    passes: list[_Pass] = []
    if len(reachable) and reachable[0] == 0:
        passes.append(_Pass(0, success=(0, -1), stop="found"))
    elif len(reachable):
        deadline = int(reachable[0])
        while True:
            passes.append(_run_pass(deadline, expand, start, args, st))
            # Iterative deepening on the deadline (as IDA* does on its cost bound): the next pass's
            # deadline is the smallest one that lets any discarded child back in; when none does before
            # max_time_s, no later pass could find more.
            if passes[-1].success is not None or passes[-1].next_deadline > steps:
                break
            deadline = passes[-1].next_deadline
    else:  # out of reach by max_time_s even flying straight at it: nothing to search
        passes.append(_Pass(0, stop="max_time"))
    final = passes[-1]
    stop = final.stop
    if stop == "exhausted" and final.counters["rejected_late"]:
        stop = "max_time"  # children could only have succeeded after max_time_s
    if final.success is not None:
        layer, cand = final.success
        chain = [] if layer == 0 else [int(cand % len(turns))]
        state = -1 if layer == 0 else int(cand // len(turns))
        last = layer - 1
    else:
        last = len(final.parents)
        state = int(np.argmin(final.last_prio)) if last > 0 else 0
        chain = []
    for layer_i in range(last, 0, -1):  # walk back to the start
        chain.append(int(final.controls[layer_i - 1][state]))
        state = int(final.parents[layer_i - 1][state])
    chain.reverse()
    # the same arithmetic, in the same order, as the kernels'
    headings = np.empty(len(chain))
    path = np.empty((len(chain) + 1, 2))
    path[0] = pos0[0]
    heading = h0
    ct, sn = args["cos_turn"], args["sin_turn"]
    for k, c in enumerate(chain):
        ch, sh = math.cos(heading * (math.pi / 180.0)), math.sin(heading * (math.pi / 180.0))
        path[k + 1] = (path[k, 0] + step_m * (ch * ct[c] - sh * sn[c]),
                       path[k, 1] + step_m * (sh * ct[c] + ch * sn[c]))
        heading = float(_wrap_np(np.array(heading + turns[c])))
        headings[k] = heading
    found = final.success is not None
    totals = {k: sum(p.counters[k] for p in passes) for k in final.counters}
    return CeilingResult(
        found=found, time_s=float(final.success[0] * dt) if final.success is not None else None,
        headings_deg=headings, path_m=path, stop_reason=stop,
        states_per_layer=np.array(final.states, dtype=np.int64),
        candidates_per_layer=np.array(final.candidates, dtype=np.int64),
        passes=[{"deadline_s": p.deadline * dt, "result": p.stop, "layers": len(p.candidates),
                 "states_explored": int(sum(p.states)), "candidates": int(sum(p.candidates))}
                for p in passes],
        **totals, search_seconds=time.perf_counter() - t_start, settings=st,
        lower_bound_s=float(possible[0] * dt) if len(possible) else None, turns_deg=turns,
    )


# ------------------------------------------------------------------------------------------- replay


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
