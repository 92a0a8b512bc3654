"""Exhaustive enumeration of a lattice of the box, then a deterministic pattern search: a reference arm.

This is not a metaheuristic and not meant to compete with one. It answers the question a study of
metaheuristics leaves open: how far is each of them from an exhaustive search of the same model, at
the same objective and the same evaluation count (every point goes through the shared
:class:`~metaopt.core.Evaluator` and is ranked by the shared :class:`~metaopt.constraints.Ranking`)?

Why a lattice. In the UAV's ``controls`` encoding (docs/problem.md section 10) a plan is a few turn-rate
commands, each held for a fixed time and bounded by the aircraft's turn limit. Dubins showed that the
shortest paths of a vehicle at constant speed with a bounded turn rate, between two poses, are made of
arcs flown at the full turn rate and straight segments only. The three values {-max, 0, +max} per command
therefore hold a discretised family of such paths (each command a hard left, straight or hard right), and
a lattice with more points per coordinate holds that family and more (an odd count keeps the zero). The
family is coarse: each arc turns by a whole multiple of one command's full turn (60 degrees for 30 degrees
a second held 2 s), where the best path may need a partial one, and the target moves, so Dubins' result
is a motivation, not a guarantee. The refinement is there for what lies between the lattice points, and
the result is only as good as the lattice and the refinement: a metaheuristic can beat it on a plan. On
a general box problem the lattice is simply a uniform grid.

The steps, top to bottom:

1. the lattice: ``levels`` equally spaced points per coordinate, both bounds included (a coordinate with
   equal bounds takes its one value, so no point is repeated). ``levels=None`` takes the largest count
   whose lattice fits the evaluation budget (budget 20 000 in 9 dimensions: 3 levels, 19 683 points;
   a budget smaller than 2^dim: the one point at the centre of the box); without an evaluation limit it
   takes 3 levels (fewer if 3^dim exceeds :data:`MAX_POINTS`). An explicit ``levels`` whose lattice
   exceeds :data:`MAX_POINTS` is refused; one that exceeds the budget is enumerated until the budget
   ends;
2. enumeration: every lattice point exactly once, in lexicographic order of its indices (the last
   coordinate fastest), ``batch_size`` points per batch (one iteration each), so that memory stays
   bounded whatever the lattice's size; the :data:`RESTARTS` best points are kept;
3. refinement (``refine=pattern``), with what the lattice left of the budget, or ``refine_evaluations``
   evaluations when the budget has no evaluation limit (the algorithm's own end): a compass search from
   the best lattice point. A poll evaluates, as one batch (one iteration), the point moved by +step and by
   -step along each free coordinate (clipped to the box; a move that clipping cancels, or the one back to
   where the last move came from, is left out). If the poll's best beats the centre under the ranking the
   centre moves there and the step is kept, else every step is halved. The first step is half the
   lattice's spacing. When the steps fall below :data:`MIN_STEP` of the box's width, the search starts
   again from the next of the kept lattice points; after the last one the run ends (``completed``).
   ``refine=none`` ends after the lattice.

The seed is not used: the same problem and budget give the same result, whatever the seed. Starting
points (``x0``) are ignored: the lattice is the reference's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from metaopt.core import ConfigError, Evaluator, Optimizer, _as_box, check_choice, check_number
from metaopt.registry import register

REFINE_RULES = ("pattern", "none")
MAX_POINTS = 10_000_000  # the largest lattice an explicit ``levels`` may ask for
DEFAULT_LEVELS = 3  # levels=None without an evaluation limit: the full-turn lattice
RESTARTS = 8  # lattice points kept as starting points of the refinement, best first
MIN_STEP = 1e-6  # the refinement's smallest step, as a fraction of the box's width

Kept = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]  # points, objectives, violations


@register("lattice")
@dataclass(kw_only=True)
class Lattice(Optimizer):
    """Exhaustive lattice enumeration plus a compass-search refinement (see the module docstring).

    Parameters
    ----------
    levels : points per coordinate (an integer >= 2, both bounds included), or ``None``: the largest
        count whose lattice fits the evaluation budget (3 without an evaluation limit).
    batch_size : points per evaluated batch of the enumeration (memory: ``batch_size * dim`` floats).
    refine : ``pattern`` (a compass search around the best lattice point with the evaluations left) or
        ``none`` (end after the lattice).
    refine_evaluations : evaluations of the refinement when the budget has no evaluation limit (then the
        algorithm's own end); with an evaluation limit the refinement spends whatever the lattice left.
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5).
    """

    levels: int | None = None
    batch_size: int = 4096
    refine: str = "pattern"
    refine_evaluations: int = 1000

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("levels", self.levels, 2, integer=True, optional=True)
        check_number("batch_size", self.batch_size, 1, integer=True)
        check_choice("refine", self.refine, REFINE_RULES)
        check_number("refine_evaluations", self.refine_evaluations, 0, integer=True)
        self._last_extra: dict[str, float] = {}

    def check_problem(self, problem: Any) -> None:
        """Also refuse an explicit ``levels`` whose lattice exceeds :data:`MAX_POINTS` on this box."""
        _, lower, upper = _as_box(problem)
        if self.levels is not None:
            free = _free_dims(lower, upper)
            if _points(self.levels, free) > MAX_POINTS:
                most = _largest_levels(MAX_POINTS, free)
                raise ConfigError(
                    f"levels={self.levels!r}: {self.levels}^{free} lattice points exceed the cap of "
                    f"{MAX_POINTS} in {free} free dimensions; allowed: 2 to {most} or null")

    def lattice_levels(self, ev: Evaluator) -> int:
        """The points per free coordinate this run enumerates (1: the centre of the box only)."""
        free = _free_dims(ev.lower, ev.upper)
        if self.levels is not None:
            return self.levels
        if ev.budget.max_evaluations is None:
            return min(DEFAULT_LEVELS, _largest_levels(MAX_POINTS, free))
        return _largest_levels(ev.budget.max_evaluations, free)

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        self.check_problem(ev.problem)  # minimize() on its own checks only the box
        levels = self.lattice_levels(ev)
        free = np.flatnonzero(ev.upper > ev.lower)
        self._last_extra = {"lattice_levels": float(levels),
                            "lattice_points": float(_points(levels, free.size))}
        kept = self._enumerate(ev, levels, free)
        if self.refine == "none" or free.size == 0:
            return
        if ev.budget.max_evaluations is None:
            self._refine(ev, kept, levels, free, ev.evaluations + self.refine_evaluations)
        else:
            self._refine(ev, kept, levels, free, None)

    def _enumerate(self, ev: Evaluator, levels: int, free: NDArray[np.intp]) -> Kept:
        """Evaluate every lattice point once, in batches; returns the best :data:`RESTARTS` points,
        best first: ``(k, dim)`` points and their objectives and violations ``(k,)``."""
        grids = [np.linspace(ev.lower[i], ev.upper[i], levels) if levels > 1
                 else np.array([(ev.lower[i] + ev.upper[i]) / 2.0]) for i in free]
        base = (ev.lower + ev.upper) / 2.0  # the fixed coordinates keep their one value
        total = _points(levels, free.size)
        keep_x = np.empty((0, ev.dim))
        keep_f, keep_v = np.empty(0), np.empty(0)
        for start in range(0, total, self.batch_size):
            index = np.arange(start, min(start + self.batch_size, total))
            X = np.repeat(base[None, :], len(index), axis=0)
            digits = np.unravel_index(index, (levels,) * free.size)
            for k, col in enumerate(free):
                X[:, col] = grids[k][digits[k]]
            f, v = ev(X)
            cand_x = np.vstack([keep_x, X])
            cand_f, cand_v = np.concatenate([keep_f, f]), np.concatenate([keep_v, v])
            top = ev.ranking.order(cand_f, cand_v)[:RESTARTS]
            keep_x, keep_f, keep_v = cand_x[top], cand_f[top], cand_v[top]
            ev.end_iteration()
        return keep_x, keep_f, keep_v

    def _refine(self, ev: Evaluator, starts: Kept, levels: int, free: NDArray[np.intp],
                end: int | None) -> None:
        """Compass search from each of ``starts`` in turn (see the module docstring) until ``end``
        evaluations (``None``: until the budget stops the run) or the last start is exhausted."""
        span = ev.upper - ev.lower
        first_step = span / (2.0 * max(levels - 1, 1))
        rank = ev.ranking
        for centre, f0, v0 in zip(*starts, strict=True):
            c, fc, vc = centre.copy(), float(f0), float(v0)
            step = first_step.copy()
            back: tuple[int, float] | None = None  # (coordinate, sign) of the move that leads back
            while np.any(step[free] >= MIN_STEP * span[free]):
                P, moves = [], []
                for i in free:
                    for sign in (1.0, -1.0):
                        if back == (i, sign):
                            continue
                        y = min(max(c[i] + sign * step[i], ev.lower[i]), ev.upper[i])
                        if y != c[i]:
                            p = c.copy()
                            p[i] = y
                            P.append(p)
                            moves.append((int(i), sign))
                if not P:
                    break
                X = np.array(P)
                if end is not None:
                    room = end - ev.evaluations
                    if room <= 0:
                        return
                    X = X[:room]
                f, v = ev(X)
                ev.end_iteration()
                j = rank.best(f, v)
                if rank.better(float(f[j]), float(v[j]), fc, vc):
                    c, fc, vc = X[j].copy(), float(f[j]), float(v[j])
                    i, sign = moves[j]
                    back = (i, -sign)
                else:
                    step = step / 2.0
                    back = None

    def _extra(self) -> dict[str, float]:
        return dict(self._last_extra)


def _free_dims(lower: NDArray[np.float64], upper: NDArray[np.float64]) -> int:
    """The number of coordinates with a nonzero width."""
    return int(np.count_nonzero(upper > lower))


def _points(levels: int, free: int) -> int:
    """The lattice's size, exact (Python integers do not overflow)."""
    return int(levels) ** int(free)


def _largest_levels(room: int, free: int) -> int:
    """The largest ``L >= 1`` with ``L ** free <= room`` (``room >= 1``); 1 for no free coordinate."""
    if free == 0:
        return 1
    n = max(1, int(math.floor(room ** (1.0 / free))))
    while _points(n + 1, free) <= room:  # the float root may be one too small or too large
        n += 1
    while n > 1 and _points(n, free) > room:
        n -= 1
    return n
