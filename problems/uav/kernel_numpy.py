"""The batched cost of one plan, in plain vectorised numpy (docs/problem.md sections 4 and 10).

This is the reference implementation: readable, and the one the compiled kernel is tested against. Both
work in the plan frame (origin at UAV0, x' axis toward the plan's end point E), for two encodings:

- ``equal_step`` (the paper): stations equally spaced along x', the candidate gives their lateral offsets;
  the path is S, P_1..P_m, E and every segment and turn is constrained.
- ``heading``: the candidate gives m turns (degrees, bounded by the turn limit), each followed by a step
  of fixed length; the path S, P_1..P_m is constrained (turns and step lengths hold by construction, the
  waypoints must stay in the airspace), and a last leg P_m -> E adds its length, turn and threat
  proximity to the objective as the cost still to go, without constraints: it is the part a later plan
  will redo.

Threats are seen through the planning model: at rest (``static``), or moving on at their frame velocity,
each segment's distance being the closest approach of UAV0 flying it at its speed (from the time it
reaches it) and the threat over the same interval; ``robust`` subtracts from that distance the bound on
how far the threat can have left its prediction by the end of the segment (a table sampled every second,
linearly interpolated; see :mod:`metaopt.problems.uav.models`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import numerics

EQUAL_STEP, HEADING = 0, 1
STATIC, MOVING, ROBUST = 0, 1, 2
RISK = 3  # predicted distances in the objective; the threat constraint is the risk check's
# Shared with the risk model's kernels (risk.py and kernel_risk.py): a cell is skipped (or counted as
# hitting every sample) only with this much room, metres, so that both kernels make the same decision
# whatever their rounding; and the samples per group envelope (one vector of doubles on AVX-512).
PRUNE_TOLERANCE_M = 1e-6
GROUP = 8


class CostParams(NamedTuple):
    """Everything the kernel needs besides the candidates, in the plan frame.

    ``threats`` has shape ``(J, 3)``: frame x', frame y', radius, metres; ``threat_velocity`` ``(J, 2)``,
    frame, metres per second; ``deviation`` ``(J, K)``: the robust model's bound at plan times 0, 1, ...
    K - 1 seconds, metres (unused otherwise). ``frame`` is ``(x_S, y_S, cos theta, sin theta)``, world
    metres, for the airspace check of the heading encoding. Angles are degrees.
    """

    encoding: int  # EQUAL_STEP or HEADING
    threat_mode: int  # STATIC, MOVING (predicted), ROBUST or RISK
    seg_dx_m: float  # equal step: station spacing along x'
    end_x_m: float  # the plan's end point E is (end_x_m, 0)
    step_m: float  # heading: length of each step
    start_heading_rad: float  # heading: UAV0's current track angle in the frame
    threats: NDArray[np.float64]
    threat_velocity: NDArray[np.float64]
    deviation: NDArray[np.float64]
    uav_speed_m_s: float
    frame: NDArray[np.float64]
    half_width_m: float
    start_offset_deg: float  # world heading of the frame axis minus the current track angle
    check_start_heading: bool
    max_turn_deg: float
    min_segment_m: float
    weight_turn: float
    weight_length: float
    weight_threat: float
    turn_scale: float  # multiplies degrees in the objective (1, pi/180, or 1/limit when normalised)
    length_scale: float  # multiplies metres in the objective (1, or 1/|SE| when normalised)
    distance_floor_m: float  # d is clamped to at least this in the objective, so it stays finite


def path_points(Y: NDArray[np.float64], p: CostParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Frame coordinates ``(x, y)`` of S, P_1..P_m, E for candidates ``(N, m)``, each ``(N, m + 2)``."""
    n, m = Y.shape
    zeros = np.zeros((n, 1))
    end = np.full((n, 1), p.end_x_m)
    if p.encoding == EQUAL_STEP:
        x = np.concatenate([zeros, np.broadcast_to(p.seg_dx_m * np.arange(1, m + 1), (n, m)), end], axis=1)
        return x, np.concatenate([zeros, Y, zeros], axis=1)
    psi = p.start_heading_rad + np.cumsum(np.radians(Y), axis=1)
    cos, sin = numerics.cos_sin(psi)
    x = np.concatenate([zeros, np.cumsum(p.step_m * cos, axis=1), end], axis=1)
    y = np.concatenate([zeros, np.cumsum(p.step_m * sin, axis=1), zeros], axis=1)
    return x, y


def evaluate_numpy(
    Y: NDArray[np.float64], p: CostParams
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Objective, violation and literal paper cost of ``Y`` of shape ``(N, m)``; each result is ``(N,)``.

    The literal cost is eq. 8 in degrees and metres where every constraint holds and ``inf`` elsewhere;
    the violation is 0 exactly where it is finite.
    """
    n, m = Y.shape
    tiny = np.finfo(float).tiny
    x, y = path_points(Y, p)
    dx = np.diff(x, axis=1)  # (N, m+1)
    dy = np.diff(y, axis=1)
    seg_len2 = dx * dx + dy * dy
    seg_len = np.sqrt(seg_len2)
    heading_deg = np.degrees(numerics.atan2(dy, dx))
    violation = np.zeros(n)
    if p.encoding == EQUAL_STEP:
        # Every segment moves forward along x', so headings lie in (-90, 90) degrees and their
        # differences need no wrapping.
        turn_deg = np.abs(np.diff(heading_deg, axis=1))  # (N, m)
        violation += (np.maximum(turn_deg - p.max_turn_deg, 0.0) / p.max_turn_deg).sum(axis=1)
        violation += (np.maximum(p.min_segment_m - seg_len, 0.0) / p.min_segment_m).sum(axis=1)
        if p.check_start_heading:
            start_turn = np.abs((heading_deg[:, 0] + p.start_offset_deg + 180.0) % 360.0 - 180.0)
            violation += np.maximum(start_turn - p.max_turn_deg, 0.0) / p.max_turn_deg
        constrained = m + 1
    else:
        # The turns are the variables (exact, bounded by the box); only the last leg's is computed.
        last = np.abs((heading_deg[:, m] - np.degrees(p.start_heading_rad + np.radians(Y).sum(axis=1))
                       + 180.0) % 360.0 - 180.0)
        turn_deg = np.concatenate([np.abs(Y[:, 1:]), last[:, None]], axis=1)
        sx, sy, c, s = p.frame
        gx = sx + c * x[:, 1:m + 1] - s * y[:, 1:m + 1]  # world coordinates of P_1..P_m
        gy = sy + s * x[:, 1:m + 1] + c * y[:, 1:m + 1]
        w = p.half_width_m
        outside = np.hypot(np.maximum(np.abs(gx) - w, 0.0), np.maximum(np.abs(gy) - w, 0.0))
        violation += (outside / w).sum(axis=1)
        constrained = m
    turn_sum = turn_deg.sum(axis=1)
    length_sum = seg_len.sum(axis=1)

    arc = np.concatenate([np.zeros((n, 1)), np.cumsum(seg_len, axis=1)], axis=1)
    tau = arc / p.uav_speed_m_s  # (N, m+2): the time UAV0 reaches each point
    d_all = segment_threat_distances(x, y, tau, p.threats, p.threat_velocity, p.deviation, p.threat_mode)
    threat_sum = np.zeros(n)
    for d, r in zip(d_all, p.threats[:, 2], strict=True):
        threat_sum += (r / np.maximum(d, p.distance_floor_m)).sum(axis=1)
        # d == r is already a breach (eq. 5 is strict), so each breach adds at least `tiny`.
        if p.threat_mode != RISK:
            dc = d[:, :constrained]
            violation += np.where(dc <= r, np.maximum((r - dc) / r, tiny), 0.0).sum(axis=1)

    objective = (
        p.weight_turn * p.turn_scale * turn_sum
        + p.weight_length * p.length_scale * length_sum
        + p.weight_threat * threat_sum
    )
    # Where every constraint holds, d > r > distance_floor_m on each constrained segment, so the clamp is
    # inactive there and this is eq. 8 (the heading encoding's last leg, unconstrained, keeps its clamp).
    paper = 0.2 * turn_sum + 0.3 * length_sum + 0.5 * threat_sum
    paper_cost = np.where(violation == 0.0, paper, np.inf)
    return objective, violation, paper_cost


def segment_threat_distances(
    x: NDArray[np.float64], y: NDArray[np.float64], tau: NDArray[np.float64], threats: NDArray[np.float64],
    velocity: NDArray[np.float64], deviation: NDArray[np.float64], mode: int,
) -> NDArray[np.float64]:
    """Each segment's distance to each threat under the model: shape ``(J, N, K - 1)``.

    ``x``, ``y`` ``(N, K)`` are the path points and ``tau`` ``(N, K)`` the times UAV0 reaches them;
    ``threats`` ``(J, 3)``, ``velocity`` ``(J, 2)`` and ``deviation`` ``(J, T)`` are in the same frame as
    the points (see :class:`CostParams`). Any frame works, the world one included.
    """
    tiny = np.finfo(float).tiny
    dx = np.diff(x, axis=1)
    dy = np.diff(y, axis=1)
    out = np.empty((len(threats),) + dx.shape)
    for j, (cx, cy, _) in enumerate(threats):
        if mode == STATIC:
            px = cx - x[:, :-1]  # threat relative to each segment's start
            py = cy - y[:, :-1]
            t = np.clip((px * dx + py * dy) / np.maximum(dx * dx + dy * dy, tiny), 0.0, 1.0)
            out[j] = np.hypot(px - t * dx, py - t * dy)
            continue
        ux, uy = velocity[j]
        # UAV0 relative to the threat at the segment's ends; in between both move linearly
        ax = x[:, :-1] - (cx + ux * tau[:, :-1])
        ay = y[:, :-1] - (cy + uy * tau[:, :-1])
        wx = x[:, 1:] - (cx + ux * tau[:, 1:]) - ax
        wy = y[:, 1:] - (cy + uy * tau[:, 1:]) - ay
        t = np.clip(-(ax * wx + ay * wy) / np.maximum(wx * wx + wy * wy, tiny), 0.0, 1.0)
        out[j] = np.hypot(ax + t * wx, ay + t * wy)
        if mode == ROBUST:
            out[j] -= _interp_rows(deviation[j], tau[:, 1:])
    return out


def _interp_rows(table: NDArray[np.float64], tau_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """The table sampled at whole seconds, linearly interpolated at ``tau_s`` (any shape)."""
    last = len(table) - 1
    k = np.minimum(np.floor(tau_s), last - 1).astype(np.intp)
    frac = tau_s - k
    return table[k] + frac * (table[k + 1] - table[k])


def prepare(p: CostParams) -> CostParams:
    """The numpy kernel works from the parameters as they are."""
    return p


evaluate = evaluate_numpy
