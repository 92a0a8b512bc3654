"""One planning instance of the UAV problem, in either encoding (docs/problem.md sections 3, 4 and 10).

- :class:`EqualStepProblem`: the paper's 2D equal-step encoding, lateral offsets y' at equally spaced
  stations between UAV0 and the plan's end point.
- :class:`HeadingProblem`: m turns (degrees, each within the turn limit) with a step of fixed length after
  each, so the turn limit holds by construction and the path may turn away from the end point.

Both take the threats with their velocities and a threat model (``static``, ``predicted``, ``robust``;
see :mod:`metaopt.problems.uav.models`) and evaluate candidates in batches with one of two kernels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import geometry, kernel_numpy, numerics
from .kernel_numpy import CostParams
from .models import THREAT_MODELS, EnemyTurnRule, deviation_tables
from .options import KERNELS, PlanOptions
from .risk import RiskSetting, ThreatSamples, check, compiled, pack, polyline_grid

_MODE = {"static": kernel_numpy.STATIC, "predicted": kernel_numpy.MOVING, "robust": kernel_numpy.ROBUST,
         "risk": kernel_numpy.RISK}


@dataclass(frozen=True)
class Evaluation:
    """Result of evaluating a batch: ``objective`` and ``violation``, each of shape ``(N,)``.

    ``violation`` is 0 exactly where the candidate is feasible; ``objective`` is finite everywhere.
    """

    objective: NDArray[np.float64]
    violation: NDArray[np.float64]

    @property
    def feasible(self) -> NDArray[np.bool_]:
        return self.violation == 0.0


def _finite_point(name: str, value: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(value, dtype=float)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}={np.asarray(value).tolist()!r}: must be two finite numbers (x, y), "
                         "metres")
    return a


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name}={value!r}: must be a finite number > 0")
    return float(value)


class PlanProblem:
    """What both encodings share: the state, the threats under their model, the kernel.

    Parameters
    ----------
    start, target : (x, y) in metres, world frame; ``target`` is the plan's end point E (the target, or
        an aim point, or a point on the way to it: see :class:`metaopt.problems.uav.UavOnlinePathProblem`).
    heading_deg : current track angle of UAV0, counter-clockwise from +x, degrees.
    threats : ``(J, 3)`` rows ``(x, y, radius_m)``.
    n_points : m, the dimension of the problem.
    threat_velocities_m_s : ``(J, 2)`` world velocities; needed by the ``predicted`` and ``robust`` models.
    threat_model : ``static`` (threats held still, the paper), ``predicted`` or ``robust``.
    speed_m_s : UAV0's speed, which times the plan against the moving threats.
    enemy_turns : when and how far the threats may turn (the ``robust`` model; default: the paper's rule
        seen at t = 0).
    robust_horizon_s : the ``robust`` model stops growing the disks after this plan time (``None``: it
        never stops). The guarantee of the model covers the first ``robust_horizon_s`` seconds of the plan;
        beyond them the disks keep the size they had reached.
    risk : ``(samples, setting)`` of :mod:`.risk` in the world frame, for ``threat_model="risk"``: the
        threat term of the objective then uses the ``predicted`` distances, and the threat constraint
        is the risk check of the path S, P_1, ..., E flown at ``speed_m_s`` (straight on past E).
    yaw_unit : ``"deg"`` (the paper) or ``"rad"`` for the turn term of the objective.
    start_heading_constraint : the first segment turns at most ``max_turn_deg`` from ``heading_deg``.
    normalized : divide lengths by |SE| and turns by ``max_turn_deg`` in the objective.
    half_width_m : the airspace is ``[-half_width_m, half_width_m]^2``.
    max_turn_deg, min_segment_m : the limits of eqs. 1 and 2.
    weights : weights of the turn, length and threat terms of the objective (eq. 8).
    kernel : ``"auto"``, ``"numpy"`` or ``"numba"``: which implementation of the batched cost runs.
    """

    encoding: ClassVar[str] = ""

    def __init__(
        self,
        start: ArrayLike,
        target: ArrayLike,
        heading_deg: float,
        threats: Sequence[Sequence[float]] | NDArray[np.float64] = (),
        n_points: int = 9,
        *,
        threat_velocities_m_s: ArrayLike | None = None,
        threat_model: str = "static",
        speed_m_s: float = 200.0,
        enemy_turns: EnemyTurnRule | None = None,
        robust_horizon_s: float | None = None,
        risk: tuple[ThreatSamples, RiskSetting] | None = None,
        yaw_unit: str = PlanOptions.yaw_unit,
        start_heading_constraint: bool = PlanOptions.start_heading_constraint,
        normalized: bool = PlanOptions.normalized,
        half_width_m: float = 10_000.0,
        max_turn_deg: float = PlanOptions.max_turn_deg,
        min_segment_m: float = PlanOptions.min_segment_m,
        weights: Sequence[float] = PlanOptions.weights,
        distance_floor_m: float = PlanOptions.distance_floor_m,
        kernel: str = PlanOptions.kernel,
    ) -> None:
        if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer, float)) \
                or int(n_points) != n_points or n_points < 1:
            raise ValueError(f"n_points={n_points!r}: must be a positive integer")
        # the options' own checks (one home for their defaults and their rules)
        opts = PlanOptions(yaw_unit=yaw_unit, start_heading_constraint=start_heading_constraint,
                           normalized=normalized, max_turn_deg=max_turn_deg, min_segment_m=min_segment_m,
                           weights=weights,
                           distance_floor_m=distance_floor_m, kernel=kernel)
        if threat_model not in THREAT_MODELS:
            raise ValueError(f"threat_model={threat_model!r}: allowed values are {', '.join(THREAT_MODELS)}")
        if threat_model == "risk" and risk is None:
            raise ValueError("threat_model='risk' needs the threats' samples (risk=...)")
        w = np.asarray(opts.weights, dtype=float)
        self.half_width_m = _positive("half_width_m", half_width_m)
        self.start = _finite_point("start", start)
        self.target = _finite_point("target", target)
        for name, point in (("start", self.start), ("target", self.target)):
            if np.any(np.abs(point) > self.half_width_m):
                raise ValueError(f"{name}={point.tolist()}: must lie inside the airspace "
                                 f"[-{self.half_width_m:g}, {self.half_width_m:g}]^2")
        if isinstance(heading_deg, bool) or not math.isfinite(float(heading_deg)):
            raise ValueError(f"heading_deg={heading_deg!r}: must be a finite number")
        self.heading_deg = float(heading_deg)
        t = np.asarray(threats, dtype=float)
        if t.size == 0:
            t = np.zeros((0, 3))
        if t.ndim != 2 or t.shape[1] != 3:
            raise ValueError(f"threats: shape {np.shape(threats)}, expected (J, 3) rows (x, y, radius_m)")
        if not np.all(np.isfinite(t)):
            raise ValueError("threats: every x, y and radius_m must be finite")
        if np.any(t[:, 2] <= 0):
            raise ValueError("threat radius_m must be positive")
        self.threats = t
        if threat_velocities_m_s is None:
            vel = np.zeros((len(t), 2))
            if threat_model != "static" and len(t):
                raise ValueError(f"threat_model={threat_model!r} needs threat_velocities_m_s")
        else:
            vel = np.asarray(threat_velocities_m_s, dtype=float)
            if vel.shape != (len(t), 2) or not np.all(np.isfinite(vel)):
                raise ValueError(f"threat_velocities_m_s: shape {vel.shape}, expected ({len(t)}, 2) finite "
                                 "numbers (m/s)")
        self.threat_velocities_m_s = vel
        self.threat_model = threat_model
        self.speed_m_s = _positive("speed_m_s", speed_m_s)
        self.enemy_turns = enemy_turns or EnemyTurnRule.at(0.0, 10.0, 30.0, self.half_width_m)
        if robust_horizon_s is not None:
            robust_horizon_s = _positive("robust_horizon_s", robust_horizon_s)
        self.robust_horizon_s = robust_horizon_s
        self.n_points = int(n_points)
        max_turn_deg, min_segment_m = float(opts.max_turn_deg), float(opts.min_segment_m)
        distance_floor_m = float(opts.distance_floor_m)
        self.length_m = float(np.hypot(*(self.target - self.start)))
        if self.length_m <= 0.0:
            raise ValueError("start and target coincide: there is no path to plan")
        self.theta_rad = geometry.frame_angle_rad(self.start, self.target)
        self.options = {
            "yaw_unit": yaw_unit,
            "start_heading_constraint": bool(start_heading_constraint),
            "normalized": bool(normalized),
            "half_width_m": self.half_width_m,
            "max_turn_deg": max_turn_deg,
            "min_segment_m": min_segment_m,
            "weights": tuple(float(x) for x in w),
            "distance_floor_m": distance_floor_m,
            "kernel": kernel,
        }
        if t.shape[0] and distance_floor_m >= t[:, 2].min():
            raise ValueError(f"distance_floor_m={distance_floor_m}: must be below every threat radius")
        self._setup()  # the encoding's own geometry: box, stations or step
        if normalized:
            turn_scale, length_scale = 1.0 / max_turn_deg, 1.0 / self.length_m
        else:
            turn_scale = 1.0 if yaw_unit == "deg" else np.pi / 180.0
            length_scale = 1.0
        threats_frame = np.empty_like(t)
        threats_frame[:, :2] = geometry.to_frame(t[:, :2], self.start, self.theta_rad)
        threats_frame[:, 2] = t[:, 2]
        c, s = numerics.cos_sin(self.theta_rad)
        vel_frame = np.stack([c * vel[:, 0] + s * vel[:, 1], -s * vel[:, 0] + c * vel[:, 1]], axis=-1)
        self.cost_params = CostParams(
            encoding=kernel_numpy.EQUAL_STEP if self.encoding == "equal_step" else kernel_numpy.HEADING,
            threat_mode=_MODE[threat_model],
            seg_dx_m=self.length_m / (self.n_points + 1),
            end_x_m=self.length_m,
            step_m=float(getattr(self, "step_m", 0.0)),
            start_heading_rad=math.radians(self.heading_deg) - self.theta_rad,
            threats=np.ascontiguousarray(threats_frame),
            # the static model holds the threats still, whatever their velocity
            threat_velocity=np.ascontiguousarray(vel_frame if threat_model != "static" else 0.0 * vel_frame),
            deviation=self._deviation_table() if threat_model == "robust" else np.zeros((len(t), 2)),
            uav_speed_m_s=self.speed_m_s,
            frame=np.array([self.start[0], self.start[1], c, s]),
            half_width_m=self.half_width_m,
            start_offset_deg=float(np.degrees(self.theta_rad) - self.heading_deg),
            check_start_heading=bool(start_heading_constraint),
            max_turn_deg=max_turn_deg,
            min_segment_m=min_segment_m,
            weight_turn=float(w[0]),
            weight_length=float(w[1]),
            weight_threat=float(w[2]),
            turn_scale=float(turn_scale),
            length_scale=float(length_scale),
            distance_floor_m=distance_floor_m,
        )
        module = _select_kernel(kernel)
        self.kernel = module.__name__.rsplit("_", 1)[-1]  # "numpy" or "numba": what actually runs
        self._kernel = module.evaluate
        self._prepared = module.prepare(self.cost_params)
        self.risk = risk
        self.risk_packed = (None if risk is None
                            else pack(*risk, self.half_width_m, self.start, self.theta_rad))
        self.risk_cells = 0 if risk is None else risk[1].cells
        self._risk_compiled = compiled(self.kernel) if risk is not None else None

    # -- what an encoding provides -------------------------------------------------------------------
    def _setup(self) -> None:
        raise NotImplementedError

    def max_path_length_m(self) -> float:
        """An upper bound on the length of any path in the box (sizes the robust model's table)."""
        raise NotImplementedError

    def encode(self, path_m: ArrayLike) -> NDArray[np.float64]:
        """The decision vector ``(dim,)`` whose path follows the world polyline ``path_m`` ``(K, 2)``
        (which starts at :attr:`start`) as closely as this encoding allows, clipped to the box."""
        raise NotImplementedError

    # -- the problem protocol ------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        return self.n_points

    @property
    def deviation(self) -> NDArray[np.float64]:
        """The robust model's bound per threat at plan times 0, 1, ... s (zeros under other models)."""
        return self.cost_params.deviation

    @property
    def threat_mode(self) -> int:
        return self.cost_params.threat_mode

    def _deviation_table(self) -> NDArray[np.float64]:
        """The robust bound of each threat at plan times 0, 1, 2, ... s, covering every path in the box."""
        return deviation_tables(self.threats, self.threat_velocities_m_s, self.enemy_turns,
                                self.max_path_length_m() / self.speed_m_s, self.half_width_m,
                                self.robust_horizon_s)

    def _batch(self, Y: ArrayLike) -> NDArray[np.float64]:
        y = np.ascontiguousarray(np.atleast_2d(np.asarray(Y, dtype=float)))
        if y.ndim != 2 or y.shape[1] != self.dim:
            raise ValueError(f"expected candidates of shape (N, {self.dim}), got {np.shape(Y)}")
        return y

    def _run(self, Y: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Objective, violation, literal cost and hit probability (NaN unless ``risk``) of a batch."""
        y = self._batch(Y)
        objective, violation, paper = self._kernel(y, self._prepared)
        prob = np.full(len(y), np.nan)
        if self.risk_packed is not None:
            prob, extra = self._risk(y)
            violation = violation + extra
            paper = np.where(extra > 0.0, np.inf, paper)
        return objective, violation, paper, prob

    def _risk(self, y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        assert self.risk_packed is not None
        px, py = kernel_numpy.path_points(y, self.cost_params)
        cells, step = self.risk_cells, float(self.risk_packed[-1][2])
        n = len(y)
        if self._risk_compiled is None:
            ux, uy = polyline_grid(px, py, self.speed_m_s, cells, step)
        else:
            ux, uy = np.empty((n, cells + 1)), np.empty((n, cells + 1))
            self._risk_compiled.polyline_grid(px, py, self.speed_m_s, step, cells, ux, uy)
        return check(ux, uy, self.risk_packed, cells, self._risk_compiled)

    def evaluate(self, Y: ArrayLike) -> Evaluation:
        """Objective and violation of candidates ``Y`` of shape ``(N, dim)``."""
        objective, violation, _, _ = self._run(Y)
        return Evaluation(objective, violation)

    def paper_cost(self, Y: ArrayLike) -> NDArray[np.float64]:
        """The literal cost of eqs. 8-11 (degrees and metres), ``inf`` where any constraint breaks."""
        return self._run(Y)[2]

    def hit_probability(self, Y: ArrayLike) -> NDArray[np.float64]:
        """The risk model's estimated hit probability of each candidate (NaN under other models)."""
        return self._run(Y)[3]

    def waypoints(self, Y: ArrayLike) -> NDArray[np.float64]:
        """World coordinates of S, P_1..P_m, E for each candidate: shape ``(N, m + 2, 2)``."""
        x, y = kernel_numpy.path_points(self._batch(Y), self.cost_params)
        world = geometry.to_world(np.stack([x, y], axis=-1), self.start, self.theta_rad)
        world[:, 0] = self.start  # exact end points, free of rounding in the transform
        world[:, -1] = self.target
        return world

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(start={self.start.tolist()}, target={self.target.tolist()}, "
            f"heading_deg={self.heading_deg}, threats={self.threats.tolist()}, n_points={self.n_points}, "
            f"threat_model={self.threat_model!r})"
        )


class EqualStepProblem(PlanProblem):
    """Plan a path from ``start`` to ``target`` through ``n_points`` lateral offsets y' (metres).

    The stations lie at ``x'_k = k |ST| / (m + 1)`` on the segment ST; ``lower`` and ``upper`` (shape
    ``(m,)``) bound y' per station so that every waypoint stays inside the airspace, replacing
    constraint (3). Every other parameter is :class:`PlanProblem`'s.
    """

    encoding = "equal_step"

    def _setup(self) -> None:
        self.seg_dx_m = self.length_m / (self.n_points + 1)
        self.stations_m = self.seg_dx_m * np.arange(1, self.n_points + 1)
        lower, upper = geometry.station_box(self.start, self.theta_rad, self.stations_m, self.half_width_m)
        # S and T lie in the (convex) square, so the straight line y' = 0 always does: rounding in the
        # box of a line along a wall must not exclude it.
        self.lower, self.upper = np.minimum(lower, 0.0), np.maximum(upper, 0.0)

    def max_path_length_m(self) -> float:
        lo = np.concatenate([[0.0], self.lower, [0.0]])
        hi = np.concatenate([[0.0], self.upper, [0.0]])
        rise = np.maximum(hi[1:] - lo[:-1], hi[:-1] - lo[1:])
        return float(np.hypot(self.seg_dx_m, rise).sum())

    def encode(self, path_m: ArrayLike) -> NDArray[np.float64]:
        frame = geometry.to_frame(np.asarray(path_m, dtype=float), self.start, self.theta_rad)
        # A path that does not run forward along x' has no exact equal-step form: keep its forward part.
        keep = np.concatenate([[True], np.diff(np.maximum.accumulate(frame[:, 0])) > 0])
        xs, ys = frame[keep, 0], frame[keep, 1]
        y = np.interp(self.stations_m, xs, ys, right=0.0)
        return np.clip(y, self.lower, self.upper)


class HeadingProblem(PlanProblem):
    """Plan m turns, each followed by a straight step of ``step_m`` metres (docs/problem.md section 10).

    Variable k is the turn (degrees, counter-clockwise positive) at the start of step k, the first one
    relative to UAV0's current heading; the box is ``[-max_turn_deg, max_turn_deg]`` for each, so the turn
    limit and the start-heading rule hold by construction, and ``step_m >= min_segment_m`` is required so
    that the segment rule does too. The waypoints must stay inside the airspace (the one constraint left
    besides the threats). The path ends with a leg from P_m to ``target`` that adds its length, turn and
    threat proximity to the objective without being constrained.
    """

    encoding = "heading"

    def __init__(self, *args: Any, step_m: float = 1000.0, **kwargs: Any) -> None:
        self.step_m = _positive("step_m", step_m)
        super().__init__(*args, **kwargs)

    def _setup(self) -> None:
        limit = self.options["max_turn_deg"]
        if self.step_m < self.options["min_segment_m"]:
            raise ValueError(f"step_m={self.step_m:g}: must be >= "
                             f"min_segment_m={self.options['min_segment_m']:g}")
        self.lower = np.full(self.n_points, -limit)
        self.upper = np.full(self.n_points, limit)

    def max_path_length_m(self) -> float:
        return 2.0 * self.step_m * self.n_points + self.length_m

    def encode(self, path_m: ArrayLike) -> NDArray[np.float64]:
        p = np.asarray(path_m, dtype=float)
        seg = np.diff(p, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        keep = seg_len > 0
        p = np.vstack([p[:1], p[1:][keep]])
        cum = np.concatenate([[0.0], np.cumsum(seg_len[keep])])
        arcs = self.step_m * np.arange(self.n_points + 1)
        if len(p) < 2:
            return np.zeros(self.n_points)
        # beyond its end the path is continued straight along its last segment
        last_dir = (p[-1] - p[-2]) / max(cum[-1] - cum[-2], 1e-12)
        pts = np.stack([np.interp(arcs, cum, p[:, c]) for c in range(2)], axis=-1)
        beyond = arcs > cum[-1]
        pts[beyond] = p[-1] + (arcs[beyond] - cum[-1])[:, None] * last_dir
        headings = geometry.segment_headings_deg(pts)
        turns = geometry.wrap_deg(np.diff(np.concatenate([[self.heading_deg], headings])))
        return np.clip(turns, self.lower, self.upper)


def _select_kernel(name: str) -> ModuleType:
    """The kernel module: numba where asked or available ("auto"), else the numpy twin."""
    if name not in KERNELS:
        raise ValueError(f"kernel={name!r}: allowed values are {', '.join(KERNELS)}")
    if name == "numpy":
        return kernel_numpy
    try:
        from . import kernel_numba
    except ImportError:
        if name == "numba":
            raise
        return kernel_numpy
    return kernel_numba
