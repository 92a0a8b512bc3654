"""A (1+lambda) evolution strategy as a metaopt optimizer: one file, loaded with METAOPT_PLUGINS."""

from dataclasses import dataclass

import numpy as np

import metaopt
from metaopt.core import check_number


@metaopt.register("one_plus_lambda")
@dataclass(kw_only=True)
class OnePlusLambda(metaopt.Optimizer):
    offspring: int = 20  # lambda: the size of every batch after the first point
    sigma: float = 0.1  # mutation step, a fraction of the box width per dimension
    max_iterations: int = 500

    def __post_init__(self) -> None:
        super().__post_init__()  # checks constraint_rule
        check_number("offspring", self.offspring, 1, integer=True)
        check_number("sigma", self.sigma, 0, low_open=True)
        check_number("max_iterations", self.max_iterations, 1, integer=True)

    def _search(self, ev: metaopt.Evaluator, rng: np.random.Generator) -> None:
        ranking = metaopt.Ranking(self.constraint_rule)
        parent = ev.initial(rng, 1)  # one point uniform in the box (or the run's starting point)
        f, v = ev(parent)  # a batch of one: objective and violation, each of shape (1,)
        ev.end_iteration()  # iteration 0 is the initialisation
        step = self.sigma * (ev.upper - ev.lower)
        for _ in range(self.max_iterations):
            children = ev.clip(parent + step * rng.standard_normal((self.offspring, ev.dim)))
            cf, cv = ev(children)  # may raise BudgetExhausted: the evaluator ends the run there
            i = ranking.best(cf, cv)
            if ranking.better(cf[i], cv[i], f[0], v[0]):
                parent, f, v = children[i:i + 1], cf[i:i + 1], cv[i:i + 1]
            ev.end_iteration()
