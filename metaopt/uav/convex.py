"""``convex``: the convex reference behind the common ``minimize`` (see docs/convex.md).

It solves each homotopy class's restricted SOCP (every solution truly feasible), improves the best with a
few sequential convex steps, and solves each class's relaxed SOCP for a certified lower bound; the work is
in :mod:`metaopt.problems.uav.convex`. Every true-cost evaluation goes through the evaluator, so it is counted
and budgeted like any optimizer's; the result's ``x`` is the best truly feasible path (or the least
violating candidate when there is none). ``extra`` carries ``lower_bound`` and ``upper_bound``, the
solve times, the classes solved and ``status`` (0 ok, 1 no feasible path found, 2 certified infeasible).
It only solves plans of the UAV problem (:class:`metaopt.problems.uav.EqualStepProblem`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from metaopt.core import BudgetExhausted, ConfigError, Evaluator, Optimizer, ProblemError, check_number
from metaopt.problems.uav.convex.settings import ConvexSettings
from metaopt.registry import register


@register("convex")
@dataclass(kw_only=True)
class Convex(Optimizer):
    """Convex reference: restriction + sequential convex steps (upper bound), relaxation (lower bound).

    Parameters
    ----------
    check_points : half the clearance rows per (segment, threat) pair: 2 x check_points points spread
        evenly, or in the sequential steps half of them crowded around the active point.
    minorant_slopes : affine minorants of the threat term per point of a segment.
    minorant_grid : cells of the grid each minorant is certified on.
    scp_iterations : sequential convex steps on the best restricted classes (0: none).
    scp_classes : how many of the best restricted classes get those steps.
    max_branch_threats : branch on at most this many threats (2^this classes).
    clearance_margin_m : the restricted path clears every disk by at least this much, metres.
    bound_safety : relative margin taken off the relaxation's optimum (solver tolerance).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5), to rank candidates.
    """

    check_points: int = ConvexSettings.check_points
    minorant_slopes: int = ConvexSettings.minorant_slopes
    minorant_grid: int = ConvexSettings.minorant_grid
    scp_iterations: int = ConvexSettings.scp_iterations
    scp_classes: int = ConvexSettings.scp_classes
    max_branch_threats: int = ConvexSettings.max_branch_threats
    clearance_margin_m: float = ConvexSettings.clearance_margin_m
    bound_safety: float = ConvexSettings.bound_safety

    def __post_init__(self) -> None:
        super().__post_init__()
        # The reference checks the ranges; a string or NaN would reach its comparisons as a TypeError.
        for name in ("check_points", "minorant_slopes", "minorant_grid", "scp_iterations", "scp_classes",
                     "max_branch_threats"):
            check_number(name, getattr(self, name), integer=True)
        check_number("clearance_margin_m", self.clearance_margin_m, 0, low_open=True)
        check_number("bound_safety", self.bound_safety, 0, 1, high_open=True)
        try:
            self._reference = self._build()
        except ValueError as e:
            raise ConfigError(str(e)) from None
        self._report: Any = None

    def _build(self) -> Any:
        from metaopt.problems.uav.convex import ConvexReference  # cvxpy loads only when convex is used

        # Every parameter but the shared constraint rule is a setting of the reference, by the same name.
        settings = self.params()
        settings.pop("constraint_rule")
        return ConvexReference(**settings)

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        stop: list[str] = []

        def evaluate(Y: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
            if stop:
                return None
            try:
                return ev(Y)
            except BudgetExhausted as e:
                stop.append(e.reason)
                return None

        def on_iteration() -> bool:
            if stop:
                return False
            try:
                ev.end_iteration()
            except BudgetExhausted as e:
                stop.append(e.reason)
            return not stop

        try:
            self._report = self._reference.solve(ev.problem, evaluate, on_iteration)
        except ProblemError:
            raise  # already names the problem and the value
        except ValueError as e:
            raise ConfigError(str(e)) from None
        if stop:
            raise BudgetExhausted(stop[0])

    @staticmethod
    def check_model(problem: Any) -> None:
        """Refuse, in one line, a plan whose planning model the bounds do not hold for."""
        from metaopt.problems.uav.planning import EqualStepProblem, PlanProblem

        # The relaxation's minorants and the restriction's clearance rows hold for disks at rest on a
        # path of equal steps; under any other planning model the bound would not be certified.
        encoding = getattr(problem, "encoding", None)
        if encoding == "controls":
            raise ConfigError("convex supports encoding=equal_step and threat_model=static only, not "
                              "encoding=controls (problem=paper plans in controls under risk: use "
                              "problem=paper_literal)")
        if isinstance(problem, PlanProblem) and problem.encoding != "equal_step":
            raise ConfigError(f"convex supports encoding=equal_step only, not encoding={problem.encoding}")
        if isinstance(problem, PlanProblem) and problem.threat_model != "static":
            raise ConfigError(f"convex supports threat_model=static only (its bounds hold for threats at "
                              f"rest), not threat_model={problem.threat_model}")
        if not isinstance(problem, EqualStepProblem):
            raise ConfigError(f"convex solves plans of the UAV problem only (EqualStepProblem), "
                              f"not {type(problem).__name__}")

    def check_problem(self, problem: Any) -> None:
        self.check_model(problem)
        super().check_problem(problem)

    def _extra(self) -> dict[str, float]:
        return self._report.as_extra() if self._report is not None else {}

    @property
    def last_report(self) -> Any:
        """The :class:`metaopt.problems.uav.convex.ConvexReport` of the last ``minimize`` (status, reason)."""
        return self._report
