"""The numeric settings that decide a mission's last bits: fixed where they can be, reported always.

Two x86-64 machines running the same packages can still compute different floating-point results, and a
mission amplifies any last-bit difference into another flight (docs/reproducibility.md has the
measurements). Three layers pick their code by the CPU they run on:

- numba compiles for the host CPU by default, so a kernel with ``fastmath`` contraction uses fused
  multiply-adds where the CPU has them. Importing this package therefore pins numba's target to the
  architecture's baseline (:data:`BASELINE_CPU`, no extra features: on x86-64, SSE2 without FMA)
  before anything is compiled, for every numba function of the process, present and future. The
  on-disk cache keys each entry by the target (numba's ``magic_tuple``), so entries of other targets
  are never loaded in its place.
- numpy dispatches some float64 functions by CPU: on AVX-512 machines ``arctan2``, ``arctan``, ``exp``,
  ``log``, ``power`` and more use SVML, elsewhere other code; OpenBLAS picks its kernels by CPU too (a
  1-D ``a @ b`` is a BLAS dot product). Neither can be switched once numpy is loaded.
- glibc's libm selects FMA variants of ``sin``, ``cos``, ``atan2``, ``exp``, ``log``, ``pow`` on CPUs
  with FMA (numpy's float64 ``sin`` and ``cos`` and Python's :mod:`math` call it).

Hence the functions below (:func:`cos_sin`, :func:`cos_sin_deg`, :func:`atan2`, :func:`dot2`): written
with + - * / floor and comparisons only, which IEEE 754 rounds the same way everywhere, so a path that
decides a mission and calls them instead of numpy's or libm's gets the same bits on every CPU. Their
error is within a few units in the last place of the correctly rounded result. Scalars take a
pure-Python path, arrays a numpy one; the two give the same bits (tested).

:func:`numeric_settings` reports what is in force, for a run's result.json. ``METAOPT_NUMBA_CPU=host``
in the environment (read at import) leaves numba's target alone, for speed over reproducibility.
"""

from __future__ import annotations

import functools
import math
import os
import platform
import sys
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _umath() -> Any:
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as mu  # type: ignore[no-redef]
    return mu


X86 = platform.machine().lower() in ("x86_64", "amd64")
# LLVM's generic model of the architecture, with none of the host's features: on x86-64 that is SSE2
# without FMA, which every x86-64 CPU runs. x86-64-v2 computes the same bits and was not faster here
# (docs/reproducibility.md); arm64's generic model has FMA, so there contraction still fuses, the same
# way on every arm64 CPU.
BASELINE_CPU = "generic"
ENV_SWITCH = "METAOPT_NUMBA_CPU"
_SWITCH_VALUES = ("baseline", "host")


def _pin_numba_target() -> dict[str, Any]:
    """Point numba at the baseline target before its code generator exists; say what happened."""
    choice = os.environ.get(ENV_SWITCH, "baseline").strip().lower() or "baseline"
    if choice not in _SWITCH_VALUES:
        raise ValueError(f"{ENV_SWITCH}={os.environ[ENV_SWITCH]!r}: allowed values are "
                         f"{', '.join(_SWITCH_VALUES)}")
    if choice == "host":
        return {"pinned": False, "reason": f"{ENV_SWITCH}=host"}
    if "numba" in sys.modules:
        from numba.core.registry import cpu_target

        # The target machine is built with the first compiled function's context. Once it exists, a
        # changed config would only relabel its cache entries (numba keys them by the config's CPU
        # name), so leave everything as it is and report it.
        if "_toplevel_target_context" in vars(cpu_target):
            return {"pinned": False, "reason": "numba had compiled code before this package was imported"}
    os.environ["NUMBA_CPU_NAME"] = BASELINE_CPU
    os.environ["NUMBA_CPU_FEATURES"] = ""  # the named CPU's own features, none of the host's
    if "numba" in sys.modules:
        from numba.core import config

        config.reload_config()
    return {"pinned": True, "reason": None}


_PIN = _pin_numba_target()


# -- deterministic elementary functions --------------------------------------------------------------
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


# -- what is in force ----------------------------------------------------------------------------------
@functools.cache
def _compiled_code_probe() -> dict[str, Any]:
    """Compile a loop of ``a * b + c`` with contraction allowed and read its machine code: whether the
    target fuses it (FMA) and the widest vector registers it uses."""
    from numba import njit

    @njit(fastmath={"contract"}, cache=False)
    def axpy(a, b, c, out):  # pragma: no cover - compiled
        for i in range(a.shape[0]):
            out[i] = a[i] * b[i] + c[i]

    v = np.ones(64)
    axpy(v, v, v, np.empty(64))
    asm = next(iter(axpy.inspect_asm().values())).lower()
    fused = any(op in asm for op in ("vfmadd", "vfmsub", "vfnmadd", "fmadd", "fmla"))
    width = 512 if "zmm" in asm else 256 if "ymm" in asm else 128
    return {"fma_contraction": fused, "vector_bits": width}


def _numpy_dispatch() -> dict[str, Any]:
    mu = _umath()
    features = mu.__cpu_features__
    dispatch = list(mu.__cpu_dispatch__)
    return {
        "version": np.__version__,
        "baseline": list(mu.__cpu_baseline__),
        "dispatch_in_use": [f for f in dispatch if features.get(f)],
        "dispatch_off": [f for f in dispatch if not features.get(f)],
        "NPY_DISABLE_CPU_FEATURES": os.environ.get("NPY_DISABLE_CPU_FEATURES"),
    }


def _blas() -> dict[str, Any]:
    """The BLAS libraries loaded (numpy's and scipy's each bring an OpenBLAS) and the kernel each chose."""
    core = os.environ.get("OPENBLAS_CORETYPE")
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return {"libraries": None, "note": "threadpoolctl is not installed", "OPENBLAS_CORETYPE": core}
    libs = [{"library": lib.get("internal_api"), "version": lib.get("version"),
             "kernel": lib.get("architecture"), "file": os.path.basename(lib.get("filepath", ""))}
            for lib in threadpool_info() if lib.get("user_api") == "blas"]
    # in a stable order: threadpoolctl lists them as the process happened to load them
    return {"libraries": sorted(libs, key=lambda lib: str(lib.get("file"))), "OPENBLAS_CORETYPE": core}


def _libm(host_features: str) -> dict[str, Any]:
    name, version = platform.libc_ver()
    flags = set(host_features.split(","))
    tunables = os.environ.get("GLIBC_TUNABLES", "")
    # glibc takes its FMA variants when the CPU has FMA and AVX2, unless the tunables hide them
    fma = (name == "glibc" and {"+fma", "+avx2"} <= flags
           and not any(f"-{k}" in tunables for k in ("FMA", "AVX2")))
    return {"library": f"{name} {version}".strip() or None, "fma_variants": fma,
            "GLIBC_TUNABLES": tunables or None}


def numeric_settings(probe: bool = True) -> dict[str, Any]:
    """The numeric settings in force in this process, JSON-ready: numba's target (pinned or not, CPU
    name and features, whether it has FMA, and with ``probe`` what its code does: FMA contraction,
    widest vectors), numpy's CPU dispatch in use, the BLAS kernels and libm. ``probe`` compiles a tiny
    function once per process: about 0.5 s on a loaded two-core machine with numba already in use,
    where the report without it takes a few tens of milliseconds."""
    import llvmlite
    import llvmlite.binding as ll
    import numba
    from numba.core import config

    host_features = ll.get_host_cpu_features().flatten()
    try:  # what the code generator was built with, if it exists (numba's own attribute)
        from numba.core.registry import cpu_target

        built = vars(cpu_target).get("_toplevel_target_context")
        features = built.codegen()._tm_features if built is not None else None
    except AttributeError:
        features = None
    if features is None:
        features = host_features if config.CPU_FEATURES is None else config.CPU_FEATURES
    nb: dict[str, Any] = {
        "version": numba.__version__,
        "llvmlite": llvmlite.__version__,
        "llvm": ".".join(map(str, ll.llvm_version_info)),
        "pinned": _PIN["pinned"],
        "not_pinned_because": _PIN["reason"],
        "target_cpu": config.CPU_NAME or ll.get_host_cpu_name(),
        # enabled features only ([] with a named CPU: that CPU's own set)
        "target_features": [f[1:] for f in features.split(",") if f.startswith("+")],
        "host_cpu": ll.get_host_cpu_name(),
    }
    enabled = set(nb["target_features"])
    # whether the target has fused multiply-add (known when pinned or with explicit features)
    nb["fma_in_target"] = (False if _PIN["pinned"] and X86
                           else bool(enabled & {"fma", "fma4", "avx512f"}) if enabled else None)
    if probe:
        nb.update(_compiled_code_probe())
    return {"numba": nb, "numpy": _numpy_dispatch(), "blas": _blas(), "libm": _libm(host_features)}
