"""A user's problem for problem=my_function: a dataclass of its parameters, loaded with METAOPT_PLUGINS."""

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

import metaopt


@metaopt.register_problem("my_function")
@dataclass
class MyFunction:
    """Sphere shifted to (shift, ..., shift) on [-5, 5]^dim, subject to sum(x) <= budget_sum."""

    dim: int = 10
    shift: float = 1.0
    budget_sum: float = 5.0

    def __post_init__(self) -> None:
        if isinstance(self.dim, bool) or not isinstance(self.dim, int) or self.dim < 1:
            raise ValueError(f"dim={self.dim!r}: must be an integer >= 1")
        if not (np.isfinite(self.shift) and np.isfinite(self.budget_sum)):
            raise ValueError(f"shift={self.shift!r}, budget_sum={self.budget_sum!r}: must be finite")
        self.lower = np.full(self.dim, -5.0)
        self.upper = np.full(self.dim, 5.0)

    def evaluate(self, X: np.ndarray):
        """``X`` of shape ``(N, dim)``; objective and violation (0 where feasible), each ``(N,)``."""
        objective = ((X - self.shift) ** 2).sum(axis=1)
        violation = np.maximum(0.0, X.sum(axis=1) - self.budget_sum)
        return SimpleNamespace(objective=objective, violation=violation)  # any object with the two
