"""The compiled parametric SOCP that every homotopy class and role shares (DPP, compiled once per shape).

cvxpy is imported here: importing this package loads it (the optimizer ``convex`` imports the package
lazily, so that a run without the convex reference never loads cvxpy).
"""

from __future__ import annotations

import math
import time
import warnings

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

_OPTIMAL = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
_FREE = 1e30  # right-hand side of an unused row: Clarabel's presolve drops rows beyond 1e20


class _Family:
    """The SOCP shared by every class and role for one ``(m, J)``; variables are y'/dx.

    minimise  c_turn sum(tau_turn) + c_len sum_i sqrt(1 + u_i^2) + c_thr sum(tau_thr) + lin @ y
    s.t.      lo <= y <= hi,  ulo <= u <= uhi,  u = D y (the slopes),
              tau_turn >= |tp * u[1:] - tq * u[:-1] + te|,
              kd <= u[1:] - kc * u[:-1],  u[1:] - ka * u[:-1] <= kb   (the turn limit),
              W @ y >= g                          (clearance rows, one block per segment and threat),
              E @ tau_thr >= cmin + S @ y,  tau_thr >= 0   (affine minorants of the threat term).
    """

    def __init__(self, m: int, J: int, rows_per_pair: int, minorants_per_pair: int) -> None:
        s = m + 1
        self.m, self.J = m, J
        D = np.zeros((s, m))
        D[np.arange(m), np.arange(m)] = 1.0
        D[np.arange(1, s), np.arange(m)] = -1.0
        self.D = D
        y = cp.Variable(m)
        u = D @ y
        P = cp.Parameter
        self.lo, self.hi, self.lin = P(m), P(m), P(m)
        self.ulo, self.uhi = P(s), P(s)
        self.tp, self.tq, self.te = P(m, nonneg=True), P(m, nonneg=True), P(m)
        self.ka, self.kb, self.kc, self.kd = P(m), P(m), P(m), P(m)
        self.c_turn, self.c_len, self.c_thr = P(nonneg=True), P(nonneg=True), P(nonneg=True)
        tau_turn = cp.Variable(m)
        turn = cp.multiply(self.tp, u[1:]) - cp.multiply(self.tq, u[:-1]) + self.te
        cons = [y >= self.lo, y <= self.hi, u >= self.ulo, u <= self.uhi,
                tau_turn >= turn, tau_turn >= -turn,
                u[1:] - cp.multiply(self.ka, u[:-1]) <= self.kb,
                u[1:] - cp.multiply(self.kc, u[:-1]) >= self.kd]
        lengths = cp.norm(cp.vstack([np.ones(s), u]), 2, axis=0)
        objective = self.c_turn * cp.sum(tau_turn) + self.c_len * cp.sum(lengths) + self.lin @ y
        self.W = self.g = self.S = self.cmin = None
        if J > 0:
            pairs = s * J
            self.W, self.g = P((pairs * rows_per_pair, m)), P(pairs * rows_per_pair)
            self.S, self.cmin = P((pairs * minorants_per_pair, m)), P(pairs * minorants_per_pair)
            E = np.kron(np.eye(pairs), np.ones((minorants_per_pair, 1)))
            tau_thr = cp.Variable(pairs)
            cons += [self.W @ y >= self.g, E @ tau_thr >= self.cmin + self.S @ y, tau_thr >= 0]
            objective = objective + self.c_thr * cp.sum(tau_thr)
        self.y = y
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        if not self.problem.is_dcp(dpp=True):  # pragma: no cover - a programming error
            raise AssertionError("the convex reference's program is not DPP")

    def solve(self) -> tuple[str, NDArray[np.float64] | None, float, float]:
        """Solve with Clarabel, or SCS if Clarabel fails (status then ends in ``_scs``); returns the
        status, y/dx (None without a solution), the optimal value and the seconds spent."""
        t0 = time.perf_counter()
        status, y, value = "solver_error", None, math.nan
        try:
            self.problem.solve(solver=cp.CLARABEL)
            status = str(self.problem.status)
        except cp.error.SolverError:
            pass
        if status == cp.SOLVER_ERROR:
            status = self._solve_scs()
        if status.removesuffix("_scs") in _OPTIMAL:
            y, value = np.array(self.y.value, dtype=float), float(self.problem.value)
        return status, y, value, time.perf_counter() - t0

    def _solve_scs(self) -> str:
        """The fallback: SCS, with the unused rows' huge right-hand sides made moderate (SCS has no
        presolve to drop them)."""
        saved = [(q, q.value) for q in (self.g, self.cmin) if q is not None]
        for q, v in saved:
            q.value = np.maximum(v, -1e3)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "solution may be inaccurate": the status says it
                self.problem.solve(solver=cp.SCS, eps_abs=1e-9, eps_rel=1e-9, max_iters=20_000)
            return f"{self.problem.status}_scs"
        except cp.error.SolverError:
            return "solver_error"
        finally:
            for q, v in saved:
                q.value = v


_FAMILIES: dict[tuple[int, int, int, int], _Family] = {}


def _family(m: int, J: int, rows_per_pair: int, minorants_per_pair: int) -> _Family:
    key = (m, J, rows_per_pair, minorants_per_pair)
    if key not in _FAMILIES:
        _FAMILIES[key] = _Family(*key)
    return _FAMILIES[key]
