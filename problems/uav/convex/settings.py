"""The settings of the convex reference, checked on construction (shared by the reference and its
search, so that neither imports the other for them)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ConvexSettings:
    """How thorough the convex reference is (:class:`~.reference.ConvexReference`).

    Parameters
    ----------
    check_points : half the clearance rows per (segment, threat) pair: 2 x check_points points spread
        evenly, or in the sequential steps half of them crowded around the active point.
    minorant_slopes : affine minorants of the threat term per point of a segment (3 points per pair).
    minorant_grid : cells of the grid the minorants are certified on.
    scp_iterations : sequential convex steps on the best restricted classes (0: none).
    scp_classes : how many of the best restricted classes get those steps.
    max_branch_threats : at most 2^this classes; further threats keep the side of their centre from ST
        (restriction) or lose their clearance rows (relaxation), so the bound stays valid.
    clearance_margin_m : the restricted path clears every disk by at least this much.
    bound_safety : the bound is the relaxation's optimum times (1 - bound_safety), covering the solver's
        tolerances (Clarabel's default gap tolerance is 1e-8).
    """

    check_points: int = 9
    minorant_slopes: int = 6
    minorant_grid: int = 64
    scp_iterations: int = 5
    scp_classes: int = 1
    max_branch_threats: int = 6
    clearance_margin_m: float = 0.01
    bound_safety: float = 1e-6

    def __post_init__(self) -> None:
        whole = lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, bool)  # noqa: E731
        checks = (
            (whole(self.check_points) and 3 <= self.check_points <= 60, "check_points",
             "must be an integer in [3, 60]"),
            (whole(self.minorant_slopes) and self.minorant_slopes >= 1, "minorant_slopes",
             "must be an integer >= 1"),
            (whole(self.minorant_grid) and self.minorant_grid >= 1, "minorant_grid",
             "must be an integer >= 1"),
            (whole(self.scp_iterations) and self.scp_iterations >= 0, "scp_iterations",
             "must be an integer >= 0"),
            (whole(self.scp_classes) and self.scp_classes >= 0, "scp_classes", "must be an integer >= 0"),
            (whole(self.max_branch_threats) and 0 <= self.max_branch_threats <= 16, "max_branch_threats",
             "must be an integer in [0, 16]"),
            (self.clearance_margin_m > 0, "clearance_margin_m", "must be > 0"),
            (0 <= self.bound_safety < 1, "bound_safety", "must be in [0, 1)"),
        )
        for ok, name, allowed in checks:
            if not ok:
                raise ValueError(f"{name}={getattr(self, name)!r}: {allowed}")
