"""The controls encoding (docs/problem.md section 10) and the airspace kept in flight (section 6)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from metaopt.problems.uav import Aircraft, Scenario, UavOnlinePathProblem, airspace
from metaopt.problems.uav.controls import TAIL_CAP_S, ControlsProblem, mirror_images
from metaopt.problems.uav.geometry import wrap_deg
from metaopt.problems.uav.guidance import PursuitGuidance
from metaopt.problems.uav.risk import fold
from metaopt.problems.uav.simulation import fly_straight

HW = 10_000.0
THREATS = np.array([(-7000.0, 7000.0, 3000.0), (0.0, 0.0, 3000.0), (7000.0, -7000.0, 3000.0)])
VEL = np.array([[-141.42, -141.42], [-141.42, -141.42], [-141.42, -141.42]])


def plan(target=(9000.0, 0.0), target_vel=(0.0, 0.0), threats=(), kernel="numpy", **kw):
    return ControlsProblem((-9000.0, 0.0), 0.0, target, target_vel, threats, 9, kernel=kernel, **kw)


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
@pytest.mark.parametrize("target, target_vel, expect", [
    ((-1000.0, 0.0), (0.0, 0.0), 15.0),  # in range along the commands: (8000 - 5000) / 200
    ((9000.0, 0.0), (0.0, 0.0), 65.0),  # beyond them: 18 s, then (14400 - 5000) / 200 from the end
    ((9000.0, 0.0), (-400.0, 0.0), 13000.0 / 600.0),  # head on, closing at 600 m/s
])
def test_objective_is_the_time_until_the_target_is_in_range(kernel, target, target_vel, expect):
    p = plan(target, target_vel, kernel=kernel)
    ev = p.evaluate(np.zeros((1, 9)))
    assert ev.objective[0] == pytest.approx(expect, rel=1e-12) and ev.violation[0] == 0.0
    assert p.paper_cost(np.zeros((1, 9)))[0] == ev.objective[0]


def test_mirror_images_follow_the_unfolded_line():
    rows, covered = mirror_images(np.array([9000.0, 0.0]), np.array([400.0, 0.0]), HW, 120.0)
    # east out of the first cell at 2.5 s, out of the next at 52.5 s, then 102.5 s
    assert rows[:, 0].tolist() == [0.0, 20_000.0, 40_000.0, 60_000.0] and rows[:, 1].tolist() == [1, -1, 1, -1]
    assert covered == 120.0
    p = np.array([3000.0, -2000.0])
    for ox, sx, oy, sy in rows:  # every image folds back onto the point
        assert fold(np.array([ox + sx * p[0], oy + sy * p[1]]), HW) == pytest.approx(p)


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_a_fleeing_target_is_awaited_where_it_comes_back(kernel):
    # twice as fast, flying away east: no straight intercept, but it turns at the east wall after 25 s
    p = plan((0.0, 0.0), (400.0, 0.0), kernel=kernel)
    obj = p.evaluate(np.zeros((1, 9))).objective[0]
    assert 18.0 < obj < TAIL_CAP_S
    # the reflected target meets UAV0 flying straight on at (-9000 + 200 t) when their distance,
    # 10000 - (400 t - 10000) - (-9000 + 200 t), is 5000: t = 24000 / 600 = 40 s; the bound is below
    assert obj <= 40.0 + 1e-9


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), tx=st.floats(-8000, 8000), ty=st.floats(-8000, 8000),
       heading=st.floats(-180, 180))
def test_the_bound_beyond_the_commands_is_admissible(seed, tx, ty, heading):
    """The objective never exceeds the time at which the path, continued straight, has the target's
    prediction in range (one of the paths the bound must not overestimate)."""
    u = 300.0 * np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading))])
    p = ControlsProblem((-9000.0, -2000.0), 20.0, (tx, ty), u, (), 9, kernel="numpy")
    Y = np.random.default_rng(seed).uniform(-30, 30, (20, 9))
    obj = p.evaluate(Y).objective
    w = p.waypoints(Y)
    t = np.arange(0.0, 400.0, 0.01)
    target = fold(np.array([tx, ty]) + t[:, None] * u, HW)  # the prediction reflects at the walls
    for k in range(len(Y)):
        velocity = w[k, -1] - w[k, -2]  # the last leg, flown in one second
        flying = t <= 18.0
        pos = np.empty((len(t), 2))
        pos[flying] = np.stack([np.interp(t[flying], np.arange(19.0), w[k, :, c]) for c in range(2)], axis=-1)
        pos[~flying] = w[k, -1] + (t[~flying, None] - 18.0) * velocity
        gap = np.hypot(*(pos - target).T)
        inside = np.flatnonzero(gap <= 5000.0)
        if inside.size:
            assert obj[k] <= t[inside[0]] + 0.05  # within the commands, contact is checked on 1 s chords


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_commands_make_legs_of_one_step_within_the_turn_limit(kernel):
    p = plan(kernel=kernel, hold_steps=2)
    Y = np.random.default_rng(0).uniform(-30, 30, (50, 9))
    w = p.waypoints(Y)
    assert w.shape == (50, 19, 2)
    legs = np.diff(w, axis=1)
    assert np.hypot(legs[..., 0], legs[..., 1]) == pytest.approx(np.full((50, 18), 200.0))
    h = np.degrees(np.arctan2(legs[..., 1], legs[..., 0]))
    turns = wrap_deg(np.diff(np.concatenate([np.zeros((50, 1)), h], axis=1), axis=1))
    assert turns == pytest.approx(np.repeat(Y, 2, axis=1), abs=1e-9)
    assert p.encode(w[3]) == pytest.approx(Y[3], abs=1e-6)


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_a_plan_into_the_wall_is_infeasible_and_one_turning_in_time_is_not(kernel):
    # 1500 m from the east wall, heading at it: straight on leaves; a hard turn now stays viable
    p = ControlsProblem((8500.0, 0.0), 0.0, (-9000.0, 0.0), (0.0, 0.0), (), 9, kernel=kernel)
    straight, turn = np.zeros(9), np.array([30.0] * 3 + [0.0] * 6)
    ev = p.evaluate(np.stack([straight, turn]))
    assert ev.violation[0] > 0.0 and ev.violation[1] == 0.0
    # heading at it 200 m from the wall: even the hardest turn ends outside its viable set
    q = ControlsProblem((9800.0, 0.0), 0.0, (-9000.0, 0.0), (0.0, 0.0), (), 9, kernel=kernel)
    assert not q.evaluate(np.full((1, 9), 30.0)).feasible[0]


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_leaving_the_airspace_by_a_leg_weighs_as_much_as_a_sure_hit(kernel):
    # Straight on from 8500 m at the east wall: after 8 legs (1600 m) UAV0 is 100 m outside, and every
    # later leg 200 m further out. Leaving by one leg must cost at least 1 (the risk model's sure hit,
    # p - bound + depth, is about 1 to 2), so no optimizer trades the airspace for a threat.
    p = ControlsProblem((8500.0, 0.0), 0.0, (-9000.0, 0.0), (0.0, 0.0), (), 9, kernel=kernel)
    x_m = 8500.0 + 200.0 * np.arange(1, 19)
    outside_legs = np.maximum(x_m - HW, 0.0).sum() / 200.0
    violation = p.evaluate(np.zeros((1, 9))).violation[0]
    assert violation >= outside_legs > 1.0
    assert p.airspace_scale_m == pytest.approx(200.0)


@pytest.mark.parametrize("detour", [0.0, 1.5])
@pytest.mark.parametrize("model", ["static", "predicted", "robust"])
def test_numba_and_numpy_agree_under_every_deterministic_model(model, detour):
    pytest.importorskip("numba")
    kw = {"threat_velocities_m_s": VEL, "threat_model": model, "tail_detour_weight": detour}
    a = ControlsProblem((-4000.0, -4000.0), 45.0, (9000, 9000), (-282.8, -282.8), THREATS, 9, kernel="numpy", **kw)
    b = ControlsProblem((-4000.0, -4000.0), 45.0, (9000, 9000), (-282.8, -282.8), THREATS, 9, kernel="numba", **kw)
    Y = np.random.default_rng(1).uniform(-30, 30, (3000, 9))
    ea, eb = a.evaluate(Y), b.evaluate(Y)
    np.testing.assert_allclose(eb.objective, ea.objective, rtol=1e-9)
    np.testing.assert_allclose(eb.violation, ea.violation, rtol=1e-9, atol=1e-12)
    assert np.array_equal(ea.feasible, eb.feasible)
    if model != "robust":
        assert 0 < ea.feasible.mean() < 1


def test_controls_plans_are_flown_exactly():
    sc = Scenario.paper()
    # the same commands at every replan turn UAV0 20 degrees left each second: feasible for 3 s
    mission = UavOnlinePathProblem(sc, max_time_s=3, encoding="controls", threat_model="predicted",
                                   fallback="none")

    class Wavy:
        def minimize(self, problem, budget, rng, callback=None):
            x = np.array([20.0, -20.0] * 4 + [10.0])
            ev = problem.evaluate(x[None])
            return type("R", (), {"x": x, "objective": float(ev.objective[0]), "violation": float(ev.violation[0]),
                                  "feasible": bool(ev.feasible[0]), "evaluations": 1, "iterations": 1})()

    res = mission.run(Wavy())
    assert all(p.feasible for p in res.plans)
    assert res.max_plan_deviation_m < 1e-6 and res.guidance_saturated_s == 0 and res.turn_violations == 0
    uav = np.array([(x, y) for _, n, x, y, *_ in res.trajectory if n == "uav0"])
    for k, p in enumerate(res.plans[:-1]):
        assert uav[k + 1] == pytest.approx(p.waypoints_m[1], abs=1e-6)


# ---------------------------------------------------------------- the airspace


def test_seconds_outside_by_hand():
    assert airspace.seconds_outside([9900.0, 0.0], [10100.0, 0.0], 1.0, HW) == pytest.approx(0.5)
    assert airspace.seconds_outside([0.0, 0.0], [100.0, 0.0], 1.0, HW) == 0.0
    assert airspace.seconds_outside([10100.0, 0.0], [10100.0, 200.0], 1.0, HW) == 1.0
    assert airspace.seconds_outside([9950.0, 9950.0], [10050.0, 10050.0], 2.0, HW) == pytest.approx(1.0)


def test_viability_by_hand():
    radius, offset = airspace.turn_circle(200.0, 30.0)
    assert radius == pytest.approx(100.0 / math.sin(math.radians(15.0))) and offset == 105.0
    # heading at the wall: the circle's centre lies 100 m behind the aircraft (R sin 15 degrees), so it
    # is viable while x - 100 + R <= the wall
    edge = HW + 100.0 - radius
    assert airspace.viable([edge - 1.0, 0.0], 0.0, 200.0, 30.0, HW)
    assert not airspace.viable([edge + 1.0, 0.0], 0.0, 200.0, 30.0, HW)
    # along the wall, close to it: only the turn away from it is viable
    assert airspace.viable_sides([HW - 100.0, 0.0], 90.0, 200.0, 30.0, HW) == (True, False)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-9600, 9600), y=st.floats(-9600, 9600), heading=st.floats(-180, 180),
       aim=st.floats(-180, 180))
def test_the_guidance_never_leaves_the_airspace_from_a_viable_state(x, y, heading, aim):
    g = PursuitGuidance(30.0, HW)
    pos = np.array([x, y])
    if not airspace.viable(pos, heading, 200.0, 30.0, HW):
        return
    # a plan straight out of the square, far beyond the wall
    path = np.vstack([pos, pos + 40_000.0 * np.array([math.cos(math.radians(aim)), math.sin(math.radians(aim))])])
    progress = 0.0
    for _ in range(120):
        cmd = g.command(path, pos, heading, progress, 200.0)
        assert abs(wrap_deg(cmd.heading_deg - heading)) <= 30.0 + 1e-9
        track = fly_straight(pos, cmd.heading_deg, 200.0, 1.0)
        assert airspace.seconds_outside(track.points_m[0], track.points_m[-1], 1.0, HW) == 0.0
        pos, heading, progress = track.points_m[-1], cmd.heading_deg, cmd.progress_m


def _wall_run():
    """UAV0 near the east wall, the target in the corner and in range only within 1 m: plans end there
    or fly straight on, out of the square."""
    return Scenario(uav=Aircraft("uav0", 8000.0, 0.0, 0.0, 200.0, 1.0),
                    target=Aircraft("target", 9990.0, 9990.0, 0.0, 0.0, 1.0),
                    threats=(Aircraft("t", -9000.0, -9000.0, 90.0, 0.0, 100.0),))


@pytest.mark.parametrize("kw", [{"threat_model": "static", "fallback": "none", "target_model": "current",
                                 "horizon_m": None},
                                {"encoding": "controls", "threat_model": "predicted", "fallback": "none"}])
def test_missions_keep_the_airspace(kw):
    class Away:
        """Plans straight on (infeasible near the wall, flown anyway: no fallback)."""

        def minimize(self, problem, budget, rng, callback=None):
            x = np.zeros(problem.dim)
            ev = problem.evaluate(x[None])
            return type("R", (), {"x": x, "objective": float(ev.objective[0]), "violation": float(ev.violation[0]),
                                  "feasible": bool(ev.feasible[0]), "evaluations": 1, "iterations": 1})()

    res = UavOnlinePathProblem(_wall_run(), max_time_s=60, **kw).run(Away())
    uav = np.array([(x, y) for _, n, x, y, *_ in res.trajectory if n == "uav0"])
    assert np.all(np.abs(uav) <= HW) and res.seconds_outside_airspace == 0.0
    assert res.viability_overrides > 0


@pytest.mark.slow
def test_the_reported_mission_no_longer_leaves_the_airspace():
    """The issue's case: `+optimizer=wpa problem=paper scenario_seed=2 seed=2` under the old default
    model flew outside from t = 46 s to 53 s."""
    import metaopt

    m = UavOnlinePathProblem(Scenario.paper(), threat_model="robust", robust_horizon_s=10.0, encoding="equal_step",
                             fallback="evasive", fallback_horizon_s=5.0, target_model="predicted",
                             horizon_m=8000.0)
    res = m.run(metaopt.make("wpa"), None, seed=2, scenario_seed=2)
    assert res.seconds_outside_airspace == 0.0


# UAV0 from (-9000, 0) heading east, the target at rest at (9000, 0): the commands end at (-5400, 0) at 18 s
# and the bound flies on east for 47 s, to (4000, 0). A disk of 1000 m whose centre the flight passes at h
# costs 2 (sqrt(a^2 + (r - h)^2) - a), a = sqrt(r^2 - h^2), metres: 2 r (sqrt(2) - 1) at h = 0.
@pytest.mark.parametrize("kernel", ["numpy", "numba"])
@pytest.mark.parametrize(("threat", "velocity", "detour_m"), [
    ((2000.0, 0.0), (0.0, 0.0), 2000.0 * (math.sqrt(2.0) - 1.0)),  # at rest, on the way
    ((2000.0, 500.0), (0.0, 0.0), 2.0 * (1000.0 - math.sqrt(750_000.0))),  # 500 m aside
    ((2000.0, 1500.0), (0.0, 0.0), 0.0),  # clear of the way
    ((6000.0, 0.0), (-100.0, 0.0), 2000.0 * (math.sqrt(2.0) - 1.0)),  # head on, met at 32 s of the 47
    ((2000.0, -5500.0), (0.0, 100.0), 2000.0 * (math.sqrt(2.0) - 1.0)),  # crossing: at (2000, 0) at 55 s
    ((2000.0, 5500.0), (0.0, 100.0), 0.0),  # crossing the other way: far ahead of UAV0
    ((5500.0, 0.0), (0.0, 0.0), 0.0),  # beyond where the bound's flight ends (5000 m short of the target)
])
def test_the_tail_detour_by_hand(kernel, threat, velocity, detour_m):
    if kernel == "numba":
        pytest.importorskip("numba")
    kw = {"threat_velocities_m_s": [velocity], "threat_model": "predicted", "kernel": kernel}
    free = plan(threats=[(*threat, 1000.0)], **kw)
    seen = plan(threats=[(*threat, 1000.0)], tail_detour_weight=2.0, **kw)
    straight = np.zeros((1, 9))
    assert free.evaluate(straight).objective[0] == pytest.approx(65.0)
    assert seen.evaluate(straight).objective[0] == pytest.approx(65.0 + 2.0 * detour_m / 200.0, abs=1e-9)
    np.testing.assert_array_equal(seen.evaluate(straight).violation, free.evaluate(straight).violation)


def test_the_tail_detour_folds_the_threats_at_the_walls():
    from metaopt.problems.uav.controls import fold_with_sign

    x = np.linspace(-45_000.0, 45_000.0, 9001)
    folded, sign = fold_with_sign(x, HW)
    np.testing.assert_array_equal(folded, fold(x, HW))
    step = fold(x + 1.0, HW) - folded  # the folded motion of a unit step, away from the walls
    away = np.abs(np.abs(folded) - HW) > 2.0
    np.testing.assert_allclose(step[away], sign[away], atol=1e-6)


def test_the_tail_detour_refuses_a_bad_weight():
    with pytest.raises(ValueError, match=r"tail_detour_weight=-1.0: must be a finite number >= 0"):
        plan(threats=[(0.0, 0.0, 1000.0)], tail_detour_weight=-1.0)
    with pytest.raises(ValueError, match=r"tail_detour_weight=inf: must be a finite number >= 0"):
        UavOnlinePathProblem(Scenario.paper(), tail_detour_weight=math.inf)
