"""A convex reference for one plan of the equal-step encoding (issue 5; the maths is in docs/convex.md).

For a plan, :class:`ConvexReference` returns a **certified lower bound** on the best objective of any truly
feasible path and a **truly feasible path** (an upper bound), both from second-order cone programs solved
with Clarabel through cvxpy.

The structure it exploits: in the plan frame the stations x'_k are fixed, so every path is the graph of a
piecewise linear function y'(x') and its homotopy class is the side (above, below) on which it passes each
threat disk that it can reach. With the side fixed, "the segment avoids the disk" is convex in y'; the
segment lengths are second-order cones in the slopes u_i = (y'_i - y'_{i-1}) / dx; the turns and the
threat term are not convex but have convex bounds:

- **restriction** (inner approximation, one SOCP per class): clearance by linear constraints against
  tangent lines of the circle (so the segment stays strictly outside the disk), turn limit by
  ``|u_{i+1} - u_i| <= limit`` (since ``|atan a - atan b| <= |a - b|``) or, where that is too tight, by
  tangents of the limit's boundary curves, start heading exactly (linear in u_1). Every solution is truly
  feasible; its true cost is computed by the problem's own evaluation. A few sequential convex steps
  (turn cost and threat term linearised, turn-limit tangents and clearance tangents moved to the current
  path, trust region, every iterate inside a restriction) improve the best one.
- **relaxation** (outer approximation, one SOCP per class): clearance only at sample abscissae, turn cost
  and limit by ``|a - b| / (1 + U^2) <= |atan a - atan b|`` with slope bounds U that every path cheaper
  than the upper bound obeys, threat term by affine minorants of ``r / |Q - c|`` at points Q of each
  segment (``d <= |Q - c|``). Its optimum never exceeds the true cost of a path of the class, so the
  minimum over classes is a lower bound on the plan's optimum.

Every class shares one compiled parametric problem per ``(n_points, threats, settings)`` (DPP), whose
parameters are rewritten for the restriction, the relaxation and the sequential steps of every class at
every replan: nothing is recompiled during a mission.

What is bounded is ``problem.evaluate(...).objective`` over the feasible set (it equals the paper's cost
there when the problem's options are the defaults); every objective variant of :class:`EqualStepProblem`
(``yaw_unit``, ``normalized``, non-negative ``weights``, ``start_heading_constraint``) is supported.
``max_turn_deg >= 90`` and negative weights are not (``ValueError`` with a one-line message).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from dataclasses import replace as _replace
from itertools import product
from typing import Any

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .planning import EqualStepProblem

# (objective, violation) of candidates (N, m), or None when no evaluation is allowed any more.
EvaluateFn = Callable[[NDArray[np.float64]], "tuple[NDArray[np.float64], NDArray[np.float64]] | None"]

STATUS_CODES = {"ok": 0.0, "no_feasible_found": 1.0, "infeasible": 2.0}
_OPTIMAL = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
# The restriction keeps the start heading this far (degrees) inside its limits and its turns this
# fraction inside the turn limit: above the solver's tolerance, far below anything that costs.
_HEADING_EPS_DEG = 1e-5
_TURN_SHRINK = 1.0 - 1e-6
_FREE = 1e30  # right-hand side of an unused row: Clarabel's presolve drops rows beyond 1e20


# --- the plan, in the frame and units the programs use ---------------------------------------------


@dataclass
class _Plan:
    """One instance: stations, box and threats in the plan frame (metres), and the objective's weights."""

    m: int
    dx: float
    length: float
    xs: NDArray[np.float64]  # (m + 2,) stations of S, P_1..P_m, T
    lo: NDArray[np.float64]  # (m + 2,) box per station, 0 at S and T
    hi: NDArray[np.float64]
    threats: NDArray[np.float64]  # (J, 3) frame x', y', radius
    c_turn: float  # objective per radian of turn
    c_len: float  # objective per metre
    c_thr: float  # objective per unit of r / d
    max_turn_deg: float
    min_segment_m: float
    distance_floor_m: float
    heading_deg: tuple[float, float] | None  # the first segment's allowed heading in the frame, degrees

    @property
    def J(self) -> int:
        return len(self.threats)

    @classmethod
    def of(cls, problem: EqualStepProblem) -> _Plan:
        p = problem.cost_params
        for name, w in (("weight_turn", p.weight_turn), ("weight_length", p.weight_length),
                        ("weight_threat", p.weight_threat)):
            if not w >= 0.0:
                raise ValueError(f"{name}={w!r}: the convex reference needs non-negative weights")
        if not 0.0 < p.max_turn_deg < 90.0:
            raise ValueError(f"max_turn_deg={p.max_turn_deg!r}: the convex reference supports 0 < limit < 90")
        m = problem.n_points
        xs = problem.seg_dx_m * np.arange(m + 2)
        xs[-1] = problem.length_m
        zero = np.zeros(1)
        heading = None
        if p.check_start_heading:
            delta = float((-p.start_offset_deg + 180.0) % 360.0 - 180.0)  # current track in the frame
            heading = (delta - p.max_turn_deg, delta + p.max_turn_deg)
        return cls(
            m=m, dx=problem.seg_dx_m, length=problem.length_m, xs=xs,
            lo=np.concatenate([zero, problem.lower, zero]), hi=np.concatenate([zero, problem.upper, zero]),
            threats=np.asarray(p.threats, dtype=float).reshape(-1, 3),
            c_turn=p.weight_turn * p.turn_scale * 180.0 / math.pi,
            c_len=p.weight_length * p.length_scale, c_thr=p.weight_threat,
            max_turn_deg=p.max_turn_deg, min_segment_m=p.min_segment_m,
            distance_floor_m=p.distance_floor_m, heading_deg=heading,
        )

    @property
    def scale(self) -> float:
        """Objective units per unit of the programs' objective (keeps the programs near 1)."""
        s = self.c_len * self.length
        return s if s > 0 else max(self.c_turn, self.c_thr, 1e-300)

    def trivially_infeasible(self) -> str:
        """A reason no path can be feasible that needs no solve, or ''."""
        if self.heading_deg is not None and (self.heading_deg[0] >= 90.0 or self.heading_deg[1] <= -90.0):
            return ("start heading: the target lies more than 90 + max_turn_deg degrees from the current "
                    "track, no first segment is within the limit")
        for j, (cx, cy, r) in enumerate(self.threats):
            if math.hypot(cx, cy) <= r:
                return f"threat clearance: the start lies inside threat {j}'s disk"
            if math.hypot(cx - self.length, cy) <= r:
                return f"threat clearance: the target lies inside threat {j}'s disk"
        return ""


def _polygon_distance(xs: NDArray, lo: NDArray, hi: NDArray, c: NDArray) -> NDArray[np.float64]:
    """Distance from points ``c`` (J, 2) to the convex polygon between the chains (xs, lo) and (xs, hi).

    The region holds every path whose stations lie in [lo, hi] (segments between stations stay in it).
    """
    if len(c) == 0:
        return np.zeros(0)
    inside = (c[:, 0] >= xs[0]) & (c[:, 0] <= xs[-1])
    xc = np.clip(c[:, 0], xs[0], xs[-1])
    inside &= (np.interp(xc, xs, lo) <= c[:, 1]) & (c[:, 1] <= np.interp(xc, xs, hi))
    a = np.concatenate([np.stack([xs[:-1], lo[:-1]], 1), np.stack([xs[:-1], hi[:-1]], 1)])
    b = np.concatenate([np.stack([xs[1:], lo[1:]], 1), np.stack([xs[1:], hi[1:]], 1)])
    ab = b - a
    ap = c[:, None, :] - a[None]
    den = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    t = np.clip(np.sum(ap * ab[None], axis=2) / den, 0.0, 1.0)
    d = np.hypot(*np.moveaxis(ap - t[..., None] * ab[None], -1, 0)).min(axis=1)
    return np.where(inside, 0.0, d)


def _ellipse_box(plan: _Plan, max_length: float) -> tuple[NDArray, NDArray]:
    """Station box of the paths no longer than ``max_length``: they lie in the ellipse of foci S, T."""
    a = max(max_length, plan.length) / 2.0
    b = math.sqrt(max(a * a - (plan.length / 2.0) ** 2, 0.0))
    y = b * np.sqrt(np.clip(1.0 - ((plan.xs - plan.length / 2.0) / a) ** 2, 0.0, 1.0))
    return np.maximum(plan.lo, -y), np.minimum(plan.hi, y)


def _slope_cap(plan: _Plan, max_length: float) -> float:
    """Largest |u_i| of a path no longer than ``max_length``.

    A path with |u_i| = U has length at least dx (sqrt(1 + U^2) + m sqrt(1 + (U/m)^2)): the other m slopes
    must sum to -u_i (the path returns to y' = 0) and the length is convex in them.
    """
    m, dx = plan.m, plan.dx
    f = lambda u: dx * (math.sqrt(1 + u * u) + m * math.sqrt(1 + (u / m) ** 2))  # noqa: E731
    if max_length <= f(0.0):
        return 0.0
    lo, hi = 0.0, 1.0
    while f(hi) < max_length:
        hi *= 2.0
    for _ in range(60):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if f(mid) < max_length else (lo, mid)
    return hi


# --- the parametric program -----------------------------------------------------------------------


class _Family:
    """The SOCP shared by every class and role for one ``(m, J)``; variables are y'/dx.

    minimise  c_turn sum(tau_turn) + c_len sum_i sqrt(1 + u_i^2) + c_thr sum(tau_thr) + lin @ y
    s.t.      lo <= y <= hi,  ulo <= u <= uhi,  u = D y (the slopes),
              tau_turn >= |tp * u[1:] - tq * u[:-1] + te|,
              kd <= u[1:] - kc * u[:-1],  u[1:] - ka * u[:-1] <= kb   (the turn limit),
              W @ y >= g                          (clearance rows, one block per segment and threat),
              E @ tau_thr >= cmin + S @ y,  tau_thr >= 0   (affine minorants of the threat term).
    """

    def __init__(self, m: int, J: int, rows_per_pair: int, minorants_per_pair: int) -> None:
        s = m + 1
        self.m, self.J = m, J
        D = np.zeros((s, m))
        D[np.arange(m), np.arange(m)] = 1.0
        D[np.arange(1, s), np.arange(m)] = -1.0
        self.D = D
        y = cp.Variable(m)
        u = D @ y
        P = cp.Parameter
        self.lo, self.hi, self.lin = P(m), P(m), P(m)
        self.ulo, self.uhi = P(s), P(s)
        self.tp, self.tq, self.te = P(m, nonneg=True), P(m, nonneg=True), P(m)
        self.ka, self.kb, self.kc, self.kd = P(m), P(m), P(m), P(m)
        self.c_turn, self.c_len, self.c_thr = P(nonneg=True), P(nonneg=True), P(nonneg=True)
        tau_turn = cp.Variable(m)
        turn = cp.multiply(self.tp, u[1:]) - cp.multiply(self.tq, u[:-1]) + self.te
        cons = [y >= self.lo, y <= self.hi, u >= self.ulo, u <= self.uhi,
                tau_turn >= turn, tau_turn >= -turn,
                u[1:] - cp.multiply(self.ka, u[:-1]) <= self.kb,
                u[1:] - cp.multiply(self.kc, u[:-1]) >= self.kd]
        lengths = cp.norm(cp.vstack([np.ones(s), u]), 2, axis=0)
        objective = self.c_turn * cp.sum(tau_turn) + self.c_len * cp.sum(lengths) + self.lin @ y
        self.W = self.g = self.S = self.cmin = None
        if J > 0:
            pairs = s * J
            self.W, self.g = P((pairs * rows_per_pair, m)), P(pairs * rows_per_pair)
            self.S, self.cmin = P((pairs * minorants_per_pair, m)), P(pairs * minorants_per_pair)
            E = np.kron(np.eye(pairs), np.ones((minorants_per_pair, 1)))
            tau_thr = cp.Variable(pairs)
            cons += [self.W @ y >= self.g, E @ tau_thr >= self.cmin + self.S @ y, tau_thr >= 0]
            objective = objective + self.c_thr * cp.sum(tau_thr)
        self.y = y
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        if not self.problem.is_dcp(dpp=True):  # pragma: no cover - a programming error
            raise AssertionError("the convex reference's program is not DPP")

    def solve(self) -> tuple[str, NDArray[np.float64] | None, float, float]:
        """Solve with Clarabel, or SCS if Clarabel fails (status then ends in ``_scs``); returns the
        status, y/dx (None without a solution), the optimal value and the seconds spent."""
        t0 = time.perf_counter()
        status, y, value = "solver_error", None, math.nan
        try:
            self.problem.solve(solver=cp.CLARABEL)
            status = str(self.problem.status)
        except cp.error.SolverError:
            pass
        if status == cp.SOLVER_ERROR:
            status = self._solve_scs()
        if status.removesuffix("_scs") in _OPTIMAL:
            y, value = np.array(self.y.value, dtype=float), float(self.problem.value)
        return status, y, value, time.perf_counter() - t0

    def _solve_scs(self) -> str:
        """The fallback: SCS, with the unused rows' huge right-hand sides made moderate (SCS has no
        presolve to drop them)."""
        saved = [(q, q.value) for q in (self.g, self.cmin) if q is not None]
        for q, v in saved:
            q.value = np.maximum(v, -1e3)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "solution may be inaccurate": the status says it
                self.problem.solve(solver=cp.SCS, eps_abs=1e-9, eps_rel=1e-9, max_iters=20_000)
            return f"{self.problem.status}_scs"
        except cp.error.SolverError:
            return "solver_error"
        finally:
            for q, v in saved:
                q.value = v


_FAMILIES: dict[tuple[int, int, int, int], _Family] = {}


def _family(m: int, J: int, rows_per_pair: int, minorants_per_pair: int) -> _Family:
    key = (m, J, rows_per_pair, minorants_per_pair)
    if key not in _FAMILIES:
        _FAMILIES[key] = _Family(*key)
    return _FAMILIES[key]


# --- the parameters of each role ------------------------------------------------------------------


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


# --- the reference ------------------------------------------------------------------------------


@dataclass
class ClassResult:
    """What one homotopy class gave. ``signature``: per threat '+' above, '-' below, '.' not fixed."""

    signature: str
    role: str  # restriction | relaxation
    status: str
    value: float  # true objective of the restricted path, or the relaxation's bound
    seconds: float


@dataclass
class ConvexReport:
    """The outcome of :meth:`ConvexReference.solve` for one plan.

    ``lower_bound`` <= the objective of every truly feasible path (``inf`` when there is none);
    ``upper_bound`` is the objective of ``x`` when ``x`` is feasible (``inf`` otherwise). ``x`` (metres,
    shape (m,)) is the best truly feasible path found, else the least violating candidate, or None.
    ``status``: ``ok`` | ``no_feasible_found`` (the bound is finite but no restricted path was feasible) |
    ``infeasible`` (certified: no path satisfies the constraints; ``reason`` names the constraint).
    """

    lower_bound: float = math.inf
    upper_bound: float = math.inf
    lower_bound_raw: float = math.inf  # before clipping to the upper bound (tests check it directly)
    x: NDArray[np.float64] | None = None
    x_violation: float = math.inf
    status: str = "ok"
    reason: str = ""
    classes: list[ClassResult] = field(default_factory=list)
    restriction_classes: int = 0
    restriction_feasible: int = 0
    restriction_violations: int = 0  # restricted paths that the evaluation found infeasible (a bug if > 0)
    pruned_classes: int = 0
    relaxation_classes: int = 0
    empty_classes: int = 0
    solver_failures: int = 0
    scp_steps: int = 0
    scp_accepted: int = 0
    evaluations: int = 0
    solve_seconds: list[float] = field(default_factory=list)
    restriction_s: float = 0.0
    scp_s: float = 0.0
    relaxation_s: float = 0.0
    total_s: float = 0.0

    @property
    def gap(self) -> float:
        """Relative gap (upper - lower) / |lower| of the reference itself."""
        if not (math.isfinite(self.upper_bound) and math.isfinite(self.lower_bound)):
            return math.inf
        return (self.upper_bound - self.lower_bound) / max(abs(self.lower_bound), 1e-300)

    def as_extra(self) -> dict[str, float]:
        """Numbers for ``OptimizeResult.extra`` / ``PlanRecord.extra`` (floats only)."""
        med = float(np.median(self.solve_seconds)) if self.solve_seconds else 0.0
        return {
            "lower_bound": float(self.lower_bound),
            "upper_bound": float(self.upper_bound),
            "status": STATUS_CODES[self.status],
            "classes_restriction": float(self.restriction_classes),
            "classes_feasible": float(self.restriction_feasible),
            "classes_pruned": float(self.pruned_classes),
            "classes_relaxation": float(self.relaxation_classes),
            "classes_empty": float(self.empty_classes),
            "solver_failures": float(self.solver_failures),
            "restriction_violations": float(self.restriction_violations),
            "scp_steps": float(self.scp_steps),
            "solves": float(len(self.solve_seconds)),
            "solve_s_median": med,
            "restriction_s": self.restriction_s,
            "scp_s": self.scp_s,
            "relaxation_s": self.relaxation_s,
            "reference_s": self.total_s,
        }


@dataclass
class ConvexReference:
    """Lower bound and strong feasible path for plans of :class:`EqualStepProblem`.

    Parameters
    ----------
    check_points : half the clearance rows per (segment, threat) pair: 2 x check_points points spread
        evenly, or in the sequential steps half of them crowded around the active point.
    minorant_slopes : affine minorants of the threat term per point of a segment (3 points per pair).
    minorant_grid : cells of the grid the minorants are certified on.
    scp_iterations : sequential convex steps on the best restricted classes (0: none).
    scp_classes : how many of the best restricted classes get those steps.
    max_branch_threats : at most 2^this classes; further threats keep the side of their centre from ST
        (restriction) or lose their clearance rows (relaxation), so the bound stays valid.
    clearance_margin_m : the restricted path clears every disk by at least this much.
    bound_safety : the bound is the relaxation's optimum times (1 - bound_safety), covering the solver's
        tolerances (Clarabel's default gap tolerance is 1e-8).
    """

    check_points: int = 9
    minorant_slopes: int = 6
    minorant_grid: int = 64
    scp_iterations: int = 5
    scp_classes: int = 1
    max_branch_threats: int = 6
    clearance_margin_m: float = 0.01
    bound_safety: float = 1e-6

    def __post_init__(self) -> None:
        whole = lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool)  # noqa: E731
        checks = (
            (whole(self.check_points) and 3 <= self.check_points <= 60, "check_points",
             "must be an integer in [3, 60]"),
            (whole(self.minorant_slopes) and self.minorant_slopes >= 1, "minorant_slopes",
             "must be an integer >= 1"),
            (whole(self.minorant_grid) and self.minorant_grid >= 1, "minorant_grid",
             "must be an integer >= 1"),
            (whole(self.scp_iterations) and self.scp_iterations >= 0, "scp_iterations",
             "must be an integer >= 0"),
            (whole(self.scp_classes) and self.scp_classes >= 0, "scp_classes", "must be an integer >= 0"),
            (whole(self.max_branch_threats) and 0 <= self.max_branch_threats <= 16, "max_branch_threats",
             "must be an integer in [0, 16]"),
            (self.clearance_margin_m > 0, "clearance_margin_m", "must be > 0"),
            (0 <= self.bound_safety < 1, "bound_safety", "must be in [0, 1)"),
        )
        for ok, name, allowed in checks:
            if not ok:
                raise ValueError(f"{name}={getattr(self, name)!r}: {allowed}")

    # --- public ---

    def solve(
        self,
        problem: EqualStepProblem,
        evaluate: EvaluateFn | None = None,
        on_iteration: Callable[[], bool] | None = None,
    ) -> ConvexReport:
        """Bounds and reference path of ``problem``.

        ``evaluate(Y)`` returns ``(objective, violation)`` of candidates (it defaults to
        ``problem.evaluate``) or None to refuse (budget spent); ``on_iteration()`` is called after the
        restriction round and after each sequential step, and returning False stops the steps. With
        evaluations refused, the bound is computed without the upper bound's help (still valid).
        """
        if not isinstance(problem, EqualStepProblem):
            raise ValueError(f"the convex reference solves EqualStepProblem plans, not "
                             f"{type(problem).__name__}")
        t_start = time.perf_counter()
        plan = _Plan.of(problem)
        rep = ConvexReport()
        run = _Run(self, plan, problem, rep, evaluate, on_iteration)
        reason = plan.trivially_infeasible()
        if reason:
            rep.status, rep.reason = "infeasible", reason
            run.fallback_candidates([])
        else:
            t0 = time.perf_counter()
            run.restrictions()
            rep.restriction_s = time.perf_counter() - t0
            if run.go_on():
                t0 = time.perf_counter()
                run.sequential()
                rep.scp_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            relaxed = run.relaxations()
            rep.relaxation_s = time.perf_counter() - t0
            if rep.x is None or rep.x_violation > 0:
                run.fallback_candidates(relaxed)
        rep.total_s = time.perf_counter() - t_start
        return rep

    def bounds(self, problem: EqualStepProblem) -> dict[str, float]:
        """``{"lower_bound", "upper_bound", "reference_s"}`` of a plan: the mission's ``reference``."""
        rep = self.solve(problem)
        return {"lower_bound": rep.lower_bound, "upper_bound": rep.upper_bound,
                "reference_s": rep.total_s}


def lower_bound_reference(**settings: Any) -> Callable[[EqualStepProblem], dict[str, float]]:
    """The callable for ``UavOnlinePathProblem.run(reference=...)``: bounds of every replan."""
    return ConvexReference(**settings).bounds


def relaxation_at(
    problem: EqualStepProblem, y: ArrayLike, upper_bound: float = math.inf,
    reference: ConvexReference | None = None,
) -> tuple[float, float]:
    """Self-check of the relaxation at a path ``y`` (metres): the relaxation of ``y``'s class, built as
    :meth:`ConvexReference.solve` builds it given ``upper_bound``, evaluated at ``y`` with its epigraph
    variables as small as its rows allow. Returns ``(value, violation)``: for a truly feasible ``y`` whose
    objective is at most ``upper_bound``, ``violation <= 0`` (up to rounding; in slope units) and
    ``value <= objective(y)``, which is what makes the bound valid. Used by the tests.
    """
    ref = reference or ConvexReference()
    plan = _Plan.of(problem)
    run = _Run(ref, plan, problem, ConvexReport(), None, None)
    run.rep.upper_bound = float(upper_bound)
    lo, hi, cap = run.relaxation_region()
    _, branched = run._branching(lo, hi)
    run._set_relaxation(run.class_of(np.asarray(y, dtype=float), branched), lo, hi, cap)
    f = run.fam
    yh = np.asarray(y, dtype=float) / plan.dx
    u = f.D @ yh
    parts = [f.lo.value - yh, yh - f.hi.value, f.ulo.value - u, u - f.uhi.value,
             u[1:] - f.ka.value * u[:-1] - f.kb.value, f.kd.value - (u[1:] - f.kc.value * u[:-1])]
    tau_turn = np.abs(f.tp.value * u[1:] - f.tq.value * u[:-1] + f.te.value)
    value = f.c_turn.value * tau_turn.sum() + f.c_len.value * np.sqrt(1.0 + u * u).sum()
    if plan.J:
        parts.append(f.g.value - f.W.value @ yh)
        rows = (f.cmin.value + f.S.value @ yh).reshape((plan.m + 1) * plan.J, -1)
        value += f.c_thr.value * np.maximum(rows.max(axis=1), 0.0).sum()
    return float(value * run.sigma), float(max(np.max(q) for q in parts))


class _Run:
    """The state of one :meth:`ConvexReference.solve`."""

    def __init__(self, ref: ConvexReference, plan: _Plan, problem: EqualStepProblem, rep: ConvexReport,
                 evaluate: EvaluateFn | None, on_iteration: Callable[[], bool] | None) -> None:
        self.ref, self.plan, self.problem, self.rep = ref, plan, problem, rep
        self._evaluate = evaluate
        self._on_iteration = on_iteration
        self.stopped = False
        self.rows = 2 * ref.check_points  # per pair: check_points evenly, as many around the active point
        self.fam = _family(plan.m, plan.J, self.rows, 3 * ref.minorant_slopes)
        self.sigma = plan.scale
        self.restricted: list[tuple[float, str, NDArray, NDArray]] = []  # cost, signature, y/dx, signs
        self.can_restrict = plan.dx >= plan.min_segment_m
        order = np.argsort(self._centrality(), kind="stable")
        self.natural = np.where(plan.threats[:, 1] <= 0.0, 1.0, -1.0) if plan.J else np.zeros(0)
        self.by_centrality = order
        self._rows: dict[str, tuple] = {}  # restriction rows per class signature

    # --- evaluation, through the caller's counter ---

    def go_on(self) -> bool:
        if self.stopped:
            return False
        if self._on_iteration is not None and not self._on_iteration():
            self.stopped = True
        return not self.stopped

    def true_cost(self, Y: NDArray) -> tuple[NDArray, NDArray] | None:
        if self.stopped:
            return None
        Y = np.clip(np.atleast_2d(Y), self.problem.lower, self.problem.upper)
        if self._evaluate is None:
            ev = self.problem.evaluate(Y)
            out = (np.asarray(ev.objective), np.asarray(ev.violation))
        else:
            res = self._evaluate(Y)
            if res is None:
                self.stopped = True
                return None
            out = (np.asarray(res[0], dtype=float), np.asarray(res[1], dtype=float))
        self.rep.evaluations += len(Y)
        for y, f, v in zip(Y, *out, strict=True):
            better = (v < self.rep.x_violation) or (v == self.rep.x_violation and f < self._x_objective)
            if self.rep.x is None or better:
                self.rep.x, self.rep.x_violation, self._x_objective = y.copy(), float(v), float(f)
            if v == 0.0 and f < self.rep.upper_bound:
                self.rep.upper_bound = float(f)
        return out

    _x_objective = math.inf

    # --- geometry of classes ---

    def _centrality(self) -> NDArray:
        """Distance from each disk to the straight line ST (smaller, more negative: more central)."""
        p = self.plan
        if not p.J:
            return np.zeros(0)
        d = _polygon_distance(p.xs, np.zeros_like(p.xs), np.zeros_like(p.xs), p.threats[:, :2])
        return d - p.threats[:, 2]

    def relaxation_region(self) -> tuple[NDArray, NDArray, float]:
        """Station box and slope cap that every path cheaper than the upper bound obeys."""
        p, ub = self.plan, self.rep.upper_bound
        lo, hi = self._region()
        if not (math.isfinite(ub) and p.c_len > 0):
            return lo, hi, math.inf
        return lo, hi, _slope_cap(p, ub / p.c_len * (1.0 + 1e-9) + 1e-6)

    def class_of(self, y: NDArray, branched: NDArray) -> NDArray:
        """Signs of the class of path ``y`` (metres) for the threats ``branched``."""
        p = self.plan
        signs = np.zeros(p.J)
        Y = np.concatenate([[0.0], y, [0.0]])
        for j in branched:
            cx, cy, _ = p.threats[j]
            signs[j] = 1.0 if np.interp(np.clip(cx, 0.0, p.length), p.xs, Y) > cy else -1.0
        return signs

    def _region(self) -> tuple[NDArray, NDArray]:
        """Station box of the paths cheaper than the upper bound (the whole box without one)."""
        p = self.plan
        ub = self.rep.upper_bound
        if not (math.isfinite(ub) and p.c_len > 0):
            return p.lo, p.hi
        return _ellipse_box(p, ub / p.c_len * (1.0 + 1e-9) + 1e-6)

    def _branching(self, lo: NDArray, hi: NDArray) -> tuple[NDArray, NDArray]:
        """Threats whose disk meets the region (mask) and the ones among them we branch on (indices)."""
        p = self.plan
        relevant = _polygon_distance(p.xs, lo, hi, p.threats[:, :2]) <= p.threats[:, 2]
        order = [j for j in self.by_centrality if relevant[j]]
        return relevant, np.array(order[: self.ref.max_branch_threats], dtype=int)

    def _side_in_region(self, j: int, lo: NDArray, hi: NDArray) -> float:
        """The side of threat j on which a region that misses its disk lies (+1 above, -1 below)."""
        cx, cy, _ = self.plan.threats[j]
        xc = float(np.clip(cx, self.plan.xs[0], self.plan.xs[-1]))
        mid = (np.interp(xc, self.plan.xs, lo) + np.interp(xc, self.plan.xs, hi)) / 2.0
        return 1.0 if mid > cy else -1.0

    @staticmethod
    def _signature(signs: NDArray) -> str:
        return "".join({1.0: "+", -1.0: "-"}.get(float(v), ".") for v in signs)

    # --- parameters ---

    def _set_common(self, lo: NDArray, hi: NDArray, ulo: NDArray, uhi: NDArray) -> None:
        f, p, sig = self.fam, self.plan, self.sigma
        f.lo.value, f.hi.value = lo[1:-1] / p.dx, hi[1:-1] / p.dx
        f.ulo.value, f.uhi.value = ulo, uhi
        f.c_turn.value, f.c_len.value, f.c_thr.value = p.c_turn / sig, p.c_len * p.dx / sig, p.c_thr / sig
        f.lin.value = np.zeros(p.m)

    def _set_restriction(self, signs: NDArray, ubar: NDArray | None = None) -> None:
        """The restriction of a class. Turn limit: ``|u_{i+1} - u_i| <= limit`` when ``ubar`` is None,
        else the tangents at the slopes ``ubar`` of the limit's boundary curves (see :func:`_turn_tangents`).
        """
        p, f, ref = self.plan, self.fam, self.ref
        ulo, uhi = _slope_bounds(p, p.lo, p.hi, "restriction")
        self._set_common(p.lo, p.hi, ulo, uhi)
        one, limit = np.ones(p.m), math.radians(p.max_turn_deg) * _TURN_SHRINK
        f.tp.value, f.tq.value, f.te.value = one, one, np.zeros(p.m)
        if ubar is None:
            f.ka.value, f.kb.value, f.kc.value, f.kd.value = one, one * limit, one, -one * limit
        else:
            f.ka.value, f.kb.value, f.kc.value, f.kd.value = _turn_tangents(ubar[:-1], limit)
        if p.J:
            key = self._signature(signs)
            if key not in self._rows:
                self._rows[key] = (
                    *_clearance_rows(p, signs, self.rows, "restriction", ref.clearance_margin_m),
                    *_minorant_rows(p, signs, p.lo, p.hi, ref.minorant_slopes, ref.minorant_grid),
                )
            f.W.value, f.g.value, f.S.value, f.cmin.value = self._rows[key]

    def _set_relaxation(self, signs: NDArray, lo: NDArray, hi: NDArray, cap: float,
                        turn_limit: bool = True, clearance: bool = True,
                        start_heading: bool = True) -> None:
        """The relaxation of a class over the station box ``[lo, hi]`` with slopes within ``cap``;
        ``turn_limit``, ``clearance`` and ``start_heading`` False drop those constraints (to diagnose
        infeasibility)."""
        p, f, ref = self.plan, self.fam, self.ref
        if not clearance:
            signs = np.zeros_like(signs)
        q = p if start_heading else _replace(p, heading_deg=None)
        ulo, uhi = _slope_bounds(q, lo, hi, "relaxation", cap, propagate=turn_limit)
        self._set_common(lo, hi, ulo, uhi)
        big = np.maximum(np.abs(ulo), np.abs(uhi))
        pair = np.maximum(big[1:], big[:-1])
        kappa = 1.0 / (1.0 + pair * pair)  # |atan a - atan b| >= kappa |a - b| for |a|, |b| <= pair
        f.tp.value, f.tq.value, f.te.value = kappa, kappa, np.zeros(p.m)
        limit = math.radians(p.max_turn_deg) / kappa if turn_limit else 2.0 * pair + 1.0
        one = np.ones(p.m)
        f.ka.value, f.kb.value, f.kc.value, f.kd.value = one, limit, one, -limit
        if p.J:
            f.W.value, f.g.value = _clearance_rows(p, signs, self.rows, "relaxation", 0.0)
            f.S.value, f.cmin.value = _minorant_rows(p, signs, lo, hi, ref.minorant_slopes,
                                                     ref.minorant_grid)

    def _solve(self) -> tuple[str, NDArray | None, float, float]:
        status, y, value, sec = self.fam.solve()
        self.rep.solve_seconds.append(sec)
        if status not in _OPTIMAL and status not in (cp.INFEASIBLE,):
            self.rep.solver_failures += 1
        return status, y, value, sec

    # --- the three phases ---

    def restrictions(self) -> None:
        """Restricted SOCP per class, cheapest-looking classes first; a class that cannot beat the upper
        bound (its side of a threat lies outside the region of cheaper paths) is skipped."""
        p, rep = self.plan, self.rep
        relevant, branched = self._branching(p.lo, p.hi)
        base = np.where(relevant, self.natural, 0.0) if p.J else np.zeros(0)
        classes = []
        for combo in product((1.0, -1.0), repeat=len(branched)):
            signs = base.copy()
            signs[branched] = combo
            need = sum(max(0.0, t[1] + t[2]) if sv > 0 else max(0.0, t[2] - t[1])
                       for t, sv in zip(p.threats, signs, strict=True) if sv != 0)
            classes.append((need, signs))
        classes.sort(key=lambda c: c[0])
        if not self.can_restrict:
            rep.reason = (f"segment length: dx = {p.dx:.1f} m < min_segment_m = {p.min_segment_m:g} m; "
                          "the restriction does not model it")
            return
        for _, signs in classes:
            if not self._worth(signs):
                rep.pruned_classes += 1
                continue
            self._restrict_class(signs)
            if self.stopped:
                return

    def _restrict_class(self, signs: NDArray) -> None:
        """The restriction of one class with the slope-difference turn limit; if that is infeasible, again
        with the turn limit's tangents at the slopes of the class's relaxation over the box."""
        p, rep = self.plan, self.rep
        sig = self._signature(signs)
        rep.restriction_classes += 1
        t0 = time.perf_counter()
        self._set_restriction(signs)
        status, yh, _, _ = self._solve()
        if yh is None:
            self._set_relaxation(signs, p.lo, p.hi, math.inf)
            rstatus, yr, _, _ = self._solve()
            if yr is None:
                rep.classes.append(ClassResult(sig, "restriction", f"{status} (relaxation {rstatus})",
                                               math.inf, time.perf_counter() - t0))
                return
            ubar = self.fam.D @ yr
            for _ in range(2):  # the tangents at the relaxed slopes, then at the restricted ones
                self._set_restriction(signs, ubar)
                st2, y2, _, _ = self._solve()
                if y2 is None:
                    status = status if yh is not None else st2
                    break
                status, yh, ubar = st2, y2, self.fam.D @ y2
            status = f"{status} (tangent turn limit)"
        value = math.inf
        if yh is not None:
            out = self.true_cost(yh * p.dx)
            if out is not None:
                value = float(out[0][0])
                if out[1][0] == 0.0:
                    rep.restriction_feasible += 1
                    self.restricted.append((value, sig, yh, signs))
                elif "_scs" in status:  # SCS's tolerance can miss the margins: not a bound
                    status += ", infeasible under evaluation"
                else:
                    rep.restriction_violations += 1
        rep.classes.append(ClassResult(sig, "restriction", status, value, time.perf_counter() - t0))

    def _worth(self, signs: NDArray) -> bool:
        """False when some fixed side lies outside the region of paths cheaper than the upper bound."""
        lo, hi = self._region()
        relevant, _ = self._branching(lo, hi)
        for j in np.flatnonzero(signs):
            if not relevant[j] and signs[j] != self._side_in_region(j, lo, hi):
                return False
        return True

    def sequential(self) -> None:
        """Sequential convex steps inside the restriction of the best classes: the turn limit by its
        tangents at the current slopes (so the current path stays feasible and the step can turn more),
        the turn cost and the threat term linearised, the length exact, a trust region."""
        p, f, rep, ref = self.plan, self.fam, self.rep, self.ref
        if ref.scp_iterations == 0 or ref.scp_classes == 0:
            return
        for cost, _, yh, signs in sorted(self.restricted, key=lambda c: c[0])[: ref.scp_classes]:
            y0, f0, rho = yh.copy(), cost, 0.25
            for _ in range(ref.scp_iterations):
                u0 = self.fam.D @ y0
                self._set_restriction(signs, u0)
                sl = 1.0 / (1.0 + u0 * u0)
                base = np.arctan(u0) - sl * u0
                f.tp.value, f.tq.value, f.te.value = sl[1:], sl[:-1], base[1:] - base[:-1]
                f.lo.value = np.maximum(p.lo[1:-1] / p.dx, y0 - rho)
                f.hi.value = np.minimum(p.hi[1:-1] / p.dx, y0 + rho)
                grad = _threat_gradient(p, y0 * p.dx) * p.dx * p.c_thr / self.sigma
                f.lin.value = grad
                if p.J:
                    f.W.value, f.g.value = _clearance_rows(p, signs, self.rows, "restriction",
                                                           ref.clearance_margin_m, focus=y0 * p.dx)
                    f.S.value, f.cmin.value = np.zeros_like(f.S.value), np.full_like(f.cmin.value, -_FREE)
                status, y1, _, _ = self._solve()
                rep.scp_steps += 1
                if y1 is None:
                    break
                u1 = self.fam.D @ y1
                model0 = (p.c_turn * np.abs(np.diff(np.arctan(u0))).sum()
                          + p.c_len * p.dx * np.sqrt(1 + u0 * u0).sum()) / self.sigma
                model1 = (p.c_turn * np.abs(sl[1:] * u1[1:] - sl[:-1] * u1[:-1] + base[1:] - base[:-1]).sum()
                          + p.c_len * p.dx * np.sqrt(1 + u1 * u1).sum()) / self.sigma + grad @ (y1 - y0)
                predicted = model0 - model1
                out = self.true_cost(y1 * p.dx)
                if out is None:
                    return
                f1, v1 = float(out[0][0]), float(out[1][0])
                if v1 > 0.0 and "_scs" not in status:
                    rep.restriction_violations += 1
                actual = (f0 - f1) / self.sigma
                if v1 == 0.0 and actual > 0.0:
                    rep.scp_accepted += 1
                    y0, f0 = y1, f1
                    if predicted > 0 and actual > 0.75 * predicted:
                        rho = min(2.0 * rho, 2.0)
                    elif predicted > 0 and actual < 0.25 * predicted:
                        rho /= 2.0
                else:
                    rho /= 4.0
                if not self.go_on() or rho < 1e-5 or abs(predicted) < 1e-12:
                    break
            if self.stopped:
                return

    def relaxations(self) -> list[NDArray]:
        """The relaxed SOCP per class over the region of paths cheaper than the upper bound; the
        bound is the smallest optimum. Returns the relaxed paths (fallback candidates)."""
        p, rep, ref = self.plan, self.rep, self.ref
        ub = rep.upper_bound
        lo, hi, cap = self.relaxation_region()
        relevant, branched = self._branching(lo, hi)
        best, paths = math.inf, []
        fallback = p.c_len * p.length  # every path is at least as long as ST; the other terms are >= 0
        for combo in product((1.0, -1.0), repeat=len(branched)):
            signs = np.zeros(p.J)
            signs[branched] = combo
            self._set_relaxation(signs, lo, hi, cap)
            status, yh, value, sec = self._solve()
            rep.relaxation_classes += 1
            if status == cp.OPTIMAL:
                bound = value * self.sigma * (1.0 - ref.bound_safety)
                paths.append(yh * p.dx)
            elif status == cp.INFEASIBLE:
                bound = math.inf
                rep.empty_classes += 1
            else:  # failure or an inaccurate answer: a bound that needs no solver
                bound = fallback
            rep.classes.append(ClassResult(self._signature(signs), "relaxation", status, bound, sec))
            best = min(best, bound)
        if math.isinf(best) and math.isfinite(ub):  # impossible in exact arithmetic: be safe
            best = fallback
            rep.solver_failures += 1
        rep.lower_bound_raw = best
        rep.lower_bound = min(best, ub)
        if math.isinf(best):
            rep.status = "infeasible"
            rep.reason = self._diagnose(lo, hi, branched)
        elif math.isinf(ub):
            rep.status = "no_feasible_found"
            rep.reason = rep.reason or "no restricted path was feasible"
        return paths

    def _diagnose(self, lo: NDArray, hi: NDArray, branched: NDArray) -> str:
        """Which constraint empties every class: re-solve the relaxations with constraints dropped."""
        p = self.plan

        def some_class(**drop: bool) -> bool:
            for combo in product((1.0, -1.0), repeat=len(branched)):
                signs = np.zeros(p.J)
                signs[branched] = combo
                self._set_relaxation(signs, lo, hi, math.inf, **drop)
                if self._solve()[0] in _OPTIMAL:
                    return True
            return False

        if not some_class(clearance=False):
            return (f"start heading and turn limit: no path within the airspace leaves within "
                    f"{p.max_turn_deg:g} deg of the current track and turns at most that much (no threat "
                    "involved)")
        if not some_class(turn_limit=False, start_heading=False):
            return ("threat clearance: every homotopy class is blocked inside the airspace (each class's "
                    "relaxation is infeasible even without the turn and heading limits)")
        if not some_class(turn_limit=False):
            return (f"start heading: every path that clears the threats leaves more than "
                    f"{p.max_turn_deg:g} deg off the current track")
        return (f"turn limit: every homotopy class that clears the threats needs a turn above "
                f"{p.max_turn_deg:g} deg (each class's relaxation is infeasible)")

    def fallback_candidates(self, relaxed: list[NDArray]) -> None:
        """Nothing feasible: evaluate the relaxed paths and the straight line, so that the least violating
        candidate is returned."""
        cands = [*relaxed, np.zeros(self.plan.m)]
        self.true_cost(np.array(cands))
