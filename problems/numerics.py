"""Elementary functions that give the same bits on every CPU: ``cos_sin``, ``cos_sin_deg``, ``atan2``,
``dot2``.

numpy's float64 ``arctan2`` (and others) are dispatched by CPU (SVML on AVX-512 machines), a 1-D ``a @ b``
is a BLAS dot product whose kernel OpenBLAS picks by CPU, and glibc's libm takes FMA variants of ``sin``,
``cos`` and ``atan2`` on CPUs with FMA (numpy's float64 ``sin`` and ``cos`` and :mod:`math` call it).
The functions here use + - * / floor and comparisons only, which IEEE 754 rounds the same way
everywhere, so code that calls them instead gets the same bits on every CPU. Their error is within a few
units in the last place of the correctly rounded result. Scalars take a pure-Python path, arrays a numpy
one; the two give the same bits (tests/problems/uav/test_repro.py).

A neutral module: the UAV physics (:mod:`.uav.numerics` re-exports it, with numba's pinning) and the
toolkit's optimizers (WPA's direction coefficients) both import it. It imports nothing but numpy.
"""

from __future__ import annotations

import math
import os
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ENV_SWITCH", "SWITCH_VALUES", "atan2", "cos_sin", "cos_sin_deg", "dot2", "numba_switch"]

# The switch of numba's target (read by :mod:`.uav.numerics`, which pins it). It lives here so that the
# command line can refuse a bad value in one line before anything imports the UAV physics.
ENV_SWITCH = "METAOPT_NUMBA_CPU"
SWITCH_VALUES = ("baseline", "host")


def numba_switch() -> str:
    """``METAOPT_NUMBA_CPU`` from the environment, lower case (``baseline`` when unset or empty); a
    ValueError naming the bad value and the allowed ones otherwise."""
    choice = os.environ.get(ENV_SWITCH, "baseline").strip().lower() or "baseline"
    if choice not in SWITCH_VALUES:
        raise ValueError(f"{ENV_SWITCH}={os.environ[ENV_SWITCH]!r}: allowed values are "
                         f"{', '.join(SWITCH_VALUES)}")
    return choice


# Cephes (S. L. Moshier): sin and cos on [-pi/4, pi/4], atan on [0, 0.66] after reduction.
_SIN = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
        -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_COS = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
        2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)
_ATAN_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
           -1.228866684490136173410e2, -6.485021904942025371773e1)
_ATAN_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
           4.853903996359136964868e2, 1.945506571482613964425e2)
# pi/4 in three parts (their sum is pi/4 to about 100 bits), for the reduction of radians
_DP1, _DP2, _DP3 = 7.85398125648498535156e-1, 3.77489470793079817668e-8, 2.69515142907905952645e-15
_FOUR_OVER_PI = 1.27323954473516268615
_DEG_TO_RAD = math.pi / 180.0
_TAN_3PI_8 = 2.41421356237309504880
_MOREBITS = 6.123233995736765886130e-17


def _horner(coefs: tuple[float, ...], z: Any, monic: bool = False) -> Any:
    acc = z + coefs[0] if monic else coefs[0]
    for c in coefs[1:]:
        acc = acc * z + c
    return acc


def _poly_sin_cos(z: Any) -> tuple[Any, Any]:
    """sin and cos of ``|z| <= pi/4`` (floats or arrays): the same operations in the same order."""
    zz = z * z
    s = z + z * (zz * _horner(_SIN, zz))
    c = (1.0 - 0.5 * zz) + zz * zz * _horner(_COS, zz)
    return s, c


def _rotate(q: Any, s: Any, c: Any) -> tuple[Any, Any]:
    """(cos, sin) of ``q * 90 degrees + z`` from sin z and cos z, ``q`` in 0..3 (floats)."""
    # + 0.0 turns the -0.0 of a negated zero (cos 90 degrees) into 0.0 and changes nothing else
    if isinstance(q, np.ndarray):
        cos = np.select([q == 0, q == 1, q == 2], [c, -s, -c], s)
        sin = np.select([q == 0, q == 1, q == 2], [s, c, -s], -c)
        return cos + 0.0, sin + 0.0
    cos, sin = ((c, s), (-s, c), (-c, -s), (s, -c))[int(q)]
    return cos + 0.0, sin + 0.0


def _cos_sin_scalar(x: float) -> tuple[float, float]:
    if not math.isfinite(x):
        return math.nan, math.nan
    ax = abs(x)
    j = math.floor(ax * _FOUR_OVER_PI)
    j += j & 1  # even: the nearest multiple of pi/2 below or above
    y = float(j)
    z = ((ax - y * _DP1) - y * _DP2) - y * _DP3
    c, s = _rotate((j >> 1) & 3, *_poly_sin_cos(z))
    return c, math.copysign(1.0, x) * s


def _cos_sin_array(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    ax = np.abs(x)
    j = np.floor(ax * _FOUR_OVER_PI)
    j = j + np.mod(j, 2.0)
    z = ((ax - j * _DP1) - j * _DP2) - j * _DP3
    c, s = _rotate(np.mod(j * 0.5, 4.0), *_poly_sin_cos(z))
    return c, np.copysign(1.0, x) * s


def _cos_sin_deg_scalar(x: float) -> tuple[float, float]:
    if not math.isfinite(x):
        return math.nan, math.nan
    r = math.fmod(x, 360.0)  # exact
    q = math.floor(r / 90.0 + 0.5)
    z = (r - 90.0 * q) * _DEG_TO_RAD  # r - 90 q is exact: |z| <= pi/4
    s, c = _poly_sin_cos(z)
    return _rotate(q % 4, s, c)


def _cos_sin_deg_array(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r = np.fmod(x, 360.0)
    q = np.floor(r / 90.0 + 0.5)
    s, c = _poly_sin_cos((r - 90.0 * q) * _DEG_TO_RAD)
    return _rotate(np.mod(q, 4.0), s, c)


def _atan_scalar(x: float) -> float:
    ax = abs(x)
    if ax > _TAN_3PI_8:
        base, extra, xr = math.pi / 2, _MOREBITS, -1.0 / ax
    elif ax > 0.66:
        base, extra, xr = math.pi / 4, 0.5 * _MOREBITS, (ax - 1.0) / (ax + 1.0)
    else:
        base, extra, xr = 0.0, 0.0, ax
    z = xr * xr
    r = base + ((xr * (z * _horner(_ATAN_P, z) / _horner(_ATAN_Q, z, monic=True)) + xr) + extra)
    return math.copysign(r, x)


def _atan_array(x: NDArray[np.float64]) -> NDArray[np.float64]:
    ax = np.abs(x)
    big, mid = ax > _TAN_3PI_8, ax > 0.66
    with np.errstate(divide="ignore", invalid="ignore"):
        xr = np.where(big, -1.0 / ax, np.where(mid, (ax - 1.0) / (ax + 1.0), ax))
    base = np.where(big, math.pi / 2, np.where(mid, math.pi / 4, 0.0))
    extra = np.where(big, _MOREBITS, np.where(mid, 0.5 * _MOREBITS, 0.0))
    z = xr * xr
    r = base + ((xr * (z * _horner(_ATAN_P, z) / _horner(_ATAN_Q, z, monic=True)) + xr) + extra)
    return np.copysign(r, x)


def _atan2_scalar(y: float, x: float) -> float:
    if x == 0.0:
        return 0.0 if y == 0.0 else math.copysign(math.pi / 2, y)
    a = _atan_scalar(y / x)
    return a + math.copysign(math.pi, y) if x < 0.0 else a


def _atan2_array(y: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    zero = x == 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = _atan_array(y / np.where(zero, 1.0, x))
    a = np.where(x < 0.0, a + np.copysign(math.pi, y), a)
    return np.where(zero, np.where(y == 0.0, 0.0, np.copysign(math.pi / 2, y)), a)


def _is_scalar(*values: Any) -> bool:
    return all(isinstance(v, (int, float, np.floating, np.integer)) for v in values)


@overload
def cos_sin(angle_rad: float) -> tuple[float, float]: ...
@overload
def cos_sin(angle_rad: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def cos_sin(angle_rad: Any) -> Any:
    """``(cos, sin)`` of angles in radians, the same bits on every CPU (a float gives floats, an array
    arrays of its shape). Accurate to a few ulp for ``|angle| < 1e8`` rad."""
    if _is_scalar(angle_rad):
        return _cos_sin_scalar(float(angle_rad))
    return _cos_sin_array(np.asarray(angle_rad, dtype=np.float64))


@overload
def cos_sin_deg(angle_deg: float) -> tuple[float, float]: ...
@overload
def cos_sin_deg(angle_deg: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def cos_sin_deg(angle_deg: Any) -> Any:
    """``(cos, sin)`` of angles in degrees, the same bits on every CPU. The reduction to [-45, 45]
    degrees is exact, so whole multiples of 90 degrees give exact 0 and +-1."""
    if _is_scalar(angle_deg):
        return _cos_sin_deg_scalar(float(angle_deg))
    return _cos_sin_deg_array(np.asarray(angle_deg, dtype=np.float64))


@overload
def atan2(y: float, x: float) -> float: ...
@overload
def atan2(y: ArrayLike, x: ArrayLike) -> NDArray[np.float64]: ...
def atan2(y: Any, x: Any) -> Any:
    """The angle of the vector ``(x, y)`` in radians, in ``[-pi, pi]`` (broadcasting like
    ``np.arctan2``), the same bits on every CPU; ``atan2(0, 0) = 0``."""
    if _is_scalar(y, x):
        return _atan2_scalar(float(y), float(x))
    yy, xx = np.broadcast_arrays(np.asarray(y, dtype=np.float64), np.asarray(x, dtype=np.float64))
    return _atan2_array(yy, xx)


def dot2(a: ArrayLike, b: ArrayLike) -> float:
    """``a[0] b[0] + a[1] b[1]`` of two 2-vectors, without BLAS (whose kernel differs by CPU)."""
    return float(a[0]) * float(b[0]) + float(a[1]) * float(b[1])  # type: ignore[index]


