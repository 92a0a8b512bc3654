"""The search over homotopy classes of one :meth:`ConvexReference.solve`: restrictions (cheapest-looking
classes first, pruned by the upper bound), sequential convex steps on the best, relaxations for the
bound, and the diagnosis of an infeasible plan."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace as _replace
from itertools import product

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..planning import EqualStepProblem
from .cuts import (
    _TURN_SHRINK,
    _clearance_rows,
    _minorant_rows,
    _slope_bounds,
    _threat_gradient,
    _turn_tangents,
)
from .family import _FREE, _OPTIMAL, _family
from .plan import _ellipse_box, _Plan, _polygon_distance, _signature, _slope_cap
from .report import ClassResult, ConvexReport, EvaluateFn
from .settings import ConvexSettings


class _Run:
    """The state of one :meth:`ConvexReference.solve`."""

    def __init__(self, ref: ConvexSettings, plan: _Plan, problem: EqualStepProblem, rep: ConvexReport,
                 evaluate: EvaluateFn | None, on_iteration: Callable[[], bool] | None) -> None:
        self.ref, self.plan, self.problem, self.rep = ref, plan, problem, rep
        self._evaluate = evaluate
        self._on_iteration = on_iteration
        self.stopped = False
        self.rows = 2 * ref.check_points  # per pair: check_points evenly, as many around the active point
        self.fam = _family(plan.m, plan.J, self.rows, 3 * ref.minorant_slopes)
        self.sigma = plan.scale
        self.restricted: list[tuple[float, str, NDArray, NDArray]] = []  # cost, signature, y/dx, signs
        self.can_restrict = plan.dx >= plan.min_segment_m
        order = np.argsort(plan.centrality(), kind="stable")
        self.natural = np.where(plan.threats[:, 1] <= 0.0, 1.0, -1.0) if plan.J else np.zeros(0)
        self.by_centrality = order
        self._rows: dict[str, tuple] = {}  # restriction rows per class signature

    # --- evaluation, through the caller's counter ---

    def go_on(self) -> bool:
        if self.stopped:
            return False
        if self._on_iteration is not None and not self._on_iteration():
            self.stopped = True
        return not self.stopped

    def true_cost(self, Y: NDArray) -> tuple[NDArray, NDArray] | None:
        if self.stopped:
            return None
        Y = np.clip(np.atleast_2d(Y), self.problem.lower, self.problem.upper)
        if self._evaluate is None:
            ev = self.problem.evaluate(Y)
            out = (np.asarray(ev.objective), np.asarray(ev.violation))
        else:
            res = self._evaluate(Y)
            if res is None:
                self.stopped = True
                return None
            out = (np.asarray(res[0], dtype=float), np.asarray(res[1], dtype=float))
        self.rep.evaluations += len(Y)
        for y, f, v in zip(Y, *out, strict=True):
            better = (v < self.rep.x_violation) or (v == self.rep.x_violation and f < self._x_objective)
            if self.rep.x is None or better:
                self.rep.x, self.rep.x_violation, self._x_objective = y.copy(), float(v), float(f)
            if v == 0.0 and f < self.rep.upper_bound:
                self.rep.upper_bound = float(f)
        return out

    _x_objective = math.inf

    # --- geometry of classes ---

    def relaxation_region(self) -> tuple[NDArray, NDArray, float]:
        """Station box and slope cap that every path cheaper than the upper bound obeys."""
        p, ub = self.plan, self.rep.upper_bound
        lo, hi = self._region()
        if not (math.isfinite(ub) and p.c_len > 0):
            return lo, hi, math.inf
        return lo, hi, _slope_cap(p, ub / p.c_len * (1.0 + 1e-9) + 1e-6)

    def _region(self) -> tuple[NDArray, NDArray]:
        """Station box of the paths cheaper than the upper bound (the whole box without one)."""
        p = self.plan
        ub = self.rep.upper_bound
        if not (math.isfinite(ub) and p.c_len > 0):
            return p.lo, p.hi
        return _ellipse_box(p, ub / p.c_len * (1.0 + 1e-9) + 1e-6)

    def _branching(self, lo: NDArray, hi: NDArray) -> tuple[NDArray, NDArray]:
        """Threats whose disk meets the region (mask) and the ones among them we branch on (indices)."""
        p = self.plan
        relevant = _polygon_distance(p.xs, lo, hi, p.threats[:, :2]) <= p.threats[:, 2]
        order = [j for j in self.by_centrality if relevant[j]]
        return relevant, np.array(order[: self.ref.max_branch_threats], dtype=int)

    # --- parameters ---

    def _set_common(self, lo: NDArray, hi: NDArray, ulo: NDArray, uhi: NDArray) -> None:
        f, p, sig = self.fam, self.plan, self.sigma
        f.lo.value, f.hi.value = lo[1:-1] / p.dx, hi[1:-1] / p.dx
        f.ulo.value, f.uhi.value = ulo, uhi
        f.c_turn.value, f.c_len.value, f.c_thr.value = p.c_turn / sig, p.c_len * p.dx / sig, p.c_thr / sig
        f.lin.value = np.zeros(p.m)

    def _set_restriction(self, signs: NDArray, ubar: NDArray | None = None) -> None:
        """The restriction of a class. Turn limit: ``|u_{i+1} - u_i| <= limit`` when ``ubar`` is None,
        else the tangents at the slopes ``ubar`` of the limit's boundary curves (see :func:`_turn_tangents`).
        """
        p, f, ref = self.plan, self.fam, self.ref
        ulo, uhi = _slope_bounds(p, p.lo, p.hi, "restriction")
        self._set_common(p.lo, p.hi, ulo, uhi)
        one, limit = np.ones(p.m), math.radians(p.max_turn_deg) * _TURN_SHRINK
        f.tp.value, f.tq.value, f.te.value = one, one, np.zeros(p.m)
        if ubar is None:
            f.ka.value, f.kb.value, f.kc.value, f.kd.value = one, one * limit, one, -one * limit
        else:
            f.ka.value, f.kb.value, f.kc.value, f.kd.value = _turn_tangents(ubar[:-1], limit)
        if p.J:
            key = _signature(signs)
            if key not in self._rows:
                self._rows[key] = (
                    *_clearance_rows(p, signs, self.rows, "restriction", ref.clearance_margin_m),
                    *_minorant_rows(p, signs, p.lo, p.hi, ref.minorant_slopes, ref.minorant_grid),
                )
            f.W.value, f.g.value, f.S.value, f.cmin.value = self._rows[key]

    def _set_relaxation(self, signs: NDArray, lo: NDArray, hi: NDArray, cap: float,
                        turn_limit: bool = True, clearance: bool = True,
                        start_heading: bool = True) -> None:
        """The relaxation of a class over the station box ``[lo, hi]`` with slopes within ``cap``;
        ``turn_limit``, ``clearance`` and ``start_heading`` False drop those constraints (to diagnose
        infeasibility)."""
        p, f, ref = self.plan, self.fam, self.ref
        if not clearance:
            signs = np.zeros_like(signs)
        q = p if start_heading else _replace(p, heading_deg=None)
        ulo, uhi = _slope_bounds(q, lo, hi, "relaxation", cap, propagate=turn_limit)
        self._set_common(lo, hi, ulo, uhi)
        big = np.maximum(np.abs(ulo), np.abs(uhi))
        pair = np.maximum(big[1:], big[:-1])
        kappa = 1.0 / (1.0 + pair * pair)  # |atan a - atan b| >= kappa |a - b| for |a|, |b| <= pair
        f.tp.value, f.tq.value, f.te.value = kappa, kappa, np.zeros(p.m)
        limit = math.radians(p.max_turn_deg) / kappa if turn_limit else 2.0 * pair + 1.0
        one = np.ones(p.m)
        f.ka.value, f.kb.value, f.kc.value, f.kd.value = one, limit, one, -limit
        if p.J:
            f.W.value, f.g.value = _clearance_rows(p, signs, self.rows, "relaxation", 0.0)
            f.S.value, f.cmin.value = _minorant_rows(p, signs, lo, hi, ref.minorant_slopes,
                                                     ref.minorant_grid)

    def _solve(self) -> tuple[str, NDArray | None, float, float]:
        status, y, value, sec = self.fam.solve()
        self.rep.solve_seconds.append(sec)
        if status not in _OPTIMAL and status not in (cp.INFEASIBLE,):
            self.rep.solver_failures += 1
        return status, y, value, sec

    # --- the three phases ---

    def restrictions(self) -> None:
        """Restricted SOCP per class, cheapest-looking classes first; a class that cannot beat the upper
        bound (its side of a threat lies outside the region of cheaper paths) is skipped."""
        p, rep = self.plan, self.rep
        relevant, branched = self._branching(p.lo, p.hi)
        base = np.where(relevant, self.natural, 0.0) if p.J else np.zeros(0)
        classes = []
        for combo in product((1.0, -1.0), repeat=len(branched)):
            signs = base.copy()
            signs[branched] = combo
            need = sum(max(0.0, t[1] + t[2]) if sv > 0 else max(0.0, t[2] - t[1])
                       for t, sv in zip(p.threats, signs, strict=True) if sv != 0)
            classes.append((need, signs))
        classes.sort(key=lambda c: c[0])
        if not self.can_restrict:
            rep.reason = (f"segment length: dx = {p.dx:.1f} m < min_segment_m = {p.min_segment_m:g} m; "
                          "the restriction does not model it")
            return
        for _, signs in classes:
            if not self._worth(signs):
                rep.pruned_classes += 1
                continue
            self._restrict_class(signs)
            if self.stopped:
                return

    def _restrict_class(self, signs: NDArray) -> None:
        """The restriction of one class with the slope-difference turn limit; if that is infeasible, again
        with the turn limit's tangents at the slopes of the class's relaxation over the box."""
        p, rep = self.plan, self.rep
        sig = _signature(signs)
        rep.restriction_classes += 1
        t0 = time.perf_counter()
        self._set_restriction(signs)
        status, yh, _, _ = self._solve()
        if yh is None:
            self._set_relaxation(signs, p.lo, p.hi, math.inf)
            rstatus, yr, _, _ = self._solve()
            if yr is None:
                rep.classes.append(ClassResult(sig, "restriction", f"{status} (relaxation {rstatus})",
                                               math.inf, time.perf_counter() - t0))
                return
            ubar = self.fam.D @ yr
            for _ in range(2):  # the tangents at the relaxed slopes, then at the restricted ones
                self._set_restriction(signs, ubar)
                st2, y2, _, _ = self._solve()
                if y2 is None:
                    status = status if yh is not None else st2
                    break
                status, yh, ubar = st2, y2, self.fam.D @ y2
            status = f"{status} (tangent turn limit)"
        value = math.inf
        if yh is not None:
            out = self.true_cost(yh * p.dx)
            if out is not None:
                value = float(out[0][0])
                if out[1][0] == 0.0:
                    rep.restriction_feasible += 1
                    self.restricted.append((value, sig, yh, signs))
                elif "_scs" in status:  # SCS's tolerance can miss the margins: not a bound
                    status += ", infeasible under evaluation"
                else:
                    rep.restriction_violations += 1
        rep.classes.append(ClassResult(sig, "restriction", status, value, time.perf_counter() - t0))

    def _worth(self, signs: NDArray) -> bool:
        """False when some fixed side lies outside the region of paths cheaper than the upper bound."""
        lo, hi = self._region()
        relevant, _ = self._branching(lo, hi)
        for j in np.flatnonzero(signs):
            if not relevant[j] and signs[j] != self.plan.side_in_region(j, lo, hi):
                return False
        return True

    def sequential(self) -> None:
        """Sequential convex steps inside the restriction of the best classes: the turn limit by its
        tangents at the current slopes (so the current path stays feasible and the step can turn more),
        the turn cost and the threat term linearised, the length exact, a trust region."""
        p, f, rep, ref = self.plan, self.fam, self.rep, self.ref
        if ref.scp_iterations == 0 or ref.scp_classes == 0:
            return
        for cost, _, yh, signs in sorted(self.restricted, key=lambda c: c[0])[: ref.scp_classes]:
            y0, f0, rho = yh.copy(), cost, 0.25
            for _ in range(ref.scp_iterations):
                u0 = self.fam.D @ y0
                self._set_restriction(signs, u0)
                sl = 1.0 / (1.0 + u0 * u0)
                base = np.arctan(u0) - sl * u0
                f.tp.value, f.tq.value, f.te.value = sl[1:], sl[:-1], base[1:] - base[:-1]
                f.lo.value = np.maximum(p.lo[1:-1] / p.dx, y0 - rho)
                f.hi.value = np.minimum(p.hi[1:-1] / p.dx, y0 + rho)
                grad = _threat_gradient(p, y0 * p.dx) * p.dx * p.c_thr / self.sigma
                f.lin.value = grad
                if p.J:
                    f.W.value, f.g.value = _clearance_rows(p, signs, self.rows, "restriction",
                                                           ref.clearance_margin_m, focus=y0 * p.dx)
                    f.S.value, f.cmin.value = np.zeros_like(f.S.value), np.full_like(f.cmin.value, -_FREE)
                status, y1, _, _ = self._solve()
                rep.scp_steps += 1
                if y1 is None:
                    break
                u1 = self.fam.D @ y1
                model0 = (p.c_turn * np.abs(np.diff(np.arctan(u0))).sum()
                          + p.c_len * p.dx * np.sqrt(1 + u0 * u0).sum()) / self.sigma
                model1 = (p.c_turn * np.abs(sl[1:] * u1[1:] - sl[:-1] * u1[:-1] + base[1:] - base[:-1]).sum()
                          + p.c_len * p.dx * np.sqrt(1 + u1 * u1).sum()) / self.sigma + grad @ (y1 - y0)
                predicted = model0 - model1
                out = self.true_cost(y1 * p.dx)
                if out is None:
                    return
                f1, v1 = float(out[0][0]), float(out[1][0])
                if v1 > 0.0 and "_scs" not in status:
                    rep.restriction_violations += 1
                actual = (f0 - f1) / self.sigma
                if v1 == 0.0 and actual > 0.0:
                    rep.scp_accepted += 1
                    y0, f0 = y1, f1
                    if predicted > 0 and actual > 0.75 * predicted:
                        rho = min(2.0 * rho, 2.0)
                    elif predicted > 0 and actual < 0.25 * predicted:
                        rho /= 2.0
                else:
                    rho /= 4.0
                if not self.go_on() or rho < 1e-5 or abs(predicted) < 1e-12:
                    break
            if self.stopped:
                return

    def relaxations(self) -> list[NDArray]:
        """The relaxed SOCP per class over the region of paths cheaper than the upper bound; the
        bound is the smallest optimum. Returns the relaxed paths (fallback candidates)."""
        p, rep, ref = self.plan, self.rep, self.ref
        ub = rep.upper_bound
        lo, hi, cap = self.relaxation_region()
        relevant, branched = self._branching(lo, hi)
        best, paths = math.inf, []
        fallback = p.c_len * p.length  # every path is at least as long as ST; the other terms are >= 0
        for combo in product((1.0, -1.0), repeat=len(branched)):
            signs = np.zeros(p.J)
            signs[branched] = combo
            self._set_relaxation(signs, lo, hi, cap)
            status, yh, value, sec = self._solve()
            rep.relaxation_classes += 1
            if status == cp.OPTIMAL:
                bound = value * self.sigma * (1.0 - ref.bound_safety)
                paths.append(yh * p.dx)
            elif status == cp.INFEASIBLE:
                bound = math.inf
                rep.empty_classes += 1
            else:  # failure or an inaccurate answer: a bound that needs no solver
                bound = fallback
            rep.classes.append(ClassResult(_signature(signs), "relaxation", status, bound, sec))
            best = min(best, bound)
        if math.isinf(best) and math.isfinite(ub):  # impossible in exact arithmetic: be safe
            best = fallback
            rep.solver_failures += 1
        rep.lower_bound_raw = best
        rep.lower_bound = min(best, ub)
        if math.isinf(best):
            rep.status = "infeasible"
            rep.reason = self._diagnose(lo, hi, branched)
        elif math.isinf(ub):
            rep.status = "no_feasible_found"
            rep.reason = rep.reason or "no restricted path was feasible"
        return paths

    def _diagnose(self, lo: NDArray, hi: NDArray, branched: NDArray) -> str:
        """Which constraint empties every class: re-solve the relaxations with constraints dropped."""
        p = self.plan

        def some_class(**drop: bool) -> bool:
            for combo in product((1.0, -1.0), repeat=len(branched)):
                signs = np.zeros(p.J)
                signs[branched] = combo
                self._set_relaxation(signs, lo, hi, math.inf, **drop)
                if self._solve()[0] in _OPTIMAL:
                    return True
            return False

        if not some_class(clearance=False):
            return (f"start heading and turn limit: no path within the airspace leaves within "
                    f"{p.max_turn_deg:g} deg of the current track and turns at most that much (no threat "
                    "involved)")
        if not some_class(turn_limit=False, start_heading=False):
            return ("threat clearance: every homotopy class is blocked inside the airspace (each class's "
                    "relaxation is infeasible even without the turn and heading limits)")
        if not some_class(turn_limit=False):
            return (f"start heading: every path that clears the threats leaves more than "
                    f"{p.max_turn_deg:g} deg off the current track")
        return (f"turn limit: every homotopy class that clears the threats needs a turn above "
                f"{p.max_turn_deg:g} deg (each class's relaxation is infeasible)")

    def fallback_candidates(self, relaxed: list[NDArray]) -> None:
        """Nothing feasible: evaluate the relaxed paths and the straight line, so that the least violating
        candidate is returned."""
        cands = [*relaxed, np.zeros(self.plan.m)]
        self.true_cost(np.array(cands))
