"""The one constraint-handling rule that every optimizer ranks with (docs/problem.md section 5).

- ``feasibility`` (default, Deb's rules): feasible beats infeasible; two feasible compare by objective;
  two infeasible compare by violation (ties by objective, which Deb's rules leave open).
- ``death``: the paper's literal rule, an infeasible point is worth +inf, so infeasible points are all
  equal and never improve on each other.

Under both rules a candidate whose objective is not finite (NaN, +inf or -inf: a problem that overflowed
or divided by zero) ranks after every candidate with a finite objective, whatever the violations: it
can never win a search against a point with a real value, nor stall one (NaN compares false with
everything, -inf would beat everything). Among such candidates the violation decides (``feasibility``)
or they are all equal (``death``).

Violations are >= 0 and not NaN: the :class:`~metaopt.core.Evaluator` refuses negative ones at the
boundary and hands a failed evaluation (a NaN objective or violation, or a +inf violation) to the
optimizer as objective NaN and violation +inf, which ranks after every candidate with finite values under
both rules (one policy for NaN, see :class:`~metaopt.core.Problem`); the ranking does not check them again.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

RULES = ("feasibility", "death")
# The ufuncs themselves, for the ranking here and the evaluator's clip: the array methods' and np.clip's
# Python wrappers cost more than the operation on a batch this small, and several run per batch.
_all, _min = np.logical_and.reduce, np.minimum.reduce
_clip = np._core.umath.clip if hasattr(np, "_core") else np.clip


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
        finite = np.isfinite(f)
        if _all(finite, axis=None):
            if self.rule == "death":
                return np.where(v > 0.0, np.inf, f), np.zeros_like(f)
            return v, f
        # A non-finite objective: primary key +inf, after every finite candidate (whose violation is
        # finite); the secondary key then orders such candidates by violation (death: after the
        # infeasible finite ones, which are +inf with secondary key 0).
        if self.rule == "death":
            return np.where(finite & (v == 0.0), f, np.inf), np.where(finite, 0.0, 1.0)
        return np.where(finite, v, np.inf), np.where(finite, f, v)

    def better(
        self, obj_a: ArrayLike, viol_a: ArrayLike, obj_b: ArrayLike, viol_b: ArrayLike
    ) -> NDArray[np.bool_]:
        """Elementwise: is a strictly better than b? (A plain bool when all four are floats.)"""
        if (isinstance(obj_a, float) and isinstance(viol_a, float) and isinstance(obj_b, float)
                and isinstance(viol_b, float)):
            # One pair of scalars (the evaluator's best-so-far, immediate updates): numpy's 0-d arrays
            # would cost several times more than the comparison itself.
            return self._scalar_key(obj_a, viol_a) < self._scalar_key(obj_b, viol_b)
        a1, a2 = self.keys(obj_a, viol_a)
        b1, b2 = self.keys(obj_b, viol_b)
        return (a1 < b1) | ((a1 == b1) & (a2 < b2))

    def _scalar_key(self, f: float, v: float) -> tuple[float, float]:
        """:meth:`keys` of one candidate, as a tuple compared lexicographically."""
        if math.isfinite(f):
            if self.rule == "death":
                return (math.inf if v > 0.0 else f), 0.0
            return v, f
        return (math.inf, 1.0) if self.rule == "death" else (math.inf, v)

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
        tied = np.flatnonzero(k1 == _min(k1, axis=None))
        return int(tied[np.argmin(k2[tied])])
