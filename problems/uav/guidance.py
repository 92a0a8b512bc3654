"""How UAV0 follows a plan while turning like an aircraft (docs/problem.md section 6).

The rule, per time step (1 s):

1. find the point of the plan nearest to UAV0, searching forward from where it was last found (so a path
   that doubles back is followed in order);
2. the aim point lies one step of flight (``speed * dt``) further along the plan, or straight on past its
   end (pure pursuit with a lookahead of one step);
3. turn toward the aim point, by at most ``max_turn_deg`` (the command saturates at the limit), and fly
   straight at that heading for the whole step;
4. keep the airspace (when ``half_width_m`` is set): if that step would end in a state that is not
   viable (no turn at the limit keeps the aircraft inside from there, see :mod:`.airspace`), turn at
   the limit to a side that is, the one nearest the command. From a viable state such a side exists
   (the circle it turns on is the one that made it viable), so UAV0 never leaves the square.

A plan that starts at UAV0 with a first segment within the turn limit of its heading and longer than one
step (every feasible plan of both encodings, the default 1 s control period) is therefore flown exactly
during the control period: the departure from the plan is zero. Otherwise the flown track departs from
the plan, and the departure is what :func:`distance_to_path` measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import numerics
from .airspace import VIABLE_TOLERANCE_M, circle_excess_m
from .geometry import point_segment_distance, wrap_deg


def distance_to_path(point_m: NDArray[np.float64], path_m: NDArray[np.float64]) -> float:
    """Distance from ``point_m`` ``(2,)`` to the polyline ``path_m`` ``(K, 2)``, metres."""
    if len(path_m) == 1:
        return float(np.hypot(*(point_m - path_m[0])))
    return float(point_segment_distance(point_m, path_m[:-1], path_m[1:]).min())


def _arc_lengths(path_m: NDArray[np.float64]) -> NDArray[np.float64]:
    seg = np.diff(path_m, axis=0)
    return np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])


def point_at(path_m: NDArray[np.float64], arc_m: float) -> NDArray[np.float64]:
    """The point ``arc_m`` along the polyline, continued straight along its last segment past its end."""
    cum = _arc_lengths(path_m)
    if arc_m <= cum[-1] or len(path_m) < 2:
        return np.array([np.interp(arc_m, cum, path_m[:, c]) for c in range(2)])
    last = path_m[-1] - path_m[-2]
    norm = float(np.hypot(*last))
    direction = last / norm if norm > 0 else np.zeros(2)
    return path_m[-1] + (arc_m - cum[-1]) * direction


def project(path_m: NDArray[np.float64], point_m: NDArray[np.float64], from_arc_m: float,
            window_m: float) -> float:
    """Arc length of the point of the plan nearest to ``point_m``, among arcs in
    ``[from_arc_m, from_arc_m + window_m]``."""
    cum = _arc_lengths(path_m)
    best_arc, best_d = from_arc_m, math.inf
    for k in range(len(path_m) - 1):
        lo, hi = max(cum[k], from_arc_m), min(cum[k + 1], from_arc_m + window_m)
        if hi < lo or cum[k + 1] <= cum[k]:
            continue
        a, b = path_m[k], path_m[k + 1]
        ab = b - a
        t = float(np.clip(numerics.dot2(point_m - a, ab) / numerics.dot2(ab, ab), 0.0, 1.0))
        arc = float(np.clip(cum[k] + t * (cum[k + 1] - cum[k]), lo, hi))
        q = a + ab * (arc - cum[k]) / (cum[k + 1] - cum[k])
        d = float(np.hypot(*(point_m - q)))
        if d < best_d:
            best_arc, best_d = arc, d
    return best_arc


@dataclass(frozen=True)
class Command:
    """One step's guidance: the heading flown, the heading wanted, and where along the plan UAV0 is."""

    heading_deg: float
    wanted_deg: float
    progress_m: float
    kept_airspace: bool = False  # the airspace rule overrode the pursuit's turn

    @property
    def saturated(self) -> bool:
        """Whether the turn limit cut the command short."""
        return abs(float(wrap_deg(self.wanted_deg - self.heading_deg))) > 1e-9


@dataclass(frozen=True)
class PursuitGuidance:
    """Pure pursuit of the plan with a one-step lookahead, turn-rate limited (see the module docstring).

    ``max_turn_deg`` is the largest heading change per step of ``dt_s`` seconds; ``half_width_m`` the
    airspace to keep (``None``: no airspace rule).
    """

    max_turn_deg: float = 30.0
    half_width_m: float | None = None

    def command(self, path_m: NDArray[np.float64], position_m: NDArray[np.float64], heading_deg: float,
                progress_m: float, step_m: float) -> Command:
        """The heading to fly for the next step of ``step_m`` metres."""
        arc = project(path_m, position_m, progress_m, 2.0 * step_m)
        aim = point_at(path_m, arc + step_m)
        offset = aim - position_m
        if float(np.hypot(*offset)) < 1e-9:
            wanted = heading_deg
        else:
            wanted = math.degrees(numerics.atan2(float(offset[1]), float(offset[0])))
        turn = float(np.clip(wrap_deg(wanted - heading_deg), -self.max_turn_deg, self.max_turn_deg))
        kept = False
        if self.half_width_m is not None:
            turn, kept = self._keep_viable(position_m, heading_deg, turn, step_m)
        return Command(float(wrap_deg(heading_deg + turn)), float(wrap_deg(wanted)), arc, kept)

    def _keep_viable(self, position_m: NDArray[np.float64], heading_deg: float, turn_deg: float,
                     step_m: float) -> tuple[float, bool]:
        """The turn, or a turn at the limit when the turn's step would end in a state that is not viable."""
        assert self.half_width_m is not None
        options = [turn_deg, self.max_turn_deg, -self.max_turn_deg]
        excess = []
        for t in options:
            unit = np.array(numerics.cos_sin_deg(heading_deg + t))
            end = np.asarray(position_m, dtype=float) + step_m * unit
            excess.append(float(circle_excess_m(end, heading_deg + t, step_m, self.max_turn_deg,
                                                self.half_width_m).min()))
        if excess[0] <= VIABLE_TOLERANCE_M:
            return turn_deg, False
        # the viable limit turn nearest the command; if neither is (a state that was not viable to
        # begin with), the one whose circle pokes out least
        best = min((1, 2), key=lambda k: (excess[k] > VIABLE_TOLERANCE_M, abs(options[k] - turn_deg),
                                          excess[k]))
        return options[best], True
