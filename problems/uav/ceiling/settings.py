"""How thorough the ceiling's search is (:class:`CeilingSettings`), what it found (:class:`CeilingResult`),
and the error of a replay that disagrees with it."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

KERNELS = ("numba", "numpy")
STOP_REASONS = ("found", "max_time", "exhausted")


class CeilingReplayError(RuntimeError):
    """The simulator's replay of a path disagrees with the search that found it (a bug, never data)."""


def _real(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) \
        and math.isfinite(float(x))


@dataclass(frozen=True)
class CeilingSettings:
    """How thorough the search is.

    turn_step_deg : resolution of the controls: heading changes are the multiples of it within the turn
        limit (plus the limit itself when it is not a multiple), degrees per step.
    cell_m : side of the position cells in which states are merged, metres; ``None`` merges nothing.
    heading_cell_deg : width of the heading cells, degrees (``None``: ``turn_step_deg``, so that headings
        on the control lattice are never merged with one another).
    margin_m : safety margin, metres, so that rounding cannot make the audited replay differ from the
        search: threat radii are grown by it; a success needs the target within the missile range minus
        it, and a state whose distance to the target is within it of the range (either side) is
        discarded, since the replay could count it a success one step earlier than the search.
    stay_inside : UAV0 must stay inside the airspace (the square) at every step.
    max_states : most states kept per layer (the beam); more are cut, the ones nearest the target kept.
    kernel : ``numba`` (compiled) or ``numpy`` (the vectorised twin, same results).
    """

    turn_step_deg: float = 5.0
    cell_m: float | None = 50.0
    heading_cell_deg: float | None = None
    margin_m: float = 1.0
    stay_inside: bool = True
    max_states: int = 1_000_000
    kernel: str = "numba"

    def __post_init__(self) -> None:
        if not (_real(self.turn_step_deg) and 0 < self.turn_step_deg <= 180):
            raise ValueError(f"turn_step_deg={self.turn_step_deg!r}: must be a number of degrees in (0, 180]")
        if self.cell_m is not None and not (_real(self.cell_m) and self.cell_m > 0):
            raise ValueError(f"cell_m={self.cell_m!r}: must be a positive number of metres or None")
        if self.heading_cell_deg is not None and not (
                _real(self.heading_cell_deg) and 0 < self.heading_cell_deg <= 360):
            raise ValueError(f"heading_cell_deg={self.heading_cell_deg!r}: must be a number of degrees in "
                             "(0, 360] or None")
        if not (_real(self.margin_m) and self.margin_m >= 0):
            raise ValueError(f"margin_m={self.margin_m!r}: must be a finite number of metres >= 0")
        if not isinstance(self.stay_inside, (bool, np.bool_)):
            raise ValueError(f"stay_inside={self.stay_inside!r}: must be true or false")
        if isinstance(self.max_states, bool) or not isinstance(self.max_states, (int, np.integer)) \
                or not 1 <= self.max_states < 2 ** 31:
            raise ValueError(f"max_states={self.max_states!r}: must be an integer in [1, 2**31)")
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel={self.kernel!r}: allowed values are {', '.join(KERNELS)}")

    @property
    def heading_cell(self) -> float:
        """The heading cell width actually used, degrees."""
        return float(self.turn_step_deg if self.heading_cell_deg is None else self.heading_cell_deg)

    def turns_deg(self, max_turn_deg: float) -> NDArray[np.float64]:
        """The heading changes tried from every state, ascending, degrees."""
        k = int(math.floor(max_turn_deg / self.turn_step_deg + 1e-9))
        side = self.turn_step_deg * np.arange(1, k + 1, dtype=float)
        if max_turn_deg - (side[-1] if k else 0.0) > 1e-9:
            side = np.append(side, max_turn_deg)
        return np.concatenate([-side[::-1], [0.0], side])

    def as_dict(self) -> dict[str, Any]:
        """The settings as plain values (what a result records and a resumed run compares)."""
        d = asdict(self)
        d["heading_cell_deg"] = self.heading_cell
        d["max_states"] = int(self.max_states)
        return d


@dataclass
class CeilingResult:
    """What the search found, and how hard it looked.

    found : whether a success was found; ``time_s`` is then its time (the earliest the search reached),
        ``None`` otherwise.
    headings_deg : ``(T,)`` the heading flown in each step of the path, degrees.
    path_m : ``(T + 1, 2)`` UAV0's positions at each step from the start, metres. When nothing was found,
        the path of the deepest layer's state nearest the target (how far the search got).
    stop_reason : ``found``; ``max_time`` (the last pass reached the mission's ``max_time_s`` without a
        success); ``exhausted`` (every child of a layer was discarded).
    passes : one entry per pass (see :func:`search`): its deadline, how it ended, its layers, states
        and candidates.
    states_per_layer : ``(layers + 1,)`` states kept in each layer of the last pass, the start included.
    candidates_per_layer : ``(layers,)`` children generated from each layer of the last pass.
    rejected_threat, rejected_airspace, rejected_edge, rejected_late, merged, truncated : children
        discarded by a threat, by the airspace, for ending within ``margin_m`` of the missile range circle,
        by the deadline bound, merged into another state's cell, cut by the beam, over all passes;
        ``truncated_layers`` is how many layers the beam cut.
    search_seconds : wall time of the search (drawing the enemies' motion included when the search
        draws it, replay excluded).
    lower_bound_s : the earliest step at which any flight at UAV0's speed could have the target in range,
        threats and turn limit ignored (``None``: not by ``max_time_s``); a success at this time is the
        earliest possible (``proven_earliest``).
    """

    found: bool
    time_s: float | None
    headings_deg: NDArray[np.float64]
    path_m: NDArray[np.float64]
    stop_reason: str
    states_per_layer: NDArray[np.int64]
    candidates_per_layer: NDArray[np.int64]
    passes: list[dict[str, Any]]
    rejected_threat: int
    rejected_airspace: int
    rejected_edge: int
    rejected_late: int
    merged: int
    truncated: int
    truncated_layers: int
    search_seconds: float
    settings: CeilingSettings
    lower_bound_s: float | None = None
    turns_deg: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def proven_earliest(self) -> bool:
        """Whether the success found is at the lower bound, so that no flight at all succeeds earlier."""
        return self.found and self.time_s == self.lower_bound_s

    @property
    def states_explored(self) -> int:
        """States kept over all layers of all passes."""
        return int(sum(p["states_explored"] for p in self.passes))

    @property
    def candidates(self) -> int:
        """Children generated (each checked against every threat) over all passes."""
        return int(sum(p["candidates"] for p in self.passes))

    @property
    def layers(self) -> int:
        """Layers the last pass expanded."""
        return len(self.candidates_per_layer)

    def thoroughness(self) -> dict[str, Any]:
        """The figures that say how hard the search looked, as plain values."""
        return {
            "settings": self.settings.as_dict(),
            "stop_reason": self.stop_reason,
            "lower_bound_s": self.lower_bound_s,
            "proven_earliest": self.proven_earliest,
            "controls": len(self.turns_deg),
            "passes": self.passes,
            "layers": self.layers,
            "states_explored": self.states_explored,
            "max_states_in_a_layer": int(self.states_per_layer.max()),
            "candidates": self.candidates,
            "rejected_threat": int(self.rejected_threat),
            "rejected_airspace": int(self.rejected_airspace),
            "rejected_edge": int(self.rejected_edge),
            "rejected_late": int(self.rejected_late),
            "merged": int(self.merged),
            "truncated": int(self.truncated),
            "truncated_layers": int(self.truncated_layers),
            "states_per_layer": [int(v) for v in self.states_per_layer],
            "search_seconds": float(self.search_seconds),
        }
