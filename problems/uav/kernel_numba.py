"""The batched cost compiled with numba: the same function as :mod:`problems.uav.kernel_numpy`.

One pass per candidate over its m + 1 segments, with no temporary arrays, so that small batches (the
scouts of one wandering round) cost little more than their arithmetic. Tested against the numpy twin
to 1e-9 relative with the same feasibility. ``cache=True`` keeps the compiled code on disk, so only the
first run on a machine pays for compilation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from problems.uav.kernel_numpy import CostParams

_RAD_TO_DEG = 180.0 / math.pi
_TINY = np.finfo(np.float64).tiny


@njit(cache=True, nogil=True)
def _cost(
    Y,
    dx,
    threats,
    start_offset_deg,
    check_start,
    max_turn,
    min_seg,
    w_turn,
    w_len,
    w_threat,
    turn_scale,
    length_scale,
    floor,
    objective,
    violation,
    paper_cost,
):  # pragma: no cover - compiled
    n, m = Y.shape
    n_threats = threats.shape[0]
    for i in range(n):
        prev_y = 0.0
        prev_heading = 0.0
        turn_sum = 0.0
        length_sum = 0.0
        threat_exact = 0.0
        threat_clamped = 0.0
        v_turn = 0.0
        v_len = 0.0
        v_start = 0.0
        v_threat = 0.0
        for s in range(m + 1):
            y1 = Y[i, s] if s < m else 0.0
            dy = y1 - prev_y
            seg_len2 = dx * dx + dy * dy
            seg_len = math.sqrt(seg_len2)
            heading = math.atan2(dy, dx) * _RAD_TO_DEG
            if s == 0:
                if check_start:
                    a = (heading + start_offset_deg + 180.0) % 360.0 - 180.0
                    a = abs(a)
                    if a > max_turn:
                        v_start = (a - max_turn) / max_turn
            else:
                turn = abs(heading - prev_heading)
                turn_sum += turn
                if turn > max_turn:
                    v_turn += (turn - max_turn) / max_turn
            length_sum += seg_len
            if seg_len < min_seg:
                v_len += (min_seg - seg_len) / min_seg
            x0 = s * dx
            for j in range(n_threats):
                px = threats[j, 0] - x0
                py = threats[j, 1] - prev_y
                r = threats[j, 2]
                t = (px * dx + py * dy) / seg_len2
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
                d = math.hypot(px - t * dx, py - t * dy)
                threat_exact += r / d if d > 0.0 else math.inf
                threat_clamped += r / (d if d > floor else floor)
                if d <= r:
                    e = (r - d) / r
                    v_threat += e if e > _TINY else _TINY
            prev_y = y1
            prev_heading = heading
        v = v_turn + v_len + v_start + v_threat
        violation[i] = v
        objective[i] = (
            w_turn * turn_scale * turn_sum
            + w_len * length_scale * length_sum
            + w_threat * threat_clamped
        )
        paper_cost[i] = 0.2 * turn_sum + 0.3 * length_sum + 0.5 * threat_exact if v == 0.0 else math.inf


def evaluate_numba(
    Y: NDArray[np.float64], p: CostParams
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Objective, violation and literal paper cost of ``Y`` of shape ``(N, m)``, as the numpy twin."""
    n = Y.shape[0]
    objective = np.empty(n)
    violation = np.empty(n)
    paper_cost = np.empty(n)
    _cost(
        Y,
        p.seg_dx_m,
        p.threats,
        p.start_offset_deg,
        p.check_start_heading,
        p.max_turn_deg,
        p.min_segment_m,
        p.weight_turn,
        p.weight_length,
        p.weight_threat,
        p.turn_scale,
        p.length_scale,
        p.distance_floor_m,
        objective,
        violation,
        paper_cost,
    )
    return objective, violation, paper_cost
