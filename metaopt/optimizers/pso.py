"""Global-best particle swarm optimisation with an inertia weight (Shi and Eberhart, 1998).

Initialisation: positions uniform in the box, velocities uniform in [-v_max, v_max], the whole swarm
evaluated once; every particle's personal best is where it starts.

One iteration, top to bottom, for the whole swarm at once (synchronous update):

1. inertia w: constant, or linear from ``inertia`` to ``inertia_end`` over the run;
2. velocity: v = w v + c1 r1 (p - x) + c2 r2 (g - x), with r1, r2 uniform in [0, 1) per particle and
   dimension, p the particle's personal best and g the swarm's global best;
3. clamping: every velocity component to [-v_max, v_max], v_max = velocity_clamp * (upper - lower);
4. move: x = x + v, then the boundary rule brings every coordinate that left the box back into it;
5. evaluate the swarm as one batch;
6. personal bests: p = x wherever x beats p; g = the best personal best.

"Beats" and "best" are the shared constraint ranking (:class:`~metaopt.constraints.Ranking`): with the
default feasibility rules, a feasible personal or global best is never replaced by an infeasible point.
The defaults w = 0.729, c1 = c2 = 1.49445 are Clerc's constriction coefficients written as an inertia
weight (Eberhart and Shi, 2000), the usual standard setting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from metaopt.core import Evaluator, Optimizer, check_choice, check_number
from metaopt.registry import register

INERTIA_SCHEDULES = ("constant", "linear")
BOUNDARY_RULES = ("absorb", "clip", "reflect", "random")


@register("pso")
@dataclass(kw_only=True)
class PSO(Optimizer):
    """Global-best PSO with inertia weight.

    Parameters
    ----------
    swarm_size : number of particles.
    max_iterations : iterations after the initial swarm (the algorithm's own end).
    inertia : w, or its starting value with ``inertia_schedule=linear``.
    inertia_schedule : ``constant`` or ``linear`` (Shi and Eberhart's linearly decreasing inertia, from
        ``inertia`` to ``inertia_end``; the run's length is the nearest of ``max_iterations`` and the
        budget's iteration and evaluation limits; a time limit cannot be foreseen and is not used).
    inertia_end : the final w of the linear schedule (the usual pair is 0.9 -> 0.4).
    cognitive : c1, the pull towards the particle's personal best.
    social : c2, the pull towards the global best.
    velocity_clamp : v_max as a fraction of the box's width in each dimension; ``None`` for no clamping
        (then initial velocities are drawn within one box width).
    boundary : what happens to a coordinate that leaves the box:
        ``absorb`` (set to the bound, that velocity component to 0), ``clip`` (set to the bound, velocity
        kept), ``reflect`` (mirrored back into the box, that velocity component reversed) or ``random``
        (redrawn uniformly in the box, velocity kept).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5).
    """

    swarm_size: int = 40
    max_iterations: int = 500
    inertia: float = 0.729
    inertia_schedule: str = "constant"
    inertia_end: float = 0.4
    cognitive: float = 1.49445
    social: float = 1.49445
    velocity_clamp: float | None = 0.5
    boundary: str = "absorb"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("swarm_size", self.swarm_size, 2, integer=True)
        check_number("max_iterations", self.max_iterations, 1, integer=True)
        for name in ("inertia", "inertia_end", "cognitive", "social"):
            check_number(name, getattr(self, name), 0)
        check_choice("inertia_schedule", self.inertia_schedule, INERTIA_SCHEDULES)
        check_number("velocity_clamp", self.velocity_clamp, 0, low_open=True, optional=True)
        check_choice("boundary", self.boundary, BOUNDARY_RULES)

    def inertia_at(self, k: int, planned: int) -> float:
        """w at iteration k (1-based) of a run planned to last ``planned`` iterations."""
        if self.inertia_schedule == "constant" or planned <= 1:
            return self.inertia
        frac = min(1.0, (k - 1) / (planned - 1))
        return self.inertia + (self.inertia_end - self.inertia) * frac

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        rank = ev.ranking
        n, span = self.swarm_size, ev.upper - ev.lower
        v_max = span * (1.0 if self.velocity_clamp is None else self.velocity_clamp)

        X = ev.initial(rng, n)
        V = rng.uniform(-1.0, 1.0, (n, ev.dim)) * v_max
        f, v = ev(X)
        P, pf, pv = X.copy(), f.copy(), v.copy()  # personal bests
        g = rank.best(pf, pv)
        ev.record()
        planned = _planned_iterations(self.max_iterations, ev, n)

        for k in range(1, self.max_iterations + 1):
            w = self.inertia_at(k, planned)
            r1, r2 = rng.random((2, n, ev.dim))
            V = w * V + self.cognitive * r1 * (P - X) + self.social * r2 * (P[g] - X)
            if self.velocity_clamp is not None:
                np.clip(V, -v_max, v_max, out=V)
            X = X + V
            self._into_box(ev, rng, X, V)
            f, v = ev(X)
            improved = rank.better(f, v, pf, pv)
            P[improved], pf[improved], pv[improved] = X[improved], f[improved], v[improved]
            g = rank.best(pf, pv)
            ev.end_iteration()

    def _into_box(self, ev: Evaluator, rng: np.random.Generator, X: NDArray, V: NDArray) -> None:
        """Apply the boundary rule to the coordinates of ``X`` outside the box (in place, with ``V``)."""
        lo, hi = ev.lower, ev.upper
        out = (X < lo) | (X > hi)
        if not out.any():
            return
        if self.boundary in ("absorb", "clip"):
            np.clip(X, lo, hi, out=X)
            if self.boundary == "absorb":
                V[out] = 0.0
        elif self.boundary == "reflect":
            rows, cols = np.nonzero(out)
            span = (hi - lo)[cols]
            with np.errstate(invalid="ignore", divide="ignore"):
                y = np.mod(X[rows, cols] - lo[cols], 2.0 * span)  # folded as often as needed
            y = np.where(y > span, 2.0 * span - y, y)
            X[rows, cols] = lo[cols] + np.where(span > 0, y, 0.0)
            V[out] = -V[out]
        else:  # random
            rows, cols = np.nonzero(out)
            X[rows, cols] = lo[cols] + rng.random(rows.size) * (hi - lo)[cols]
        ev.clip(X)  # rounding only


def _planned_iterations(own: int, ev: Evaluator, batch: int) -> int:
    """How many iterations the run will have: its own limit, or the budget's if nearer."""
    planned = own
    if ev.budget.max_iterations is not None:
        planned = min(planned, ev.budget.max_iterations)
    if ev.budget.max_evaluations is not None:
        planned = min(planned, math.ceil((ev.budget.max_evaluations - ev.evaluations) / batch))
    return max(planned, 1)
