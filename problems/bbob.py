"""One function of COCO's noiseless ``bbob`` suite (24 functions), evaluated by COCO itself (``cocoex``).

Nothing of the functions is written here: ``cocoex.Suite("bbob", ...)`` builds the instance and its
C code computes every value. This class gives it the problem protocol (``dim``, ``lower``, ``upper``,
batched ``evaluate``) and bbob's identity: ``function`` (1-24), ``instance`` and ``dim``.

- **Box**: the suite's region of interest, [-5, 5] in every coordinate (COCO's ``lower_bounds`` and
  ``upper_bounds``); every bbob optimum lies inside.
- **Optimum**: ``optimum_value`` is the function's f_opt as COCO defines it (``cocoex.BareProblem``'s
  ``best_value()``, the same number COCO's targets f_opt + 10^k are built on); ``optimum_x`` is COCO's
  ``best_parameter()``. Both come from a separate bare copy, so reading them is not an evaluation of the
  problem and never reaches an observer.
- **Evaluation**: cocoex's suite problems take one point per call (a 2-D array is refused), so
  ``evaluate`` loops over the rows; the cost per point, a few microseconds, is measured by
  benchmarks/bench_coco.py (docs/baselines.md) and is small next to any optimizer's own work.
- **Observer**: :meth:`observe` attaches a ``cocoex.Observer``, which then logs every evaluation in
  COCO's format for ``cocopp``; :meth:`free` must be called before the same observer watches another
  problem (COCO's rule: its C code crashes otherwise).

Dimensions are those the suite holds (2, 3, 5, 10, 20, 40); an instance is any COCO instance number from
1 to 100 000 (the suite's own years use 1-15 and 71-80; instance k is the same function for every user).
``cocoex`` is imported when a problem is built, not when this module is imported.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

N_FUNCTIONS = 24
DIMENSIONS = (2, 3, 5, 10, 20, 40)
MAX_INSTANCE = 100_000
BOX = (-5.0, 5.0)
# COCO's short names of the 24 functions (bbob-benchmarkinfos), for titles and tables.
FUNCTION_NAMES = (
    "Sphere", "Ellipsoid separable", "Rastrigin separable", "Skew Rastrigin-Bueche", "Linear slope",
    "Attractive sector", "Step-ellipsoid", "Rosenbrock original", "Rosenbrock rotated", "Ellipsoid",
    "Discus", "Bent cigar", "Sharp ridge", "Sum of different powers", "Rastrigin", "Weierstrass",
    "Schaffer F7, condition 10", "Schaffer F7, condition 1000", "Griewank-Rosenbrock F8F2",
    "Schwefel x*sin(x)", "Gallagher 101 peaks", "Gallagher 21 peaks", "Katsuura", "Lunacek bi-Rastrigin",
)


def _whole(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def check_identity(function: Any, instance: Any, dim: Any) -> None:
    """Raise ``ValueError`` naming the first bad one of ``function``, ``instance`` and ``dim``."""
    if not (_whole(function) and 1 <= function <= N_FUNCTIONS):
        raise ValueError(f"function={function!r}: must be an integer in [1, {N_FUNCTIONS}] (bbob's "
                         "functions)")
    if not (_whole(instance) and 1 <= instance <= MAX_INSTANCE):
        raise ValueError(f"instance={instance!r}: must be an integer in [1, {MAX_INSTANCE}]")
    if not (_whole(dim) and dim in DIMENSIONS):
        raise ValueError(f"dim={dim!r}: allowed values are {', '.join(map(str, DIMENSIONS))} "
                         "(the dimensions of COCO's bbob suite)")


class BbobFunction:
    """bbob function ``function`` (1-24), instance ``instance``, dimension ``dim``, through cocoex.

    ``evaluate(X)`` takes ``(N, dim)`` points and returns their ``(N,)`` objective values (unconstrained).
    """

    def __init__(self, function: int = 1, instance: int = 1, dim: int = 2) -> None:
        check_identity(function, instance, dim)
        import cocoex

        self.function, self.instance, self._dim = int(function), int(instance), int(dim)
        # A suite of one problem: "instances: k" picks COCO's instance k, whatever the year's list is.
        self._suite = cocoex.Suite("bbob", f"instances: {self.instance}",
                                   f"function_indices: {self.function} dimensions: {self._dim}")
        self._problem = self._suite.get_problem(0)
        self.lower = np.array(self._problem.lower_bounds, dtype=float)
        self.upper = np.array(self._problem.upper_bounds, dtype=float)
        bare = cocoex.BareProblem("bbob", self.function, self._dim, self.instance)
        self.optimum_value = float(bare.best_value())
        self.optimum_x = np.array(bare.best_parameter(), dtype=float)
        self.name = f"bbob_f{self.function:03d}_i{self.instance:02d}_d{self._dim:02d}"  # COCO's problem id

    @property
    def dim(self) -> int:
        return self._dim

    @property
    def identity(self) -> dict[str, int]:
        """bbob's identity of this problem: ``function``, ``instance`` and ``dim``."""
        return {"function": self.function, "instance": self.instance, "dim": self._dim}

    @property
    def function_name(self) -> str:
        return FUNCTION_NAMES[self.function - 1]

    @property
    def coco_evaluations(self) -> int:
        """Evaluations COCO has counted on this problem (all of them, observed or not)."""
        return int(self._problem.evaluations)

    def evaluate(self, X: ArrayLike) -> NDArray[np.float64]:
        """Objective values ``(N,)`` of the points ``X`` of shape ``(N, dim)``, one COCO call per row."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self._dim:
            raise ValueError(f"X has shape {X.shape}: expected (N, {self._dim})")
        f = self._problem
        return np.array([f(x) for x in X], dtype=float)

    def __call__(self, x: ArrayLike) -> float:
        return float(self.evaluate(np.asarray(x, dtype=float)[None, :])[0])

    def observe(self, observer: Any) -> None:
        """Attach a ``cocoex.Observer``: from now on COCO logs every evaluation of this problem."""
        self._problem.observe_with(observer)

    def free(self) -> None:
        """Release COCO's problem (and finish its observer's files); the problem cannot be evaluated after."""
        self._problem.free()

    def __repr__(self) -> str:
        return f"BbobFunction(function={self.function}, instance={self.instance}, dim={self._dim})"
