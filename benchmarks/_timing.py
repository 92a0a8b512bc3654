"""Kernel against kernel on a shared machine: the timing loop the benchmark scripts share."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from typing import Any


def alternating_rates(problems: Mapping[str, Any], Y: Any, repeats: int,
                      calls: Callable[[str], int]) -> tuple[float, float, float]:
    """Evaluations per second of ``problems["numpy"]`` and ``problems["numba"]`` on the batch ``Y``.

    The kernels are timed alternately, repeat by repeat (``calls(kernel)`` evaluations of ``Y`` each), so
    that both see the same machine load; each is warmed up first. Returns the medians of numpy's and
    numba's rates and the median of the per-repeat ratios numba / numpy.
    """
    batch = len(Y)
    rates: dict[str, list[float]] = {"numpy": [], "numba": []}
    for prob in problems.values():
        prob.evaluate(Y[:10])
    for _ in range(repeats):
        for kernel in ("numpy", "numba"):
            n = calls(kernel)
            t0 = time.perf_counter()
            for _ in range(n):
                problems[kernel].evaluate(Y)
            rates[kernel].append(batch * n / (time.perf_counter() - t0))
    ratios = [b / a for a, b in zip(rates["numpy"], rates["numba"], strict=True)]
    return statistics.median(rates["numpy"]), statistics.median(rates["numba"]), statistics.median(ratios)
