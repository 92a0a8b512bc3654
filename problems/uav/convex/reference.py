"""The public entry points of the convex reference: its settings and ``solve``, the mission's callable,
and the relaxation's self-check at a given path (the tests' tool)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..planning import EqualStepProblem
from .plan import _Plan
from .report import ConvexReport, EvaluateFn
from .search import _Run


@dataclass
class ConvexReference:
    """Lower bound and strong feasible path for plans of :class:`EqualStepProblem`.

    Parameters
    ----------
    check_points : half the clearance rows per (segment, threat) pair: 2 x check_points points spread
        evenly, or in the sequential steps half of them crowded around the active point.
    minorant_slopes : affine minorants of the threat term per point of a segment (3 points per pair).
    minorant_grid : cells of the grid the minorants are certified on.
    scp_iterations : sequential convex steps on the best restricted classes (0: none).
    scp_classes : how many of the best restricted classes get those steps.
    max_branch_threats : at most 2^this classes; further threats keep the side of their centre from ST
        (restriction) or lose their clearance rows (relaxation), so the bound stays valid.
    clearance_margin_m : the restricted path clears every disk by at least this much.
    bound_safety : the bound is the relaxation's optimum times (1 - bound_safety), covering the solver's
        tolerances (Clarabel's default gap tolerance is 1e-8).
    """

    check_points: int = 9
    minorant_slopes: int = 6
    minorant_grid: int = 64
    scp_iterations: int = 5
    scp_classes: int = 1
    max_branch_threats: int = 6
    clearance_margin_m: float = 0.01
    bound_safety: float = 1e-6

    def __post_init__(self) -> None:
        whole = lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool)  # noqa: E731
        checks = (
            (whole(self.check_points) and 3 <= self.check_points <= 60, "check_points",
             "must be an integer in [3, 60]"),
            (whole(self.minorant_slopes) and self.minorant_slopes >= 1, "minorant_slopes",
             "must be an integer >= 1"),
            (whole(self.minorant_grid) and self.minorant_grid >= 1, "minorant_grid",
             "must be an integer >= 1"),
            (whole(self.scp_iterations) and self.scp_iterations >= 0, "scp_iterations",
             "must be an integer >= 0"),
            (whole(self.scp_classes) and self.scp_classes >= 0, "scp_classes", "must be an integer >= 0"),
            (whole(self.max_branch_threats) and 0 <= self.max_branch_threats <= 16, "max_branch_threats",
             "must be an integer in [0, 16]"),
            (self.clearance_margin_m > 0, "clearance_margin_m", "must be > 0"),
            (0 <= self.bound_safety < 1, "bound_safety", "must be in [0, 1)"),
        )
        for ok, name, allowed in checks:
            if not ok:
                raise ValueError(f"{name}={getattr(self, name)!r}: {allowed}")

    # --- public ---

    def solve(
        self,
        problem: EqualStepProblem,
        evaluate: EvaluateFn | None = None,
        on_iteration: Callable[[], bool] | None = None,
    ) -> ConvexReport:
        """Bounds and reference path of ``problem``.

        ``evaluate(Y)`` returns ``(objective, violation)`` of candidates (it defaults to
        ``problem.evaluate``) or None to refuse (budget spent); ``on_iteration()`` is called after the
        restriction round and after each sequential step, and returning False stops the steps. With
        evaluations refused, the bound is computed without the upper bound's help (still valid).
        """
        if not isinstance(problem, EqualStepProblem):
            raise ValueError(f"the convex reference solves EqualStepProblem plans, not "
                             f"{type(problem).__name__}")
        t_start = time.perf_counter()
        plan = _Plan.of(problem)
        rep = ConvexReport()
        run = _Run(self, plan, problem, rep, evaluate, on_iteration)
        reason = plan.trivially_infeasible()
        if reason:
            rep.status, rep.reason = "infeasible", reason
            run.fallback_candidates([])
        else:
            t0 = time.perf_counter()
            run.restrictions()
            rep.restriction_s = time.perf_counter() - t0
            if run.go_on():
                t0 = time.perf_counter()
                run.sequential()
                rep.scp_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            relaxed = run.relaxations()
            rep.relaxation_s = time.perf_counter() - t0
            if rep.x is None or rep.x_violation > 0:
                run.fallback_candidates(relaxed)
        rep.total_s = time.perf_counter() - t_start
        return rep

    def bounds(self, problem: EqualStepProblem) -> dict[str, float]:
        """``{"lower_bound", "upper_bound", "reference_s"}`` of a plan: the mission's ``reference``."""
        rep = self.solve(problem)
        return {"lower_bound": rep.lower_bound, "upper_bound": rep.upper_bound,
                "reference_s": rep.total_s}


def lower_bound_reference(**settings: Any) -> Callable[[EqualStepProblem], dict[str, float]]:
    """The callable for ``UavOnlinePathProblem.run(reference=...)``: bounds of every replan."""
    return ConvexReference(**settings).bounds


def relaxation_at(
    problem: EqualStepProblem, y: ArrayLike, upper_bound: float = math.inf,
    reference: ConvexReference | None = None,
) -> tuple[float, float]:
    """Self-check of the relaxation at a path ``y`` (metres): the relaxation of ``y``'s class, built as
    :meth:`ConvexReference.solve` builds it given ``upper_bound``, evaluated at ``y`` with its epigraph
    variables as small as its rows allow. Returns ``(value, violation)``: for a truly feasible ``y`` whose
    objective is at most ``upper_bound``, ``violation <= 0`` (up to rounding; in slope units) and
    ``value <= objective(y)``, which is what makes the bound valid. Used by the tests.
    """
    ref = reference or ConvexReference()
    plan = _Plan.of(problem)
    run = _Run(ref, plan, problem, ConvexReport(), None, None)
    run.rep.upper_bound = float(upper_bound)
    lo, hi, cap = run.relaxation_region()
    _, branched = run._branching(lo, hi)
    run._set_relaxation(plan.class_of(np.asarray(y, dtype=float), branched), lo, hi, cap)
    f = run.fam
    yh = np.asarray(y, dtype=float) / plan.dx
    u = f.D @ yh
    parts = [f.lo.value - yh, yh - f.hi.value, f.ulo.value - u, u - f.uhi.value,
             u[1:] - f.ka.value * u[:-1] - f.kb.value, f.kd.value - (u[1:] - f.kc.value * u[:-1])]
    tau_turn = np.abs(f.tp.value * u[1:] - f.tq.value * u[:-1] + f.te.value)
    value = f.c_turn.value * tau_turn.sum() + f.c_len.value * np.sqrt(1.0 + u * u).sum()
    if plan.J:
        parts.append(f.g.value - f.W.value @ yh)
        rows = (f.cmin.value + f.S.value @ yh).reshape((plan.m + 1) * plan.J, -1)
        value += f.c_thr.value * np.maximum(rows.max(axis=1), 0.0).sum()
    return float(value * run.sigma), float(max(np.max(q) for q in parts))
