"""What one solve of the convex reference returns: the per-class results and the plan's report."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

# (objective, violation) of candidates (N, m), or None when no evaluation is allowed any more.
EvaluateFn = Callable[[NDArray[np.float64]], "tuple[NDArray[np.float64], NDArray[np.float64]] | None"]

STATUS_CODES = {"ok": 0.0, "no_feasible_found": 1.0, "infeasible": 2.0}


@dataclass
class ClassResult:
    """What one homotopy class gave. ``signature``: per threat '+' above, '-' below, '.' not fixed."""

    signature: str
    role: str  # restriction | relaxation
    status: str
    value: float  # true objective of the restricted path, or the relaxation's bound
    seconds: float


@dataclass
class ConvexReport:
    """The outcome of :meth:`ConvexReference.solve` for one plan.

    ``lower_bound`` <= the objective of every truly feasible path (``inf`` when there is none);
    ``upper_bound`` is the objective of ``x`` when ``x`` is feasible (``inf`` otherwise). ``x`` (metres,
    shape (m,)) is the best truly feasible path found, else the least violating candidate, or None.
    ``status``: ``ok`` | ``no_feasible_found`` (the bound is finite but no restricted path was feasible) |
    ``infeasible`` (certified: no path satisfies the constraints; ``reason`` names the constraint).
    """

    lower_bound: float = math.inf
    upper_bound: float = math.inf
    lower_bound_raw: float = math.inf  # before clipping to the upper bound (tests check it directly)
    x: NDArray[np.float64] | None = None
    x_violation: float = math.inf
    status: str = "ok"
    reason: str = ""
    classes: list[ClassResult] = field(default_factory=list)
    restriction_classes: int = 0
    restriction_feasible: int = 0
    restriction_violations: int = 0  # restricted paths that the evaluation found infeasible (a bug if > 0)
    pruned_classes: int = 0
    relaxation_classes: int = 0
    empty_classes: int = 0
    solver_failures: int = 0
    scp_steps: int = 0
    scp_accepted: int = 0
    evaluations: int = 0
    solve_seconds: list[float] = field(default_factory=list)
    restriction_s: float = 0.0
    scp_s: float = 0.0
    relaxation_s: float = 0.0
    total_s: float = 0.0

    @property
    def gap(self) -> float:
        """Relative gap (upper - lower) / |lower| of the reference itself."""
        if not (math.isfinite(self.upper_bound) and math.isfinite(self.lower_bound)):
            return math.inf
        return (self.upper_bound - self.lower_bound) / max(abs(self.lower_bound), 1e-300)

    def as_extra(self) -> dict[str, float]:
        """Numbers for ``OptimizeResult.extra`` / ``PlanRecord.extra`` (floats only)."""
        med = float(np.median(self.solve_seconds)) if self.solve_seconds else 0.0
        return {
            "lower_bound": float(self.lower_bound),
            "upper_bound": float(self.upper_bound),
            "status": STATUS_CODES[self.status],
            "classes_restriction": float(self.restriction_classes),
            "classes_feasible": float(self.restriction_feasible),
            "classes_pruned": float(self.pruned_classes),
            "classes_relaxation": float(self.relaxation_classes),
            "classes_empty": float(self.empty_classes),
            "solver_failures": float(self.solver_failures),
            "restriction_violations": float(self.restriction_violations),
            "scp_steps": float(self.scp_steps),
            "solves": float(len(self.solve_seconds)),
            "solve_s_median": med,
            "restriction_s": self.restriction_s,
            "scp_s": self.scp_s,
            "relaxation_s": self.relaxation_s,
            "reference_s": self.total_s,
        }
