"""The batched cost of the 2D equal-step encoding, in plain vectorised numpy (SPEC section 4).

This is the reference implementation: readable, and the one the compiled kernel is tested against. Both
work in the plan frame, where the stations are equally spaced along x' and a path is given by its lateral
offsets alone, so no rotation is done per candidate.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


class CostParams(NamedTuple):
    """Everything the kernel needs besides the candidates, in the plan frame.

    ``threats`` has shape ``(J, 3)``: frame x', frame y', radius, metres. Angles are degrees.
    """

    seg_dx_m: float
    threats: NDArray[np.float64]
    start_offset_deg: float  # world heading of the frame axis minus the current track angle
    check_start_heading: bool
    max_turn_deg: float
    min_segment_m: float
    weight_turn: float
    weight_length: float
    weight_threat: float
    turn_scale: float  # multiplies degrees in the objective (1, pi/180, or 1/limit when normalised)
    length_scale: float  # multiplies metres in the objective (1, or 1/|ST| when normalised)
    distance_floor_m: float  # d is clamped to at least this in the objective, so it stays finite


def evaluate_numpy(
    Y: NDArray[np.float64], p: CostParams
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Objective, violation and literal paper cost of ``Y`` of shape ``(N, m)``; each result is ``(N,)``.

    The literal cost is eq. 8 in degrees and metres where every constraint holds and ``inf`` elsewhere;
    the violation is 0 exactly where it is finite.
    """
    n, m = Y.shape
    zeros = np.zeros((n, 1))
    yp = np.concatenate([zeros, Y, zeros], axis=1)  # (N, m+2): S, P_1..P_m, T
    dy = np.diff(yp, axis=1)  # (N, m+1)
    dx = p.seg_dx_m
    seg_len2 = dx * dx + dy * dy
    seg_len = np.sqrt(seg_len2)
    # In the plan frame every segment moves forward along x', so headings lie in (-90, 90) degrees and
    # their differences need no wrapping.
    heading_deg = np.degrees(np.arctan2(dy, dx))
    turn_deg = np.abs(np.diff(heading_deg, axis=1))  # (N, m)

    turn_sum = turn_deg.sum(axis=1)
    length_sum = seg_len.sum(axis=1)

    violation = (np.maximum(turn_deg - p.max_turn_deg, 0.0) / p.max_turn_deg).sum(axis=1)
    violation += (np.maximum(p.min_segment_m - seg_len, 0.0) / p.min_segment_m).sum(axis=1)
    if p.check_start_heading:
        start_turn = np.abs((heading_deg[:, 0] + p.start_offset_deg + 180.0) % 360.0 - 180.0)
        violation += np.maximum(start_turn - p.max_turn_deg, 0.0) / p.max_turn_deg

    threat_sum = np.zeros(n)
    threat_sum_clamped = np.zeros(n)
    x0 = np.arange(m + 1) * dx  # segment start x' (m+1,)
    tiny = np.finfo(float).tiny
    for cx, cy, r in p.threats:
        px = cx - x0  # (m+1,)
        py = cy - yp[:, :-1]  # (N, m+1)
        t = np.clip((px * dx + py * dy) / seg_len2, 0.0, 1.0)
        d = np.hypot(px - t * dx, py - t * dy)
        with np.errstate(divide="ignore"):
            threat_sum += (r / d).sum(axis=1)
        threat_sum_clamped += (r / np.maximum(d, p.distance_floor_m)).sum(axis=1)
        # d == r is already a breach (eq. 5 is strict), so each breach adds at least `tiny`.
        violation += np.where(d <= r, np.maximum((r - d) / r, tiny), 0.0).sum(axis=1)

    objective = (
        p.weight_turn * p.turn_scale * turn_sum
        + p.weight_length * p.length_scale * length_sum
        + p.weight_threat * threat_sum_clamped
    )
    paper = 0.2 * turn_sum + 0.3 * length_sum + 0.5 * threat_sum
    paper_cost = np.where(violation == 0.0, paper, np.inf)
    return objective, violation, paper_cost


def prepare(p: CostParams) -> CostParams:
    """The numpy kernel works from the parameters as they are."""
    return p


evaluate = evaluate_numpy
