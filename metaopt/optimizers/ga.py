"""Real-coded genetic algorithm with Deb's operators.

Initialisation: ``population_size`` points uniform in the box, evaluated as one batch.

One generation, top to bottom:

1. selection: ``population_size`` parents (one more when it is odd), each the winner of a tournament
   among ``tournament_size`` members (drawn from shuffled copies of the population, so every member enters
   the same number of tournaments); the winner is the best under the shared constraint ranking, which with
   the default feasibility rules is Deb's (2000) constrained tournament;
2. crossover: consecutive parents are paired; with probability ``crossover_prob`` a pair is crossed by
   simulated binary crossover (Deb and Agrawal, 1995) in its bounded form (Deb's NSGA-II code), gene by
   gene with probability ``crossover_gene_prob``, the two children's genes swapped with probability 1/2;
3. mutation: polynomial mutation in its bounded form (Deb and Goyal, 1996), gene by gene with
   probability ``mutation_gene_prob`` (1/D by default); an offspring still identical to a parent (no
   crossover and no mutation happened) gets one random gene mutated, so no evaluation is spent on a copy;
4. evaluate the offspring as one batch;
5. survival with elitism: ``plus`` keeps the best ``population_size`` of parents and offspring together
   ((mu + lambda), as NSGA-II and pymoo's GA do); ``generational`` keeps the offspring except that the
   ``elites`` best parents replace the worst offspring.

"Best", "beats" and "worst" are the shared constraint ranking (:class:`~metaopt.constraints.Ranking`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from metaopt.constraints import Ranking
from metaopt.core import Evaluator, Optimizer, check_choice, check_number
from metaopt.registry import register

SURVIVALS = ("plus", "generational")


@register("ga")
@dataclass(kw_only=True)
class GA(Optimizer):
    """Real-coded GA: tournament selection, SBX, polynomial mutation, elitist survival.

    Parameters
    ----------
    population_size : mu, the number of members; also the number of offspring per generation.
    max_iterations : generations after the initial population (the algorithm's own end).
    tournament_size : members per tournament (2: binary tournament).
    crossover_prob : probability that a pair of parents is crossed at all.
    crossover_eta : eta_c, SBX's distribution index (larger: children closer to their parents).
    crossover_gene_prob : probability that SBX acts on a gene of a crossed pair.
    mutation_eta : eta_m, the polynomial mutation's distribution index.
    mutation_gene_prob : probability that a gene is mutated; ``None`` means 1/D.
    survival : ``plus`` ((mu + lambda) truncation) or ``generational`` (with ``elites``).
    elites : best parents kept by ``generational`` survival (ignored by ``plus``, elitist by nature).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5).
    """

    population_size: int = 100
    max_iterations: int = 500
    tournament_size: int = 2
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    crossover_gene_prob: float = 0.5
    mutation_eta: float = 20.0
    mutation_gene_prob: float | None = None
    survival: str = "plus"
    elites: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("population_size", self.population_size, 2, integer=True)
        check_number("max_iterations", self.max_iterations, 1, integer=True)
        check_number("tournament_size", self.tournament_size, 1, self.population_size, integer=True,
                     interval="[1, population_size]")
        for name in ("crossover_prob", "crossover_gene_prob"):
            check_number(name, getattr(self, name), 0, 1)
        check_number("mutation_gene_prob", self.mutation_gene_prob, 0, 1, optional=True)
        for name in ("crossover_eta", "mutation_eta"):
            check_number(name, getattr(self, name), 0)
        check_choice("survival", self.survival, SURVIVALS)
        check_number("elites", self.elites, 0, self.population_size, integer=True,
                     interval="[0, population_size]")

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        rank = ev.ranking
        n = self.population_size
        X = ev.initial(rng, n)
        f, v = ev(X)
        ev.record()
        pm = 1.0 / ev.dim if self.mutation_gene_prob is None else self.mutation_gene_prob

        for _ in range(self.max_iterations):
            parents = self._tournaments(rank, rng, f, v)
            children = self._sbx(ev, rng, X[parents])
            children = self._mutate(ev, rng, children, pm, X[parents])
            fc, vc = ev(children)
            X, f, v = self._survive(rank, X, f, v, children, fc, vc)
            ev.end_iteration()

    def _tournaments(
        self, rank: Ranking, rng: np.random.Generator, f: NDArray, v: NDArray
    ) -> NDArray[np.intp]:
        """Indices of the n parents, in mating order: parents 2k and 2k+1 are a pair (step 1)."""
        n, k = self.population_size, self.tournament_size
        needed = _even(n)
        copies = -(-needed * k // n)
        draws = np.concatenate([rng.permutation(n) for _ in range(copies)])[: needed * k]
        draws = draws.reshape(needed, k)
        winners = draws[:, 0].copy()
        for j in range(1, k):  # the order within a tournament is random, so ties go to a random member
            challenger = draws[:, j]
            beats = rank.better(f[challenger], v[challenger], f[winners], v[winners])
            winners[beats] = challenger[beats]
        return winners

    def _sbx(self, ev: Evaluator, rng: np.random.Generator, parents: NDArray) -> NDArray[np.float64]:
        """Bounded simulated binary crossover of pairs (rows 2k, 2k+1) (step 2)."""
        p1, p2 = parents[0::2], parents[1::2]
        pairs, dim = p1.shape
        lo, hi = np.broadcast_to(ev.lower, p1.shape), np.broadcast_to(ev.upper, p1.shape)
        crossed = (rng.random((pairs, 1)) < self.crossover_prob) & (rng.random((pairs, dim))
                                                                      < self.crossover_gene_prob)
        crossed &= (np.abs(p1 - p2) > 1e-14) & (hi > lo)
        y1, y2 = np.minimum(p1, p2)[crossed], np.maximum(p1, p2)[crossed]
        lo, hi = lo[crossed], hi[crossed]
        u = rng.random(y1.size)
        eta = self.crossover_eta
        delta = y2 - y1

        def betaq(beta: NDArray) -> NDArray:
            alpha = 2.0 - beta ** -(eta + 1.0)
            return np.where(u <= 1.0 / alpha, (u * alpha) ** (1.0 / (eta + 1.0)),
                            (1.0 / np.maximum(2.0 - u * alpha, 1e-300)) ** (1.0 / (eta + 1.0)))

        c1 = 0.5 * (y1 + y2 - betaq(1.0 + 2.0 * (y1 - lo) / delta) * delta)
        c2 = 0.5 * (y1 + y2 + betaq(1.0 + 2.0 * (hi - y2) / delta) * delta)
        c1, c2 = np.clip(c1, lo, hi), np.clip(c2, lo, hi)
        swap = rng.random(y1.size) < 0.5
        child1, child2 = p1.copy(), p2.copy()
        child1[crossed], child2[crossed] = np.where(swap, c2, c1), np.where(swap, c1, c2)
        children = np.empty_like(parents)
        children[0::2], children[1::2] = child1, child2
        return children[: self.population_size]

    def _mutate(
        self, ev: Evaluator, rng: np.random.Generator, X: NDArray, pm: float, parents: NDArray
    ) -> NDArray[np.float64]:
        """Bounded polynomial mutation, gene by gene with probability pm (step 3).

        ``parents`` are the mating pairs the offspring ``X`` came from (row i from rows i and i ^ 1).
        """
        m, dim = X.shape
        lo, hi = np.broadcast_to(ev.lower, X.shape), np.broadcast_to(ev.upper, X.shape)
        mutate = rng.random((m, dim)) < pm
        own, mate = parents[np.arange(m)], parents[np.arange(m) ^ 1]
        copy = ~mutate.any(axis=1) & ((X == own).all(axis=1) | (X == mate).all(axis=1))
        mutate[np.flatnonzero(copy), rng.integers(0, dim, int(copy.sum()))] = True
        mutate &= hi > lo
        x, lo, hi = X[mutate], lo[mutate], hi[mutate]
        span = hi - lo
        d1, d2 = (x - lo) / span, (hi - x) / span
        u = rng.random(x.size)
        power = 1.0 / (self.mutation_eta + 1.0)
        low = u <= 0.5
        val = np.where(low, 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1) ** (self.mutation_eta + 1.0),
                       2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2) ** (self.mutation_eta + 1.0))
        deltaq = np.where(low, val ** power - 1.0, 1.0 - val ** power)
        out = X.copy()
        out[mutate] = np.clip(x + deltaq * span, lo, hi)
        return out

    def _survive(
        self, rank: Ranking, X: NDArray, f: NDArray, v: NDArray, Xc: NDArray, fc: NDArray, vc: NDArray
    ) -> tuple[NDArray, NDArray, NDArray]:
        """The next population (step 5)."""
        n = self.population_size
        if self.survival == "plus":
            allX, allf, allv = np.vstack([X, Xc]), np.concatenate([f, fc]), np.concatenate([v, vc])
            keep = rank.order(allf, allv)[:n]  # stable: on ties, parents before offspring
            return allX[keep], allf[keep], allv[keep]
        e = self.elites
        elite = rank.order(f, v)[:e]
        worst = rank.order(fc, vc)[::-1][:e]
        Xn, fn, vn = Xc.copy(), fc.copy(), vc.copy()
        Xn[worst], fn[worst], vn[worst] = X[elite], f[elite], v[elite]
        return Xn, fn, vn


def _even(n: int) -> int:
    return n + (n % 2)
