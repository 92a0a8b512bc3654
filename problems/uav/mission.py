"""The receding-horizon mission (SPEC section 6): replan, fly one control period, move the enemies."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from problems.uav.geometry import wrap_deg
from problems.uav.planning import EqualStepProblem
from problems.uav.scenario import Scenario
from problems.uav.simulation import closest_approach, fly_polyline, move_reflecting

OUTCOMES = ("success", "shot_down", "timeout")


class _Result(Protocol):
    x: NDArray[np.float64]
    objective: float
    violation: float
    feasible: bool
    evaluations: int
    iterations: int


class _Optimizer(Protocol):
    def minimize(
        self, problem: Any, budget: Any, rng: np.random.Generator, callback: Any = None
    ) -> _Result: ...


@dataclass
class PlanRecord:
    """One replan: when, the planned waypoints ``(m + 2, 2)`` in metres, and what it cost to find."""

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
    extra: dict[str, float] = field(default_factory=dict)


@dataclass
class MissionResult:
    """What a mission produced. ``trajectory`` rows are ``(t_s, aircraft, x_m, y_m, heading_deg)``."""

    outcome: str
    terminal_time_s: float
    trajectory: list[tuple[float, str, float, float, float]]
    plans: list[PlanRecord]
    min_threat_clearance_m: float
    max_turn_deg: float
    turn_violations: int  # seconds whose heading change exceeded the turn limit
    flown_length_m: float
    first_plan: Any = None  # the optimizer's full result for the plan at t = 0 (with its history)
    first_problem: EqualStepProblem | None = None

    @property
    def evaluations(self) -> int:
        return sum(p.evaluations for p in self.plans)

    @property
    def replans(self) -> int:
        return len(self.plans)


class UavOnlinePathProblem:
    """The online problem: at every replanning time build an :class:`EqualStepProblem` and solve it.

    Parameters
    ----------
    scenario : the aircraft and airspace.
    control_period_s : how long UAV0 flies one plan before replanning; a positive multiple of the
        scenario's time step.
    max_time_s : the mission times out when it has not succeeded by then (a multiple of the step).
    n_points : stations per plan (the dimension of each plan).
    threat_margin_m : added to every threat radius when planning (not when checking for a hit);
        0 is the paper. Plans treat threats as fixed, so a margin buys room for their motion.
    **problem_options : passed to every :class:`EqualStepProblem` (yaw unit, start-heading constraint...).
    """

    def __init__(
        self,
        scenario: Scenario,
        control_period_s: float = 1.0,
        max_time_s: float = 300.0,
        n_points: int = 9,
        threat_margin_m: float = 0.0,
        **problem_options: Any,
    ) -> None:
        dt = scenario.time_step_s
        steps = control_period_s / dt
        if control_period_s <= 0 or abs(steps - round(steps)) > 1e-9:
            raise ValueError(
                f"control_period_s={control_period_s}: must be a positive multiple of {dt} s"
            )
        max_steps = max_time_s / dt
        if max_time_s <= 0 or abs(max_steps - round(max_steps)) > 1e-9:
            raise ValueError(f"max_time_s={max_time_s}: must be a positive multiple of {dt} s")
        self.scenario = scenario
        self.control_period_s = float(control_period_s)
        self.steps_per_plan = int(round(steps))
        if threat_margin_m < 0:
            raise ValueError(f"threat_margin_m={threat_margin_m}: must be >= 0")
        self.max_time_s = float(max_time_s)
        self.n_points = int(n_points)
        self.threat_margin_m = float(threat_margin_m)
        self.problem_options = dict(problem_options)
        # Fail on bad options now rather than at the first replan, and load the compiled kernel now so
        # that compilation is not charged to the first plan's wall time.
        first = self.instance(*self.initial_state())
        first.evaluate(np.zeros((1, first.dim)))

    def initial_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Positions (m) and velocities (m/s) at t = 0, rows in :attr:`Scenario.aircraft` order."""
        ac = self.scenario.aircraft
        pos = np.array([[a.x_m, a.y_m] for a in ac])
        vel = np.array(
            [
                [a.speed_m_s * math.cos(math.radians(a.heading_deg)),
                 a.speed_m_s * math.sin(math.radians(a.heading_deg))]
                for a in ac
            ]
        )
        return pos, vel

    def instance(
        self, positions_m: NDArray[np.float64], velocities_m_s: NDArray[np.float64],
        uav_heading_deg: float | None = None,
    ) -> EqualStepProblem:
        """The plan to solve for the given state (rows in :attr:`Scenario.aircraft` order)."""
        sc = self.scenario
        if uav_heading_deg is None:
            uav_heading_deg = math.degrees(math.atan2(velocities_m_s[0, 1], velocities_m_s[0, 0]))
        threats = [
            (positions_m[2 + j, 0], positions_m[2 + j, 1], a.radius_m + self.threat_margin_m)
            for j, a in enumerate(sc.threats)
        ]
        return EqualStepProblem(
            positions_m[0], positions_m[1], uav_heading_deg, threats, self.n_points,
            half_width_m=sc.half_width_m, **self.problem_options,
        )

    def run(
        self,
        optimizer: _Optimizer,
        budget: Any = None,
        seed: int = 0,
        scenario_seed: int = 0,
        on_plan: Callable[[PlanRecord], None] | None = None,
        reference: Callable[[EqualStepProblem], dict[str, float]] | None = None,
    ) -> MissionResult:
        """Fly the mission with ``optimizer`` replanning every control period.

        ``seed`` drives the optimizer (one independent stream per replan, spawned from it);
        ``scenario_seed`` drives the enemies' turns, so every optimizer can face the same enemies.
        ``reference``, if given, is called with each replan's problem after the optimizer (outside its
        wall time); the floats it returns (e.g. ``{"lower_bound": ...}``) are merged into the plan's
        ``extra``.
        """
        sc = self.scenario
        dt = sc.time_step_s
        names = [a.name for a in sc.aircraft]
        radii = np.array([a.radius_m for a in sc.threats])
        speeds = np.array([a.speed_m_s for a in sc.aircraft])
        plan_seeds = np.random.SeedSequence(seed)
        enemy_rng = np.random.default_rng(np.random.SeedSequence(scenario_seed))
        turn_every = int(round(sc.turn_interval_s / dt))

        pos, vel = self.initial_state()
        heading = np.array([a.heading_deg for a in sc.aircraft])
        trajectory: list[tuple[float, str, float, float, float]] = []
        plans: list[PlanRecord] = []
        first_plan = None
        first_problem = None
        path = None
        flown_on_path = 0.0
        min_clearance = math.inf
        flown_length = 0.0
        outcome = "timeout"
        terminal = self.max_time_s

        def record(t: float, p: NDArray[np.float64]) -> None:
            for i, name in enumerate(names):
                trajectory.append((t, name, float(p[i, 0]), float(p[i, 1]), float(heading[i])))

        step = 0
        while True:
            t = step * dt
            record(t, pos)
            distance = float(np.hypot(*(pos[1] - pos[0])))
            if distance <= sc.uav.radius_m:
                outcome, terminal = "success", t
                break
            if t >= self.max_time_s - 1e-9:
                outcome, terminal = "timeout", t
                break
            if step % self.steps_per_plan == 0:
                problem = self.instance(pos, vel, heading[0])
                rng = np.random.default_rng(plan_seeds.spawn(1)[0])
                t0 = time.perf_counter()
                res = optimizer.minimize(problem, budget, rng)
                wall = time.perf_counter() - t0
                x = np.asarray(res.x, dtype=float).reshape(1, -1)
                path = problem.waypoints(x)[0]
                flown_on_path = 0.0
                rec = PlanRecord(
                    t_s=t, waypoints_m=path, objective=float(res.objective),
                    violation=float(res.violation), paper_cost=float(problem.paper_cost(x)[0]),
                    feasible=bool(res.feasible), evaluations=int(res.evaluations),
                    iterations=int(res.iterations), wall_s=wall, distance_to_target_m=distance,
                    stop_reason=str(getattr(res, "stop_reason", "")),
                    extra=dict(getattr(res, "extra", {}) or {}),
                )
                if reference is not None:
                    rec.extra.update(reference(problem))
                plans.append(rec)
                if first_plan is None:
                    first_plan, first_problem = res, problem
                if on_plan is not None:
                    on_plan(rec)

            # Enemies change course every turn_interval_s, before flying the next step.
            if step > 0 and step % turn_every == 0:
                change = enemy_rng.uniform(-sc.max_yaw_change_deg, sc.max_yaw_change_deg, len(names) - 1)
                heading[1:] = heading[1:] + change
                rad = np.radians(heading[1:])
                vel[1:, 0] = speeds[1:] * np.cos(rad)
                vel[1:, 1] = speeds[1:] * np.sin(rad)

            assert path is not None
            uav_track, flown_on_path, uav_heading = fly_polyline(
                path, flown_on_path, speeds[0] * dt, speeds[0]
            )
            flown_length += float(np.sum(np.hypot(*np.diff(uav_track.points_m, axis=0).T)))
            new_pos = pos.copy()
            new_pos[0] = uav_track.points_m[-1]
            vel[0] = speeds[0] * np.array(
                [math.cos(math.radians(uav_heading)), math.sin(math.radians(uav_heading))]
            )
            heading[0] = uav_heading
            contact: float | None = None
            for i in range(1, len(names)):
                track, vel[i] = move_reflecting(pos[i], vel[i], dt, sc.half_width_m)
                new_pos[i] = track.points_m[-1]
                heading[i] = math.degrees(math.atan2(vel[i, 1], vel[i, 0]))
                if i >= 2:
                    d, c = closest_approach(uav_track, track, radii[i - 2])
                    min_clearance = min(min_clearance, d - radii[i - 2])
                    if c is not None and (contact is None or c < contact):
                        contact = c
            pos = new_pos
            step += 1
            if contact is not None:
                outcome, terminal = "shot_down", t + contact
                record(step * dt, pos)
                break

        uav_headings = [row[4] for row in trajectory if row[1] == names[0]]
        turns = np.abs(wrap_deg(np.diff(uav_headings))) if len(uav_headings) > 1 else np.zeros(1)
        return MissionResult(
            outcome=outcome, terminal_time_s=float(terminal), trajectory=trajectory, plans=plans,
            min_threat_clearance_m=float(min_clearance), max_turn_deg=float(turns.max(initial=0.0)),
            turn_violations=int(np.sum(turns > self.problem_options.get("max_turn_deg", 30.0) + 1e-9)),
            flown_length_m=flown_length, first_plan=first_plan, first_problem=first_problem,
        )
