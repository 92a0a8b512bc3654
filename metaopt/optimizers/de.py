"""Differential evolution (Storn and Price, 1997): DE/rand/1/bin, DE/best/1/bin, DE/current-to-best/1/bin.

Initialisation: ``population_size`` points uniform in the box, evaluated as one batch.

One generation, top to bottom (``vectorized=True``, the default: every trial is built from the population
of the previous generation and the whole trial population is evaluated as one batch):

1. scale factor F: ``mutation``, or with dithering drawn uniformly from [mutation, mutation_max] once per
   generation (``dither=generation``, as scipy does) or once per trial (``dither=individual``);
2. mutation, for each target i with r1, r2, r3 distinct random members other than i:
   ``rand1bin``: m = x_r1 + F (x_r2 - x_r3);  ``best1bin``: m = x_best + F (x_r1 - x_r2);
   ``currenttobest1bin``: m = x_i + F (x_best - x_i) + F (x_r1 - x_r2);
3. binomial crossover: the trial takes m_j where u_j < CR, and always at one random index j_rand (so
   every trial differs from its target in at least one gene), x_i,j elsewhere;
4. bounds: a trial coordinate outside the box is redrawn uniformly in it (``random``, scipy's rule), set
   to the bound (``clip``), or set halfway between the target's coordinate and the bound it crossed
   (``midpoint``);
5. evaluate the trials as one batch;
6. selection: the trial replaces its target unless the target beats it (so a trial as good as its
   target replaces it, which lets the population drift on plateaus).

With ``vectorized=False`` steps 2-6 run trial by trial, each trial built from the current population
and selected at once (scipy's ``updating='immediate'``); a trial is then a batch of one.
"Beats" and "best" are the shared constraint ranking (:class:`~metaopt.constraints.Ranking`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from metaopt.core import Evaluator, Optimizer, check_bool, check_choice, check_number
from metaopt.registry import register

STRATEGIES = ("rand1bin", "best1bin", "currenttobest1bin")
DITHERS = ("none", "generation", "individual")
BOUNDARY_RULES = ("random", "clip", "midpoint")


@register("de")
@dataclass(kw_only=True)
class DE(Optimizer):
    """Differential evolution with binomial crossover.

    Parameters
    ----------
    population_size : NP, the number of members (at least 4).
    max_iterations : generations after the initial population (the algorithm's own end).
    strategy : ``rand1bin``, ``best1bin`` or ``currenttobest1bin``.
    mutation : the scale factor F, or the lower end of its range with dithering.
    dither : ``none``, ``generation`` (F ~ U(mutation, mutation_max) once per generation) or
        ``individual`` (once per trial vector).
    mutation_max : the upper end of F's range when dithering.
    recombination : CR, the probability that a gene comes from the mutant.
    boundary : ``random``, ``clip`` or ``midpoint`` (step 4 above).
    vectorized : evaluate the whole trial population as one batch per generation (deferred updating);
        ``false`` evaluates and selects trial by trial (immediate updating).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5).
    """

    population_size: int = 50
    max_iterations: int = 1000
    strategy: str = "rand1bin"
    mutation: float = 0.5
    dither: str = "none"
    mutation_max: float = 1.0
    recombination: float = 0.9
    boundary: str = "random"
    vectorized: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("population_size", self.population_size, 4, integer=True)
        check_number("max_iterations", self.max_iterations, 1, integer=True)
        check_choice("strategy", self.strategy, STRATEGIES)
        check_number("mutation", self.mutation, 0, 2, low_open=True)
        check_choice("dither", self.dither, DITHERS)
        check_number("mutation_max", self.mutation_max, self.mutation, 2, interval="[mutation, 2]")
        check_number("recombination", self.recombination, 0, 1)
        check_choice("boundary", self.boundary, BOUNDARY_RULES)
        check_bool("vectorized", self.vectorized)

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        rank = ev.ranking
        n = self.population_size
        X = ev.initial(rng, n)
        f, v = ev(X)
        ev.record()

        for _ in range(self.max_iterations):
            F = self._scale_factors(rng, n)
            if self.vectorized:
                targets = np.arange(n)
                trials = self._trials(ev, rng, X, targets, rank.best(f, v), F)
                ft, vt = ev(trials)
                keep = ~rank.better(f, v, ft, vt)
                X[keep], f[keep], v[keep] = trials[keep], ft[keep], vt[keep]
            else:
                best = rank.best(f, v)
                for i in range(n):
                    trial = self._trials(ev, rng, X, np.array([i]), best, F[i:i + 1])
                    ft, vt = ev(trial)
                    if not rank.better(f[i], v[i], ft[0], vt[0]):
                        X[i], f[i], v[i] = trial[0], ft[0], vt[0]
                        if rank.better(f[i], v[i], f[best], v[best]):
                            best = i
            ev.end_iteration()

    def _scale_factors(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        """F for each of the n trials of this generation (step 1)."""
        if self.dither == "none":
            return np.full(n, self.mutation)
        if self.dither == "generation":
            return np.full(n, rng.uniform(self.mutation, self.mutation_max))
        return rng.uniform(self.mutation, self.mutation_max, n)

    def _trials(
        self, ev: Evaluator, rng: np.random.Generator, X: NDArray[np.float64], targets: NDArray[np.intp],
        best: int, F: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Trial vectors for ``targets`` (steps 2-4)."""
        n, dim = X.shape
        # r1, r2, r3: three distinct members other than the target, uniformly at random
        keys = rng.random((targets.size, n))
        keys[np.arange(targets.size), targets] = np.inf
        r = np.argsort(keys, axis=1)[:, :3]
        Fc = F[:, None]
        base = X[targets]
        if self.strategy == "rand1bin":
            mutant = X[r[:, 0]] + Fc * (X[r[:, 1]] - X[r[:, 2]])
        elif self.strategy == "best1bin":
            mutant = X[best] + Fc * (X[r[:, 0]] - X[r[:, 1]])
        else:  # currenttobest1bin
            mutant = base + Fc * (X[best] - base) + Fc * (X[r[:, 0]] - X[r[:, 1]])

        cross = rng.random((targets.size, dim)) < self.recombination
        cross[np.arange(targets.size), rng.integers(0, dim, targets.size)] = True  # j_rand
        trial = np.where(cross, mutant, base)
        return self._into_box(ev, rng, trial, base)

    def _into_box(
        self, ev: Evaluator, rng: np.random.Generator, trial: NDArray[np.float64], base: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Step 4: the coordinates of ``trial`` outside the box, by the boundary rule (``base``: targets)."""
        lo, hi = ev.lower, ev.upper
        below, above = trial < lo, trial > hi
        if below.any() or above.any():
            if self.boundary == "random":
                rows, cols = np.nonzero(below | above)
                trial[rows, cols] = lo[cols] + rng.random(rows.size) * (hi - lo)[cols]
            elif self.boundary == "midpoint":
                trial = np.where(below, (lo + base) / 2.0, trial)
                trial = np.where(above, (hi + base) / 2.0, trial)
            else:  # clip
                np.clip(trial, lo, hi, out=trial)
        return ev.clip(trial)
