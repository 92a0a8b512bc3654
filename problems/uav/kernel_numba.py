"""The batched cost compiled with numba: the same function as :mod:`problems.uav.kernel_numpy`.

Tested against the numpy twin (same values to 1e-9 relative, same feasibility). What makes it fast:

- segment-major loops with the candidates innermost, over contiguous scratch rows, so LLVM vectorises
  the distance, length and violation arithmetic across candidates;
- a branch-free arctangent (Cephes' rational approximation, within 2.3e-16 of ``math.atan``) so the
  heading loop vectorises too; numba calls libm's atan one value at a time otherwise;
- one packed parameter array instead of a dozen scalars, which keeps the dispatch cost of a call (it
  matters for the scouts' small batches) at a few microseconds;
- ``cache=True``: the compiled code is kept on disk, so only the first run on a machine compiles.

The literal cost reuses the clamped threat term: it is finite only where every d > r, and the problem
guarantees ``distance_floor_m < r``, so the clamp is inactive there.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from problems.uav.kernel_numpy import CostParams

_RAD_TO_DEG = 180.0 / math.pi
_TINY = float(np.finfo(np.float64).tiny)
_TAN_3PI_8 = 2.41421356237309504880
_MOREBITS = 6.123233995736765886130e-17
_FASTMATH = {"contract", "arcp", "nsz"}  # no nnan/ninf: the literal cost is +inf on purpose


@njit(inline="always", fastmath=_FASTMATH)
def _atan(x0):  # pragma: no cover - compiled
    # Cephes atan: reduce |x| to [0, 0.66] via pi/2 - atan(1/x) or pi/4 + atan((x-1)/(x+1)), then a
    # degree 4/5 rational in x^2. Written with selects only, so it vectorises.
    x = abs(x0)
    big = x > _TAN_3PI_8
    mid = x > 0.66
    xb = -1.0 / (x if big else 1.0)
    xm = (x - 1.0) / (x + 1.0)
    xr = xb if big else (xm if mid else x)
    y = math.pi / 2 if big else (math.pi / 4 if mid else 0.0)
    extra = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = xr * xr
    p = (((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z
          - 7.500855792314704667340e1) * z - 1.228866684490136173410e2) * z - 6.485021904942025371773e1
    q = ((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z
          + 4.328810604912902668951e2) * z + 4.853903996359136964868e2) * z + 1.945506571482613964425e2
    y = y + (xr * (z * p / q) + xr + extra)
    return -y if x0 < 0.0 else y


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath=_FASTMATH)
def _cost(Y, threats, prm, out):  # pragma: no cover - compiled
    dx = prm[0]
    start_offset = prm[1]
    check_start = prm[2] != 0.0
    max_turn = prm[3]
    min_seg = prm[4]
    w_turn = prm[5] * prm[8]
    w_len = prm[6] * prm[9]
    w_threat = prm[7]
    floor = prm[10]
    n, m = Y.shape
    n_threats = threats.shape[0]
    inv_dx = 1.0 / dx
    dx2 = dx * dx
    inv_turn = 1.0 / max_turn
    inv_seg = 1.0 / min_seg

    # Lateral offsets of S, P_1..P_m, T, one contiguous row per station.
    yt = np.zeros((m + 2, n))
    for i in range(n):
        for s in range(m):
            yt[s + 1, i] = Y[i, s]
    acc = np.zeros((4, n))  # turn sum (deg), length sum (m), threat sum, violation
    turn_sum, length_sum, threat_sum, viol = acc[0], acc[1], acc[2], acc[3]
    work = np.empty((4, n))
    dy, inv_len2, heading, prev_heading = work[0], work[1], work[2], work[3]

    for s in range(m + 1):
        y0 = yt[s]
        y1 = yt[s + 1]
        for i in range(n):
            d = y1[i] - y0[i]
            dy[i] = d
            len2 = dx2 + d * d
            seg_len = math.sqrt(len2)
            length_sum[i] += seg_len
            viol[i] += max(min_seg - seg_len, 0.0) * inv_seg
            inv_len2[i] = 1.0 / len2
        for i in range(n):
            heading[i] = _atan(dy[i] * inv_dx) * _RAD_TO_DEG
        if s == 0:
            if check_start:
                for i in range(n):
                    a = heading[i] + start_offset
                    a = abs(a - 360.0 * math.floor((a + 180.0) / 360.0))
                    viol[i] += max(a - max_turn, 0.0) * inv_turn
        else:
            for i in range(n):
                turn = abs(heading[i] - prev_heading[i])
                turn_sum[i] += turn
                viol[i] += max(turn - max_turn, 0.0) * inv_turn
        prev_heading[:] = heading
        x0 = s * dx
        for j in range(n_threats):
            px = threats[j, 0] - x0
            cy = threats[j, 1]
            r = threats[j, 2]
            inv_r = 1.0 / r
            for i in range(n):
                py = cy - y0[i]
                t = min(max((px * dx + py * dy[i]) * inv_len2[i], 0.0), 1.0)
                ex = px - t * dx
                ey = py - t * dy[i]
                dist = math.sqrt(ex * ex + ey * ey)
                threat_sum[i] += r / max(dist, floor)
                # d == r is already a breach (eq. 5 is strict): each breach adds at least TINY.
                viol[i] += max((r - dist) * inv_r, _TINY) if dist <= r else 0.0

    for i in range(n):
        out[0, i] = w_turn * turn_sum[i] + w_len * length_sum[i] + w_threat * threat_sum[i]
        out[1, i] = viol[i]
        out[2, i] = (0.2 * turn_sum[i] + 0.3 * length_sum[i] + 0.5 * threat_sum[i]
                     if viol[i] == 0.0 else math.inf)


def prepare(p: CostParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pack the parameters once per problem: ``(threats (J, 3), scalars (11,))``."""
    packed = np.array([
        p.seg_dx_m, p.start_offset_deg, float(p.check_start_heading), p.max_turn_deg, p.min_segment_m,
        p.weight_turn, p.weight_length, p.weight_threat, p.turn_scale, p.length_scale,
        p.distance_floor_m,
    ])
    return np.ascontiguousarray(p.threats, dtype=np.float64), packed


def evaluate(
    Y: NDArray[np.float64], prepared: tuple[NDArray[np.float64], NDArray[np.float64]]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Objective, violation and literal paper cost of ``Y`` ``(N, m)``, each ``(N,)``."""
    out = np.empty((3, Y.shape[0]))
    _cost(Y, prepared[0], prepared[1], out)
    return out[0], out[1], out[2]
