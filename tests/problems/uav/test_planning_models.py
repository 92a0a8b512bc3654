"""Planning models (docs/problem.md section 10): threat and target models, horizon, the heading encoding, guidance,
the evasive fallback, and the robust model's guarantee."""

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from metaopt.problems.uav import PAPER_MODEL, Aircraft, Scenario, UavOnlinePathProblem
from metaopt.problems.uav.fallback import evasive_manoeuvres, path_violation
from metaopt.problems.uav.geometry import wrap_deg
from metaopt.problems.uav.guidance import PursuitGuidance, distance_to_path
from metaopt.problems.uav.models import (
    EnemyTurnRule,
    aim_point,
    deviation_bound_m,
    plan_end,
    turn_deviation_table,
)
from metaopt.problems.uav.options import PlanningModel
from metaopt.problems.uav.planning import EqualStepProblem, HeadingProblem
from metaopt.problems.uav.simulation import Track, closest_approach, move_reflecting

HW = 10_000.0
THREATS = [(-7000.0, 7000.0, 3000.0), (0.0, 0.0, 3000.0), (7000.0, -7000.0, 3000.0)]
VEL = np.array([[-141.42, -141.42], [-141.42, -141.42], [-141.42, -141.42]])


def problem(cls=EqualStepProblem, model="static", kernel="numpy", **kw):
    if cls is HeadingProblem:
        kw.setdefault("step_m", 800.0)
    return cls((-9000.0, -9000.0), (9000.0, 9000.0), 45.0, THREATS, 9, threat_velocities_m_s=VEL,
               threat_model=model, kernel=kernel, **kw)


def uniform(p, n, seed=0):
    rng = np.random.default_rng(seed)
    return p.lower + rng.random((n, p.dim)) * (p.upper - p.lower)


# ---------------------------------------------------------------- target model and horizon


def test_aim_point_meets_the_target_in_range():
    s, t, u = np.array([-9000.0, -9000.0]), np.array([9000.0, 9000.0]), np.array([-282.84, -282.84])
    point, tau = aim_point(s, 200.0, t, u, 5000.0, HW)
    # head on at 200 + 400 m/s: in range after (25456 - 5000) / 600 s
    assert tau == pytest.approx((math.hypot(18000, 18000) - 5000.0) / (200.0 + math.hypot(*u)), rel=1e-9)
    assert point == pytest.approx(t + u * tau)
    assert math.hypot(*(point - s)) == pytest.approx(200.0 * tau + 5000.0, rel=1e-12)


def test_aim_point_crossing_target_is_led():
    s, t, u = np.array([0.0, -3000.0]), np.array([-4000.0, 0.0]), np.array([400.0, 0.0])
    point, tau = aim_point(s, 200.0, t, u, 1000.0, HW)
    assert tau is not None and point[0] > t[0]  # aimed ahead of the target, not at it
    assert math.hypot(*(t + u * tau - s)) == pytest.approx(200.0 * tau + 1000.0, rel=1e-12)


def test_aim_point_without_intercept_is_the_current_position():
    # the target flies straight away at twice UAV0's speed: no point can be reached in time
    s, t, u = np.array([-9000.0, 0.0]), np.array([0.0, 0.0]), np.array([400.0, 0.0])
    point, tau = aim_point(s, 200.0, t, u, 5000.0, HW)
    assert tau is None and point == pytest.approx(t)


def test_aim_point_in_range_already_and_clipped_into_the_airspace():
    point, tau = aim_point([0, 0], 200.0, [3000, 0], [400, 0], 5000.0, HW)
    assert tau == 0.0 and point == pytest.approx([3000, 0])
    # a fast target near the wall, coming at UAV0 along it: the aim point would lie outside
    point, tau = aim_point([9000, -9000], 200.0, [9900, 9000], [100, -400], 1000.0, HW)
    assert tau is not None and np.all(np.abs(point) <= HW)


def test_plan_end_cuts_at_the_horizon():
    assert plan_end([0, 0], [3000, 4000], None) == pytest.approx([3000, 4000])
    assert plan_end([0, 0], [3000, 4000], 10_000.0) == pytest.approx([3000, 4000])
    assert plan_end([0, 0], [3000, 4000], 2500.0) == pytest.approx([1500, 2000])


def test_mission_plans_toward_the_predicted_aim_within_the_horizon():
    sc = Scenario.paper()
    m = UavOnlinePathProblem(sc, target_model="predicted", horizon_m=6000.0, encoding="equal_step")
    pos, vel = m.initial_state()
    p = m.instance(pos, vel)
    aim, _ = aim_point(pos[0], 200.0, pos[1], vel[1], 5000.0, HW)
    assert p.length_m == pytest.approx(6000.0)
    direction = (p.target - p.start) / 6000.0
    assert direction == pytest.approx((aim - pos[0]) / np.hypot(*(aim - pos[0])))
    assert UavOnlinePathProblem(sc, planning=PAPER_MODEL).instance(pos, vel).target == pytest.approx(pos[1])


# ---------------------------------------------------------------- the robust model's bound


@pytest.mark.parametrize("t, expect", [(0.0, 10.0), (3.0, 7.0), (10.0, 0.0), (15.0, 5.0), (20.0, 0.0)])
def test_enemy_turn_rule_seen_from_a_replan(t, expect):
    # a plan made at t = 10 is made before the turn of t = 10: it sees that turn at plan time 0
    assert EnemyTurnRule.at(t, 10.0, 30.0, HW).time_to_turn_s == expect


def test_turn_deviation_is_exact_until_the_second_turn():
    rule = EnemyTurnRule(time_to_turn_s=4.0)
    table = turn_deviation_table(200.0, rule, 60.0)
    tau = np.arange(len(table), dtype=float)
    first = (tau >= 4) & (tau <= 14)
    assert np.all(table[tau <= 4] == 0.0)
    assert table[first] == pytest.approx(2 * 200.0 * math.sin(math.radians(15)) * (tau[first] - 4.0))
    assert np.all(np.diff(table) >= 0) and np.all(np.diff(table, 2) >= -1e-9)  # grows, ever faster
    # once the heading may be reversed it grows at twice the speed
    assert table[-1] - table[-2] == pytest.approx(400.0)


def _enemy_future(pos, vel, rule, turns_deg, times):
    """Positions of an enemy obeying docs/problem.md section 2 at the given plan times: turns at the rule's
    instants, reflection at the border. Returns ``(len(times), 2)``."""
    out = []
    p, v = np.array(pos, float), np.array(vel, float)
    t_now, k = 0.0, 0
    next_turn = rule.time_to_turn_s
    for t in times:
        while next_turn <= t:
            if next_turn > t_now:
                tr, v = move_reflecting(p, v, next_turn - t_now, HW)
                p, t_now = tr.points_m[-1], next_turn
            a = math.radians(turns_deg[k % len(turns_deg)])
            v = np.array([math.cos(a) * v[0] - math.sin(a) * v[1], math.sin(a) * v[0] + math.cos(a) * v[1]])
            k += 1
            next_turn += rule.turn_interval_s
        if t > t_now:
            tr, v = move_reflecting(p, v, t - t_now, HW)
            p, t_now = tr.points_m[-1], t
        out.append(p.copy())
    return np.array(out)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-9900, 9900), y=st.floats(-9900, 9900), heading=st.floats(-180, 180),
       speed=st.floats(50, 400), to_turn=st.integers(0, 9),
       turns=st.lists(st.floats(-30, 30), min_size=8, max_size=8))
def test_deviation_bound_covers_every_admissible_enemy(x, y, heading, speed, to_turn, turns):
    rule = EnemyTurnRule(time_to_turn_s=float(to_turn))
    pos = np.array([x, y])
    vel = speed * np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading))])
    table = turn_deviation_table(speed, rule, 80.0)
    times = np.linspace(0.0, 80.0, 161)
    actual = _enemy_future(pos, vel, rule, turns, times)
    bound = deviation_bound_m(times, table, pos, vel, HW)
    gap = np.hypot(*(actual - (pos + vel * times[:, None])).T)
    assert np.all(gap <= bound + 1e-6)


# ---------------------------------------------------------------- kernels


@pytest.mark.parametrize("cls", [EqualStepProblem, HeadingProblem])
@pytest.mark.parametrize("model", ["static", "predicted", "robust"])
def test_numba_kernel_equals_numpy_twin(cls, model):
    pytest.importorskip("numba")
    kw = {"enemy_turns": EnemyTurnRule(time_to_turn_s=3.0)}
    a, b = problem(cls, model, "numpy", **kw), problem(cls, model, "numba", **kw)
    Y = uniform(a, 3000, seed=1)
    ea, eb = a.evaluate(Y), b.evaluate(Y)
    np.testing.assert_allclose(eb.objective, ea.objective, rtol=1e-9)
    np.testing.assert_allclose(eb.violation, ea.violation, rtol=1e-9, atol=1e-12)
    assert np.array_equal(ea.feasible, eb.feasible)
    pa, pb = a.paper_cost(Y), b.paper_cost(Y)
    assert np.array_equal(np.isfinite(pa), ea.feasible) and np.array_equal(np.isfinite(pb), eb.feasible)
    np.testing.assert_allclose(pb[np.isfinite(pb)], pa[np.isfinite(pa)], rtol=1e-9)


def test_static_model_ignores_velocities_and_predicted_at_rest_is_static():
    Y = uniform(problem(), 500)
    ref = EqualStepProblem((-9000, -9000), (9000, 9000), 45.0, THREATS, 9, kernel="numpy").evaluate(Y)
    at_rest = EqualStepProblem((-9000, -9000), (9000, 9000), 45.0, THREATS, 9, kernel="numpy",
                               threat_velocities_m_s=0 * VEL, threat_model="predicted")
    for p in (problem(), at_rest):
        ev = p.evaluate(Y)
        np.testing.assert_allclose(ev.objective, ref.objective, rtol=1e-12)
        np.testing.assert_allclose(ev.violation, ref.violation, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("cls", [EqualStepProblem, HeadingProblem])
def test_predicted_distance_is_the_closest_approach_in_time(cls):
    # Brute force: sample UAV0 along each segment in time and the threats at the same instants.
    p = problem(cls, "predicted")
    Y = uniform(p, 20, seed=3)
    w = p.waypoints(Y)
    for k in range(len(Y)):
        path = w[k]
        seg = np.hypot(*np.diff(path, axis=0).T)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        tau = np.linspace(0.0, arc[-1] / 200.0, 20001)
        uav = np.stack([np.interp(tau * 200.0, arc, path[:, c]) for c in range(2)], axis=-1)
        sampled = min(np.hypot(*(uav - (np.array(t[:2]) + v * tau[:, None])).T).min() for t, v in
                      zip(THREATS, VEL, strict=True))
        # the objective's threat term is sum(r / d); compare the closest approach via a single threat
        one = [cls((-9000.0, -9000.0), (9000.0, 9000.0), 45.0, [t], 9, threat_velocities_m_s=[v],
                   threat_model="predicted", kernel="numpy", **({"step_m": 800.0} if cls is HeadingProblem
                                                                else {}))
               for t, v in zip(THREATS, VEL, strict=True)]
        from metaopt.problems.uav.kernel_numpy import path_points, segment_threat_distances
        d_min = math.inf
        for q in one:
            x, y = path_points(Y[k:k + 1], q.cost_params)
            lens = np.hypot(np.diff(x), np.diff(y))
            t_pts = np.concatenate([[0.0], np.cumsum(lens)]) / 200.0
            d = segment_threat_distances(x, y, t_pts[None], q.cost_params.threats,
                                         q.cost_params.threat_velocity, q.cost_params.deviation, 1)
            d_min = min(d_min, float(d.min()))
        assert d_min == pytest.approx(sampled, abs=1.0)  # 20 001 samples: within a metre
        assert d_min <= sampled + 1e-6


# ---------------------------------------------------------------- the heading encoding


def test_heading_encoding_turns_steps_and_box():
    p = problem(HeadingProblem, step_m=700.0)
    assert np.all(p.lower == -30.0) and np.all(p.upper == 30.0)
    Y = uniform(p, 50, seed=2)
    w = p.waypoints(Y)
    steps = np.hypot(*np.diff(w[:, :-1], axis=1).transpose(2, 0, 1))
    assert steps == pytest.approx(np.full((50, 9), 700.0))
    headings = np.degrees(np.arctan2(*np.diff(w[:, :-1], axis=1).transpose(2, 0, 1)[::-1]))
    turns = wrap_deg(np.diff(np.concatenate([np.full((50, 1), 45.0), headings], axis=1), axis=1))
    assert turns == pytest.approx(Y, abs=1e-9)
    assert np.all(w[:, -1] == p.target)
    # every candidate keeps the turn and segment rules by construction: only threats and the airspace
    # can make one infeasible
    far = HeadingProblem((-9000, -9000), (9000, 9000), 45.0, [], 9, step_m=700.0, kernel="numpy")
    inside = np.all(np.abs(far.waypoints(Y)[:, 1:-1]) <= HW, axis=(1, 2))
    assert np.array_equal(far.evaluate(Y).feasible, inside)


def test_heading_encoding_may_turn_away_from_the_end_point():
    p = HeadingProblem((0, 0), (5000, 0), 0.0, [], 9, step_m=500.0, kernel="numpy")
    away = p.waypoints(np.array([[30.0] * 6 + [0.0] * 3]))[0]
    assert away[7, 0] < away[5, 0]  # after 180 degrees of turning it flies back
    assert p.evaluate(np.array([[30.0] * 6 + [0.0] * 3])).feasible[0]


@pytest.mark.parametrize("cls", [EqualStepProblem, HeadingProblem])
def test_encode_recovers_a_path_of_the_encoding(cls):
    p = problem(cls)
    Y = uniform(p, 5, seed=4)
    for y in Y:
        assert p.encode(p.waypoints(y[None])[0]) == pytest.approx(y, abs=1e-6)


def test_heading_encoding_rejects_a_step_below_the_segment_minimum():
    with pytest.raises(ValueError, match="step_m=400"):
        problem(HeadingProblem, step_m=400.0)


# ---------------------------------------------------------------- guidance and fallback


def test_pursuit_flies_a_feasible_plan_exactly_and_saturates_otherwise():
    g = PursuitGuidance(30.0)
    path = np.array([[0.0, 0.0], [1000.0, 200.0], [2000.0, 0.0]])
    heading0 = math.degrees(math.atan2(200, 1000))
    cmd = g.command(path, np.zeros(2), heading0 - 10.0, 0.0, 200.0)
    assert cmd.heading_deg == pytest.approx(heading0) and not cmd.saturated
    back = g.command(path, np.zeros(2), 180.0, 0.0, 200.0)  # flying away: turn 30 degrees, no more
    assert abs(wrap_deg(back.heading_deg - 180.0)) == pytest.approx(30.0) and back.saturated


def test_feasible_plans_are_flown_without_departure():
    sc = Scenario(uav=Aircraft("uav0", -9000.0, -9000.0, 45.0, 200.0, 5000.0),
                  target=Aircraft("target", 9000.0, 9000.0, 225.0, 400.0, 4000.0),
                  threats=(Aircraft("t", 9000.0, -9000.0, 90.0, 200.0, 1000.0),))
    mission = UavOnlinePathProblem(sc, max_time_s=12, planning=PAPER_MODEL)

    class Straight:
        def minimize(self, problem, budget, rng, callback=None):
            x = np.zeros(problem.dim)
            ev = problem.evaluate(x[None])

            class R:
                pass
            r = R()
            r.x, r.objective, r.violation = x, float(ev.objective[0]), float(ev.violation[0])
            r.feasible, r.evaluations, r.iterations = bool(ev.feasible[0]), 1, 1
            return r

    res = mission.run(Straight())
    assert all(p.feasible for p in res.plans)
    assert res.max_plan_deviation_m < 1e-6 and res.guidance_saturated_s == 0


def test_evasive_manoeuvres_are_flyable():
    paths = evasive_manoeuvres(np.zeros(2), 45.0, 200.0, 30.0, 10.0)
    assert "straight" in paths and "left_180" in paths and "right_30" in paths
    for path in paths.values():
        legs = np.diff(path, axis=0)
        assert np.hypot(*legs.T) == pytest.approx(np.full(10, 200.0))
        h = np.degrees(np.arctan2(legs[:, 1], legs[:, 0]))
        assert np.all(np.abs(wrap_deg(np.diff(np.concatenate([[45.0], h])))) <= 30.0 + 1e-9)


def _ambush():
    """UAV0 flies east toward a target; a threat waits just off its line, stationary."""
    return Scenario(
        uav=Aircraft("uav0", -9000.0, 0.0, 0.0, 200.0, 5000.0),
        target=Aircraft("target", 9000.0, 0.0, 180.0, 0.0, 4000.0),
        threats=(Aircraft("t", -4000.0, 0.0, 90.0, 0.0, 1500.0),),
    )


class _Straight:
    """Always returns the straight line to the plan's end (infeasible when a disk sits on it)."""

    def minimize(self, problem, budget, rng, callback=None):
        x = np.zeros(problem.dim)
        ev = problem.evaluate(x[None])
        return type("R", (), {"x": x, "objective": float(ev.objective[0]), "violation": float(ev.violation[0]),
                              "feasible": bool(ev.feasible[0]), "evaluations": 1, "iterations": 1})()


def test_evasive_fallback_avoids_a_fatal_plan():
    shot = UavOnlinePathProblem(_ambush(), max_time_s=120, planning=PAPER_MODEL).run(_Straight())
    assert shot.outcome == "shot_down" and shot.fallbacks == 0
    safe = UavOnlinePathProblem(_ambush(), max_time_s=120, planning=PAPER_MODEL, fallback="evasive",
                                fallback_horizon_s=10.0)
    res = safe.run(_Straight())
    assert res.outcome != "shot_down" and res.fallbacks > 0
    assert res.min_threat_clearance_m > 0 and res.turn_violations == 0
    flown = [p for p in res.plans if p.flown != "plan"]
    assert all(not p.feasible for p in flown)


def test_path_violation_of_a_clear_and_a_blocked_path():
    p = EqualStepProblem((-9000, 0), (9000, 0), 0.0, [(0.0, 0.0, 1000.0)], 9, kernel="numpy")
    clear = np.array([[-9000.0, 0.0], [-9000.0, 5000.0]])
    blocked = np.array([[-9000.0, 0.0], [9000.0, 0.0]])
    v = path_violation(p, [clear, blocked], 40.0)
    assert v[0] == 0.0 and v[1] > 0.0
    # continued straight past its end, the clear path leaves the airspace after 50 s
    assert path_violation(p, [clear], 60.0)[0] > 0.0
    # the threat is 8 km away: 10 s of the blocked path (2 km) do not reach it
    assert path_violation(p, [blocked], 10.0)[0] == 0.0


# ---------------------------------------------------------------- the robust guarantee


def _hit_after_a_feasible_plan(rng, t0, encoding, model):
    """A random instance, a random plan feasible under ``model`` and random admissible enemies: whether
    UAV0 flying the plan is hit anywhere along it (None when the instance has no feasible random plan)."""
    uav = rng.uniform(-8000, 8000, 2)
    heading = float(rng.uniform(-180, 180))
    aim = rng.uniform(-9000, 9000, 2)
    if np.hypot(*(aim - uav)) <= 5000:
        return None
    n_thr = int(rng.integers(1, 4))
    pos = rng.uniform(-9500, 9500, (n_thr, 2))
    speed = rng.uniform(100, 300, n_thr)
    ang = rng.uniform(-np.pi, np.pi, n_thr)
    vel = speed[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    radius = rng.uniform(500, 2500, n_thr)
    rule = EnemyTurnRule.at(float(t0), 10.0, 30.0, HW)
    end = plan_end(uav, aim, 6000.0)
    kw = {"threat_velocities_m_s": vel, "threat_model": model, "enemy_turns": rule, "kernel": "numpy"}
    threats = np.column_stack([pos, radius])
    if encoding == "heading":
        p = HeadingProblem(uav, end, heading, threats, 6, step_m=600.0, **kw)
    else:
        p = EqualStepProblem(uav, end, heading, threats, 9, **kw)
    Y = p.lower + rng.random((400, p.dim)) * (p.upper - p.lower)
    ok = Y[p.evaluate(Y).feasible]
    if len(ok) == 0:
        return None
    # the constrained part of the path (the heading encoding's last leg is not)
    path = p.waypoints(ok[:1])[0][: p.dim + (1 if encoding == "heading" else 2)]
    seg = np.hypot(*np.diff(path, axis=0).T)
    times = np.concatenate([[0.0], np.cumsum(seg)]) / 200.0
    uav_track = Track(times, path)
    turns = rng.uniform(-30, 30, (n_thr, 40))
    for j in range(n_thr):
        # the enemy's true motion, sampled densely enough to be piecewise linear between samples
        ts = np.union1d(times, np.arange(0.0, times[-1] + 1e-9, 0.25))
        enemy = Track(ts, _enemy_future(pos[j], vel[j], rule, turns[j], ts))
        if closest_approach(uav_track, enemy, radius[j])[1] is not None:
            return True
    return False


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(data=st.data(), t0=st.integers(0, 40), encoding=st.sampled_from(["equal_step", "heading"]))
def test_a_robust_feasible_plan_cannot_be_hit(data, t0, encoding):
    """Random instances, random plans kept where robust-feasible, random admissible enemies: UAV0 flying
    the plan is never hit during the control period flown, nor anywhere along the plan (the model's
    bound holds for the whole plan when its growth is not capped)."""
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    hit = _hit_after_a_feasible_plan(rng, t0, encoding, "robust")
    assume(hit is not None)
    assert not hit


def test_a_predicted_feasible_plan_can_be_hit():
    """The same check as above fails without the robust margin: the bound is what makes it hold."""
    rng = np.random.default_rng(2024)
    outcomes = [_hit_after_a_feasible_plan(rng, int(rng.integers(0, 40)), enc, "predicted")
                for _ in range(60) for enc in ("equal_step", "heading")]
    assert sum(o is True for o in outcomes) >= 1 and sum(o is False for o in outcomes) >= 1


def test_fly_path_replays_a_heading_sequence_exactly():
    sc = _ambush()
    mission = UavOnlinePathProblem(sc, max_time_s=60)
    headings = np.radians(np.concatenate([np.full(5, 30.0), np.full(55, 0.0)]))
    legs = 200.0 * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    path = np.vstack([[-9000.0, 0.0], [-9000.0, 0.0] + np.cumsum(legs, axis=0)])
    res = mission.fly_path(path)
    uav = np.array([(x, y) for _, n, x, y, *_ in res.trajectory if n == "uav0"])
    assert uav == pytest.approx(path[: len(uav)], abs=1e-6)
    assert res.replans == 0 and res.max_plan_deviation_m < 1e-6
    with pytest.raises(ValueError, match="starts at"):
        mission.fly_path(path + 1.0)


@pytest.mark.parametrize("kw, match", [
    ({"threat_model": "psychic"}, "threat_model='psychic': allowed values are static, predicted, robust, risk"),
    ({"target_model": "past"}, "target_model='past'"),
    ({"encoding": "spline"}, "encoding='spline'"),
    ({"fallback": "pray"}, "fallback='pray'"),
    ({"fallback_threat_model": "x"}, "fallback_threat_model='x'"),
    ({"horizon_m": -5.0}, "horizon_m=-5.0"),
    ({"horizon_m": math.inf}, "horizon_m=inf"),
    ({"horizon_m": math.nan}, "horizon_m=nan"),
    ({"heading_step_m": 0.0}, "heading_step_m=0.0"),
    ({"fallback_horizon_s": 0.5}, "fallback_horizon_s=0.5"),
    ({"robust_horizon_s": -1.0}, "robust_horizon_s=-1.0"),
    ({"threat_margin_m": math.nan}, "threat_margin_m=nan"),
    ({"warm_start": "yes"}, "warm_start='yes'"),
    ({"risk_samples": 0}, "risk_samples=0: must be an integer in [1, 65536]"),
    ({"risk_samples": 2.5}, "risk_samples=2.5"),
    ({"risk_samples": True}, "risk_samples=True"),
    ({"risk_bound": 1.0}, "risk_bound=1.0: must be a probability in [0, 1)"),
    ({"risk_bound": -0.1}, "risk_bound=-0.1"),
    ({"risk_bound": math.nan}, "risk_bound=nan"),
    ({"risk_horizon_s": 0.5}, "risk_horizon_s=0.5: must be a number of seconds in [1, 600]"),
    ({"risk_horizon_s": math.inf}, "risk_horizon_s=inf"),
    ({"controls_step_s": 0.0}, "controls_step_s=0.0"),
    ({"risk_weight_s": -1.0}, "risk_weight_s=-1.0: must be a finite number of seconds >= 0"),
])
def test_planning_model_rejects_bad_values_in_one_line(kw, match):
    with pytest.raises(ValueError, match=re.escape(match)) as e:
        PlanningModel(**kw)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match=list(kw)[0]):
        UavOnlinePathProblem(Scenario.paper(), **kw)


def test_enemy_future_is_what_the_mission_flies():
    mission = UavOnlinePathProblem(Scenario.paper(), max_time_s=40)
    future = mission.enemy_future(scenario_seed=7)
    res = mission.run(_Straight(), scenario_seed=7)
    flown = {n: np.array([(x, y) for t, m, x, y, *_ in res.trajectory if m == n]) for n in
             ("target", "threat1", "threat2", "threat3")}
    for k in range(int(res.terminal_time_s)):
        for i, name in enumerate(("target", "threat1", "threat2", "threat3")):
            assert future[k][i].points_m[0] == pytest.approx(flown[name][k])
            assert future[k][i].points_m[-1] == pytest.approx(flown[name][k + 1])


@pytest.mark.parametrize("encoding", ["equal_step", "heading"])
def test_warm_start_hands_the_previous_plan_carried_over(encoding):
    import metaopt

    seen = []

    class Recording:
        def __init__(self):
            self.inner = metaopt.make("de", population_size=10, max_iterations=3)

        def minimize(self, problem, budget, rng, callback=None, x0=None):
            seen.append((problem, None if x0 is None else x0.copy()))
            return self.inner.minimize(problem, budget, rng, x0=x0)

    mission = UavOnlinePathProblem(Scenario.paper(), max_time_s=3, planning=PAPER_MODEL, warm_start=True,
                                   encoding=encoding, horizon_m=8000.0)
    res = mission.run(Recording(), metaopt.Budget(max_evaluations=200))
    assert seen[0][1] is None and all(x0 is not None for _, x0 in seen[1:])
    for k in range(1, len(seen)):
        problem, x0 = seen[k]
        assert x0.shape == (1, problem.dim)
        assert np.all(x0 >= problem.lower - 1e-9) and np.all(x0 <= problem.upper + 1e-9)
        # the carried-over plan follows the previous one from UAV0's new position on
        before = res.plans[k - 1].flown_path_m
        carried = problem.waypoints(x0)[0]
        assert distance_to_path(carried[1], before) < 1.0
    off = UavOnlinePathProblem(Scenario.paper(), max_time_s=3, encoding=encoding)
    seen.clear()
    off.run(Recording(), metaopt.Budget(max_evaluations=200))
    assert all(x0 is None for _, x0 in seen)


@pytest.mark.parametrize("field, value, match", [
    ("x_m", math.nan, "x_m=nan"), ("y_m", math.inf, "y_m=inf"), ("heading_deg", math.nan, "heading_deg=nan"),
    ("speed_m_s", math.nan, "speed_m_s=nan"), ("speed_m_s", -1.0, "speed_m_s=-1.0"),
    ("radius_m", 0.0, "radius_m=0.0"), ("radius_m", "3000", "radius_m='3000'"), ("x_m", True, "x_m=True"),
])
def test_aircraft_refuses_bad_numbers(field, value, match):
    kw = {"name": "t", "x_m": 0.0, "y_m": 0.0, "heading_deg": 0.0, "speed_m_s": 100.0, "radius_m": 1000.0}
    kw[field] = value
    with pytest.raises(ValueError, match=match):
        Aircraft(**kw)


@pytest.mark.parametrize("kw, match", [
    ({"half_width_m": math.nan}, "half_width_m=nan"), ({"half_width_m": -5.0}, "half_width_m=-5.0"),
    ({"turn_interval_s": 0.0}, "turn_interval_s=0.0"), ({"turn_interval_s": 2.5}, "turn_interval_s=2.5"),
    ({"max_yaw_change_deg": 200.0}, "max_yaw_change_deg=200.0"), ({"time_step_s": math.inf}, "time_step_s=inf"),
])
def test_scenario_refuses_bad_settings(kw, match):
    sc = Scenario.paper()
    with pytest.raises(ValueError, match=match):
        Scenario(uav=sc.uav, target=sc.target, threats=sc.threats, **kw)


def test_scenario_refuses_a_standing_uav_and_an_aircraft_outside():
    sc = Scenario.paper()
    with pytest.raises(ValueError, match="UAV0 must move"):
        Scenario(uav=Aircraft("uav0", 0.0, 0.0, 0.0, 0.0, 5000.0), target=sc.target, threats=sc.threats)
    with pytest.raises(ValueError, match="outside the airspace"):
        Scenario(uav=sc.uav, target=Aircraft("target", 12000.0, 0.0, 0.0, 1.0, 1.0), threats=sc.threats)


def test_default_model_is_the_measured_one_and_paper_model_the_papers():
    m = UavOnlinePathProblem(Scenario.paper())
    assert m.planning == PlanningModel()
    assert (m.planning.threat_model, m.planning.fallback) != ("static", "none")
    lit = UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL)
    assert (lit.planning.threat_model, lit.planning.target_model, lit.planning.horizon_m,
            lit.planning.encoding, lit.planning.fallback) == ("static", "current", None, "equal_step", "none")
    # one field given as a keyword replaces the model's
    assert UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL, threat_model="robust") \
        .planning.threat_model == "robust"


@pytest.mark.slow
@pytest.mark.parametrize("args, message", [
    (["problem.threat_model=psychic"],
     "problem.threat_model='psychic': allowed values are static, predicted, robust, risk"),
    (["problem.horizon_m=-5"], "problem.horizon_m=-5.0: must be a positive number of metres or null"),
    (["problem.encoding=spline"], "problem.encoding='spline': allowed values are equal_step, heading, controls"),
    (["problem.target_model=future"], "problem.target_model='future'"),
    (["problem.fallback=pray"], "problem.fallback='pray'"),
    (["problem.encoding=heading", "problem.heading_step_m=100"], "step_m=100: must be >= min_segment_m=500"),
    (["+optimizer=convex"], "convex supports encoding=equal_step and threat_model=static only, not "
                            "encoding=controls"),
    (["+optimizer=convex", "problem=paper_literal", "problem.encoding=heading"],
     "convex supports encoding=equal_step only"),
    (["+optimizer=convex", "problem=paper_literal", "problem.threat_model=risk"],
     "convex supports threat_model=static only"),
    (["problem.risk_samples=0"], "problem.risk_samples=0: must be an integer in [1, 65536]"),
    (["problem.risk_bound=1.5"], "problem.risk_bound=1.5: must be a probability in [0, 1)"),
    (["problem.risk_horizon_s=0.2"], "problem.risk_horizon_s=0.2: must be a number of seconds in [1, 600]"),
    (["problem.controls_step_s=1.5"], "problem.controls_step_s=1.5: must be a positive multiple of 1.0 s"),
])
def test_cli_refuses_bad_planning_input_in_one_line(tmp_path, args, message):
    import subprocess
    import sys

    opt = [] if any(a.startswith("+optimizer") for a in args) else ["+optimizer=iwpa"]
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "metaopt", *opt, *args, f"hydra.run.dir={out}"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"metaopt: error: {proc.stderr.split('error: ', 1)[1].strip()}"]
    assert message in proc.stderr
    assert not out.exists()  # nothing written
