"""The mission's settings, each default in one place: what a plan may be, how the mission is flown, and
how each plan sees the world (docs/problem.md sections 4, 6 and 10).

- :class:`PlanOptions`: the objective and constraints of one plan (units, limits, weights, kernel);
- :class:`MissionOptions`: the receding-horizon loop (control period, time limit, plan dimension);
- :class:`PlanningModel`: the planning model (threat and target models, horizon, encoding, fallback...);
  :data:`PAPER_MODEL` is the paper's.

They are plain frozen dataclasses that check their values on construction (a ``ValueError`` naming the
field and what is allowed). The toolkit's configuration of a mission is made of their fields, so a field
added here is a configuration key, with its default, without editing anything else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from . import models

YAW_UNITS = ("deg", "rad")
MAX_RISK_SAMPLES = 65536  # bounds the samples' memory (about 0.8 kB per sample at a 15 s horizon)
KERNELS = ("auto", "numpy", "numba")


def is_real(x: Any) -> bool:
    """A real number that is not a bool and not NaN (infinities pass: the callers bound them)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) \
        and not math.isnan(x)


def _positive(name: str, value: Any, unit: str = "") -> None:
    if not (is_real(value) and 0 < value < math.inf):
        raise ValueError(f"{name}={value!r}: must be a finite number > 0{unit}")


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name}={value!r}: allowed values are {', '.join(allowed)}")


def _flag(name: str, value: Any) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}={value!r}: must be true or false")


@dataclass(frozen=True)
class PlanOptions:
    """The objective and the limits of every plan (docs/problem.md section 4).

    yaw_unit : unit of the turn term of the objective, ``deg`` (the paper) or ``rad``.
    start_heading_constraint : the first segment turns at most ``max_turn_deg`` from UAV0's heading
        (``false`` is the paper, which leaves that turn free).
    normalized : divide lengths by the plan's straight length and turns by ``max_turn_deg`` in the
        objective.
    max_turn_deg : the turn limit between consecutive segments, degrees (eq. 1).
    min_segment_m : the shortest segment, metres (eq. 2).
    weights : weights of the turn, length and threat terms of the objective (eq. 8).
    distance_floor_m : the threat term's distances are clamped to at least this, metres, so that the
        objective stays finite on a threat centre.
    kernel : ``auto`` (numba where installed), ``numba`` or ``numpy``: which implementation of the
        batched cost runs (the same numbers either way, to rounding).
    """

    yaw_unit: str = "deg"
    start_heading_constraint: bool = True
    normalized: bool = False
    max_turn_deg: float = 30.0
    min_segment_m: float = 500.0
    weights: tuple[float, float, float] = (0.2, 0.3, 0.5)
    distance_floor_m: float = 1e-3
    kernel: str = "auto"

    def __post_init__(self) -> None:
        _choice("yaw_unit", self.yaw_unit, YAW_UNITS)
        _choice("kernel", self.kernel, KERNELS)
        _flag("start_heading_constraint", self.start_heading_constraint)
        _flag("normalized", self.normalized)
        _positive("max_turn_deg", self.max_turn_deg)
        _positive("min_segment_m", self.min_segment_m)
        _positive("distance_floor_m", self.distance_floor_m)
        w = self.weights
        if isinstance(w, str) or not hasattr(w, "__len__") or len(w) != 3 \
                or not all(is_real(v) and math.isfinite(v) for v in w):
            raise ValueError(f"weights={w!r}: must be three finite numbers (turn, length, threat)")
        object.__setattr__(self, "weights", tuple(float(v) for v in w))


@dataclass(frozen=True)
class MissionOptions:
    """The receding-horizon loop (docs/problem.md section 6).

    control_period_s : how long UAV0 flies one plan before replanning, seconds (a multiple of the
        scenario's time step, checked by the mission).
    max_time_s : the mission times out when it has not succeeded by then, seconds.
    n_points : the dimension of each plan (stations of the equal-step encoding, turns of the heading one).
    """

    control_period_s: float = 1.0
    max_time_s: float = 300.0
    n_points: int = 9

    def __post_init__(self) -> None:
        _positive("control_period_s", self.control_period_s, " (seconds)")
        _positive("max_time_s", self.max_time_s, " (seconds)")
        n = self.n_points
        if isinstance(n, bool) or not is_real(n) or int(n) != n or n < 1:
            raise ValueError(f"n_points={n!r}: must be a positive integer")


FALLBACK_SAMPLES = ("same", "fresh")


@dataclass(frozen=True)
class PlanningModel:
    """How each plan sees the world (docs/problem.md section 10).

    The defaults are the model that measured best on the tuning seeds (docs/results.md says which seeds
    and what it measured); :data:`PAPER_MODEL` is the paper's.

    threat_model : ``static`` (the paper), ``predicted``, ``robust`` (see :mod:`.models`) or ``risk`` (see
        :mod:`.risk`).
    target_model : ``current`` (the paper: aim at the target) or ``predicted`` (aim where it can first be
        had in range; the current position when it flies away too fast for that).
    horizon_m : plan at most this far toward the aim point; ``None`` plans all the way (the paper).
    encoding : ``equal_step`` (the paper), ``heading`` (turns at a fixed step of ``heading_step_m``) or
        ``controls`` (turn commands, each held ``controls_step_s``, flown exactly; see :mod:`.controls`).
    heading_step_m : the step length of the heading encoding, metres.
    controls_step_s : how long each command of the controls encoding is held, seconds (a multiple of
        the time step).
    fallback : ``none`` (fly whatever the optimizer returns, the paper), ``evasive``: when the plan
        would enter a threat disk (or leave the airspace) within the next ``fallback_horizon_s`` seconds
        under ``fallback_threat_model`` (default: the planning model), fly the least violating of it and a
        set of evasive manoeuvres over that window instead; or ``escape``: fly the plan only if, from
        where it leaves UAV0 after the control period, some escape manoeuvre stays clear for
        ``fallback_horizon_s`` seconds, else the manoeuvre least likely to be hit (see :mod:`.fallback`).
    fallback_samples : under ``risk``, the futures the fallback checks against: ``same`` (the samples the
        optimizer planned on) or ``fresh`` (a draw of the same size from a stream of their own, so that a
        plan tuned to dodge the planning samples is judged on samples it never saw).
    threat_margin_m : added to every threat radius when planning (never when checking for a hit).
    robust_horizon_s : the ``robust`` model grows the disks up to this plan time only (``None``: always).
    warm_start : hand the optimizer the previous plan, carried over to the new state, as a starting
        point (for optimizers that take one; see ``metaopt.Optimizer.minimize``).
    risk_samples : the ``risk`` model's sampled futures per threat and replan (an integer in [1, 65536]).
    risk_horizon_s : how long the ``risk`` model checks a plan, seconds of plan time (in [1, 600]).
    risk_bound : the largest estimated hit probability a ``risk`` plan may have, in [0, 1).
    risk_weight_s : the controls encoding under ``risk`` adds this many seconds per unit of estimated hit
        probability to its objective (time), so that of two plans nearly as fast the safer wins.
    wall_clearance_m, wall_weight_s : the controls encoding adds up to ``wall_weight_s`` seconds to a
        plan's objective for flying within ``wall_clearance_m`` metres of a wall (0 turns it off; see
        :func:`.controls.wall_cost`).
    tail_detour_weight : the controls encoding's objective beyond its commands (the bound from the path's
        end) adds this many times the seconds of detour round the threats in the bound's way (0: the
        admissible bound alone; see :func:`.controls.tail_detour_m`).
    """

    threat_model: str = "risk"
    target_model: str = "predicted"
    horizon_m: float | None = 8000.0
    encoding: str = "controls"
    heading_step_m: float = 1000.0
    fallback: str = "escape"
    fallback_horizon_s: float = 8.0
    fallback_threat_model: str | None = None
    fallback_samples: str = "same"
    threat_margin_m: float = 100.0
    robust_horizon_s: float | None = 10.0
    warm_start: bool = False
    controls_step_s: float = 2.0
    risk_samples: int = 48
    risk_horizon_s: float = 15.0
    risk_bound: float = 0.1
    risk_weight_s: float = 0.0
    wall_clearance_m: float = 4000.0
    wall_weight_s: float = 60.0
    tail_detour_weight: float = 1.0

    def __post_init__(self) -> None:
        for name, allowed in (("threat_model", models.THREAT_MODELS), ("target_model", models.TARGET_MODELS),
                              ("encoding", models.ENCODINGS), ("fallback", models.FALLBACKS)):
            _choice(name, getattr(self, name), allowed)
        if self.fallback_threat_model not in (None, *models.THREAT_MODELS):
            raise ValueError(f"fallback_threat_model={self.fallback_threat_model!r}: allowed values are "
                             f"{', '.join(models.THREAT_MODELS)} or null (the planning model)")
        _choice("fallback_samples", self.fallback_samples, FALLBACK_SAMPLES)
        if self.horizon_m is not None and not (is_real(self.horizon_m) and 0 < self.horizon_m < math.inf):
            raise ValueError(f"horizon_m={self.horizon_m!r}: must be a positive number of metres or null")
        _positive("heading_step_m", self.heading_step_m, " (metres)")
        if not (is_real(self.fallback_horizon_s) and 1 <= self.fallback_horizon_s <= 600):
            raise ValueError(f"fallback_horizon_s={self.fallback_horizon_s!r}: must be a number of seconds "
                             "in [1, 600]")
        if self.robust_horizon_s is not None and not (
                is_real(self.robust_horizon_s) and 0 < self.robust_horizon_s < math.inf):
            raise ValueError(f"robust_horizon_s={self.robust_horizon_s!r}: must be a positive number of "
                             "seconds or null")
        if not (is_real(self.threat_margin_m) and 0 <= self.threat_margin_m < math.inf):
            raise ValueError(f"threat_margin_m={self.threat_margin_m!r}: must be a finite number >= 0")
        _flag("warm_start", self.warm_start)
        _positive("controls_step_s", self.controls_step_s, " (seconds)")
        n = self.risk_samples
        if isinstance(n, bool) or not is_real(n) or int(n) != n or not 1 <= n <= MAX_RISK_SAMPLES:
            raise ValueError(f"risk_samples={n!r}: must be an integer in [1, {MAX_RISK_SAMPLES}]")
        object.__setattr__(self, "risk_samples", int(n))
        if not (is_real(self.risk_horizon_s) and 1 <= self.risk_horizon_s <= 600):
            raise ValueError(f"risk_horizon_s={self.risk_horizon_s!r}: must be a number of seconds in "
                             "[1, 600]")
        if not (is_real(self.risk_bound) and 0 <= self.risk_bound < 1):
            raise ValueError(f"risk_bound={self.risk_bound!r}: must be a probability in [0, 1)")
        if not (is_real(self.risk_weight_s) and 0 <= self.risk_weight_s < math.inf):
            raise ValueError(f"risk_weight_s={self.risk_weight_s!r}: must be a finite number of seconds >= 0")
        if not (is_real(self.wall_clearance_m) and 0 <= self.wall_clearance_m < math.inf):
            raise ValueError(f"wall_clearance_m={self.wall_clearance_m!r}: must be a finite number of metres "
                             ">= 0")
        if not (is_real(self.wall_weight_s) and 0 <= self.wall_weight_s < math.inf):
            raise ValueError(f"wall_weight_s={self.wall_weight_s!r}: must be a finite number of seconds >= 0")
        if not (is_real(self.tail_detour_weight) and 0 <= self.tail_detour_weight < math.inf):
            raise ValueError(f"tail_detour_weight={self.tail_detour_weight!r}: must be a finite number >= 0")


# The default before the risk model (problem=paper_robust): worst-case disks grown for 10 s, aimed at the
# target's predicted intercept 8 km ahead, in equal steps, with the evasive fallback over 5 s.
ROBUST_MODEL = PlanningModel(threat_model="robust", robust_horizon_s=10.0, target_model="predicted",
                             horizon_m=8000.0, encoding="equal_step", fallback="evasive",
                             fallback_horizon_s=5.0, threat_margin_m=0.0, wall_clearance_m=0.0,
                             wall_weight_s=0.0, tail_detour_weight=0.0)

# The paper's planning model exactly (problem=paper_literal): threats held still, the target's current
# position, all the way to it, in equal steps, flown as planned.
PAPER_MODEL = PlanningModel(threat_model="static", target_model="current", horizon_m=None,
                            encoding="equal_step", fallback="none", fallback_horizon_s=10.0,
                            robust_horizon_s=None, threat_margin_m=0.0, wall_clearance_m=0.0,
                            wall_weight_s=0.0, tail_detour_weight=0.0)


def field_names(cls: type) -> tuple[str, ...]:
    """The field names of one of the option dataclasses, in declaration order."""
    return tuple(f.name for f in fields(cls))
