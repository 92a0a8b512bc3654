"""The one constraint-handling rule that every optimizer ranks with (SPEC section 5).

- ``feasibility`` (default, Deb's rules): feasible beats infeasible; two feasible compare by objective;
  two infeasible compare by violation (ties by objective, which Deb's rules leave open).
- ``death``: the paper's literal rule, an infeasible point is worth +inf, so infeasible points are all
  equal and never improve on each other.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

RULES = ("feasibility", "death")


class Ranking:
    """Compare candidates given their objective and violation arrays (any broadcastable shapes)."""

    def __init__(self, rule: str = "feasibility") -> None:
        if rule not in RULES:
            raise ValueError(f"constraint_rule={rule!r}: allowed values are {', '.join(RULES)}")
        self.rule = rule

    def keys(self, objective: ArrayLike, violation: ArrayLike) -> tuple[NDArray, NDArray]:
        """Primary and secondary sort keys; smaller is better, compared lexicographically."""
        f = np.asarray(objective, dtype=float)
        v = np.asarray(violation, dtype=float)
        if self.rule == "death":
            return np.where(v > 0.0, np.inf, f), np.zeros_like(f)
        return v, f

    def better(
        self, obj_a: ArrayLike, viol_a: ArrayLike, obj_b: ArrayLike, viol_b: ArrayLike
    ) -> NDArray[np.bool_]:
        """Elementwise: is a strictly better than b?"""
        a1, a2 = self.keys(obj_a, viol_a)
        b1, b2 = self.keys(obj_b, viol_b)
        return (a1 < b1) | ((a1 == b1) & (a2 < b2))

    def order(self, objective: ArrayLike, violation: ArrayLike) -> NDArray[np.intp]:
        """Indices from best to worst (stable, so equal candidates keep their order)."""
        k1, k2 = self.keys(objective, violation)
        return np.lexsort((k2, k1))

    def best_per_row(self, objective: ArrayLike, violation: ArrayLike) -> NDArray[np.intp]:
        """Column index of the best candidate in each row of ``(A, h)`` arrays (first among equals)."""
        k1, k2 = self.keys(objective, violation)
        on_top = k1 == k1.min(axis=1, keepdims=True)
        return np.argmin(np.where(on_top, k2, np.inf), axis=1)

    def best(self, objective: ArrayLike, violation: ArrayLike) -> int:
        """Index of the best candidate (the first among equals)."""
        k1, k2 = self.keys(objective, violation)
        tied = np.flatnonzero(k1 == k1.min())
        return int(tied[np.argmin(k2[tied])])
