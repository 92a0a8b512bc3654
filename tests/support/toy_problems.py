"""The shared toy problems of the optimizer tests and the one recording proxy.

Problems follow the structural protocol (``dim``, ``lower``, ``upper``, ``evaluate``), no subclassing.
Tests that need the class (a parametrize list, a subclass, a class attribute such as ``Trap.r``) import
it from here; tests that take a ready instance get it from the fixtures of tests/conftest.py.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np


class Sphere:
    """Shifted sphere on a box (plain array output): optimum 0 at ``centre`` (default inside the box)."""

    def __init__(self, dim=3, lower=-5.0, upper=5.0, centre=None):
        self.dim = dim
        self.lower = np.broadcast_to(np.asarray(lower, float), (dim,)).copy()
        self.upper = np.broadcast_to(np.asarray(upper, float), (dim,)).copy()
        self.centre = (np.linspace(1.3, -2.1, dim) if centre is None
                       else np.broadcast_to(np.asarray(centre, float), (dim,)).copy())

    def evaluate(self, X):
        return ((np.asarray(X) - self.centre) ** 2).sum(axis=1)


class ConstrainedSphere:
    """Minimise |x - (2, 2, ...)|^2 subject to sum(x) <= 1 on an asymmetric box: the unconstrained
    optimum is infeasible, so the ranking rule matters. Returns ``objective`` and ``violation``."""

    def __init__(self, dim: int = 2) -> None:
        self.dim = dim
        self.lower = np.array([-3.0, -1.0, -2.0, -4.0][:dim])
        self.upper = np.array([4.0, 2.0, 3.0, 1.0][:dim])

    def evaluate(self, X):
        X = np.asarray(X)
        return SimpleNamespace(objective=((X - 2.0) ** 2).sum(axis=1),
                               violation=np.maximum(0.0, X.sum(axis=1) - 1.0))


class Downhill:
    """f = sum(w x), minimised at the lower corner of an asymmetric box: pushes everyone out."""

    dim = 4
    lower = np.array([-3.0, 0.5, -10.0, 2.0])
    upper = np.array([1.0, 0.75, 10.0, 2.5])

    def evaluate(self, X):
        return X @ np.array([1.0, 50.0, 0.1, 3.0])


class Trap:
    """Feasible only inside a small ball around c; the objective rewards going *away* from c, so every
    infeasible point has a lower objective than every feasible one. Only the ranking can keep a search
    inside the ball; the constrained optimum lies on its surface, f* = -r."""

    dim = 3
    lower = np.full(3, -5.0)
    upper = np.full(3, 5.0)
    c = np.array([1.0, -2.0, 0.5])
    r = 1.0

    def evaluate(self, X):
        d = np.linalg.norm(X - self.c, axis=1)
        return SimpleNamespace(objective=-d, violation=np.maximum(0.0, d - self.r))


def split(out, n):
    """``(objective, violation)`` copies of a problem's output (a plain array, or no or a null violation:
    violation 0)."""
    if hasattr(out, "objective"):
        v = getattr(out, "violation", None)
        return np.array(out.objective, dtype=float), (np.zeros(n) if v is None else np.array(v, dtype=float))
    return np.array(out, dtype=float), np.zeros(n)


class RecordingProxy:
    """Wraps a problem: keeps a copy of every batch with its values, fails on a point outside the box
    (unless ``strict_box=False``: then counts them), and keeps the best row ever evaluated under
    ``rule``, computed independently of metaopt.Ranking. ``delay_s`` slows every call (clock budgets)."""

    def __init__(self, inner, rule: str = "feasibility", delay_s: float = 0.0, strict_box: bool = True):
        self.inner = inner
        self._evaluate = inner.evaluate
        self.dim = inner.dim
        self.lower = np.asarray(inner.lower, float)
        self.upper = np.asarray(inner.upper, float)
        self.rule = rule
        self.delay_s = delay_s
        self.strict_box = strict_box
        self.batches: list[np.ndarray] = []
        self.values: list[tuple[np.ndarray, np.ndarray]] = []
        self.out_of_box = 0
        self.best = None  # (x, f, v)

    def instrument(self):
        """Record the wrapped problem's own evaluations, for optimizers that accept only problems of
        their own kind (the convex reference): returns the problem, its ``evaluate`` now this proxy's."""
        self.inner.evaluate = self.evaluate
        return self.inner

    def for_optimizer(self, name: str):
        """``(problem to pass, self)``: this proxy, or for an optimizer that accepts only its own kind of
        problem (its ``check_problem`` refuses the proxy), the wrapped problem instrumented."""
        import metaopt
        from metaopt.core import ConfigError

        try:
            metaopt.make(name).check_problem(self)
            return self, self
        except ConfigError:
            return self.instrument(), self

    @property
    def rows(self) -> int:
        return sum(len(b) for b in self.batches)

    @property
    def sizes(self) -> list[int]:
        return [len(b) for b in self.batches]

    def _better(self, f, v, bf, bv) -> bool:
        if self.rule == "death":
            return (f if v == 0 else math.inf) < (bf if bv == 0 else math.inf)
        if (v == 0) != (bv == 0):
            return v == 0
        if v == 0:
            return f < bf
        return v < bv or (v == bv and f < bf)

    def evaluate(self, X):
        X = np.array(X, dtype=float, copy=True)
        assert X.ndim == 2 and X.shape[1] == self.dim
        if self.delay_s:
            time.sleep(self.delay_s)
        outside = bool(np.any(X < self.lower) or np.any(X > self.upper))
        assert not (outside and self.strict_box), "a point left the box"
        self.out_of_box += outside
        out = self._evaluate(X)
        f, v = split(out, len(X))
        self.batches.append(X)
        self.values.append((f.copy(), v.copy()))  # the optimizer may change the arrays it gets
        for i in range(len(X)):
            if self.best is None or self._better(f[i], v[i], self.best[1], self.best[2]):
                self.best = (X[i].copy(), float(f[i]), float(v[i]))
        return out
