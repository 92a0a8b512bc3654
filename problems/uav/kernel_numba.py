"""The batched cost compiled with numba: the same function as :mod:`metaopt.problems.uav.kernel_numpy`.

Tested against the numpy twin (same values to 1e-9 relative, same feasibility) for every encoding and
threat model. What makes it fast:

- segment-major loops with the candidates innermost, over contiguous scratch rows, so LLVM vectorises
  the distance, length and violation arithmetic across candidates;
- a branch-free arctangent (Cephes' rational approximation, within 2.3e-16 of ``math.atan``) so the
  heading loop vectorises too; numba calls libm's atan one value at a time otherwise;
- one packed parameter array instead of a dozen scalars, which keeps the dispatch cost of a call (it
  matters for the scouts' small batches) at a few microseconds;
- ``cache=True``: the compiled code is kept on disk, so only the first run on a machine compiles.

Compiled, like every numba function of the package, for the baseline CPU that :mod:`.numerics` pins
before anything compiles: the same machine code, hence the same bits, on every CPU (the start heading's
cosine and sine come from :mod:`.numerics`, not libm), and cache entries that any machine can load
(numba keys them by target). ``contract`` in the fast-math flags is inert
there (the baseline has no FMA); it matters only when ``METAOPT_NUMBA_CPU=host`` lifts the pin.

The literal cost reuses the clamped threat term: it is finite only where every constrained d > r, and the
problem guarantees ``distance_floor_m < r``, so the clamp is inactive there.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from . import numerics
from .kernel_numpy import EQUAL_STEP, RISK, ROBUST, STATIC, CostParams

_RAD_TO_DEG = 180.0 / math.pi
_DEG_TO_RAD = math.pi / 180.0
_TINY = float(np.finfo(np.float64).tiny)
_TAN_3PI_8 = 2.41421356237309504880
_MOREBITS = 6.123233995736765886130e-17
_FASTMATH = {"contract", "arcp", "nsz"}  # no nnan/ninf: the literal cost is +inf on purpose

# Slots of the packed parameter array (see prepare()).
(_ENC, _MODE, _DX, _END_X, _STEP, _PSI0, _SPEED, _SX, _SY, _COS, _SIN, _HALF, _START_OFF, _CHECK_START,
 _MAX_TURN, _MIN_SEG, _W_TURN, _W_LEN, _W_THREAT, _TURN_SCALE, _LEN_SCALE, _FLOOR,
 _COS_PSI0, _SIN_PSI0) = range(24)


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


@njit(inline="always", fastmath=_FASTMATH)
def _atan2(y, x):  # pragma: no cover - compiled
    ax = abs(x)
    a = _atan(y / (x if ax > 0.0 else 1.0))
    a = a if ax > 0.0 else (math.copysign(math.pi / 2, y) if y != 0.0 else 0.0)
    return a + (math.copysign(math.pi, y) if x < 0.0 else 0.0)


@njit(inline="always", fastmath=_FASTMATH)
def _sincos(x):  # pragma: no cover - compiled
    # sin and cos of |x| <= pi from Taylor series of the half angle (|h| <= pi/2: the degree-21 terms
    # leave less than 1e-17), then the double-angle formulas; vectorises, where libm's calls do not.
    h = 0.5 * x
    z = h * h
    s = h * (1.0 + z * (-1.0 / 6 + z * (1.0 / 120 + z * (-1.0 / 5040 + z * (1.0 / 362880 + z * (
        -1.0 / 39916800 + z * (1.0 / 6227020800 + z * (-1.0 / 1307674368000 + z * (
            1.0 / 355687428096000 + z * (-1.0 / 121645100408832000 + z / 51090942171709440000.0))))))))))
    c = 1.0 + z * (-0.5 + z * (1.0 / 24 + z * (-1.0 / 720 + z * (1.0 / 40320 + z * (-1.0 / 3628800 + z * (
        1.0 / 479001600 + z * (-1.0 / 87178291200 + z * (1.0 / 20922789888000 + z * (
            -1.0 / 6402373705728000 + z / 2432902008176640000.0)))))))))
    return 2.0 * s * c, 1.0 - 2.0 * s * s


@njit(inline="always", fastmath=_FASTMATH)
def _wrap_abs_deg(a):  # pragma: no cover - compiled
    return abs(a - 360.0 * math.floor((a + 180.0) / 360.0))


@njit(inline="always", fastmath=_FASTMATH)
def _deviation(dev, j, tau):  # pragma: no cover - compiled
    # The robust bound sampled at whole seconds, linearly interpolated (the table covers every plan).
    last = dev.shape[1] - 1
    k = min(int(tau), last - 1)
    frac = tau - k
    return dev[j, k] + frac * (dev[j, k + 1] - dev[j, k])


@njit(inline="always", fastmath=_FASTMATH)
def _threat_segment(xa, ya, xb, yb, ta, tb, j, threats, vel, dev, mode, constrained, floor,
                    threat_sum, viol, n):  # pragma: no cover - compiled
    # One segment per candidate, from (xa, ya) at time ta to (xb, yb) at tb, against moving threat j:
    # the closest approach of the two linear motions, less the robust bound where asked.
    cx = threats[j, 0]
    cy = threats[j, 1]
    r = threats[j, 2]
    ux = vel[j, 0]
    uy = vel[j, 1]
    inv_r = 1.0 / r
    for i in range(n):
        ax = xa[i] - (cx + ux * ta[i])
        ay = ya[i] - (cy + uy * ta[i])
        wx = xb[i] - (cx + ux * tb[i]) - ax
        wy = yb[i] - (cy + uy * tb[i]) - ay
        ww = max(wx * wx + wy * wy, _TINY)
        t = min(max(-(ax * wx + ay * wy) / ww, 0.0), 1.0)
        ex = ax + t * wx
        ey = ay + t * wy
        dist = math.sqrt(ex * ex + ey * ey)
        if mode == ROBUST:
            dist -= _deviation(dev, j, tb[i])
        threat_sum[i] += r / max(dist, floor)
        if constrained:
            viol[i] += max((r - dist) * inv_r, _TINY) if dist <= r else 0.0


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath=_FASTMATH)
def _cost_equal_step(Y, threats, vel, dev, prm, out):  # pragma: no cover - compiled
    mode = int(prm[_MODE])
    constrained = mode != RISK  # under risk the threats are the risk check's
    dx = prm[_DX]
    speed = prm[_SPEED]
    start_offset = prm[_START_OFF]
    check_start = prm[_CHECK_START] != 0.0
    max_turn = prm[_MAX_TURN]
    min_seg = prm[_MIN_SEG]
    w_turn = prm[_W_TURN] * prm[_TURN_SCALE]
    w_len = prm[_W_LEN] * prm[_LEN_SCALE]
    w_threat = prm[_W_THREAT]
    floor = prm[_FLOOR]
    n, m = Y.shape
    n_threats = threats.shape[0]
    inv_dx = 1.0 / dx
    dx2 = dx * dx
    inv_turn = 1.0 / max_turn
    inv_seg = 1.0 / min_seg
    inv_speed = 1.0 / speed

    # Lateral offsets of S, P_1..P_m, E, one contiguous row per station.
    yt = np.zeros((m + 2, n))
    for i in range(n):
        for s in range(m):
            yt[s + 1, i] = Y[i, s]
    acc = np.zeros((4, n))  # turn sum (deg), length sum (m), threat sum, violation
    turn_sum, length_sum, threat_sum, viol = acc[0], acc[1], acc[2], acc[3]
    work = np.empty((8, n))
    dy, inv_len2, heading, prev_heading = work[0], work[1], work[2], work[3]
    xa, xb, ta, tb = work[4], work[5], work[6], work[7]

    for s in range(m + 1):
        y0 = yt[s]
        y1 = yt[s + 1]
        for i in range(n):
            d = y1[i] - y0[i]
            dy[i] = d
            len2 = dx2 + d * d
            seg_len = math.sqrt(len2)
            ta[i] = length_sum[i] * inv_speed
            length_sum[i] += seg_len
            tb[i] = length_sum[i] * inv_speed
            viol[i] += max(min_seg - seg_len, 0.0) * inv_seg
            inv_len2[i] = 1.0 / len2
        for i in range(n):
            heading[i] = _atan(dy[i] * inv_dx) * _RAD_TO_DEG
        if s == 0:
            if check_start:
                for i in range(n):
                    viol[i] += max(_wrap_abs_deg(heading[i] + start_offset) - max_turn, 0.0) * inv_turn
        else:
            for i in range(n):
                turn = abs(heading[i] - prev_heading[i])
                turn_sum[i] += turn
                viol[i] += max(turn - max_turn, 0.0) * inv_turn
        prev_heading[:] = heading
        x0 = s * dx
        if mode == STATIC:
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
        else:
            x1 = prm[_END_X] if s == m else (s + 1) * dx
            xa[:] = x0
            xb[:] = x1
            for j in range(n_threats):
                _threat_segment(xa, y0, xb, y1, ta, tb, j, threats, vel, dev, mode, constrained, floor,
                                threat_sum, viol, n)

    for i in range(n):
        out[0, i] = w_turn * turn_sum[i] + w_len * length_sum[i] + w_threat * threat_sum[i]
        out[1, i] = viol[i]
        out[2, i] = (0.2 * turn_sum[i] + 0.3 * length_sum[i] + 0.5 * threat_sum[i]
                     if viol[i] == 0.0 else math.inf)


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy", fastmath=_FASTMATH)
def _cost_heading(Y, threats, vel, dev, prm, out):  # pragma: no cover - compiled
    mode = int(prm[_MODE])
    constrained = mode != RISK
    step = prm[_STEP]
    speed = prm[_SPEED]
    sx, sy, c, s_ = prm[_SX], prm[_SY], prm[_COS], prm[_SIN]
    half = prm[_HALF]
    end_x = prm[_END_X]
    w_turn = prm[_W_TURN] * prm[_TURN_SCALE]
    w_len = prm[_W_LEN] * prm[_LEN_SCALE]
    w_threat = prm[_W_THREAT]
    floor = prm[_FLOOR]
    n, m = Y.shape
    n_threats = threats.shape[0]
    inv_speed = 1.0 / speed
    inv_half = 1.0 / half
    step_time = step * inv_speed

    acc = np.zeros((4, n))  # turn sum (deg), length sum (m), threat sum, violation
    turn_sum, length_sum, threat_sum, viol = acc[0], acc[1], acc[2], acc[3]
    work = np.empty((10, n))
    xa, ya, xb, yb, ta, tb, psi = work[0], work[1], work[2], work[3], work[4], work[5], work[6]
    cos_psi, sin_psi, zero = work[7], work[8], work[9]
    zero[:] = 0.0
    psi[:] = prm[_PSI0]
    cos_psi[:] = prm[_COS_PSI0]  # computed in prepare(): libm's cos differs by CPU
    sin_psi[:] = prm[_SIN_PSI0]
    xa[:] = 0.0
    ya[:] = 0.0
    ta[:] = 0.0

    for k in range(m):
        for i in range(n):
            u = Y[i, k]
            if k > 0:
                turn_sum[i] += abs(u)
            su, cu = _sincos(u * _DEG_TO_RAD)  # the heading turns by u: rotate its unit vector
            cp = cos_psi[i] * cu - sin_psi[i] * su
            sp = sin_psi[i] * cu + cos_psi[i] * su
            cos_psi[i] = cp
            sin_psi[i] = sp
            psi[i] += u * _DEG_TO_RAD
            xb[i] = xa[i] + step * cp
            yb[i] = ya[i] + step * sp
            tb[i] = ta[i] + step_time
            wx = sx + c * xb[i] - s_ * yb[i]
            wy = sy + s_ * xb[i] + c * yb[i]
            ox = max(abs(wx) - half, 0.0)
            oy = max(abs(wy) - half, 0.0)
            viol[i] += math.sqrt(ox * ox + oy * oy) * inv_half
        for j in range(n_threats):
            _threat_segment(xa, ya, xb, yb, ta, tb, j, threats, vel, dev, mode, constrained, floor,
                            threat_sum, viol, n)
        xa[:] = xb
        ya[:] = yb
        ta[:] = tb
    # The last leg to E: cost still to go, without constraints.
    for i in range(n):
        ex = end_x - xa[i]
        ey = -ya[i]
        leg = math.sqrt(ex * ex + ey * ey)
        turn_sum[i] += _wrap_abs_deg((_atan2(ey, ex) - psi[i]) * _RAD_TO_DEG)
        length_sum[i] += step * m + leg
        xb[i] = end_x
        yb[i] = 0.0
        tb[i] = ta[i] + leg * inv_speed
    for j in range(n_threats):
        _threat_segment(xa, ya, xb, yb, ta, tb, j, threats, vel, dev, mode, False, floor,
                        threat_sum, zero, n)

    for i in range(n):
        out[0, i] = w_turn * turn_sum[i] + w_len * length_sum[i] + w_threat * threat_sum[i]
        out[1, i] = viol[i]
        out[2, i] = (0.2 * turn_sum[i] + 0.3 * length_sum[i] + 0.5 * threat_sum[i]
                     if viol[i] == 0.0 else math.inf)


def prepare(p: CostParams) -> tuple[NDArray[np.float64], ...]:
    """Pack the parameters once per problem: threats ``(J, 3)``, velocities ``(J, 2)``, deviation
    table ``(J, K)`` and the scalars."""
    packed = np.array([
        p.encoding, p.threat_mode, p.seg_dx_m, p.end_x_m, p.step_m, p.start_heading_rad, p.uav_speed_m_s,
        *p.frame, p.half_width_m, p.start_offset_deg, float(p.check_start_heading), p.max_turn_deg,
        p.min_segment_m, p.weight_turn, p.weight_length, p.weight_threat, p.turn_scale, p.length_scale,
        p.distance_floor_m, *numerics.cos_sin(p.start_heading_rad),
    ], dtype=np.float64)
    dev = p.deviation
    if dev.ndim != 2 or dev.shape[1] < 2:
        dev = np.zeros((len(p.threats), 2))
    return (np.ascontiguousarray(p.threats, dtype=np.float64),
            np.ascontiguousarray(p.threat_velocity, dtype=np.float64),
            np.ascontiguousarray(dev, dtype=np.float64), packed)


def evaluate(
    Y: NDArray[np.float64], prepared: tuple[NDArray[np.float64], ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Objective, violation and literal paper cost of ``Y`` ``(N, m)``, each ``(N,)``."""
    threats, vel, dev, packed = prepared
    out = np.empty((3, Y.shape[0]))
    if packed[_ENC] == EQUAL_STEP:
        _cost_equal_step(Y, threats, vel, dev, packed, out)
    else:
        _cost_heading(Y, threats, vel, dev, packed, out)
    return out[0], out[1], out[2]
