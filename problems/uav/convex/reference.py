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
from .settings import ConvexSettings


@dataclass
class ConvexReference(ConvexSettings):
    """Lower bound and strong feasible path for plans of :class:`EqualStepProblem`, with the settings of
    :class:`~.settings.ConvexSettings`."""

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
