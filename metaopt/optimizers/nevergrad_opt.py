"""Any nevergrad optimizer, by name, through nevergrad's ask-and-tell interface (``+optimizer=nevergrad
optimizer.method=NGOpt``).

Nothing of the algorithms is written here: ``nevergrad.optimizers.registry[method]`` is built on an
``ng.p.Array`` of the problem's dimension and driven by ``ask`` and ``tell``. One batch: ``num_workers``
candidates are asked, evaluated as one Evaluator call and told, then ``ev.end_iteration()``. Valid names:
``python -c "import nevergrad as ng; print(sorted(ng.optimizers.registry))"``.

**Budget.** nevergrad is told its budget at construction (some optimizers, NGOpt among them, choose their
algorithm from it, and one-shot ones lay out their points by it): the run's ``max_evaluations`` when the
:class:`~metaopt.core.Budget` has one, otherwise ``default_evaluations`` (10 000; the run then ends there,
or earlier at the Budget's time or iteration limit). No more candidates are asked than that budget, the
last batch is as large as the evaluations left, and the Evaluator counts every one. A method that stops
asking before its budget is spent (``NevergradEarlyStopping``, or one that has laid out all its points)
is restarted: a new optimizer of the same method, told the evaluations left, from a new random state of
the run's Generator; ``result.extra['restarts']`` counts them. So the run spends exactly
``max_evaluations``, like every optimizer.

**Constraints.** nevergrad takes one scalar loss per candidate and keeps it in archives across batches,
so the loss must order candidates as the shared :class:`~metaopt.constraints.Ranking` does, globally and
once and for all (a loss cannot be revised later):

- ``death``: loss = objective where feasible, 1e20 where infeasible: every infeasible point ties, and is
  worse than any feasible one whose objective is below 1e20 (nevergrad clips any loss from 5e20 on, and
  would clip +inf there with a warning);
- ``feasibility`` (Deb's rules): loss = objective where feasible, ``B + violation`` where infeasible,
  with ``B`` above every feasible loss, which is Deb's order (except that two infeasible points of equal
  violation tie instead of being ordered by their objective). ``B`` comes from one of two rules:

  - ``infeasible_offset`` given (the right choice when a bound on the objective is known): ``B`` is it and
    feasible losses are the objectives, unchanged; a feasible objective above ``B`` would be ranked below
    some infeasible points. ``B`` must lie in [0, 1e19]: metaopt's constrained problems (the UAV plans)
    have objectives >= 0, so a negative ``B`` would rank every feasible point after the infeasible ones
    (Deb's order reversed); and ``B + violation`` must stay below the 1e20 given to non-finite
    objectives, which rank after everything. For a problem with negative objectives, use ``null``;
  - ``infeasible_offset: null`` (default): at the first batch holding an infeasible point, with lo and hi
    the least and largest objectives evaluated so far (feasible or not), a threshold ``T = hi + s`` and a
    scale ``s = max(hi - lo, |hi|)`` are fixed. Feasible losses are the objectives up to ``T`` and
    saturate above it, ``T + s (1 - exp(-(f - T) / s))``, which stays below ``B = T + s``: the order is
    Deb's for every objective, whatever the search finds later, but objectives far above ``T`` (beyond
    about ``T + 36 s``) tie in double precision, and methods that use loss values (surrogate models,
    Cobyla, Powell) see the saturated part compressed. Comparison-based methods (CMA, DE, (1+1), PSO)
    see Deb's order, up to those ties.

  Feasible points with an objective above ``B`` (user rule) or ``T`` (default rule), and under ``death``
  at or above 1e20, are counted in ``result.extra['feasible_above_offset']``. On a problem without
  constraints the loss is the objective.

  Not chosen: nevergrad's own ``tell(..., constraint_violation=...)``, which adds a penalty growing with
  the number of tells (``(a + |loss|) * (1 + n_tell)^0.5 * sum(v^0.5)``) and so lets an infeasible point
  with a low objective beat a feasible one; and ranks within a batch, which nevergrad's archives would
  compare across batches as if they were objective values. Whatever nevergrad is told, the result is
  the Evaluator's best point under the shared rule, not nevergrad's recommendation.

**Box.** ``Array(init=centre of the box).set_bounds(lower, upper, method=bounds_method)`` over the free
coordinates (``lower < upper``); a coordinate with ``lower == upper`` is fixed at that value, and every
candidate is completed with the fixed values before the Evaluator sees it (a box of one point is
evaluated once). ``bouncing``
(nevergrad's default) and ``clipping`` fold or clip every candidate into the box, ``arctan`` and ``tanh``
map an unbounded space onto it; candidates are clipped again only against rounding. Bounded sampling
(``full_range_sampling``, on when both bounds are given) makes initial populations uniform in the box.

**Seed.** The parametrization's ``random_state`` (a ``RandomState`` that nevergrad's optimizers draw
from) is seeded from the run's Generator. Some nevergrad code draws from numpy's global generator
directly (the adaptive mutation rates of the (1+1) family, MetaModel's choices, the scikit-learn models
it fits), some of it in background threads (nevergrad runs scipy's and pycma's minimisers in a thread
that computes from one ``tell`` until it posts its next candidate, and may still be running while the
problem is evaluated). So that those draws are reproducible and leave the user's global state alone, the
whole run happens with numpy's global state swapped for a private one, also seeded from the Generator;
at the end the background threads the run started are stopped and joined, and the user's state is put
back. The problem and callbacks therefore see the private state during a nevergrad run (the same for the
same seed). The swap is per process and not thread-safe (metaopt's launchers run jobs in processes).

nevergrad's ``CmaFmin2`` (which NGOpt picks, inside ``MetaModel(CmaFmin2)``, at many settings with one
worker) calls ``cma.fmin`` without a seed, so pycma would seed itself from the clock; during a run,
``cma.fmin`` is therefore wrapped to pass a seed drawn from the private global state when none is given.

Not reproducible bit for bit: NGOpt with ``num_workers=1`` at many settings (it then picks optimizers
that nevergrad runs in a background thread, and that thread and the main one both draw from numpy's
global state in an order that depends on thread timing; seen on the t = 0 plan at 3 000 evaluations
and on a 3-dimensional problem at 400). With the default ``num_workers=10`` NGOpt picks batch methods and
the runs tested are reproducible; the contract test (tests/metaopt/optimizers/test_contract.py) holds the
default to it.
"""

from __future__ import annotations

import difflib
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from metaopt.core import BudgetExhausted, ConfigError, Evaluator, Optimizer, check, is_int, is_real
from metaopt.registry import register

BOUNDS_METHODS = ("bouncing", "clipping", "arctan", "tanh")
DEATH_LOSS = 1e20  # below nevergrad's clipping level 5e20 (see the module docstring)
MAX_OFFSET = 1e19  # B + violation stays below DEATH_LOSS for violations up to 9e19
THREAD_JOIN_S = 10.0  # how long the end of a run waits for each of nevergrad's background threads
LIST_METHODS = 'python -c "import nevergrad as ng; print(sorted(ng.optimizers.registry))"'


def nevergrad_registry() -> Any:
    """``nevergrad.optimizers.registry``, imported on first use (the import takes over a second, and most
    runs use other optimizers). Importing nevergrad draws from numpy's global generator (nevergrad 1.0.12,
    ``nevergrad.common``): the first import restores the state it found."""
    state = np.random.get_state()  # noqa: NPY002  (saved to be restored, not drawn from)
    try:
        import nevergrad as ng
    finally:
        np.random.set_state(state)  # noqa: NPY002
    _backport_metamodel_fix(ng.__version__)
    return ng.optimizers.registry


def _backport_metamodel_fix(version: str) -> None:
    """nevergrad <= 1.0.12 converts a one-element prediction to a number with ``float(array)``, which
    numpy >= 2.4 refuses (TypeError): every method that goes through MetaModel fails, NGOpt among them at
    most budgets. Upstream fixed it after 1.0.12 (facebookresearch/nevergrad#1712: ``.item()``), in no
    release yet. Until then, ``float`` in that one module (its only use is that conversion) takes
    one-element arrays, which is the upstream fix's effect."""
    from nevergrad.optimization import metamodel

    def released(v: str) -> tuple[int, ...]:
        return tuple(int(p) for p in v.split(".")[:3] if p.isdigit())

    if released(version) <= (1, 0, 12) and released(np.__version__) >= (2, 4):
        metamodel.float = _float_of_one_element  # type: ignore[attr-defined]


def _float_of_one_element(x: Any) -> float:
    return float(np.asarray(x).item()) if isinstance(x, np.ndarray) else float(x)


class _PrivateGlobalRandom:
    """A context in which numpy's global RandomState is a private one (see the module docstring).

    On exit, the nevergrad background threads started inside are stopped and joined first, so that none
    of them draws from the user's state once it is back.
    """

    def __init__(self, rng: np.random.Generator) -> None:
        self._mine = np.random.RandomState(_mt19937(rng)).get_state()
        self._theirs: Any = None
        self._threads: set[threading.Thread] = set()

    def __enter__(self) -> None:
        import cma

        self._threads = set(threading.enumerate())
        self._theirs = np.random.get_state()  # noqa: NPY002  (saved to be restored, not drawn from)
        np.random.set_state(self._mine)  # noqa: NPY002
        self._fmin = cma.fmin
        cma.fmin = _seeded(cma.fmin)

    def __exit__(self, *exc: object) -> None:
        from nevergrad.optimization.recaster import _MessagingThread

        started = [t for t in threading.enumerate() if t not in self._threads]
        for t in started:
            if isinstance(t, _MessagingThread):
                t.stop()  # it raises StopOptimizerThread at its next exchange, and ends
        for t in started:
            if isinstance(t, _MessagingThread):
                t.join(THREAD_JOIN_S)
        self._mine = np.random.get_state()  # noqa: NPY002
        np.random.set_state(self._theirs)  # noqa: NPY002
        import cma

        cma.fmin = self._fmin


def _seeded(fmin: Any) -> Any:
    """``cma.fmin`` given a seed from numpy's (private, during a run) global state when it has none."""

    def fmin_with_seed(*args: Any, options: dict | None = None, **kwargs: Any) -> Any:
        options = dict(options or {})
        if "seed" not in options:
            options["seed"] = int(np.random.randint(1, 2**31 - 1))  # noqa: NPY002  (the private state)
        return fmin(*args, options=options, **kwargs)

    return fmin_with_seed


def _mt19937(rng: np.random.Generator) -> np.random.MT19937:
    return np.random.MT19937(np.random.SeedSequence(int(rng.integers(2**63))))


@register("nevergrad")
@dataclass(kw_only=True)
class Nevergrad(Optimizer):
    """Any nevergrad optimizer through ask and tell (see the module docstring).

    Parameters
    ----------
    method : a name of ``nevergrad.optimizers.registry`` (NGOpt, CMA, DE, TwoPointsDE, OnePlusOne, PSO, ...).
    num_workers : candidates asked before any is told: one batch per Evaluator call (nevergrad's
        ``num_workers``; some methods, such as Cobyla or BO, work one at a time and need 1).
    default_evaluations : nevergrad's budget when the run's Budget sets no ``max_evaluations``.
    bounds_method : how nevergrad keeps candidates in the box: ``bouncing``, ``clipping``, ``arctan``,
        ``tanh`` (``ng.p.Array.set_bounds``).
    infeasible_offset : ``B`` of the feasibility encoding (loss = B + violation where infeasible), a
        number above every feasible objective; ``None`` derives it from the objectives seen first and
        saturates feasible losses below it (module docstring).
    constraint_rule : ``feasibility`` (Deb) or ``death`` (docs/problem.md section 5), as a scalar loss.
    """

    method: str = "NGOpt"
    num_workers: int = 10
    default_evaluations: int = 10_000
    bounds_method: str = "bouncing"
    infeasible_offset: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check(isinstance(self.method, str) and bool(self.method), "method", self.method,
              f"must be the name of a nevergrad optimizer; list them with {LIST_METHODS}")
        check(is_int(self.num_workers) and self.num_workers >= 1, "num_workers", self.num_workers,
              "must be an integer >= 1")
        check(is_int(self.default_evaluations) and self.default_evaluations >= 1, "default_evaluations",
              self.default_evaluations, "must be an integer >= 1")
        check(self.bounds_method in BOUNDS_METHODS, "bounds_method", self.bounds_method,
              f"allowed values are {', '.join(BOUNDS_METHODS)}")
        check(self.infeasible_offset is None or (is_real(self.infeasible_offset)
                                                 and 0 <= self.infeasible_offset <= MAX_OFFSET),
              "infeasible_offset", self.infeasible_offset,
              f"must be a number in [0, {MAX_OFFSET:g}] (above every feasible objective) or null")
        registry = nevergrad_registry()
        if self.method not in registry:
            close = difflib.get_close_matches(self.method, list(registry), n=3)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise ConfigError(f"method={self.method!r}: not a nevergrad optimizer; {hint}"
                              f"list the {len(registry)} names with {LIST_METHODS}")
        if self.num_workers > 1 and getattr(registry[self.method], "no_parallelization", False):
            raise ConfigError(f"num_workers={self.num_workers}: nevergrad's {self.method} evaluates one "
                              "candidate at a time; use num_workers=1")
        self._last_extra: dict[str, float] = {}

    def nevergrad_budget(self, ev: Evaluator) -> int:
        """The budget nevergrad is told: the evaluations left, or ``default_evaluations``."""
        if ev.budget.max_evaluations is None:
            return int(self.default_evaluations)
        return ev.budget.max_evaluations - ev.evaluations

    def build(self, ev: Evaluator, rng: np.random.Generator) -> Any:
        """The nevergrad optimizer of this run, its random state seeded from ``rng``."""
        registry = nevergrad_registry()
        import nevergrad as ng

        free = ev.upper > ev.lower
        lower, upper = ev.lower[free], ev.upper[free]
        param = ng.p.Array(init=(lower + upper) / 2.0).set_bounds(lower, upper, method=self.bounds_method)
        param.random_state = np.random.RandomState(_mt19937(rng))
        return registry[self.method](parametrization=param, budget=self.nevergrad_budget(ev),
                                     num_workers=int(self.num_workers))

    def _search(self, ev: Evaluator, rng: np.random.Generator) -> None:
        from nevergrad.common.errors import NevergradEarlyStopping

        encode = _LossEncoding(ev.ranking.rule, self.infeasible_offset)
        self._last_extra = {}
        free = ev.upper > ev.lower
        if not free.any():  # the box is one point
            ev(ev.lower[None, :].copy())
            ev.end_iteration()
            return
        full = ev.lower.copy()  # fixed coordinates keep lower == upper; free ones are overwritten
        budget = self.nevergrad_budget(ev)
        asked, restarts = 0, 0
        try:
            with _PrivateGlobalRandom(rng):
                opt = self.build(ev, rng)
                told_since_start = 0
                while asked < budget:
                    batch = []
                    try:
                        for _ in range(min(self.num_workers, budget - asked)):
                            batch.append(opt.ask())
                    except NevergradEarlyStopping:
                        pass
                    if not batch:
                        if told_since_start == 0:
                            return  # a fresh optimizer that asks nothing: the method cannot go on
                        opt, told_since_start = self.build(ev, rng), 0  # told the evaluations left
                        restarts += 1
                        continue
                    asked += len(batch)
                    X = np.tile(full, (len(batch), 1))
                    X[:, free] = [c.value for c in batch]
                    f, v = ev(ev.clip(X))
                    for cand, loss in zip(batch, encode(f, v), strict=True):
                        opt.tell(cand, float(loss))
                    told_since_start += len(batch)
                    ev.end_iteration()
        finally:
            self._last_extra = {"nevergrad_budget": float(budget), "restarts": float(restarts),
                                "feasible_above_offset": float(encode.above)}
            if encode.offset is not None:
                self._last_extra["infeasible_offset"] = encode.offset
        if ev.budget.max_evaluations is not None and ev.evaluations >= ev.budget.max_evaluations:
            raise BudgetExhausted("max_evaluations")

    def _extra(self) -> dict[str, float]:
        return dict(self._last_extra)


class _LossEncoding:
    """Objective and violation -> nevergrad's scalar loss (see the module docstring)."""

    def __init__(self, rule: str, offset: float | None) -> None:
        self.rule = rule
        self.offset = None if offset is None else float(offset)
        self.auto = offset is None
        self.scale = 0.0
        self.above = 0  # feasible points with an objective above the offset
        self._lo, self._hi = math.inf, -math.inf

    def __call__(self, f: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        # A non-finite objective ranks after everything (metaopt.Ranking); nevergrad's models need finite
        # losses, so it gets the largest loss nevergrad keeps unclipped.
        finite = np.isfinite(f)
        if not finite.all():
            loss = np.full(len(f), DEATH_LOSS)
            if finite.any():
                loss[finite] = self(f[finite], v[finite])
            return loss
        feasible = v == 0.0
        if self.rule == "death":
            self.above += int(np.sum(feasible & (f >= DEATH_LOSS)))
            return np.where(feasible, f, DEATH_LOSS)
        self._lo, self._hi = min(self._lo, float(np.min(f))), max(self._hi, float(np.max(f)))
        if self.offset is None and not feasible.all():
            self.scale = max(self._hi - self._lo, abs(self._hi), 1e-300)
            self.offset = self._hi + self.scale
        if self.offset is None:
            return f
        T = self.offset
        over = feasible & (f > T)
        self.above += int(np.sum(over))
        loss = np.where(feasible, f, (T + self.scale if self.auto else T) + v)
        if self.auto and over.any():  # saturate: T + s (1 - exp(-(f - T) / s)) stays below T + s
            loss[over] = T + self.scale * -np.expm1(-(f[over] - T) / self.scale)
        return loss
