"""The receding-horizon mission (docs/problem.md sections 6 and 10).

Every second: check for the end; if a plan is due, build the planning instance under the mission's
planning model and solve it (:meth:`_Flight.replan`); let the enemies turn (:meth:`_Flight.turn_enemies`);
fly UAV0 one step along its plan, turning like an aircraft (:meth:`_Flight.fly`); move the enemies and
check for contact in continuous time (:meth:`_Flight.move_enemies`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, fields, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from . import airspace, audit, fallback, models, numerics, risk
from .controls import ControlsProblem
from .geometry import wrap_deg
from .guidance import PursuitGuidance, distance_to_path
from .options import MissionOptions, PlanningModel, PlanOptions, is_real
from .planning import EqualStepProblem, HeadingProblem, PlanProblem
from .records import OUTCOMES, MissionResult, PlanRecord
from .scenario import Scenario
from .simulation import Track, closest_approach, fly_straight, move_reflecting

__all__ = ["OUTCOMES", "MissionResult", "PlanRecord", "UavOnlinePathProblem"]
# The risk model's samples come from the run's seed sequence through this spawn key: a child the
# per-replan spawning of the optimizer's streams (keys 0, 1, 2, ...) never reaches.
RISK_SPAWN_KEY = 2**32
CHECK_SPAWN_KEY = 2**32 + 1  # the fallback's own samples (fallback_samples=fresh)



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


class UavOnlinePathProblem:
    """The online problem: at every replanning time build a plan under the planning model and solve it.

    Parameters
    ----------
    scenario : the aircraft and airspace.
    control_period_s : how long UAV0 flies one plan before replanning; a positive multiple of the
        scenario's time step.
    max_time_s : the mission times out when it has not succeeded by then (a multiple of the step).
    n_points : the dimension of each plan (stations or turns).
    planning : the planning model (default: ``PlanningModel()``, the one that measured best; the paper's
        is :data:`~.options.PAPER_MODEL`); its fields may also be given one by one as keywords
        (``threat_model="static"``), as the app does, and then replace the model's.
    **problem_options : :class:`~.options.PlanOptions` fields, passed to every plan problem (yaw unit,
        start-heading constraint, kernel...).
    """

    def __init__(
        self,
        scenario: Scenario,
        control_period_s: float = MissionOptions.control_period_s,
        max_time_s: float = MissionOptions.max_time_s,
        n_points: int = MissionOptions.n_points,
        *,
        planning: PlanningModel | None = None,
        **problem_options: Any,
    ) -> None:
        dt = scenario.time_step_s
        if not is_real(control_period_s) or not 0 < control_period_s < math.inf \
                or abs(control_period_s / dt - round(control_period_s / dt)) > 1e-9:
            raise ValueError(f"control_period_s={control_period_s}: must be a positive multiple of {dt} s")
        if not is_real(max_time_s) or not 0 < max_time_s < math.inf \
                or abs(max_time_s / dt - round(max_time_s / dt)) > 1e-9:
            raise ValueError(f"max_time_s={max_time_s}: must be a positive finite multiple of {dt} s")
        if isinstance(n_points, bool) or not is_real(n_points) or int(n_points) != n_points or n_points < 1:
            raise ValueError(f"n_points={n_points!r}: must be a positive integer")
        self.scenario = scenario
        self.control_period_s = float(control_period_s)
        self.steps_per_plan = int(round(control_period_s / dt))
        self.max_time_s = float(max_time_s)
        self.n_points = int(n_points)
        names = {f.name for f in fields(PlanningModel)}
        chosen = {k: problem_options.pop(k) for k in list(problem_options) if k in names}
        self.planning = replace(planning or PlanningModel(), **chosen)
        self.threat_margin_m = self.planning.threat_margin_m
        self.problem_options = dict(problem_options)
        self.max_turn_deg = float(self.problem_options.get("max_turn_deg", PlanOptions.max_turn_deg))
        self.guidance = PursuitGuidance(self.max_turn_deg, scenario.half_width_m)
        hold = self.planning.controls_step_s / dt
        if abs(hold - round(hold)) > 1e-9:
            raise ValueError(f"controls_step_s={self.planning.controls_step_s}: must be a positive multiple "
                             f"of {dt} s")
        self.controls_hold_steps = int(round(hold))
        pm = self.planning
        self.uses_risk = "risk" in (pm.threat_model, pm.fallback_threat_model)
        # the samples cover the risk horizon and the escape check's window
        self.sample_duration_s = max(pm.risk_horizon_s, self.control_period_s + pm.fallback_horizon_s
                                     if pm.fallback == "escape" else 0.0)
        # Fail on bad options now rather than at the first replan, and load the compiled kernel now so
        # that compilation is not charged to the first plan's wall time.
        first = self.instance(*self.initial_state())
        first.evaluate(np.zeros((1, first.dim)))

    def initial_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Positions (m) and velocities (m/s) at t = 0, rows in :attr:`Scenario.aircraft` order."""
        ac = self.scenario.aircraft
        pos = np.array([[a.x_m, a.y_m] for a in ac])
        vel = np.array([a.speed_m_s * np.array(numerics.cos_sin_deg(a.heading_deg)) for a in ac])
        return pos, vel

    def aim(self, positions_m: NDArray[np.float64],
            velocities_m_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """The point a plan made in this state heads for (before the horizon cuts it short)."""
        sc = self.scenario
        if self.planning.target_model == "current":
            return positions_m[1].copy()
        point, _ = models.aim_point(positions_m[0], sc.uav.speed_m_s, positions_m[1], velocities_m_s[1],
                                    sc.uav.radius_m, sc.half_width_m)
        return point

    def sample_threats(self, positions_m: NDArray[np.float64], velocities_m_s: NDArray[np.float64],
                       t_s: float, rng: np.random.Generator) -> risk.ThreatSamples:
        """The ``risk`` model's sampled futures of the threats from this state at mission time ``t_s``."""
        sc = self.scenario
        rule = models.EnemyTurnRule.at(t_s, sc.turn_interval_s, sc.max_yaw_change_deg, sc.half_width_m)
        radii = [a.radius_m + self.planning.threat_margin_m for a in sc.threats]
        return risk.sample_threats(positions_m[2:], velocities_m_s[2:], radii, rule,
                                   self.planning.risk_samples, self.sample_duration_s, rng)

    def risk_setting(self, positions_m: NDArray[np.float64],
                     velocities_m_s: NDArray[np.float64]) -> risk.RiskSetting:
        """The ``risk`` model's bound, horizon and the target's prediction in this state."""
        sc, pm = self.scenario, self.planning
        return risk.RiskSetting(pm.risk_bound, pm.risk_horizon_s, tuple(positions_m[1]),
                                tuple(velocities_m_s[1]), sc.uav.radius_m, sc.uav.speed_m_s)

    def instance(
        self, positions_m: NDArray[np.float64], velocities_m_s: NDArray[np.float64],
        uav_heading_deg: float | None = None, t_s: float = 0.0, threat_model: str | None = None,
        samples: risk.ThreatSamples | None = None,
    ) -> Any:
        """The plan to solve for the given state (rows in :attr:`Scenario.aircraft` order) at mission
        time ``t_s``; ``threat_model`` overrides the model's (to check a plan under another one).
        ``samples`` are the ``risk`` model's (drawn from seed 0 when not given: a mission draws its own,
        see :meth:`run`)."""
        sc = self.scenario
        pm = self.planning
        model = threat_model or pm.threat_model
        if uav_heading_deg is None:
            uav_heading_deg = math.degrees(numerics.atan2(float(velocities_m_s[0, 1]),
                                                          float(velocities_m_s[0, 0])))
        # A plan starts inside the airspace (the guidance keeps UAV0 there); the clip only guards
        # against rounding at a wall.
        start = np.clip(positions_m[0], -sc.half_width_m, sc.half_width_m)
        threats = [
            (positions_m[2 + j, 0], positions_m[2 + j, 1], a.radius_m + pm.threat_margin_m)
            for j, a in enumerate(sc.threats)
        ]
        options: dict[str, Any] = {
            "threat_velocities_m_s": velocities_m_s[2:], "threat_model": model,
            "speed_m_s": sc.uav.speed_m_s, "half_width_m": sc.half_width_m,
            "enemy_turns": models.EnemyTurnRule.at(t_s, sc.turn_interval_s, sc.max_yaw_change_deg,
                                                   sc.half_width_m),
            "robust_horizon_s": pm.robust_horizon_s,
            **self.problem_options,
        }
        if model == "risk":
            if samples is None:
                samples = self.sample_threats(positions_m, velocities_m_s, t_s, np.random.default_rng(0))
            options["risk"] = (samples, self.risk_setting(positions_m, velocities_m_s))
        if pm.encoding == "controls":
            return ControlsProblem(start, uav_heading_deg, positions_m[1], velocities_m_s[1], threats,
                                   self.n_points, hold_steps=self.controls_hold_steps,
                                   range_m=sc.uav.radius_m, step_s=sc.time_step_s,
                                   risk_weight_s=pm.risk_weight_s, wall_clearance_m=pm.wall_clearance_m,
                                   wall_weight_s=pm.wall_weight_s,
                                   tail_detour_weight=pm.tail_detour_weight, **options)
        end = models.plan_end(start, self.aim(positions_m, velocities_m_s), pm.horizon_m)
        if pm.encoding == "heading":
            return HeadingProblem(start, end, uav_heading_deg, threats, self.n_points,
                                  step_m=pm.heading_step_m, **options)
        return EqualStepProblem(start, end, uav_heading_deg, threats, self.n_points, **options)

    def run(
        self,
        optimizer: _Optimizer,
        budget: Any = None,
        seed: int = 0,
        scenario_seed: int = 0,
        on_plan: Callable[[PlanRecord], None] | None = None,
        reference: Callable[[PlanProblem], dict[str, float]] | None = None,
    ) -> MissionResult:
        """Fly the mission with ``optimizer`` replanning every control period.

        ``seed`` drives the optimizer (one independent stream per replan, spawned from it);
        ``scenario_seed`` drives the enemies' turns, so every optimizer can face the same enemies.
        ``reference``, if given, is called with each replan's problem after the optimizer (outside its
        wall time); the floats it returns (e.g. ``{"lower_bound": ...}``) are merged into the plan's
        ``extra``.
        """
        flight = _Flight(self, seed, scenario_seed)
        while True:
            flight.record()
            if flight.finished():
                break
            if flight.step % self.steps_per_plan == 0:
                rec = flight.replan(optimizer, budget, reference)
                if on_plan is not None:
                    on_plan(rec)
            flight.turn_enemies()
            uav_track = flight.fly()
            if flight.move_enemies(uav_track):
                break
        result = flight.result()
        audit.realised_hits(self, result, scenario_seed)
        return result

    def enemy_future(self, scenario_seed: int = 0, duration_s: float | None = None) -> list[list[Track]]:
        """The enemies' motion, which no plan changes: for each time step, one :class:`Track` per enemy
        (target first, then the threats), each spanning that step with its reflections as breakpoints.
        The same draws as :meth:`run` with this ``scenario_seed``. ``duration_s`` defaults to
        ``max_time_s``."""
        flight = _Flight(self, 0, scenario_seed)
        steps = int(round((self.max_time_s if duration_s is None else duration_s) / flight.dt))
        out: list[list[Track]] = []
        for _ in range(steps):
            flight.turn_enemies()
            out.append(flight.move_enemies_only())
        return out

    def fly_path(self, path_m: NDArray[np.float64], scenario_seed: int = 0) -> MissionResult:
        """Fly one fixed world path ``(K, 2)`` from UAV0's start, with no replanning, through the same
        simulator as :meth:`run` (guidance, enemies, contact checks): how a path found offline, such as
        the clairvoyant ceiling's, is audited. A path of one waypoint per second of flight whose heading
        changes by at most the turn limit per second is flown exactly."""
        path = np.asarray(path_m, dtype=float)
        flight = _Flight(self, 0, scenario_seed)
        if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2 or not np.all(np.isfinite(path)):
            raise ValueError(f"path_m: shape {path.shape}, expected (K >= 2, 2) finite points in metres")
        if not np.allclose(path[0], flight.pos[0]):
            raise ValueError(f"path_m starts at {path[0].tolist()}, not at UAV0's start "
                             f"{flight.pos[0].tolist()}")
        flight.path = path
        while True:
            flight.record()
            if flight.finished():
                break
            flight.turn_enemies()
            uav_track = flight.fly()
            if flight.move_enemies(uav_track):
                break
        return flight.result()


class _Flight:
    """The state of one mission as it is flown; each method is one step of the loop, in order."""

    def __init__(self, mission: UavOnlinePathProblem, seed: int, scenario_seed: int) -> None:
        sc = mission.scenario
        self.mission = mission
        self.sc = sc
        self.dt = sc.time_step_s
        self.names = [a.name for a in sc.aircraft]
        self.radii = np.array([a.radius_m for a in sc.threats])
        self.speeds = np.array([a.speed_m_s for a in sc.aircraft])
        self.plan_seeds = np.random.SeedSequence(seed)
        self.risk_seeds = np.random.SeedSequence(seed, spawn_key=(RISK_SPAWN_KEY,))
        self.check_seeds = np.random.SeedSequence(seed, spawn_key=(CHECK_SPAWN_KEY,))
        self.enemy_rng = np.random.default_rng(np.random.SeedSequence(scenario_seed))
        self.turn_every = int(round(sc.turn_interval_s / self.dt))
        self.pos, self.vel = mission.initial_state()
        self.heading = np.array([a.heading_deg for a in sc.aircraft])
        self.step = 0
        self.trajectory: list[tuple[float, str, float, float, float, float]] = []
        self.plans: list[PlanRecord] = []
        self.first_plan: Any = None
        self.first_problem: Any = None
        self.path: NDArray[np.float64] | None = None  # what UAV0 follows
        self.progress_m = 0.0
        self.deviation_m = 0.0
        self.deviations: list[float] = []
        self.saturated = 0
        self.min_clearance = math.inf
        self.flown_length = 0.0
        self.outside_s = 0.0
        self.kept_airspace = 0
        self.outcome, self.terminal = "timeout", mission.max_time_s

    @property
    def t(self) -> float:
        return self.step * self.dt

    def record(self) -> None:
        for i, name in enumerate(self.names):
            dev = self.deviation_m if i == 0 else math.nan
            self.trajectory.append((self.t, name, float(self.pos[i, 0]), float(self.pos[i, 1]),
                                    float(self.heading[i]), dev))

    def finished(self) -> bool:
        """Success (the target within UAV0's missile range at a step) or timeout."""
        if float(np.hypot(*(self.pos[1] - self.pos[0]))) <= self.sc.uav.radius_m:
            self.outcome, self.terminal = "success", self.t
            return True
        if self.t >= self.mission.max_time_s - 1e-9:
            self.outcome, self.terminal = "timeout", self.t
            return True
        return False

    def replan(self, optimizer: _Optimizer, budget: Any,
               reference: Callable[[Any], dict[str, float]] | None) -> PlanRecord:
        """Build the plan for the current state, solve it, and choose what to fly."""
        start = time.perf_counter()
        m = self.mission
        pm = m.planning
        samples = None
        if m.uses_risk:  # the planner's own stream, never the optimizer's nor the enemies'
            samples = m.sample_threats(self.pos, self.vel, self.t,
                                       np.random.default_rng(self.risk_seeds.spawn(1)[0]))
        problem = m.instance(self.pos, self.vel, self.heading[0], self.t, samples=samples)
        rng = np.random.default_rng(self.plan_seeds.spawn(1)[0])
        kwargs: dict[str, Any] = {}
        if pm.warm_start and self.path is not None:
            kwargs["x0"] = problem.encode(self._remaining_path())[None]
        t0 = time.perf_counter()
        res = optimizer.minimize(problem, budget, rng, **kwargs)
        wall = time.perf_counter() - t0
        x = np.asarray(res.x, dtype=float).reshape(1, -1)
        plan = problem.waypoints(x)[0]
        if pm.threat_model == "robust":
            robust_ok = bool(res.feasible)
        else:
            robust_ok = bool(m.instance(self.pos, self.vel, self.heading[0], self.t, "robust")
                             .evaluate(x).violation[0] == 0.0)
        flown, path, checked, passed = "plan", plan, False, False
        if pm.fallback != "none":
            check = problem
            check_samples = samples
            if samples is not None and pm.fallback_samples == "fresh":
                check_samples = m.sample_threats(self.pos, self.vel, self.t,
                                                 np.random.default_rng(self.check_seeds.spawn(1)[0]))
            if pm.fallback_threat_model not in (None, problem.threat_model) or check_samples is not samples:
                check = m.instance(self.pos, self.vel, self.heading[0], self.t, pm.fallback_threat_model,
                                   samples=check_samples)
            args = (check, plan, self.pos[0], float(self.heading[0]), self.speeds[0], m.max_turn_deg)
            if pm.fallback == "evasive":
                flown, path = fallback.safest(*args, pm.fallback_horizon_s, self.dt)
            else:
                flown, path, passed = fallback.escape(*args, pm.fallback_horizon_s, m.control_period_s,
                                                      self.dt)
                checked = True
        hit_p = float(problem.hit_probability(x)[0]) if problem.threat_model == "risk" else math.nan
        rec = PlanRecord(
            t_s=self.t, waypoints_m=plan, objective=float(res.objective), violation=float(res.violation),
            paper_cost=float(problem.paper_cost(x)[0]), feasible=bool(res.feasible),
            evaluations=int(res.evaluations), iterations=int(res.iterations), wall_s=wall,
            distance_to_target_m=float(np.hypot(*(self.pos[1] - self.pos[0]))),
            stop_reason=str(getattr(res, "stop_reason", "")), flown=flown, robust_feasible=robust_ok,
            flown_path_m=path, extra=dict(getattr(res, "extra", {}) or {}), hit_probability=hit_p,
            check_horizon_s=audit.check_horizon_s(m, plan, self.pos[1], self.vel[1]),
            escape_checked=checked, escape_passed=passed,
        )
        rec.replan_s = time.perf_counter() - start
        if reference is not None:
            rec.extra.update(reference(problem))
        self.plans.append(rec)
        if self.first_plan is None:
            self.first_plan, self.first_problem = res, problem
        self.path, self.progress_m, self.deviation_m = path, 0.0, 0.0
        return rec

    def _remaining_path(self) -> NDArray[np.float64]:
        """The path being followed, from UAV0's position on (where a warm start picks it up)."""
        assert self.path is not None
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.path, axis=0).T))])
        ahead = self.path[cum > self.progress_m + 1e-9]
        return np.vstack([self.pos[0], ahead]) if len(ahead) else np.vstack([self.pos[0], self.path[-1:]])

    def turn_enemies(self) -> None:
        """Enemies change course every turn interval before the next step (docs/problem.md, section 2)."""
        if self.step > 0 and self.step % self.turn_every == 0:
            sc = self.sc
            change = self.enemy_rng.uniform(-sc.max_yaw_change_deg, sc.max_yaw_change_deg,
                                            len(self.names) - 1)
            self.heading[1:] = self.heading[1:] + change
            cos, sin = numerics.cos_sin_deg(self.heading[1:])
            self.vel[1:, 0] = self.speeds[1:] * cos
            self.vel[1:, 1] = self.speeds[1:] * sin

    def fly(self) -> Track:
        """UAV0 flies one step: the guidance's heading, straight, at its speed."""
        assert self.path is not None
        step_m = self.speeds[0] * self.dt
        cmd = self.mission.guidance.command(self.path, self.pos[0], float(self.heading[0]), self.progress_m,
                                            step_m)
        self.saturated += cmd.saturated
        self.kept_airspace += cmd.kept_airspace
        track = fly_straight(self.pos[0], cmd.heading_deg, self.speeds[0], self.dt)
        self.outside_s += airspace.seconds_outside(track.points_m[0], track.points_m[-1], self.dt,
                                                   self.sc.half_width_m)
        self.heading[0] = cmd.heading_deg
        self.vel[0] = self.speeds[0] * np.array(numerics.cos_sin_deg(cmd.heading_deg))
        self.progress_m = cmd.progress_m
        self.flown_length += step_m
        return track

    def move_enemies_only(self) -> list[Track]:
        """The enemies' step without UAV0 (for :meth:`UavOnlinePathProblem.enemy_future`)."""
        tracks = []
        for i in range(1, len(self.names)):
            track, self.vel[i] = move_reflecting(self.pos[i], self.vel[i], self.dt, self.sc.half_width_m)
            self.pos[i] = track.points_m[-1]
            self.heading[i] = math.degrees(numerics.atan2(float(self.vel[i, 1]), float(self.vel[i, 0])))
            tracks.append(track)
        self.step += 1
        return tracks

    def move_enemies(self, uav_track: Track) -> bool:
        """The enemies fly one step (reflecting at the border); returns whether UAV0 was hit on the way."""
        new_pos = self.pos.copy()
        new_pos[0] = uav_track.points_m[-1]
        contact: float | None = None
        for i in range(1, len(self.names)):
            track, self.vel[i] = move_reflecting(self.pos[i], self.vel[i], self.dt, self.sc.half_width_m)
            new_pos[i] = track.points_m[-1]
            self.heading[i] = math.degrees(numerics.atan2(float(self.vel[i, 1]), float(self.vel[i, 0])))
            if i >= 2:
                r = self.radii[i - 2]
                d, c = closest_approach(uav_track, track, r)
                self.min_clearance = min(self.min_clearance, d - r)
                if c is not None and (contact is None or c < contact):
                    contact = c
        t = self.t
        self.pos = new_pos
        self.step += 1
        assert self.path is not None
        self.deviation_m = distance_to_path(self.pos[0], self.path)
        self.deviations.append(self.deviation_m)
        if contact is not None:
            self.outcome, self.terminal = "shot_down", t + contact
            self.record()
            return True
        return False

    def result(self) -> MissionResult:
        uav_headings = [row[4] for row in self.trajectory if row[1] == self.names[0]]
        turns = np.abs(wrap_deg(np.diff(uav_headings))) if len(uav_headings) > 1 else np.zeros(1)
        devs = np.array(self.deviations) if self.deviations else np.zeros(1)
        return MissionResult(
            outcome=self.outcome, terminal_time_s=float(self.terminal), trajectory=self.trajectory,
            plans=self.plans, min_threat_clearance_m=float(self.min_clearance),
            max_turn_deg=float(turns.max(initial=0.0)),
            turn_violations=int(np.sum(turns > self.mission.max_turn_deg + 1e-9)),
            flown_length_m=self.flown_length, max_plan_deviation_m=float(devs.max()),
            mean_plan_deviation_m=float(devs.mean()), guidance_saturated_s=int(self.saturated),
            planning=asdict(self.mission.planning), first_plan=self.first_plan,
            first_problem=self.first_problem, seconds_outside_airspace=self.outside_s,
            viability_overrides=self.kept_airspace,
        )
