"""What a mission records (docs/problem.md section 6): one :class:`PlanRecord` per replan and the
:class:`MissionResult`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

OUTCOMES = ("success", "shot_down", "timeout")  # how a mission ends


@dataclass
class PlanRecord:
    """One replan: when, the planned waypoints ``(K, 2)`` in metres, and what it cost to find.

    ``flown`` is ``plan`` or the name of the evasive manoeuvre flown instead; ``flown_path_m`` is what
    the aircraft followed. ``robust_feasible`` says whether the plan holds under the ``robust`` model too.
    ``hit_probability`` is the ``risk`` model's estimate for the plan (NaN under the other models);
    ``realised_hit`` is 1 when the true enemies would have hit UAV0 flying the plan as planned over
    ``check_horizon_s`` seconds, else 0 (filled in after the mission); ``check_horizon_s`` is the
    planning model's risk horizon, or less when the target's prediction comes within range sooner
    along the plan. ``escape_checked`` and ``escape_passed``: whether the escape fallback checked the
    plan, and whether some escape manoeuvre was clear from where the plan leaves UAV0.
    """

    t_s: float
    waypoints_m: NDArray[np.float64]
    objective: float
    violation: float
    paper_cost: float
    feasible: bool
    evaluations: int
    iterations: int
    wall_s: float
    distance_to_target_m: float
    stop_reason: str = ""
    flown: str = "plan"
    robust_feasible: bool = False
    flown_path_m: NDArray[np.float64] | None = None
    replan_s: float = 0.0  # the whole replan: instance, optimizer, checks and fallback (wall_s: optimizer)
    extra: dict[str, float] = field(default_factory=dict)
    hit_probability: float = math.nan
    realised_hit: float = math.nan
    check_horizon_s: float = math.nan
    escape_checked: bool = False
    escape_passed: bool = False


@dataclass
class MissionResult:
    """What a mission produced.

    ``trajectory`` rows are ``(t_s, aircraft, x_m, y_m, heading_deg, plan_deviation_m)``; the deviation
    (UAV0's distance from the path it was following) is NaN for the other aircraft.
    ``seconds_outside_airspace`` is the time UAV0 flew outside the square (a broken rule when not 0).
    """

    outcome: str
    terminal_time_s: float
    trajectory: list[tuple[float, str, float, float, float, float]]
    plans: list[PlanRecord]
    min_threat_clearance_m: float
    max_turn_deg: float
    turn_violations: int  # seconds whose heading change exceeded the turn limit
    flown_length_m: float
    max_plan_deviation_m: float = 0.0
    mean_plan_deviation_m: float = 0.0
    guidance_saturated_s: int = 0  # seconds in which the turn limit cut the guidance command short
    planning: dict[str, Any] = field(default_factory=dict)
    first_plan: Any = None  # the optimizer's full result for the plan at t = 0 (with its history)
    first_problem: Any = None
    seconds_outside_airspace: float = 0.0
    viability_overrides: int = 0  # seconds in which the guidance turned away from a wall instead

    @property
    def evaluations(self) -> int:
        return sum(p.evaluations for p in self.plans)

    @property
    def replans(self) -> int:
        return len(self.plans)

    @property
    def fallbacks(self) -> int:
        """Replans whose plan was replaced by an evasive manoeuvre."""
        return sum(p.flown != "plan" for p in self.plans)

    @property
    def escape_checks(self) -> int:
        """Replans whose plan the escape fallback checked."""
        return sum(p.escape_checked for p in self.plans)

    @property
    def escape_passes(self) -> int:
        """Replans whose plan passed the escape check (some escape stayed clear after its first period)."""
        return sum(p.escape_passed for p in self.plans)
