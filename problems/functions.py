"""Standard benchmark functions at any dimension, plain or shifted and rotated.

Every function is a :class:`~metaopt.core.Problem` (``dim``, ``lower``, ``upper``, batched ``evaluate``),
unconstrained (``evaluate`` returns the objective alone, shape ``(N,)``), with its known optimum as
``optimum_x`` and ``optimum_value``. Boxes are those of Yao, Liu and Lin, "Evolutionary programming made
faster" (IEEE TEC 1999), the usual source of this set:

==========  ========================================================  =====================  ==========
name        f(z)                                                      box (every dimension)  z*
==========  ========================================================  =====================  ==========
sphere      sum z_i^2                                                 [-100, 100]            0
rastrigin   sum z_i^2 - 10 cos(2 pi z_i) + 10                         [-5.12, 5.12]          0
rosenbrock  sum 100 (z_{i+1} - z_i^2)^2 + (z_i - 1)^2                 [-30, 30]              1
ackley      -20 exp(-0.2 sqrt(mean z^2)) - exp(mean cos 2 pi z) + 20 + e  [-32, 32]          0
griewank    sum z_i^2 / 4000 - prod cos(z_i / sqrt(i)) + 1            [-600, 600]            0
schwefel    418.98... D - sum g(z_i), g(z) = z sin sqrt|z| in the box [-500, 500]            420.97
step        sum floor(z_i + 1/2)^2                                    [-100, 100]            0
==========  ========================================================  =====================  ==========

All minima are 0 (schwefel's up to the rounding of its constant 418.98...).

Shifted and rotated forms evaluate ``F(x) = f(R (x - o) + z*)``: the optimum moves from z* to the shift
``o``, drawn uniformly from the central 80 % of the box (so it is neither at the centre nor on a diagonal),
and ``R`` is a uniformly random rotation (QR of a Gaussian matrix, signs fixed, det = +1), which makes the
separable functions non-separable. Both come from ``instance_seed`` alone (independent streams, so turning
rotation on does not move the shift). Unshifted, ``o = z*``; unrotated, ``R = I``; both off give the
textbook function exactly. Since a rotation maps points of the box to points outside it, every f must keep
its global minimum at z* over all of R^D: all do except Schwefel's, which is replaced outside [-500, 500]
by the bounded continuation of CEC 2014 (identical inside, where the plain function lives).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def sphere(z: Array) -> Array:
    return np.sum(z * z, axis=1)


def rastrigin(z: Array) -> Array:
    return np.sum(z * z - 10.0 * np.cos(2.0 * np.pi * z) + 10.0, axis=1)


def rosenbrock(z: Array) -> Array:
    return np.sum(100.0 * (z[:, 1:] - z[:, :-1] ** 2) ** 2 + (z[:, :-1] - 1.0) ** 2, axis=1)


def ackley(z: Array) -> Array:
    d = z.shape[1]
    return (-20.0 * np.exp(-0.2 * np.sqrt(np.sum(z * z, axis=1) / d))
            - np.exp(np.sum(np.cos(2.0 * np.pi * z), axis=1) / d) + 20.0 + math.e)


def griewank(z: Array) -> Array:
    i = np.arange(1, z.shape[1] + 1)
    return np.sum(z * z, axis=1) / 4000.0 - np.prod(np.cos(z / np.sqrt(i)), axis=1) + 1.0


SCHWEFEL_Z = 420.968746359982025  # argmax of z sin(sqrt|z|) on [-500, 500]
SCHWEFEL_C = SCHWEFEL_Z * math.sin(math.sqrt(SCHWEFEL_Z))  # 418.98288727...


def schwefel(z: Array) -> Array:
    """Schwefel 2.26, continued outside [-500, 500] as in CEC 2014 so that the minimum stays at z*."""
    d = z.shape[1]
    g = z * np.sin(np.sqrt(np.abs(z)))
    hi, lo = z > 500.0, z < -500.0
    if hi.any():
        w = 500.0 - np.fmod(z[hi], 500.0)
        g[hi] = w * np.sin(np.sqrt(w)) - (z[hi] - 500.0) ** 2 / (10_000.0 * d)
    if lo.any():
        w = np.fmod(np.abs(z[lo]), 500.0) - 500.0
        g[lo] = w * np.sin(np.sqrt(np.abs(w))) - (z[lo] + 500.0) ** 2 / (10_000.0 * d)
    return SCHWEFEL_C * d - np.sum(g, axis=1)


def step(z: Array) -> Array:
    return np.sum(np.floor(z + 0.5) ** 2, axis=1)


@dataclass(frozen=True)
class _Spec:
    f: Callable[[Array], Array]
    lower: float
    upper: float
    z_star: float  # the optimum is (z_star, ..., z_star)


FUNCTIONS: dict[str, _Spec] = {
    "sphere": _Spec(sphere, -100.0, 100.0, 0.0),
    "rastrigin": _Spec(rastrigin, -5.12, 5.12, 0.0),
    "rosenbrock": _Spec(rosenbrock, -30.0, 30.0, 1.0),
    "ackley": _Spec(ackley, -32.0, 32.0, 0.0),
    "griewank": _Spec(griewank, -600.0, 600.0, 0.0),
    "schwefel": _Spec(schwefel, -500.0, 500.0, SCHWEFEL_Z),
    "step": _Spec(step, -100.0, 100.0, 0.0),
}


def random_rotation(dim: int, rng: np.random.Generator) -> Array:
    """A rotation matrix uniformly distributed over SO(dim) (Haar measure), from ``rng`` alone."""
    q, r = np.linalg.qr(rng.standard_normal((dim, dim)))
    q = q * np.where(np.diag(r) < 0.0, -1.0, 1.0)  # the sign fix that makes QR Haar-distributed
    if np.linalg.det(q) < 0.0:
        q[:, 0] = -q[:, 0]
    return q


@dataclass(frozen=True)
class FunctionOptions:
    """The parameters of every benchmark function, with their defaults (``problem=NAME`` takes them)."""

    dim: int = 10
    shifted: bool = False
    rotated: bool = False
    instance_seed: int = 0


class BenchmarkFunction:
    """One benchmark function instance (see the module docstring for the definitions).

    Parameters
    ----------
    name : one of ``sphere, rastrigin, rosenbrock, ackley, griewank, schwefel, step``.
    dim : the dimension D, an integer >= 1 (rosenbrock needs D >= 2).
    shifted : move the optimum to a random point of the central 80 % of the box (a bool).
    rotated : rotate the function around its optimum by a random rotation (a bool).
    instance_seed : the seed of the shift and the rotation, an integer >= 0 (the same seed gives the
        same instance).

    Anything else is a ``ValueError`` naming the argument. ``evaluate`` takes any real ``(N, dim)``
    batch (points outside the box included) and refuses another shape; NaN coordinates give NaN values.
    """

    def __init__(
        self, name: str, dim: int = FunctionOptions.dim, *, shifted: bool = FunctionOptions.shifted,
        rotated: bool = FunctionOptions.rotated, instance_seed: int = FunctionOptions.instance_seed,
    ) -> None:
        if not (isinstance(name, str) and name in FUNCTIONS):
            raise ValueError(f"name={name!r}: allowed values are {', '.join(FUNCTIONS)}")
        _check_whole("dim", dim, 2 if name == "rosenbrock" else 1)
        _check_whole("instance_seed", instance_seed, 0)
        for flag, value in (("shifted", shifted), ("rotated", rotated)):
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{flag}={value!r}: must be true or false")
        spec = FUNCTIONS[name]
        self.name, self._f = name, spec.f
        self._dim = int(dim)
        self.shifted, self.rotated, self.instance_seed = bool(shifted), bool(rotated), int(instance_seed)
        self.lower = np.full(self._dim, spec.lower)
        self.upper = np.full(self._dim, spec.upper)
        self.z_star = np.full(self._dim, spec.z_star)
        shift_rng, rotation_rng = (np.random.default_rng(s)
                                   for s in np.random.SeedSequence(self.instance_seed).spawn(2))
        span = self.upper - self.lower
        u = shift_rng.random(self._dim)
        self.shift = self.lower + span * (0.1 + 0.8 * u) if self.shifted else self.z_star.copy()
        self.rotation = random_rotation(self._dim, rotation_rng) if self.rotated else None
        self.optimum_x = self.shift.copy()
        self.optimum_value = float(self._f(self.z_star[None, :])[0])

    @property
    def dim(self) -> int:
        return self._dim

    def transform(self, X: ArrayLike) -> Array:
        """z = R (x - o) + z*, row by row, for ``X`` of shape ``(N, dim)``."""
        x = np.atleast_2d(np.asarray(X, dtype=float))
        if x.ndim != 2 or x.shape[1] != self._dim:
            raise ValueError(f"expected candidates of shape (N, {self._dim}), got {np.shape(X)}")
        if not (self.shifted or self.rotated):
            return x
        d = x - self.shift
        if self.rotation is not None:
            d = d @ self.rotation.T
        return d + self.z_star

    def evaluate(self, X: ArrayLike) -> Array:
        """Objective values of ``X`` (shape ``(N, dim)``), shape ``(N,)``."""
        return self._f(self.transform(X))

    def __call__(self, x: ArrayLike) -> float:
        """The value at one point ``x`` of shape ``(dim,)``."""
        return float(self.evaluate(np.asarray(x, dtype=float).reshape(1, -1))[0])

    def __repr__(self) -> str:
        return (f"BenchmarkFunction({self.name!r}, dim={self._dim}, shifted={self.shifted}, "
                f"rotated={self.rotated}, instance_seed={self.instance_seed})")


def _check_whole(name: str, value: object, minimum: int) -> None:
    """A ValueError naming ``value`` unless it is a whole number >= ``minimum`` (3.0 counts: Hydra and
    YAML may give one; bools, NaN, infinities and strings do not)."""
    whole = isinstance(value, (int, np.integer)) or (
        isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer())
    if isinstance(value, (bool, np.bool_)) or not whole or value < minimum:
        raise ValueError(f"{name}={value!r}: must be an integer >= {minimum}")


def make_function(name: str, dim: int = FunctionOptions.dim, shifted: bool = FunctionOptions.shifted,
                  rotated: bool = FunctionOptions.rotated,
                  instance_seed: int = FunctionOptions.instance_seed) -> BenchmarkFunction:
    """Build the benchmark function ``name`` (the keyword arguments of ``problem=NAME``)."""
    return BenchmarkFunction(name, dim, shifted=shifted, rotated=rotated, instance_seed=instance_seed)
