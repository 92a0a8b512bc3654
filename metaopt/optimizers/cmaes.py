"""CMA-ES (Hansen and Ostermeier, 2001) run by pycma (``cma``) through its ask-and-tell interface.

Nothing of the algorithm is written here: ``cma.CMAEvolutionStrategy`` samples, adapts the step size and
the covariance and decides when it has converged. This module connects it to the :class:`Evaluator`.

One generation: ``es.ask()`` gives ``popsize`` points (already inside the box, see below), they are
evaluated as one batch, ``es.tell(points, fitness)`` updates the distribution, then
``ev.end_iteration()``.

**Restarts (IPOP).** When pycma's own termination criteria end a run (``tolx``, ``tolflatfitness``, ...,
or ``maxiter`` = ``max_iterations`` generations), a new run starts from a new initial mean (``x0``: a new
uniform point of the box, or the centre again) with the same ``sigma0`` and ``incpopsize`` times the
population of the run before: the rule of pycma's ``cma.fmin(..., restarts=k, incpopsize=2)`` (IPOP-CMA-ES,
Auger and Hansen 2005), written here because ``cma.fmin`` owns the loop and could not evaluate through the
Evaluator in batches. So the run spends exactly ``max_evaluations`` (the Evaluator truncates the last
generation; that generation is never told), also on a flat or everywhere-NaN objective, where every run
ends after its first flat generations and the population doubles. ``restarts`` caps the number of
restarts (0: one run of pycma, which then ends the search with ``stop_reason='completed'``); ``null``
restarts until the Budget ends the run (a run without any Budget limit is one run of pycma, as with 0).
An iteration is one generation of whichever run is current: ``Budget.max_iterations`` counts generations
over all restarts, while ``max_iterations`` (pycma's ``maxiter``) limits each run. ``result.extra`` holds
``restarts`` (restarts begun: runs - 1), ``popsize`` (of the last run), ``sigma`` and ``pycma_iterations``
of the last run;
:attr:`CMAES.restart_stops` lists the criteria that ended each run. All random numbers, of every run,
come from the run's Generator.

**Fixed coordinates.** A coordinate with ``lower == upper`` is fixed at that value: pycma searches the
other coordinates (its dimension is theirs, and so is its default population), and every point is
completed with the fixed values before the Evaluator sees it. A box with no free coordinate is one point,
evaluated once (``completed``).

**Constraints.** pycma's update uses only the order of the fitness values of a generation (weighted
recombination, CSA and the covariance updates rank the points), so pycma is told, for each point, its
rank within its generation under the run's :class:`~metaopt.constraints.Ranking` (0 for the best; equal
candidates share the rank of the first of them, so ties stay ties). The order pycma sees is therefore
the shared rule's order exactly, for Deb's rules and for ``death`` alike; on an unconstrained problem
without ties it is the order of the objective, and the search is pycma's on raw objective values, bit for
bit, given the same random stream (tested). What ranks change is every pycma feature that reads the
values themselves or compares them across generations:

- termination on objective values: ``tolfun``, ``tolfunhist``, ``tolfunrel`` and ``tolstagnation`` read
  the spread and history of the values; on ranks the best is 0 in every generation, so ``tolfunhist``
  would end every run after 10 + 30 D / popsize generations. All four are switched off (``ftarget``
  stays off, pycma's default). pycma's criteria on the distribution remain: ``tolx``, ``tolupsigma``,
  ``tolfacupx``, ``tolconditioncov``, ``noeffectaxis``, ``noeffectcoord``, ``tolxstagnation``, and
  ``tolflatfitness``: the best rank equal to the 75th-percentile rank means the same ties as on raw
  values, so it fires where pycma's would (two flat generations: on a plateau, or under ``death`` when
  a whole generation is infeasible). So where pycma alone would stop on a flat objective change (about
  1e-11), this one goes on until the step size is below ``tolx`` or the budget is spent;
- ``es.best`` and ``es.result`` hold ranks and are not used (the Evaluator keeps the best point);
- not exposed, because they compare values across generations: elitism (``CMA_elitist``), the
  median-success step-size rule, and ``BoundPenalty`` (its penalty weights scale with the values).
  Two-point step-size adaptation would be fine (it compares two points of one generation) but is not
  exposed either; pycma's default CSA uses no values.

**Box.** pycma's ``BoundTransform`` (its default boundary handler): the search runs in an unbounded space
that a piecewise linear-quadratic map folds onto [lower, upper], so every point pycma returns is inside;
the points are clipped again only against rounding. The initial step size is ``sigma0`` times the box
width in each coordinate (pycma's ``CMA_stds``), and the initial mean is a uniform random point of the
box (``x0=uniform``, pycma's advice) or its centre.

**Seed.** pycma draws its normal variates from ``randn``, which is set to the run's Generator, and
``seed=nan`` stops it from seeding (or reading) numpy's global generator; the initial mean comes from the
same Generator. pycma writes no files and prints nothing (``verbose=-9``), and does not read the
``cma_signals.in`` file it otherwise looks for in the working directory every generation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from metaopt.constraints import Ranking
from metaopt.core import Evaluator, Optimizer, check, is_int, is_real
from metaopt.registry import register

X0_RULES = ("uniform", "center")

# pycma's termination criteria on objective values, meaningless on ranks (see the module docstring).
_OFF_ON_RANKS = {"tolfun": 0.0, "tolfunhist": 0.0, "tolfunrel": 0.0, "tolstagnation": 0}


def generation_ranks(ranking: Ranking, objective: NDArray[np.float64],
                     violation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rank of each candidate of one generation under ``ranking``, shape ``(N,)``: 0 for the best, and
    equal candidates share the rank of the first of them (competition ranking, 0, 1, 1, 3)."""
    k1, k2 = ranking.keys(objective, violation)
    order = np.lexsort((k2, k1))
    s1, s2 = k1[order], k2[order]
    starts = np.r_[True, (s1[1:] != s1[:-1]) | (s2[1:] != s2[:-1])]
    first = np.maximum.accumulate(np.where(starts, np.arange(order.size), 0))
    ranks = np.empty(order.size)
    ranks[order] = first
    return ranks


def free_coordinates(ev: Evaluator) -> NDArray[np.bool_]:
    """``(dim,)`` mask of the coordinates the box leaves free (``upper > lower``); the others are fixed."""
    return ev.upper > ev.lower


@register("cmaes")
@dataclass(kw_only=True)
class CMAES(Optimizer):
    """CMA-ES through pycma's ask-and-tell interface (see the module docstring).

    Parameters
    ----------
    population_size : lambda, points per generation; ``None`` for pycma's default 4 + floor(3 ln D).
    sigma0 : the initial step size as a fraction of the box width in each coordinate (pycma's advice:
        about a quarter of the domain).
    x0 : the initial mean: ``uniform`` (a random point of the box) or ``center``.
    max_iterations : generations of each run (pycma's ``maxiter``); ``None`` for pycma's default
        100 + 150 (D + 3)^2 / sqrt(popsize).
    active : pycma's active covariance update (``CMA_active``, on by default in pycma).
    restarts : at most this many restarts (IPOP, see the module docstring); ``None`` restarts until the
        budget is spent (no restart when the run has no budget limit at all).
    incpopsize : the population's factor at each restart (pycma's ``incpopsize``; 1 keeps it).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5), applied as ranks.
    """

    population_size: int | None = None
    sigma0: float = 0.25
    x0: str = "uniform"
    max_iterations: int | None = None
    active: bool = True
    restarts: int | None = None
    incpopsize: int = 2

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.population_size is None or (is_int(self.population_size) and self.population_size >= 2),
              "population_size", self.population_size, "must be an integer >= 2 or null")
        check(is_real(self.sigma0) and 0 < self.sigma0 <= 1, "sigma0", self.sigma0,
              "must be a number in (0, 1] (a fraction of the box width)")
        check(self.x0 in X0_RULES, "x0", self.x0, f"allowed values are {', '.join(X0_RULES)}")
        check(self.max_iterations is None or (is_int(self.max_iterations) and self.max_iterations >= 1),
              "max_iterations", self.max_iterations, "must be an integer >= 1 or null")
        check(isinstance(self.active, (bool, np.bool_)), "active", self.active, "must be true or false")
        check(self.restarts is None or (is_int(self.restarts) and self.restarts >= 0), "restarts",
              self.restarts, "must be an integer >= 0 or null (restart until the budget is spent)")
        check(is_int(self.incpopsize) and self.incpopsize >= 1, "incpopsize", self.incpopsize,
              "must be an integer >= 1 (the population's factor at each restart; 1 keeps it)")
        import cma  # noqa: F401  (here, not at the top: it takes about a second, and not inside a timed run)

        self._last_stop: dict[str, Any] = {}
        self._stops: list[dict[str, Any]] = []
        self._last_extra: dict[str, float] = {}

    def pycma_options(self, ev: Evaluator, rng: np.random.Generator,
                      popsize: int | None = None) -> dict[str, Any]:
        """The options one run gives ``cma.CMAEvolutionStrategy`` (the random stream is ``rng``), in the
        free coordinates of the box; ``popsize`` overrides ``population_size`` (the restarts' rule)."""

        def randn(*shape: int) -> NDArray[np.float64]:  # pycma calls randn(lam, N) and randn(N)
            return rng.standard_normal(shape)

        free = free_coordinates(ev)
        lower, upper = ev.lower[free], ev.upper[free]
        opts: dict[str, Any] = {
            "bounds": [lower.tolist(), upper.tolist()],
            "BoundaryHandler": "BoundTransform",
            "CMA_stds": (upper - lower).tolist(),
            "CMA_active": bool(self.active),
            "randn": randn,
            "seed": math.nan,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "signals_filename": "",
            **_OFF_ON_RANKS,
        }
        popsize = self.population_size if popsize is None else popsize
        if popsize is not None:
            opts["popsize"] = int(popsize)
        if self.max_iterations is not None:
            opts["maxiter"] = int(self.max_iterations)
        return opts

    def initial_mean(self, ev: Evaluator, rng: np.random.Generator) -> NDArray[np.float64]:
        """A run's initial mean in the free coordinates (``x0``: uniform in the box, or its centre)."""
        free = free_coordinates(ev)
        if self.x0 == "center":
            return ((ev.lower + ev.upper) / 2.0)[free]
        return ev.uniform(rng, 1)[0][free]

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        import cma

        self._last_stop, self._stops, self._last_extra = {}, [], {}
        free = free_coordinates(ev)
        if not free.any():  # the box is one point
            ev(ev.lower[None, :].copy())
            ev.end_iteration()
            return
        b = ev.budget
        limited = b.max_evaluations is not None or b.max_iterations is not None or b.max_seconds is not None
        # restarts=null means "until the budget is spent": with no budget at all, that is one run
        restarts = 0 if self.restarts is None and not limited else self.restarts
        full = ev.lower.copy()  # fixed coordinates keep lower == upper; free ones are overwritten
        popsize: int | None = None
        runs = 0
        es = None
        try:
            while restarts is None or runs <= restarts:
                x0 = self.initial_mean(ev, rng)
                es = cma.CMAEvolutionStrategy(x0, float(self.sigma0), self.pycma_options(ev, rng, popsize))
                runs += 1
                while not es.stop():
                    asked = es.ask()
                    X = np.tile(full, (len(asked), 1))
                    X[:, free] = asked
                    f, v = ev(ev.clip(X))
                    es.tell(asked, generation_ranks(ev.ranking, f, v).tolist())
                    ev.end_iteration()
                self._last_stop = dict(es.stop())
                self._stops.append(self._last_stop)
                popsize = int(es.popsize) * int(self.incpopsize)
        finally:
            if es is not None:
                self._last_extra = {"sigma": float(es.sigma), "pycma_iterations": float(es.countiter),
                                    "restarts": float(runs - 1), "popsize": float(es.popsize)}

    @property
    def last_stop(self) -> dict[str, Any]:
        """pycma's termination criteria that ended the last finished run (empty if the budget ended the
        first run)."""
        return self._last_stop

    @property
    def restart_stops(self) -> list[dict[str, Any]]:
        """pycma's termination criteria of each finished run of the last search, in order."""
        return list(self._stops)

    def _extra(self) -> dict[str, float]:
        return dict(self._last_extra)
