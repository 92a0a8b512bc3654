"""One planning instance of the 2D equal-step encoding (SPEC sections 3 and 4)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from problems.uav import geometry, kernel_numpy
from problems.uav.kernel_numpy import CostParams

YAW_UNITS = ("deg", "rad")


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


class EqualStepProblem:
    """Plan a path from ``start`` to ``target`` through ``n_points`` lateral offsets y' (metres).

    Parameters
    ----------
    start, target : (x, y) in metres, world frame.
    heading_deg : current track angle of the UAV, counter-clockwise from +x, degrees.
    threats : sequence of ``(x, y, radius_m)``; held fixed for this plan.
    n_points : number of interior stations m (the dimension of the problem).
    yaw_unit : ``"deg"`` (the paper) or ``"rad"`` for the turn term of the objective.
    start_heading_constraint : require the first segment to turn at most ``max_turn_deg`` from
        ``heading_deg`` (on by default; ``False`` restores the paper).
    normalized : divide lengths by |ST| and turns by ``max_turn_deg`` in the objective.
    half_width_m : the airspace is ``[-half_width_m, half_width_m]^2``.
    max_turn_deg, min_segment_m : the limits of eqs. 1 and 2.
    weights : weights of the turn, length and threat terms of the objective (eq. 8).
    kernel : ``"auto"``, ``"numpy"`` or ``"numba"``: which implementation of the batched cost runs.

    ``lower`` and ``upper`` (shape ``(m,)``) bound y' per station so that every waypoint stays inside
    the airspace; they replace constraint (3).
    """

    def __init__(
        self,
        start: ArrayLike,
        target: ArrayLike,
        heading_deg: float,
        threats: Sequence[Sequence[float]] | NDArray[np.float64] = (),
        n_points: int = 9,
        *,
        yaw_unit: str = "deg",
        start_heading_constraint: bool = True,
        normalized: bool = False,
        half_width_m: float = 10_000.0,
        max_turn_deg: float = 30.0,
        min_segment_m: float = 500.0,
        weights: Sequence[float] = (0.2, 0.3, 0.5),
        distance_floor_m: float = 1e-3,
        kernel: str = "auto",
    ) -> None:
        if int(n_points) != n_points or n_points < 1:
            raise ValueError(f"n_points={n_points!r}: must be a positive integer")
        if yaw_unit not in YAW_UNITS:
            raise ValueError(f"yaw_unit={yaw_unit!r}: allowed values are {', '.join(YAW_UNITS)}")
        if len(weights) != 3:
            raise ValueError(f"weights={weights!r}: must be three numbers (turn, length, threat)")
        self.start = np.asarray(start, dtype=float).reshape(2)
        self.target = np.asarray(target, dtype=float).reshape(2)
        self.heading_deg = float(heading_deg)
        t = np.asarray(threats, dtype=float).reshape(-1, 3)
        if np.any(t[:, 2] <= 0):
            raise ValueError("threat radius_m must be positive")
        self.threats = t
        self.n_points = int(n_points)
        self.length_m = float(np.hypot(*(self.target - self.start)))
        if self.length_m <= 0.0:
            raise ValueError("start and target coincide: there is no path to plan")
        self.theta_rad = geometry.frame_angle_rad(self.start, self.target)
        self.seg_dx_m = self.length_m / (self.n_points + 1)
        self.stations_m = self.seg_dx_m * np.arange(1, self.n_points + 1)
        self.lower, self.upper = geometry.station_box(
            self.start, self.theta_rad, self.stations_m, half_width_m
        )
        self.options = {
            "yaw_unit": yaw_unit,
            "start_heading_constraint": bool(start_heading_constraint),
            "normalized": bool(normalized),
            "half_width_m": float(half_width_m),
            "max_turn_deg": float(max_turn_deg),
            "min_segment_m": float(min_segment_m),
            "weights": tuple(float(w) for w in weights),
            "distance_floor_m": float(distance_floor_m),
            "kernel": kernel,
        }
        if normalized:
            turn_scale, length_scale = 1.0 / max_turn_deg, 1.0 / self.length_m
        else:
            turn_scale = 1.0 if yaw_unit == "deg" else np.pi / 180.0
            length_scale = 1.0
        threats_frame = np.empty_like(t)
        threats_frame[:, :2] = geometry.to_frame(t[:, :2], self.start, self.theta_rad)
        threats_frame[:, 2] = t[:, 2]
        self.cost_params = CostParams(
            seg_dx_m=self.seg_dx_m,
            threats=np.ascontiguousarray(threats_frame),
            start_offset_deg=float(np.degrees(self.theta_rad) - self.heading_deg),
            check_start_heading=bool(start_heading_constraint),
            max_turn_deg=float(max_turn_deg),
            min_segment_m=float(min_segment_m),
            weight_turn=float(weights[0]),
            weight_length=float(weights[1]),
            weight_threat=float(weights[2]),
            turn_scale=float(turn_scale),
            length_scale=float(length_scale),
            distance_floor_m=float(distance_floor_m),
        )
        if t.shape[0] and distance_floor_m >= t[:, 2].min():
            raise ValueError(f"distance_floor_m={distance_floor_m}: must be below every threat radius")
        module = _select_kernel(kernel)
        self.kernel = module.__name__.rsplit("_", 1)[-1]  # "numpy" or "numba": what actually runs
        self._kernel = module.evaluate
        self._prepared = module.prepare(self.cost_params)

    @property
    def dim(self) -> int:
        return self.n_points

    def _batch(self, Y: ArrayLike) -> NDArray[np.float64]:
        y = np.ascontiguousarray(np.atleast_2d(np.asarray(Y, dtype=float)))
        if y.ndim != 2 or y.shape[1] != self.dim:
            raise ValueError(f"expected candidates of shape (N, {self.dim}), got {np.shape(Y)}")
        return y

    def evaluate(self, Y: ArrayLike) -> Evaluation:
        """Objective and violation of candidates ``Y`` of shape ``(N, dim)``."""
        objective, violation, _ = self._kernel(self._batch(Y), self._prepared)
        return Evaluation(objective, violation)

    def paper_cost(self, Y: ArrayLike) -> NDArray[np.float64]:
        """The literal cost of eqs. 8-11 (degrees and metres), ``inf`` where any constraint breaks."""
        return self._kernel(self._batch(Y), self._prepared)[2]

    def waypoints(self, Y: ArrayLike) -> NDArray[np.float64]:
        """World coordinates of S, P_1..P_m, T for each candidate: shape ``(N, m + 2, 2)``."""
        y = self._batch(Y)
        n = y.shape[0]
        frame = np.zeros((n, self.n_points + 2, 2))
        frame[:, 1:-1, 0] = self.stations_m
        frame[:, -1, 0] = self.length_m
        frame[:, 1:-1, 1] = y
        world = geometry.to_world(frame, self.start, self.theta_rad)
        world[:, 0] = self.start  # exact end points, free of rounding in the transform
        world[:, -1] = self.target
        return world

    def __repr__(self) -> str:
        return (
            f"EqualStepProblem(start={self.start.tolist()}, target={self.target.tolist()}, "
            f"heading_deg={self.heading_deg}, threats={self.threats.tolist()}, n_points={self.n_points})"
        )


KERNELS = ("auto", "numpy", "numba")


def _select_kernel(name: str) -> ModuleType:
    """The kernel module: numba where asked or available ("auto"), else the numpy twin."""
    if name not in KERNELS:
        raise ValueError(f"kernel={name!r}: allowed values are {', '.join(KERNELS)}")
    if name == "numpy":
        return kernel_numpy
    try:
        from problems.uav import kernel_numba
    except ImportError:
        if name == "numba":
            raise
        return kernel_numpy
    return kernel_numba
