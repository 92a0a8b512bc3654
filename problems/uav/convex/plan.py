"""The plan in the frame and units the convex programs use: its homotopy classes (which side of each
threat a path passes) and the regions every path cheaper than a given cost stays in.

In the plan frame the start S is the origin, the target T lies on the x' axis at ``length``, and the
stations x'_k are fixed; a path is its offsets y'_k (metres). Nothing here solves a program.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..planning import EqualStepProblem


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

    def centrality(self) -> NDArray:
        """Distance from each disk to the straight line ST (smaller, more negative: more central)."""
        if not self.J:
            return np.zeros(0)
        line = np.zeros_like(self.xs)
        d = _polygon_distance(self.xs, line, line, self.threats[:, :2])
        return d - self.threats[:, 2]

    def class_of(self, y: NDArray, branched: NDArray) -> NDArray:
        """Signs of the class of path ``y`` (metres) for the threats ``branched``."""
        signs = np.zeros(self.J)
        Y = np.concatenate([[0.0], y, [0.0]])
        for j in branched:
            cx, cy, _ = self.threats[j]
            signs[j] = 1.0 if np.interp(np.clip(cx, 0.0, self.length), self.xs, Y) > cy else -1.0
        return signs

    def side_in_region(self, j: int, lo: NDArray, hi: NDArray) -> float:
        """The side of threat j on which a region that misses its disk lies (+1 above, -1 below)."""
        cx, cy, _ = self.threats[j]
        xc = float(np.clip(cx, self.xs[0], self.xs[-1]))
        mid = (np.interp(xc, self.xs, lo) + np.interp(xc, self.xs, hi)) / 2.0
        return 1.0 if mid > cy else -1.0


def _signature(signs: NDArray) -> str:
    """A class's name: per threat '+' above, '-' below, '.' side not fixed."""
    return "".join({1.0: "+", -1.0: "-"}.get(float(v), ".") for v in signs)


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

