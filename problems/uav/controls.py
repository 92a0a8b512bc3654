"""The ``controls`` encoding (docs/problem.md section 10): turn commands over a time horizon, flown exactly.

The decision vector is m turn commands, degrees per time step, each in ``[-max_turn_deg,
max_turn_deg]``; command k is held for ``hold_steps`` steps, so the plan is ``m * hold_steps`` legs of
one time step each (200 m at 200 m/s), every leg turning from the previous one by its command. The
guidance flies such a path exactly (one heading per step, each within the turn limit), and no end
point is pinned: the path may go anywhere it can fly.

- Objective: the time, seconds, until the target's prediction is within UAV0's missile range along the
  path. The prediction flies straight on at the target's velocity and reflects at the walls, as the
  enemies do; along each leg the first contact is the closed-form root of the relative motion's
  distance, between the prediction's positions at the leg's ends. If that does not happen within the
  commands, their duration plus an admissible bound from the path's end E: unfold the reflections, so
  that the prediction is the straight line X(tau) = X + u tau; UAV0 at P has the folded target in range
  exactly when X(tau) is within R of the mirror image h(P) in the cell X(tau) is in, and |h(P) - h(E)|
  <= v tau, so no path from E can do it before ``min over the cells the line crosses of the smallest
  tau with |X + u tau - h(E)| = v tau + R`` (capped at :data:`TAIL_CAP_S`). A target twice as fast as
  UAV0 cannot be caught on the open plane, but it comes back from the walls: the bound stays finite
  and says where. With ``tail_detour_weight`` > 0 the bound also pays for the threats in its way
  (:func:`tail_detour_m`), and is then no longer a lower bound but a cost-to-go that sees them.
- Constraints: every vertex inside the airspace and *viable* (a turn at the limit to one side keeps
  the aircraft inside, see :mod:`.airspace`), the distances outside summed over the vertices and over
  :data:`AIRSPACE_SCALE_LEGS` legs' length; and the threats under the
  planning model, leg by leg as :mod:`.kernel_numpy` does (``static``, ``predicted``, ``robust``) or by
  the risk check of :mod:`.risk`. Threats are checked until the first whole second at which the target's
  prediction is in range (the mission would have ended).
- The cost reported as ``paper_cost`` is the objective where every constraint holds, ``inf`` elsewhere.

:class:`ControlsProblem` evaluates with the compiled kernel (:mod:`.kernel_risk`) or this module's
numpy twin (:func:`evaluate_numpy`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import airspace, geometry, numerics
from .kernel_numpy import MOVING, ROBUST, STATIC, _interp_rows
from .models import THREAT_MODELS, EnemyTurnRule, deviation_tables
from .options import KERNELS, PlanOptions
from .planning import Evaluation, _finite_point, _positive
from .risk import RiskSetting, ThreatSamples, check, compiled, counts_and_depth, fold, pack, polyline_grid

TAIL_CAP_S = 600.0  # the bound beyond the commands looks this far ahead of their end
MAX_IMAGES = 16  # cells of the unfolded plane the bound considers
# A vertex one leg's flight (200 m) outside, or non-viable by as much, weighs as much as the risk model's
# violation of a plan that the samples hit for sure. Over the half width (10 km), as before, leaving the
# square late in a plan was cheap, so under pressure the optimizers chose plans that dodge the threats by
# flying out of the airspace, which the guidance never flies: the estimate then described a path that
# could not be flown, and UAV0 met the threats along the wall.
AIRSPACE_SCALE_LEGS = 1.0
_MODE = {"static": STATIC, "predicted": MOVING, "robust": ROBUST, "risk": -1}


class ControlsProblem:
    """One plan in the controls encoding (see the module docstring).

    Parameters
    ----------
    start : UAV0's position (x, y), metres, world frame; ``heading_deg`` its track angle.
    target_m, target_velocity_m_s : the target's position and velocity (its prediction flies straight).
    threats : ``(J, 3)`` rows ``(x, y, radius_m)`` (radius with the planning margin).
    n_points : m, the number of commands; ``hold_steps`` steps each.
    range_m : UAV0's missile range.
    threat_velocities_m_s, threat_model, enemy_turns, robust_horizon_s : as
        :class:`.planning.PlanProblem` (``threat_model`` may also be ``risk``, with ``risk``).
    risk : ``(samples, setting)`` of :mod:`.risk` (world frame), for ``threat_model="risk"``.
    risk_weight_s : seconds added to the objective per unit of estimated hit probability (``risk``).
    wall_clearance_m, wall_weight_s : seconds added to the objective for flying within
        ``wall_clearance_m`` of a wall (:func:`wall_cost`, times ``wall_weight_s``; 0 turns it off).
    tail_detour_weight : the objective beyond the commands adds this many times the seconds of
        :func:`tail_detour_m` (0 turns it off: the admissible bound alone).
    speed_m_s, step_s : UAV0's speed and the time step (one leg).
    half_width_m, max_turn_deg, kernel : the airspace, the turn limit per step, the kernel.
    **plan_options : the other :class:`.options.PlanOptions` fields, checked and otherwise unused (they
        shape eq. 8, which this encoding does not minimise).
    """

    encoding = "controls"

    def __init__(
        self, start: ArrayLike, heading_deg: float, target_m: ArrayLike, target_velocity_m_s: ArrayLike,
        threats: Sequence[Sequence[float]] | NDArray[np.float64] = (), n_points: int = 9, *,
        hold_steps: int = 2, range_m: float = 5000.0, threat_velocities_m_s: ArrayLike | None = None,
        threat_model: str = "static", speed_m_s: float = 200.0, step_s: float = 1.0,
        enemy_turns: EnemyTurnRule | None = None, robust_horizon_s: float | None = None,
        risk: tuple[ThreatSamples, RiskSetting] | None = None, risk_weight_s: float = 0.0,
        wall_clearance_m: float = 0.0, wall_weight_s: float = 0.0, tail_detour_weight: float = 0.0,
        half_width_m: float = 10_000.0,
        max_turn_deg: float = PlanOptions.max_turn_deg, kernel: str = PlanOptions.kernel,
        **plan_options: Any,
    ) -> None:
        opts = PlanOptions(max_turn_deg=max_turn_deg, kernel=kernel, **plan_options)
        if isinstance(n_points, bool) or int(n_points) != n_points or n_points < 1:
            raise ValueError(f"n_points={n_points!r}: must be a positive integer")
        if isinstance(hold_steps, bool) or int(hold_steps) != hold_steps or hold_steps < 1:
            raise ValueError(f"hold_steps={hold_steps!r}: must be a positive integer")
        if threat_model not in (*THREAT_MODELS,):
            raise ValueError(f"threat_model={threat_model!r}: allowed values are {', '.join(THREAT_MODELS)}")
        if threat_model == "risk" and risk is None:
            raise ValueError("threat_model='risk' needs the threats' samples (risk=...)")
        self.half_width_m = _positive("half_width_m", half_width_m)
        self.start = _finite_point("start", start)
        if np.any(np.abs(self.start) > self.half_width_m):
            raise ValueError(f"start={self.start.tolist()}: must lie inside the airspace")
        self.heading_deg = float(heading_deg)
        if not math.isfinite(self.heading_deg):
            raise ValueError(f"heading_deg={heading_deg!r}: must be a finite number")
        self.target_m = _finite_point("target_m", target_m)
        self.target = self.target_m
        self.target_velocity_m_s = _finite_point("target_velocity_m_s", target_velocity_m_s)
        t = np.asarray(threats, dtype=float).reshape(-1, 3)
        self.threats = t
        vel = np.zeros((len(t), 2)) if threat_velocities_m_s is None else \
            np.asarray(threat_velocities_m_s, dtype=float).reshape(-1, 2)
        if vel.shape != (len(t), 2) or not np.all(np.isfinite(vel)):
            raise ValueError(f"threat_velocities_m_s: shape {vel.shape}, expected ({len(t)}, 2) finite "
                             "numbers")
        self.threat_velocities_m_s = vel
        self.threat_model = threat_model
        self.speed_m_s = _positive("speed_m_s", speed_m_s)
        self.step_s = _positive("step_s", step_s)
        self.range_m = _positive("range_m", range_m)
        self.n_points = int(n_points)
        self.hold_steps = int(hold_steps)
        self.legs = self.n_points * self.hold_steps
        self.max_turn_deg = float(opts.max_turn_deg)
        self.lower = np.full(self.n_points, -self.max_turn_deg)
        self.upper = np.full(self.n_points, self.max_turn_deg)
        self.options = {"max_turn_deg": self.max_turn_deg, "kernel": kernel, "hold_steps": self.hold_steps}
        self.enemy_turns = enemy_turns or EnemyTurnRule.at(0.0, 10.0, 30.0, self.half_width_m)
        self.robust_horizon_s = robust_horizon_s
        duration = self.legs * self.step_s
        self.deviation = (deviation_tables(t, vel, self.enemy_turns, duration, self.half_width_m,
                                           robust_horizon_s) if threat_model == "robust"
                          else np.zeros((len(t), 2)))
        self.threat_mode = _MODE[threat_model]
        leg = self.speed_m_s * self.step_s
        self.airspace_scale_m = AIRSPACE_SCALE_LEGS * leg
        self.circle_radius_m, offset_deg = airspace.turn_circle(leg, self.max_turn_deg)
        times = np.arange(self.legs + 1)[:, None] * self.step_s
        self.target_track = np.ascontiguousarray(
            fold(self.target_m + self.target_velocity_m_s * times, self.half_width_m))
        self.end_target_m = self.target_m + self.target_velocity_m_s * duration  # unfolded
        self.images, cap = mirror_images(self.end_target_m, self.target_velocity_m_s, self.half_width_m)
        self.tail_detour_weight = float(tail_detour_weight) if len(t) else 0.0
        if not (math.isfinite(self.tail_detour_weight) and self.tail_detour_weight >= 0.0):
            raise ValueError(f"tail_detour_weight={tail_detour_weight!r}: must be a finite number >= 0")
        self.params = np.array([
            self.start[0], self.start[1], math.radians(self.heading_deg), leg, self.step_s, self.hold_steps,
            self.half_width_m, self.circle_radius_m, math.radians(offset_deg), *self.end_target_m,
            *self.target_velocity_m_s, self.range_m, self.speed_m_s, float(self.threat_mode), cap,
            # cosines and sines for the kernel, whose libm calls would follow the CPU
            *numerics.cos_sin_deg(self.heading_deg), *numerics.cos_sin_deg(offset_deg),
            1.0 / self.airspace_scale_m, self.tail_detour_weight / self.speed_m_s,
        ])
        self.tail_cap_s = cap
        self.risk = risk
        self.risk_weight_s = float(risk_weight_s)
        self.wall_clearance_m = float(wall_clearance_m)
        self.wall_weight_s = float(wall_weight_s) if self.wall_clearance_m > 0 else 0.0
        self.risk_cells = risk[1].cells if risk is not None else 0
        self.risk_packed = pack(*risk, self.half_width_m) if risk is not None else None
        self.grid = max(self.legs, self.risk_cells) + 1
        if kernel not in KERNELS:
            raise ValueError(f"kernel={kernel!r}: allowed values are {', '.join(KERNELS)}")
        self._compiled = compiled(kernel)
        self.kernel = "numba" if self._compiled is not None else "numpy"
        self._threat_vel = np.ascontiguousarray(vel if threat_model != "static" else 0.0 * vel)

    @property
    def dim(self) -> int:
        return self.n_points

    def _batch(self, Y: ArrayLike) -> NDArray[np.float64]:
        y = np.ascontiguousarray(np.atleast_2d(np.asarray(Y, dtype=float)))
        if y.ndim != 2 or y.shape[1] != self.dim:
            raise ValueError(f"expected candidates of shape (N, {self.dim}), got {np.shape(Y)}")
        return y

    def _run(self, Y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Objective, violation and hit probability (NaN unless ``risk``) of a batch."""
        y = self._batch(Y)
        n = len(y)
        prob = np.full(n, np.nan)
        if self._compiled is not None:
            ux, uy = np.empty((n, self.grid)), np.empty((n, self.grid))
            out = np.empty((2, n))
            self._compiled.controls_cost(y, self.threats, self._threat_vel, self.deviation, self.target_track,
                                         self.images, self.params, ux, uy, out)
            if self.risk_packed is None and not self.wall_weight_s:
                return out[0], out[1], prob
            # the risk and wall terms in one compiled call, rounding as the numpy lines below do
            if self.risk_packed is not None:
                counts, depth = counts_and_depth(ux, uy, self.risk_packed, self.risk_cells, self._compiled)
                n_samples, bound = self.risk_packed[0].shape[2], self.risk_packed[-1][1]
            else:
                counts, depth, n_samples, bound = np.empty((n, 0)), np.empty(n), 1, 0.0
            self._compiled.finish(out, counts, depth, n_samples, bound, self.risk_weight_s, ux, uy, self.legs,
                                  self.half_width_m, self.wall_clearance_m or 1.0, self.wall_weight_s, prob)
            return out[0], out[1], prob
        objective, violation, ux, uy = evaluate_numpy(y, self)
        if self.risk_packed is not None:
            prob, extra = check(ux, uy, self.risk_packed, self.risk_cells, self._compiled)
            violation = violation + extra
            if self.risk_weight_s:
                objective = objective + self.risk_weight_s * prob
        if self.wall_weight_s:
            legs = slice(1, self.legs + 1)
            hugging = wall_cost(ux[:, legs], uy[:, legs], self.half_width_m, self.wall_clearance_m)
            objective = objective + self.wall_weight_s * hugging
        return objective, violation, prob

    def evaluate(self, Y: ArrayLike) -> Evaluation:
        """Objective and violation of candidates ``Y`` of shape ``(N, dim)``."""
        objective, violation, _ = self._run(Y)
        return Evaluation(objective, violation)

    def paper_cost(self, Y: ArrayLike) -> NDArray[np.float64]:
        """The objective where every constraint holds, ``inf`` elsewhere."""
        objective, violation, _ = self._run(Y)
        return np.where(violation == 0.0, objective, np.inf)

    def hit_probability(self, Y: ArrayLike) -> NDArray[np.float64]:
        """The risk model's estimated hit probability of each candidate (NaN under other models)."""
        return self._run(Y)[2]

    def waypoints(self, Y: ArrayLike) -> NDArray[np.float64]:
        """World positions of UAV0 at every time step of the plan: ``(N, legs + 1, 2)``."""
        y = self._batch(Y)
        px, py = positions(y, self)
        return np.stack([px, py], axis=-1)

    def encode(self, path_m: ArrayLike) -> NDArray[np.float64]:
        """The commands whose path follows the world polyline ``path_m`` (from :attr:`start`): the mean
        turn per step of each command's legs, clipped to the box."""
        p = np.asarray(path_m, dtype=float)
        gx, gy = polyline_grid(p[None, :, 0], p[None, :, 1], self.speed_m_s, self.legs, self.step_s)
        headings = geometry.segment_headings_deg(np.stack([gx[0], gy[0]], axis=-1))
        turns = geometry.wrap_deg(np.diff(np.concatenate([[self.heading_deg], headings])))
        return np.clip(turns.reshape(self.n_points, self.hold_steps).mean(axis=1), self.lower, self.upper)

    def __repr__(self) -> str:
        return (f"ControlsProblem(start={self.start.tolist()}, heading_deg={self.heading_deg}, "
                f"n_points={self.n_points}, hold_steps={self.hold_steps}, "
                f"threat_model={self.threat_model!r})")


def wall_cost(x_m: NDArray[np.float64], y_m: NDArray[np.float64], half_width_m: float,
              clearance_m: float) -> NDArray[np.float64]:
    """How much of a plan hugs the walls, in [0, 1]: the mean over its vertices ``(N, K)`` of
    ``(1 - d / clearance_m)^2`` where d, the distance to the nearest wall, is below ``clearance_m``.

    Why: the risk model looks 15 s ahead, and a plan that waits along a wall is safe for those 15 s
    while the threats that drift towards it close every way out; the losses of the tuning seeds were
    such traps (docs/algorithms.md). A plan away from the walls keeps turns to both sides open."""
    d = half_width_m - np.maximum(np.abs(x_m), np.abs(y_m))
    s = np.clip(1.0 - d / clearance_m, 0.0, 1.0)
    return (s * s).mean(axis=1)


def fold_with_sign(x: NDArray[np.float64],
                   half_width_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`.risk.fold` of free-plane coordinates and the sign (+1 or -1) that folding gives a velocity
    there (the reflecting motion's direction along that axis)."""
    period = 4.0 * half_width_m
    y = np.mod(x + half_width_m, period)
    inside = y <= 2.0 * half_width_m
    return np.where(inside, y - half_width_m, 3.0 * half_width_m - y), np.where(inside, 1.0, -1.0)


def tail_detour_m(ex: NDArray[np.float64], ey: NDArray[np.float64], mx: NDArray[np.float64],
                  my: NDArray[np.float64], flight_s: NDArray[np.float64], threats: NDArray[np.float64],
                  velocities_m_s: NDArray[np.float64], end_s: float, half_width_m: float,
                  speed_m_s: float) -> NDArray[np.float64]:
    """Metres of detour around the threats on the flight that the tail bound assumes, ``(N,)``.

    From the path's end ``(ex, ey)`` at plan time ``end_s``, UAV0 flies straight at ``speed_m_s`` for
    ``flight_s`` seconds towards ``(mx, my)`` (the target's prediction where the bound meets it,
    unfolded; folded here into the square). Each threat (rows ``(x, y, radius_m)`` at plan time 0, with
    ``velocities_m_s``) flies straight on from its prediction at ``end_s``, reflected at the walls;
    where the relative motion's closest approach h comes within the radius r, flying round it costs
    the two legs over the point r - h aside instead of the chord: ``2 (sqrt(a^2 + (r - h)^2) - a)``,
    ``a = sqrt(r^2 - h^2)`` (square roots only: libm's other functions differ by CPU). Summed over the
    threats.

    Why: the bound is admissible because it ignores the threats, so the fastest plans end where the
    straight way on runs through a threat, and UAV0 waits at its edge for a way that never opens (the
    tuning seeds' losses, docs/algorithms.md). A cost-to-go that sees the threats prefers the plan
    ending with a clear way round them."""
    cx_, sx = fold_with_sign(mx, half_width_m)
    cy_, sy = fold_with_sign(my, half_width_m)
    dx, dy = cx_ - ex, cy_ - ey
    dist = np.hypot(dx, dy)
    some = dist > 0.0
    safe = np.where(some, dist, 1.0)
    dirx, diry = speed_m_s * dx / safe, speed_m_s * dy / safe
    extra = np.zeros(len(ex))
    tiny = np.finfo(float).tiny
    for (x0, y0, r), (vx, vy) in zip(threats, velocities_m_s, strict=True):
        tx, tsx = fold_with_sign(np.array([x0 + vx * end_s]), half_width_m)
        ty, tsy = fold_with_sign(np.array([y0 + vy * end_s]), half_width_m)
        ax, ay = ex - tx[0], ey - ty[0]
        wx, wy = dirx - tsx[0] * vx, diry - tsy[0] * vy
        f = np.clip(-(ax * wx + ay * wy) / np.maximum(wx * wx + wy * wy, tiny), 0.0, flight_s)
        h = np.hypot(ax + f * wx, ay + f * wy)
        inside = some & (h < r)
        hh = np.minimum(h, r)
        a = np.sqrt(r * r - hh * hh)
        d = r - hh
        extra = extra + np.where(inside, 2.0 * (np.sqrt(a * a + d * d) - a), 0.0)
    return extra


def positions(Y: NDArray[np.float64], p: ControlsProblem) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """UAV0's world positions ``(N, grid)`` at every time step: the commands' legs, then straight on."""
    turns = np.repeat(Y, p.hold_steps, axis=1)
    extra = p.grid - 1 - p.legs
    if extra > 0:
        turns = np.concatenate([turns, np.zeros((len(Y), extra))], axis=1)
    psi = math.radians(p.heading_deg) + np.cumsum(np.radians(turns), axis=1)
    leg = p.speed_m_s * p.step_s
    cos, sin = numerics.cos_sin(psi)
    x = np.concatenate([np.full((len(Y), 1), p.start[0]), p.start[0] + np.cumsum(leg * cos, axis=1)], axis=1)
    y = np.concatenate([np.full((len(Y), 1), p.start[1]), p.start[1] + np.cumsum(leg * sin, axis=1)], axis=1)
    return x, y


def first_contact(ax: NDArray, ay: NDArray, wx: NDArray, wy: NDArray, reach2: float) -> NDArray[np.float64]:
    """First fraction ``tau`` in [0, 1] of a leg with ``|a + tau w| <= R``, else ``inf`` (vectorised)."""
    aa = ax * ax + ay * ay
    ww = wx * wx + wy * wy
    aw = ax * wx + ay * wy
    disc = aw * aw - ww * (aa - reach2)
    ok = (ww > 0.0) & (disc >= 0.0) & (aw < 0.0)
    tau = np.where(ok, (-aw - np.sqrt(np.maximum(disc, 0.0))) / np.where(ww > 0.0, ww, 1.0), np.inf)
    tau = np.where(tau <= 1.0, tau, np.inf)
    return np.where(aa <= reach2, 0.0, tau)


def mirror_images(point_m: NDArray[np.float64], velocity_m_s: NDArray[np.float64], half_width_m: float,
                  horizon_s: float = TAIL_CAP_S) -> tuple[NDArray[np.float64], float]:
    """The cells of the unfolded plane that the line ``point_m + velocity_m_s * tau`` crosses for
    ``tau`` in ``[0, horizon_s]`` (at most :data:`MAX_IMAGES`), as rows ``(offset_x, sign_x, offset_y,
    sign_y)`` mapping a point P of the square to its image ``(offset_x + sign_x P_x, ...)`` in that
    cell; and the time covered (``horizon_s``, or when the line leaves the last cell listed)."""
    w = half_width_m
    cell = [int(np.floor((point_m[c] + w) / (2.0 * w))) for c in range(2)]
    rows = []
    covered = horizon_s
    while True:
        rows.append([2.0 * w * cell[0], (-1.0) ** cell[0], 2.0 * w * cell[1], (-1.0) ** cell[1]])
        exits = [math.inf, math.inf]
        for c in range(2):
            v = float(velocity_m_s[c])
            if v != 0.0:
                wall = (2 * cell[c] + (1 if v > 0 else -1)) * w
                exits[c] = (wall - float(point_m[c])) / v
        nxt = min(exits)
        if nxt >= horizon_s:
            break
        if len(rows) == MAX_IMAGES:
            covered = nxt
            break
        for c in range(2):
            if exits[c] <= nxt:
                cell[c] += 1 if velocity_m_s[c] > 0 else -1
    return np.ascontiguousarray(rows, dtype=float), float(covered)


def intercept(dx: NDArray, dy: NDArray, u: NDArray[np.float64], speed: float,
              reach: float) -> NDArray[np.float64]:
    """Smallest ``tau >= 0`` with ``|d + u tau| = v tau + R`` (UAV0 flying straight from a point ``d``
    behind a target moving at ``u`` has it within ``R``), ``inf`` where there is none; vectorised."""
    c = dx * dx + dy * dy - reach * reach
    a = numerics.dot2(u, u) - speed * speed
    b = 2.0 * (dx * u[0] + dy * u[1]) - 2.0 * speed * reach
    if abs(a) < 1e-12:
        best = np.where(b < 0.0, -c / np.where(b < 0.0, b, -1.0), np.inf)
    else:
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        r1, r2 = (-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)
        best = np.where(r1 >= 0.0, r1, np.inf)
        best = np.where((r2 >= 0.0) & (r2 < best), r2, best)
        best = np.where(disc >= 0.0, best, np.inf)
    return np.where(c <= 0.0, 0.0, best)


def evaluate_numpy(Y: NDArray[np.float64], p: ControlsProblem) -> tuple[NDArray[np.float64], ...]:
    """Objective, violation (airspace and deterministic threats) and the grid positions ``(N, grid)``
    of commands ``Y`` ``(N, m)``: the numpy twin of :func:`.kernel_risk.controls_cost`."""
    n, legs, step, w = len(Y), p.legs, p.step_s, p.half_width_m
    x, y = positions(Y, p)
    psi = math.radians(p.heading_deg) + np.cumsum(np.radians(np.repeat(Y, p.hold_steps, axis=1)), axis=1)
    vx, vy = x[:, 1:legs + 1], y[:, 1:legs + 1]  # the vertices after each leg, and the heading into them
    outside = np.hypot(np.maximum(np.abs(vx) - w, 0.0), np.maximum(np.abs(vy) - w, 0.0))
    circle = airspace.circle_excess_m(np.stack([vx, vy], axis=-1), np.degrees(psi), p.speed_m_s * step,
                                      p.max_turn_deg, w).min(axis=-1)
    violation = ((outside + circle) / p.airspace_scale_m).sum(axis=1)
    # the target's prediction, at the legs' ends
    t = np.arange(legs + 1) * step
    rx, ry = x[:, :legs + 1] - p.target_track[:, 0], y[:, :legs + 1] - p.target_track[:, 1]
    reach2 = p.range_m * p.range_m
    tau = first_contact(rx[:, :-1], ry[:, :-1], np.diff(rx, axis=1), np.diff(ry, axis=1), reach2)
    hit = np.isfinite(tau)
    first = np.argmax(hit, axis=1)
    rows = np.arange(n)
    found = np.where(hit.any(axis=1), first * step + tau[rows, first] * step, np.inf)
    end = legs * step
    bound = np.full(n, p.tail_cap_s)
    met = np.zeros(n, dtype=bool)  # the bound meets the target's prediction (else it is the cap)
    for ox, sx, oy, sy in p.images:
        gap_x = p.end_target_m[0] - (ox + sx * x[:, legs])
        gap_y = p.end_target_m[1] - (oy + sy * y[:, legs])
        tau = intercept(gap_x, gap_y, p.target_velocity_m_s, p.speed_m_s, p.range_m)
        met |= tau < bound
        bound = np.minimum(bound, tau)
    tail = end + bound
    if p.tail_detour_weight:
        meet = p.end_target_m + np.where(met, bound, 0.0)[:, None] * p.target_velocity_m_s
        extra = tail_detour_m(x[:, legs], y[:, legs], meet[:, 0], meet[:, 1], bound, p.threats,
                              p._threat_vel, end, w, p.speed_m_s)
        tail = tail + np.where(met, extra, 0.0) * (p.tail_detour_weight / p.speed_m_s)
    objective = np.where(np.isfinite(found), found, tail)
    if p.threat_mode >= 0 and len(p.threats):
        in_range = rx * rx + ry * ry <= reach2  # (N, legs + 1) at the whole steps
        counted = ~np.logical_or.accumulate(in_range, axis=1)[:, :legs]  # leg l: none of 0..l in range
        tiny = np.finfo(float).tiny
        for j, (cx, cy, r) in enumerate(p.threats):
            ux_, uy_ = p._threat_vel[j]
            ax = x[:, :legs] - (cx + ux_ * t[:-1])
            ay = y[:, :legs] - (cy + uy_ * t[:-1])
            wx = x[:, 1:legs + 1] - (cx + ux_ * t[1:]) - ax
            wy = y[:, 1:legs + 1] - (cy + uy_ * t[1:]) - ay
            f = np.clip(-(ax * wx + ay * wy) / np.maximum(wx * wx + wy * wy, tiny), 0.0, 1.0)
            d = np.hypot(ax + f * wx, ay + f * wy)
            if p.threat_mode == ROBUST:
                d = d - _interp_rows(p.deviation[j], t[1:])
            breach = np.where(counted & (d <= r), np.maximum((r - d) / r, tiny), 0.0)
            violation = violation + breach.sum(axis=1)
    return objective, violation, x, y

