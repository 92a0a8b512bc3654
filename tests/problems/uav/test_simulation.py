"""Kinematics and the receding-horizon mission (docs/problem.md sections 1, 2 and 6)."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from metaopt.problems.uav import PAPER_MODEL, Aircraft, Scenario, UavOnlinePathProblem
from metaopt.problems.uav.geometry import turn_angles_deg, wrap_deg
from metaopt.problems.uav.guidance import distance_to_path
from metaopt.problems.uav.simulation import Track, closest_approach, move_reflecting

import metaopt

HW = 10_000.0


def track(times, points):
    return Track(np.asarray(times, dtype=float), np.asarray(points, dtype=float))


# ---------------------------------------------------------------- cheap optimizers


@dataclass
class Result:
    x: np.ndarray
    objective: float
    violation: float
    feasible: bool
    evaluations: int = 1
    iterations: int = 1


class FixedPlan:
    """Returns ``fraction * upper`` (0: the straight line S-T), or with ``zigzag`` alternately
    ``fraction * upper`` and ``fraction * lower``, which puts a real turn at every vertex."""

    def __init__(self, fraction=0.0, zigzag=False):
        self.fraction = fraction
        self.zigzag = zigzag
        self.calls = 0

    def minimize(self, problem, budget, rng, callback=None):
        self.calls += 1
        x = self.fraction * np.asarray(problem.upper, dtype=float)
        if self.zigzag:
            x[1::2] = self.fraction * np.asarray(problem.lower, dtype=float)[1::2]
        ev = problem.evaluate(x[None])
        return Result(x, float(ev.objective[0]), float(ev.violation[0]), bool(ev.feasible[0]))


def aircraft(name, x, y, heading, speed, radius):
    return Aircraft(name, float(x), float(y), float(heading), float(speed), float(radius))


def rows_of(result, name):
    """``(t, x, y, heading)`` rows of one aircraft, as an array ordered by time."""
    return np.array([(t, x, y, h) for t, n, x, y, h, _ in result.trajectory if n == name])


def quiet_scenario():
    """Slow enemies far from UAV0's path and from the walls: no reflection, no contact for ~45 s."""
    return Scenario(
        uav=aircraft("uav0", -9000, -9000, 60, 200, 5000),
        target=aircraft("target", 0, 5000, 10, 50, 4000),
        threats=(
            aircraft("t1", 5000, -5000, 90, 50, 100),
            aircraft("t2", -5000, 5000, 0, 80, 100),
        ),
    )


# ---------------------------------------------------------------- move_reflecting


def test_move_straight_without_wall():
    tr, vel = move_reflecting(np.array([0.0, 0.0]), np.array([30.0, -40.0]), 2.0, HW)
    assert tr.points_m[-1] == pytest.approx([60.0, -80.0])
    assert tr.times_s[0] == 0.0 and tr.times_s[-1] == 2.0
    assert vel == pytest.approx([30.0, -40.0])


def test_move_reflects_at_one_wall():
    # Reaches x = 10000 after 0.5 s and flies back 0.5 s.
    tr, vel = move_reflecting(np.array([9900.0, 0.0]), np.array([200.0, 0.0]), 1.0, HW)
    assert tr.times_s == pytest.approx([0.0, 0.5, 1.0])
    assert tr.points_m == pytest.approx(np.array([[9900.0, 0.0], [10000.0, 0.0], [9900.0, 0.0]]))
    assert vel == pytest.approx([-200.0, 0.0])
    # Left wall, with a y component that must not change.
    tr, vel = move_reflecting(np.array([-9950.0, 100.0]), np.array([-100.0, 50.0]), 1.0, HW)
    assert tr.points_m[-1] == pytest.approx([-9950.0, 150.0])
    assert vel == pytest.approx([100.0, 50.0])


def test_move_reflects_in_a_corner_flips_both():
    tr, vel = move_reflecting(np.array([9900.0, 9900.0]), np.array([200.0, 200.0]), 1.0, HW)
    assert vel == pytest.approx([-200.0, -200.0])
    assert tr.points_m[-1] == pytest.approx([9900.0, 9900.0])
    assert tr.at(np.array([0.5]))[0] == pytest.approx([HW, HW])
    # Bottom-left corner.
    tr, vel = move_reflecting(np.array([-9990.0, -9980.0]), np.array([-20.0, -40.0]), 1.0, HW)
    assert vel == pytest.approx([20.0, 40.0])
    assert tr.points_m[-1] == pytest.approx([-9990.0, -9980.0])


def test_move_reflects_at_two_walls_in_one_step():
    # x wall at 0.5 s, y wall at 0.75 s.
    tr, vel = move_reflecting(np.array([9950.0, 9850.0]), np.array([100.0, 200.0]), 1.0, HW)
    assert tr.times_s == pytest.approx([0.0, 0.5, 0.75, 1.0])
    expect = [[9950.0, 9850.0], [10000.0, 9950.0], [9975.0, 10000.0], [9950.0, 9950.0]]
    assert tr.points_m == pytest.approx(np.array(expect))
    assert vel == pytest.approx([-100.0, -200.0])


@settings(max_examples=150, deadline=None)
@given(
    x=st.floats(-HW, HW), y=st.floats(-HW, HW), heading=st.floats(-180.0, 180.0),
    # Subnormal velocity components overflow the wall-time division (harmless: inf = never), so keep
    # speeds away from them.
    speed=st.one_of(st.just(0.0), st.floats(1e-3, 3000.0)), duration=st.floats(0.01, 5.0),
)
def test_move_reflecting_stays_inside_and_keeps_speed(x, y, heading, speed, duration):
    v = speed * np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading))])
    tr, vel = move_reflecting(np.array([x, y]), v, duration, HW)
    assert np.all(np.abs(tr.points_m) <= HW + 1e-9)
    assert np.all(np.diff(tr.times_s) >= 0.0)
    assert tr.times_s[-1] == pytest.approx(duration)
    # Reflection only flips signs, so each component keeps its magnitude and the path length is v t.
    assert np.abs(vel) == pytest.approx(np.abs(v))
    length = float(np.sum(np.hypot(*np.diff(tr.points_m, axis=0).T)))
    assert length == pytest.approx(speed * duration, rel=1e-9, abs=1e-6)


# ---------------------------------------------------------------- closest_approach


def test_head_on_pass_between_whole_seconds():
    # a flies +x, b flies -x 100 m to the side: 2002 m apart at both ends, 100 m at t = 0.5.
    a = track([0.0, 1.0], [[-1000.0, 0.0], [1000.0, 0.0]])
    b = track([0.0, 1.0], [[1000.0, 100.0], [-1000.0, 100.0]])
    d, contact = closest_approach(a, b, 500.0)
    assert d == pytest.approx(100.0)
    # |(-2000 + 4000 t, -100)| = 500  =>  t = 0.5 - sqrt(500^2 - 100^2) / 4000.
    assert contact == pytest.approx(0.5 - math.sqrt(240_000.0) / 4000.0)
    d, contact = closest_approach(a, b, 99.0)
    assert d == pytest.approx(100.0) and contact is None


def test_closest_approach_over_breakpoints_of_both_tracks():
    # a turns at t = 0.5; b sits still. The minimum (100 m) is reached inside a's second piece at 0.75.
    a = track([0.0, 0.5, 1.0], [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    b = track([0.0, 1.0], [[200.0, 50.0], [200.0, 50.0]])
    d, contact = closest_approach(a, b, 105.0)
    assert d == pytest.approx(100.0)
    # On the second piece rel = (-100, -50 + 200 tau): 100^2 + (200 tau - 50)^2 = 105^2.
    assert contact == pytest.approx(0.5 + (50.0 - math.sqrt(105.0**2 - 100.0**2)) / 200.0)
    # b with its own breakpoint: it is at (100, 300) until 0.25, then flies to (100, 60) at 1.0.
    b2 = track([0.0, 0.25, 1.0], [[100.0, 300.0], [100.0, 300.0], [100.0, 60.0]])
    d, _ = closest_approach(a, b2, 1.0)
    # After 0.5 both move along x = 100: a's y = 200 (t - 0.5), b's y = 300 - 320 (t - 0.25); they meet
    # where 200 t - 100 = 380 - 320 t, i.e. t = 12/13 < 1.
    assert d == pytest.approx(0.0, abs=1e-9)


def test_closest_approach_contact_at_start_and_parallel():
    a = track([0.0, 1.0], [[0.0, 0.0], [200.0, 0.0]])
    b = track([0.0, 1.0], [[0.0, 50.0], [200.0, 50.0]])
    d, contact = closest_approach(a, b, 60.0)
    assert d == pytest.approx(50.0) and contact == 0.0
    d, contact = closest_approach(a, b, 40.0)
    assert d == pytest.approx(50.0) and contact is None
    # Receding: the minimum is at the start of the step.
    c = track([0.0, 1.0], [[-300.0, 0.0], [-600.0, 0.0]])
    d, contact = closest_approach(a, c, 100.0)
    assert d == pytest.approx(300.0) and contact is None


# ---------------------------------------------------------------- the mission


def test_straight_mission_speeds_plans_and_timeout():
    sc = Scenario.paper()
    res = UavOnlinePathProblem(sc, planning=PAPER_MODEL, max_time_s=15).run(FixedPlan(0.0), scenario_seed=5)
    # The straight line meets the centre threat only after ~24 s: the mission must time out at 15 s.
    assert res.outcome == "timeout" and res.terminal_time_s == 15.0
    uav, tgt = rows_of(res, "uav0"), rows_of(res, "target")
    assert uav[:, 0] == pytest.approx(np.arange(16.0))
    assert res.replans == 15
    assert uav[0, 3] == 45.0 and tgt[0, 3] == 225.0
    for k in range(15):
        # Each second UAV0 flies 200 m straight at the target's position at the replan.
        to_target = tgt[k, 1:3] - uav[k, 1:3]
        expect = uav[k, 1:3] + 200.0 * to_target / np.hypot(*to_target)
        assert uav[k + 1, 1:3] == pytest.approx(expect, abs=1e-6)
        plan = res.plans[k]
        assert plan.t_s == k
        assert plan.waypoints_m[0] == pytest.approx(uav[k, 1:3])
        assert plan.waypoints_m[-1] == pytest.approx(tgt[k, 1:3])
        assert (plan.paper_cost == math.inf) == (not plan.feasible) == (plan.violation > 0.0)
    for name, speed in (("target", 400.0), ("threat1", 200.0), ("threat2", 200.0), ("threat3", 200.0)):
        r = rows_of(res, name)
        step = np.hypot(*np.diff(r[:, 1:3], axis=0).T)
        assert step == pytest.approx(np.full(15, speed), rel=1e-9)
    # The first plan's threats are the threats' positions at t = 0.
    assert res.first_problem.threats[:, :2] == pytest.approx(np.array([[-7000, 7000], [0, 0], [7000, -7000]]))


def test_uav_follows_a_bent_plan_turning_like_an_aircraft():
    # One zigzag plan flown for 30 s (6000 m): its vertices turn by more than the 30 degree limit, so the
    # aircraft cannot fly it exactly; it follows it at most 30 degrees a second, staying near it.
    sc = quiet_scenario()
    mission = UavOnlinePathProblem(sc, planning=PAPER_MODEL, control_period_s=30.0, max_time_s=30)
    opt = FixedPlan(0.3, zigzag=True)
    res = mission.run(opt)
    assert opt.calls == 1 and res.replans == 1
    path = res.plans[0].waypoints_m
    assert turn_angles_deg(path).max() > 30.0 and not res.plans[0].feasible
    uav = rows_of(res, "uav0")
    turns = np.abs(wrap_deg(np.diff(uav[:, 3])))
    assert turns.max() <= 30.0 + 1e-9 and turns.max() > 20.0
    assert res.max_turn_deg == pytest.approx(turns.max()) and res.turn_violations == 0
    assert res.guidance_saturated_s > 0
    dev = np.array([d for _, n, *_, d in res.trajectory if n == "uav0"])
    expect = [distance_to_path(p, path) for p in uav[:, 1:3]]
    assert dev == pytest.approx(expect, abs=1e-9)
    assert res.max_plan_deviation_m == pytest.approx(dev.max()) and 0 < dev.max() < 1500.0
    assert np.all(np.hypot(*np.diff(uav[:, 1:3], axis=0).T) == pytest.approx(200.0, rel=1e-12))
    assert res.flown_length_m == pytest.approx(6000.0, rel=1e-12)


def test_enemies_turn_only_every_10_s_by_at_most_30_deg():
    res = UavOnlinePathProblem(quiet_scenario(), planning=PAPER_MODEL, max_time_s=44).run(FixedPlan(0.0), scenario_seed=11)
    assert res.outcome == "timeout"
    for name, speed in (("target", 50.0), ("t1", 50.0), ("t2", 80.0)):
        r = rows_of(res, name)
        assert np.all(np.abs(r[:, 1:3]) < HW)  # no reflection in this window
        d = np.diff(r[:, 1:3], axis=0)  # d[k]: motion over [k, k + 1]
        assert np.hypot(*d.T) == pytest.approx(np.full(len(d), speed), rel=1e-9)
        course = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        change = np.abs(wrap_deg(np.diff(course)))  # change[k - 1]: between [k-1, k] and [k, k+1]
        turn_times = np.arange(1, len(d))
        at_turn = turn_times % 10 == 0
        assert np.all(change[~at_turn] < 1e-9)
        assert np.all(change[at_turn] <= 30.0 + 1e-9)
        assert np.all(change[at_turn] > 1e-6)  # a uniform draw is never exactly zero
        # Until t = 10 they fly their initial course.
        h0 = {"target": 10.0, "t1": 90.0, "t2": 0.0}[name]
        assert np.abs(wrap_deg(course[:10] - h0)) == pytest.approx(np.zeros(10), abs=1e-9)


def test_scenario_seed_fixes_enemy_tracks_whatever_the_optimizer():
    mission = UavOnlinePathProblem(quiet_scenario(), planning=PAPER_MODEL, max_time_s=25)
    a = mission.run(FixedPlan(0.0), seed=0, scenario_seed=3)
    b = mission.run(FixedPlan(0.2), seed=99, scenario_seed=3)
    c = mission.run(FixedPlan(0.0), seed=0, scenario_seed=4)
    assert not np.allclose(rows_of(a, "uav0"), rows_of(b, "uav0"))  # the optimizers differ
    for name in ("target", "t1", "t2"):
        ra, rb, rc = rows_of(a, name), rows_of(b, name), rows_of(c, name)
        assert np.array_equal(ra[:, :3], rb[:, :3])
        # Another scenario seed: the same until the first turn at t = 10, different after it.
        assert np.array_equal(ra[:11, :3], rc[:11, :3])
        assert not np.allclose(ra[11:, 1:3], rc[11:, 1:3])


def _line_scenario(threat, target_x=9000.0):
    return Scenario(
        uav=aircraft("uav0", -9000, 0, 0, 200, 5000),
        target=aircraft("target", target_x, 0, 180, 0, 4000),
        threats=(threat,),
    )


def test_shot_down_by_a_threat_on_the_path():
    # UAV0 flies along y = 0 from x = -9000; the threat sits at (100, 0) with r = 3000, so contact is at
    # x = -2900: (9000 - 2900) / 200 = 30.5 s, inside the step from 30 to 31.
    sc = _line_scenario(aircraft("t", 100, 0, 90, 0, 3000))
    res = UavOnlinePathProblem(sc, planning=PAPER_MODEL, max_time_s=100).run(FixedPlan(0.0))
    assert res.outcome == "shot_down"
    assert res.terminal_time_s == pytest.approx(30.5, abs=1e-9)
    assert rows_of(res, "uav0")[-1, 0] == 31.0
    assert res.min_threat_clearance_m == pytest.approx(-100.0, abs=1e-6)


def test_shot_down_first_contact_off_axis():
    # Threat at (0, 2000), r = 3000: first contact where x^2 + 2000^2 = 3000^2, x = -sqrt(5e6).
    sc = _line_scenario(aircraft("t", 0, 2000, 90, 0, 3000))
    res = UavOnlinePathProblem(sc, planning=PAPER_MODEL, max_time_s=100).run(FixedPlan(0.0))
    assert res.outcome == "shot_down"
    assert res.terminal_time_s == pytest.approx((9000.0 - math.sqrt(5e6)) / 200.0, abs=1e-9)


def test_shot_down_between_whole_seconds():
    # A 1000 m/s threat crosses UAV0's track at t = 0.5 with r = 50: ~510 m apart at t = 0 and t = 1.
    # rel(t) = (200 t - 100, 1000 t - 500) = (t - 0.5)(200, 1000): contact at 0.5 - 50 / |(200, 1000)|.
    sc = _line_scenario(aircraft("t", -8900, 500, -90, 1000, 50))
    res = UavOnlinePathProblem(sc, planning=PAPER_MODEL, max_time_s=100).run(FixedPlan(0.0))
    uav, thr = rows_of(res, "uav0"), rows_of(res, "t")
    assert np.all(np.hypot(*(uav[:, 1:3] - thr[:, 1:3]).T) > 500.0)
    assert res.outcome == "shot_down"
    assert res.terminal_time_s == pytest.approx(0.5 - 50.0 / math.hypot(200.0, 1000.0), abs=1e-9)


def test_success_when_target_within_5000_m():
    # 6100 m apart, closing at 200 m/s: 5100 m at t = 5, 4900 m at t = 6.
    sc = Scenario(
        uav=aircraft("uav0", -3000, 0, 0, 200, 5000),
        target=aircraft("target", 3100, 0, 90, 0, 4000),
        threats=(aircraft("t", 0, -9000, 0, 0, 100),),
    )
    res = UavOnlinePathProblem(sc, planning=PAPER_MODEL, max_time_s=100).run(FixedPlan(0.0))
    assert res.outcome == "success"
    assert res.terminal_time_s == 6.0
    assert res.replans == 6
    # Already within range at t = 0: success before any plan.
    sc0 = Scenario(uav=sc.uav, target=aircraft("target", 1900, 0, 90, 0, 4000), threats=sc.threats)
    res0 = UavOnlinePathProblem(sc0, planning=PAPER_MODEL, max_time_s=100).run(FixedPlan(0.0))
    assert res0.outcome == "success" and res0.terminal_time_s == 0.0 and res0.replans == 0


def test_mission_rejects_bad_settings():
    with pytest.raises(ValueError):
        UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL, control_period_s=1.5)
    with pytest.raises(ValueError):
        UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL, max_time_s=0)
    with pytest.raises(ValueError):
        UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL, kernel="fortran")


def test_numba_and_numpy_kernels_fly_the_same_mission():
    runs = {}
    for kernel in ("numba", "numpy"):
        mission = UavOnlinePathProblem(Scenario.paper(), planning=PAPER_MODEL, max_time_s=5, kernel=kernel)
        opt = metaopt.make("iwpa", max_iterations=3, pack_size=20)
        runs[kernel] = mission.run(opt, metaopt.Budget(), seed=1, scenario_seed=2)
    a, b = runs["numba"], runs["numpy"]
    assert a.outcome == b.outcome == "timeout"
    assert [r[:2] for r in a.trajectory] == [r[:2] for r in b.trajectory]
    np.testing.assert_allclose(
        np.array([r[2:] for r in a.trajectory]), np.array([r[2:] for r in b.trajectory]), rtol=0, atol=1e-6,
        equal_nan=True,
    )
    assert [p.feasible for p in a.plans] == [p.feasible for p in b.plans]
    assert a.evaluations == b.evaluations
    for pa, pb in zip(a.plans, b.plans):
        np.testing.assert_allclose(pa.waypoints_m, pb.waypoints_m, rtol=0, atol=1e-6)
