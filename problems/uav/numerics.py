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

The pin covers the machine code numba generates. Inside it ``math.sqrt`` (correctly rounded by IEEE
754), ``math.floor`` and ``abs`` (exact) give the same bits whatever code computes them; ``math.sin``,
``math.cos``, ``math.atan2``, ``math.exp`` and the like compile to calls into libm (the third layer),
which the pin does not cover, so compiled code on a mission's path takes such values from its caller.
For everything else there are the deterministic functions of :mod:`metaopt.problems.numerics`
(:func:`cos_sin`, :func:`cos_sin_deg`, :func:`atan2`, :func:`dot2`), re-exported here: a path that
decides a mission calls them instead of numpy's or libm's and gets the same bits on every CPU.

:func:`numeric_settings` reports what is in force, for a run's result.json. ``METAOPT_NUMBA_CPU=host``
in the environment (read at import) leaves numba's target alone, for speed over reproducibility.
"""

from __future__ import annotations

import functools
import os
import platform
import sys
from typing import Any

import numpy as np

from ..numerics import ENV_SWITCH, atan2, cos_sin, cos_sin_deg, dot2, numba_switch

__all__ = ["BASELINE_CPU", "ENV_SWITCH", "atan2", "cos_sin", "cos_sin_deg", "dot2", "numeric_settings"]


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


def _pin_numba_target() -> dict[str, Any]:
    """Point numba at the baseline target before its code generator exists; say what happened."""
    if numba_switch() == "host":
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
