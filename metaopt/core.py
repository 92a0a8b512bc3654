"""The optimizer protocol: problems, budgets, results and the evaluator that counts every evaluation.

An optimizer never calls ``problem.evaluate`` itself: it calls an :class:`Evaluator`, which enforces the
:class:`Budget` exactly (a batch that would overrun ``max_evaluations`` is truncated, then the search
stops), keeps the best point ever evaluated under the shared :class:`~metaopt.constraints.Ranking`, and
records the history. That makes budgets, best-so-far results and histories identical in meaning for
every optimizer, whatever its structure.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from metaopt.constraints import Ranking, _clip


class ConfigError(ValueError):
    """A user-facing error in a parameter or input; its message is one line naming the bad value."""


class ProblemError(ConfigError):
    """A problem that breaks the :class:`Problem` protocol: a bad ``dim`` or box, or an ``evaluate`` that
    returned the wrong shape or a negative violation (a NaN is a failed evaluation, not an error). The
    message is one line naming the problem's class, what it gave and what is allowed. It is a
    :class:`ConfigError`, so whatever turns those into one line turns this one too."""


@runtime_checkable
class Problem(Protocol):
    """Anything with a dimension, a box and a batched ``evaluate``: no subclassing needed.

    - ``dim``: an integer >= 1;
    - ``lower``, ``upper``: a number or an array of shape ``(dim,)`` each, finite, ``lower <= upper``
      (equal bounds fix a coordinate);
    - ``evaluate(Y)`` takes ``(N, dim)`` and returns an object with ``objective`` and ``violation``
      arrays of shape ``(N,)`` (violation 0 where feasible), or a plain ``(N,)`` objective array for an
      unconstrained problem.

    What the :class:`Evaluator` does with what ``evaluate`` returns (the same for every optimizer). One
    policy for NaN, in the objective and in the violation alike: a point whose evaluation gave NaN is a
    failed evaluation, counted in the budget and ranked worst; the run goes on.

    - a non-finite objective (NaN, +inf or -inf) is allowed and ranks as the worst: after every
      candidate with a finite objective, whatever the violations (see :class:`~metaopt.constraints.
      Ranking`);
    - a violation of NaN or +inf marks a failed evaluation the same way: the optimizer (and the result,
      if nothing better was evaluated) sees that point's objective as NaN and its violation as +inf, so
      it ranks after every candidate with finite values under both constraint rules;
    - a negative violation (-inf included) breaks the protocol (0 means feasible, more means further
      from it) and is refused with a :class:`ProblemError` naming ``evaluate``, the value and its row;
    - an output of any other shape than ``(N,)`` is refused the same way.

    So a result has a finite objective and violation whenever the run evaluated any point with both.

    The dimension and the box are checked (:class:`ProblemError`) before anything is evaluated.
    """

    @property
    def dim(self) -> int: ...

    @property
    def lower(self) -> NDArray[np.float64]: ...

    @property
    def upper(self) -> NDArray[np.float64]: ...

    def evaluate(self, Y: NDArray[np.float64]) -> Any: ...


@dataclass(frozen=True)
class Budget:
    """Limits of one run; ``None`` means no limit. Each limit is honoured exactly:

    - ``max_evaluations``: never one evaluation more (the last batch is truncated);
    - ``max_iterations``: main-loop iterations of the algorithm;
    - ``max_seconds``: wall clock; checked before each batch, the best so far is returned.
    """

    max_evaluations: int | None = None
    max_iterations: int | None = None
    max_seconds: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_evaluations", "max_iterations"):
            v = getattr(self, name)
            integral = isinstance(v, (int, np.integer)) or (isinstance(v, float) and v.is_integer())
            if v is not None and (isinstance(v, bool) or not integral or v < 1):
                raise ConfigError(f"{name}={v!r}: must be a positive integer or null")
            if v is not None:
                object.__setattr__(self, name, int(v))  # 130.0 -> 130: it is used as a count
        check_number("max_seconds", self.max_seconds, 0, low_open=True, optional=True)


class History(NamedTuple):
    """Best-so-far trace, one entry per completed iteration (entry 0: after initialisation)."""

    iteration: NDArray[np.int64]
    evaluations: NDArray[np.int64]
    best_objective: NDArray[np.float64]
    best_violation: NDArray[np.float64]


@dataclass
class OptimizeResult:
    """The outcome of :meth:`Optimizer.minimize`.

    ``x`` is the best point ever evaluated (shape ``(dim,)``) under the run's constraint rule;
    ``objective`` and ``violation`` are its values and ``feasible`` is ``violation == 0``.
    ``stop_reason`` is ``completed`` (the algorithm's own end), ``max_evaluations``, ``max_iterations``,
    ``max_seconds`` or ``callback``. ``extra`` holds optimizer-specific numbers.
    """

    x: NDArray[np.float64]
    objective: float
    violation: float
    feasible: bool
    evaluations: int
    iterations: int
    history: History
    stop_reason: str
    wall_time_s: float
    optimizer: str = ""
    extra: dict[str, float] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"OptimizeResult(optimizer={self.optimizer!r}, objective={self.objective:.6g}, "
            f"violation={self.violation:.3g}, feasible={self.feasible}, evaluations={self.evaluations}, "
            f"iterations={self.iterations}, stop_reason={self.stop_reason!r})"
        )


class Progress(NamedTuple):
    """What a callback sees after each iteration; return ``True`` from the callback to stop."""

    iteration: int
    evaluations: int
    best_x: NDArray[np.float64]
    best_objective: float
    best_violation: float


class BudgetExhausted(Exception):
    """Raised by the evaluator to unwind a search whose budget is spent."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _problem_name(problem: Any) -> str:
    return type(problem).__name__


def _as_box(problem: Any) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """``(dim, lower, upper)`` of ``problem``, bounds as ``(dim,)`` arrays; :class:`ProblemError` if any
    breaks the :class:`Problem` protocol."""
    who = _problem_name(problem)
    for attr in ("dim", "lower", "upper", "evaluate"):
        if not hasattr(problem, attr):
            raise ProblemError(f"{who} has no {attr!r}: a problem needs dim, lower, upper and evaluate(Y)")
    raw = problem.dim
    integral = is_int(raw) or (is_real(raw) and math.isfinite(raw) and float(raw).is_integer())
    if not integral or raw < 1:
        raise ProblemError(f"{who}.dim={raw!r}: a problem's dimension must be an integer >= 1")
    dim = int(raw)
    box = []
    for attr in ("lower", "upper"):
        value = getattr(problem, attr)
        try:
            bound = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ProblemError(f"{who}.{attr}={value!r}: must be a number or {dim} numbers") from None
        if bound.ndim > 1 or bound.size not in (1, dim):
            raise ProblemError(f"{who}.{attr} has shape {bound.shape}: expected a number or shape ({dim},)")
        bound = np.broadcast_to(bound.reshape(-1), (dim,)).copy()
        bad = np.flatnonzero(~np.isfinite(bound))
        if bad.size:
            i = int(bad[0])
            raise ProblemError(f"{who}.{attr}[{i}]={float(bound[i])!r}: bounds must be finite")
        box.append(bound)
    lower, upper = box
    crossed = np.flatnonzero(lower > upper)
    if crossed.size:
        i = int(crossed[0])
        raise ProblemError(f"{who}: lower[{i}]={float(lower[i])!r} > upper[{i}]={float(upper[i])!r}: "
                           "bounds must satisfy lower <= upper")
    return dim, lower, upper


class Evaluator:
    """Counts, limits and remembers every evaluation of one run (see the module docstring)."""

    def __init__(
        self,
        problem: Any,
        budget: Budget,
        ranking: Ranking,
        callback: Callable[[Progress], bool | None] | None = None,
    ) -> None:
        self.problem = problem
        self.dim, self.lower, self.upper = _as_box(problem)
        self.budget = budget
        self.ranking = ranking
        self.callback = callback
        self.evaluations = 0
        self.iterations = 0
        # Until the first batch there is no best; the first evaluated point then is, whatever its value
        # (under the death rule nothing infeasible is ever "better" than anything).
        self.best_x = (self.lower + self.upper) / 2.0
        self.best_objective = math.inf
        self.best_violation = math.inf
        self._has_best = False
        self.x0: NDArray[np.float64] | None = None  # starting points handed to minimize, if any
        self._rows: list[tuple[int, int, float, float]] = []
        self._start = time.perf_counter()

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self._start

    def __call__(self, X: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Evaluate a batch ``(N, dim)``; returns ``(objective, violation)``, each ``(N,)``.

        Raises :class:`BudgetExhausted` when the budget leaves no room for the whole batch (after
        evaluating the part that fits) or when the time is up.
        """
        b = self.budget
        if b.max_seconds is not None and self.elapsed_s >= b.max_seconds:
            raise BudgetExhausted("max_seconds")
        truncated = False
        if b.max_evaluations is not None:
            room = b.max_evaluations - self.evaluations
            if room <= 0:
                raise BudgetExhausted("max_evaluations")
            if len(X) > room:
                X, truncated = X[:room], True
        if len(X) == 0:
            return np.empty(0), np.empty(0)
        f, v = self._outputs(self.problem.evaluate(X), len(X))
        self.evaluations += len(X)
        i = self.ranking.best(f, v)
        if not self._has_best or self.ranking.better(f[i], v[i], self.best_objective, self.best_violation):
            self._has_best = True
            self.best_x = np.array(X[i], dtype=float)
            self.best_objective, self.best_violation = float(f[i]), float(v[i])
        if truncated:
            raise BudgetExhausted("max_evaluations")
        return f, v

    def _outputs(self, out: Any, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(objective, violation)`` of one ``evaluate`` output for ``n`` rows, checked (see
        :class:`Problem`) and copied: O(n), two reductions for the violations."""
        if hasattr(out, "objective"):
            f = self._output_array(out.objective, "objective", n)
            raw_v = getattr(out, "violation", None)
            if raw_v is None:
                return f, np.zeros(n)
            v = self._output_array(raw_v, "violation", n)
            # NaN fails the first comparison, +inf the second: the slow path runs only on a fault.
            if not (np.minimum.reduce(v) >= 0.0 and np.maximum.reduce(v) < math.inf):
                negative = np.flatnonzero(v < 0.0)
                if negative.size:
                    i = int(negative[0])
                    raise ProblemError(
                        f"{_problem_name(self.problem)}.evaluate returned violation={float(v[i])!r} at row "
                        f"{i} of a batch of {n}: violations must be >= 0 (NaN or +inf marks a failed "
                        "evaluation, ranked worst)"
                    )
                failed = ~(v < math.inf)  # NaN or +inf: a failed evaluation (see Problem)
                f[failed], v[failed] = math.nan, math.inf
            return f, v
        return self._output_array(out, "objective", n), np.zeros(n)

    def _output_array(self, value: Any, what: str, n: int) -> NDArray[np.float64]:
        who = f"{_problem_name(self.problem)}.evaluate"
        try:
            # A copy: optimizers update what they get in place, and a problem may reuse its buffers.
            a = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ProblemError(f"{who} returned {what} of type {type(value).__name__}, not numbers: "
                               f"expected an array of shape (N,) = ({n},)") from None
        if a.shape != (n,):
            raise ProblemError(f"{who} returned {what} of shape {a.shape} for a batch of N={n} points: "
                               f"expected shape (N,) = ({n},), one value per row")
        return a

    def record(self) -> None:
        """Append the current best to the history (at the current iteration count)."""
        row = (self.iterations, self.evaluations, self.best_objective, self.best_violation)
        if not self._rows or self._rows[-1] != row:
            self._rows.append(row)

    def end_iteration(self) -> None:
        """Mark one main-loop iteration done; stops the run on ``max_iterations`` or the callback."""
        self.iterations += 1
        self.record()
        if self.callback is not None:
            stop = self.callback(
                Progress(self.iterations, self.evaluations, self.best_x.copy(),
                         self.best_objective, self.best_violation)
            )
            if stop:
                raise BudgetExhausted("callback")
        if self.budget.max_iterations is not None and self.iterations >= self.budget.max_iterations:
            raise BudgetExhausted("max_iterations")

    def result(self, stop_reason: str, optimizer: str = "") -> OptimizeResult:
        if not self._rows or self._rows[-1][1] != self.evaluations:
            self._rows.append(
                (self.iterations, self.evaluations, self.best_objective, self.best_violation)
            )
        rows = self._rows
        it, ev, bo, bv = (np.array(c) for c in zip(*rows, strict=True))
        return OptimizeResult(
            x=self.best_x.copy(),
            objective=self.best_objective,
            violation=self.best_violation,
            feasible=self.best_violation == 0.0,
            evaluations=self.evaluations,
            iterations=self.iterations,
            history=History(it.astype(np.int64), ev.astype(np.int64), bo.astype(float), bv.astype(float)),
            stop_reason=stop_reason,
            wall_time_s=self.elapsed_s,
            optimizer=optimizer,
        )

    def clip(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Clip points to the box, in place, and return them."""
        return _clip(X, self.lower, self.upper, out=X)

    def uniform(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        """``n`` points uniform in the box, shape ``(n, dim)``."""
        return self.lower + rng.random((n, self.dim)) * (self.upper - self.lower)

    def initial(self, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
        """An initial population of ``n`` points ``(n, dim)``: uniform in the box, its first rows
        replaced by the run's starting points (``minimize(x0=...)``, clipped to the box), if any.

        The uniform draw is made in full either way, so a warm start changes no other random number."""
        X = self.uniform(rng, n)
        if self.x0 is not None:
            k = min(len(self.x0), n)
            X[:k] = np.clip(self.x0[:k], self.lower, self.upper)
        return X


@dataclass(kw_only=True)
class Optimizer:
    """Base of every registered optimizer: a dataclass of parameters plus a ``_search`` method.

    Subclasses implement ``_search(ev, rng)``, calling ``ev(X)`` for every batch and
    ``ev.end_iteration()`` after every iteration; they may simply return when the algorithm ends.
    """

    constraint_rule: str = "feasibility"
    name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        try:
            Ranking(self.constraint_rule)
        except ValueError as e:
            raise ConfigError(str(e)) from None

    def minimize(
        self,
        problem: Any,
        budget: Budget | None = None,
        rng: np.random.Generator | int | None = None,
        callback: Callable[[Progress], bool | None] | None = None,
        x0: Any = None,
    ) -> OptimizeResult:
        """Minimise ``problem`` within ``budget`` using randomness from ``rng`` only.

        ``budget``: a :class:`Budget` or ``None`` (no limit but the algorithm's own end); ``rng``: a
        ``numpy.random.Generator``, a seed (an integer >= 0 or a ``SeedSequence``) or ``None`` (fresh
        entropy); ``callback``: called with a :class:`Progress` after every iteration, or ``None``;
        ``x0``: starting points ``(k, dim)`` (or one point ``(dim,)``) for a warm start, or ``None``.
        A population-based optimizer puts them in its initial population (:meth:`Evaluator.initial`);
        one that cannot use them ignores them.
        Anything else, and a problem this optimizer cannot solve (:meth:`check_problem`), is a one-line
        :class:`ConfigError` before anything is evaluated.
        """
        check(budget is None or isinstance(budget, Budget), "budget", budget,
              "must be a metaopt.Budget or None")
        if not isinstance(rng, np.random.Generator):
            check(rng is None or isinstance(rng, np.random.SeedSequence) or (is_int(rng) and rng >= 0),
                  "rng", rng, "must be a numpy.random.Generator, a seed (integer >= 0, SeedSequence) or None")
            rng = np.random.default_rng(rng)
        check(callback is None or callable(callback), "callback", callback, "must be callable or None")
        self.check_problem(problem)
        ev = Evaluator(problem, budget or Budget(), Ranking(self.constraint_rule), callback)
        if x0 is not None:
            start = np.atleast_2d(np.asarray(x0, dtype=float))
            check(start.ndim == 2 and start.shape[1] == ev.dim and bool(np.all(np.isfinite(start))), "x0",
                  np.shape(x0), f"must be finite starting points of shape (k, {ev.dim})")
            ev.x0 = start
        try:
            self._search(ev, rng)
            reason = "completed"
        except BudgetExhausted as stop:
            reason = stop.reason
        res = ev.result(reason, self.name)
        res.extra.update(self._extra())
        return res

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def check_problem(self, problem: Any) -> None:
        """Raise :class:`ConfigError` if this optimizer cannot solve ``problem`` (default: any problem
        whose ``dim`` and box keep the :class:`Problem` protocol; :class:`ProblemError` otherwise).

        The app calls it before a run starts, so that a mismatch is a one-line error, not a crash later;
        :meth:`minimize` checks the box again in any case.
        """
        _as_box(problem)

    def _extra(self) -> dict[str, float]:
        return {}

    def params(self) -> dict[str, Any]:
        """The parameters as a plain dict (what :func:`metaopt.make` accepts)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def is_int(value: Any) -> bool:
    """An integer parameter (bool excluded, though Python counts it as one)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def is_real(value: Any) -> bool:
    """A real-number parameter (integers accepted, bool excluded; NaN and infinities included)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def is_finite_real(value: Any) -> bool:
    """A real number that is neither NaN nor infinite (bool excluded)."""
    return is_real(value) and math.isfinite(value)


def check(condition: bool, name: str, value: Any, allowed: str) -> None:
    """Raise a one-line :class:`ConfigError` naming the bad value when ``condition`` is false."""
    if not condition:
        raise ConfigError(f"{name}={value!r}: {allowed}")


def check_number(
    name: str, value: Any, low: float | None = None, high: float | None = None, *,
    low_open: bool = False, high_open: bool = False, integer: bool = False, optional: bool = False,
    interval: str | None = None,
) -> None:
    """Raise a one-line :class:`ConfigError` unless ``value`` is a finite real (an integer if ``integer``)
    in the range from ``low`` to ``high`` (``None``: unbounded; ``*_open``: the end is excluded).

    ``optional`` also accepts ``None``; ``interval`` replaces the written range (for an end that is
    another parameter, ``"[mutation, 2]"``). NaN, infinities, bools and strings are always refused:

    >>> check_number("inertia", float("inf"), 0)
    Traceback (most recent call last):
    metaopt.core.ConfigError: inertia=inf: must be a finite number >= 0
    """
    if optional and value is None:
        return
    ok = is_int(value) if integer else is_finite_real(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if ok:
        return
    kind = "an integer" if integer else "a finite number"
    if interval is None:
        if low is not None and high is not None:
            interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        elif low is not None:
            interval = f"{'>' if low_open else '>='} {low:g}"
        elif high is not None:
            interval = f"{'<' if high_open else '<='} {high:g}"
    where = "" if interval is None else (f" in {interval}" if interval[0] in "([" else f" {interval}")
    raise ConfigError(f"{name}={value!r}: must be {kind}{where}{' or null' if optional else ''}")


def check_bool(name: str, value: Any) -> None:
    """Raise a one-line :class:`ConfigError` unless ``value`` is a bool (Python's or numpy's)."""
    check(isinstance(value, (bool, np.bool_)), name, value, "must be true or false")


def check_choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    """Raise a one-line :class:`ConfigError` unless ``value`` is one of the strings ``allowed``."""
    check(isinstance(value, str) and value in allowed, name, value,
          f"allowed values are {', '.join(allowed)}")
